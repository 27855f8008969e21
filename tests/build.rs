//! Generates one test per reference scenario file, so that a new file is a new test.

use std::fmt::Write;
use std::path::Path;

/// The reference scenarios the project holds, per folder of `tests/reference` (the open-loop
/// set, and the closed-loop one that needs `control`): a file deleted or added by mistake changes
/// the count, and the build says so instead of silently dropping tests.
const EXPECTED_SCENARIOS: [(&str, usize); 2] = [("", 7), ("closed-loop", 1)];

/// The scenario names of one folder, sorted.
fn scenarios(dir: &Path) -> Vec<String> {
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".json"))
                .map(str::to_string)
        })
        .collect();
    names.sort();
    names
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("reference");
    let mut code = String::new();
    for (folder, expected) in EXPECTED_SCENARIOS {
        let names = scenarios(&root.join(folder).join("scenarios"));
        assert_eq!(
            names.len(),
            expected,
            "tests/reference/{folder}/scenarios holds {} scenarios ({names:?}), expected {expected}: update EXPECTED_SCENARIOS with the shared references",
            names.len()
        );
        for name in names {
            let ident = name.replace('-', "_");
            let id = if folder.is_empty() {
                name.clone()
            } else {
                format!("{folder}/{name}")
            };
            writeln!(code, "#[test] fn {ident}_dop853() {{ check_reference({id:?}, Method::Dop853, REFERENCE_TOLERANCE); }}").unwrap();
            writeln!(code, "#[test] fn {ident}_dopri5() {{ check_reference({id:?}, Method::Dopri5, REFERENCE_TOLERANCE); }}").unwrap();
            writeln!(code, "#[test] fn {ident}_vern6() {{ check_reference({id:?}, Method::Vern6, REFERENCE_TOLERANCE); }}").unwrap();
            writeln!(code, "#[test] fn {ident}_rk4_1ms() {{ check_reference({id:?}, Method::Rk4, RK4_TOLERANCE); }}").unwrap();
        }
    }
    let out = Path::new(&std::env::var("OUT_DIR").unwrap()).join("reference_tests.rs");
    std::fs::write(out, code).unwrap();
}
