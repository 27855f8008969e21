//! The README's examples, executed: what it shows is what the tools answer.

use std::process::Command;

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap()
}

#[test]
fn the_ablation_table_is_what_slosh_compare_prints() {
    let text = readme();
    let start = text.find("<!-- ablation-table").expect("table marker");
    let start = start + text[start..].find('\n').unwrap() + 1;
    let end = text.find("<!-- /ablation-table -->").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(["compare", "--format", "table"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(&text[start..end], String::from_utf8(out.stdout).unwrap());
}

#[test]
fn the_danger_zone_example_gives_the_numbers_the_readme_quotes() {
    let text = readme();
    let doc_start = text
        .find(r#"{"vehicle": {"mass": 15000"#)
        .expect("example document");
    let doc_end = doc_start + text[doc_start..].find("\n```").unwrap();
    let answer = eom_core::danger::danger_zone_json(&text[doc_start..doc_end], None).unwrap();
    let m = &answer.modes[0];
    let quoted = |s: &str| assert!(text.contains(s), "README no longer quotes {s}");
    quoted("`centre_of_percussion` 1.33333 m");
    assert!((answer.centre_of_percussion - 1.33333).abs() < 5e-6);
    quoted("`k3_extended` [−0.492625, 1.333333] m");
    assert!(
        (m.k3_extended[0] + 0.492625).abs() < 5e-7 && (m.k3_extended[1] - 1.333333).abs() < 5e-7
    );
    quoted("`required_damping_ratio` 0.011568");
    assert!((m.required_damping_ratio.unwrap() - 0.011568).abs() < 5e-7);
    quoted("`unstable_interval` [−0.4926245, 1.3333333]");
    let [a, b] = answer.sweep.unstable_interval.unwrap();
    assert!(
        (a + 0.4926245).abs() < 5e-8 && (b - 1.3333333).abs() < 5e-8,
        "[{a}, {b}]"
    );
    assert!(m.inside);
}

#[test]
fn the_bundled_summary_is_what_slosh_simulate_prints() {
    let text = readme();
    let out = Command::new(env!("CARGO_BIN_EXE_slosh"))
        .arg("simulate")
        .output()
        .unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&printed),
        "README's summary differs from:\n{printed}"
    );
}
