//! Generates one test per reference scenario file, so that a new file is a new test.

use std::fmt::Write;

/// The reference scenarios the project holds (`tests/reference/scenarios`): a file deleted or
/// added by mistake changes the count, and the build says so instead of silently dropping tests.
const EXPECTED_SCENARIOS: usize = 7;

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reference")
        .join("scenarios");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("tests/reference/scenarios")
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".json"))
                .map(str::to_string)
        })
        .collect();
    names.sort();
    assert_eq!(
        names.len(),
        EXPECTED_SCENARIOS,
        "tests/reference/scenarios holds {} scenarios ({names:?}), expected {EXPECTED_SCENARIOS}: update EXPECTED_SCENARIOS with the shared references",
        names.len()
    );
    let mut code = String::new();
    for name in names {
        let ident = name.replace('-', "_");
        writeln!(code, "#[test] fn {ident}_dop853() {{ check_reference({name:?}, Method::Dop853, REFERENCE_TOLERANCE); }}").unwrap();
        writeln!(code, "#[test] fn {ident}_dopri5() {{ check_reference({name:?}, Method::Dopri5, REFERENCE_TOLERANCE); }}").unwrap();
        writeln!(code, "#[test] fn {ident}_rk4_1ms() {{ check_reference({name:?}, Method::Rk4, RK4_TOLERANCE); }}").unwrap();
    }
    let out = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("reference_tests.rs");
    std::fs::write(out, code).unwrap();
}
