//! The Python module (`eom-py`) in the virtual environment `.ci/run` makes
//! (`target/py-venv`, or `$SLOSHGEN_PYTHON`): its own tests, and the README's Python section,
//! whose printed numbers must be the Rust run's. Without that environment the tests say so and
//! pass locally; in CI (`CI` set) its absence is a failure.

use crate::common;

use common::{required, root, stdout_of, venv_python};
use std::path::PathBuf;
use std::process::Command;

/// The interpreter with `sloshgen` installed, if there is one.
fn python() -> Option<PathBuf> {
    let path = venv_python();
    required(path.exists(), &path, "Python environment")
}

#[test]
fn the_python_module_passes_its_tests() {
    let Some(python) = python() else { return };
    let out = Command::new(python)
        .args([
            "-m",
            "unittest",
            "discover",
            "-s",
            "eom-py/python/tests",
            "-v",
        ])
        .env("SLOSH_BIN", env!("CARGO_BIN_EXE_slosh"))
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Every test ran, none skipped (SLOSH_BIN is given).
    assert!(
        stderr.contains("\nOK\n") && !stderr.contains("skipped"),
        "{stderr}"
    );
}

#[test]
fn the_readme_python_section_runs_and_prints_the_runs_numbers() {
    let Some(python) = python() else { return };
    let readme = std::fs::read_to_string(root().join("docs/hosts.md")).unwrap();
    let start = readme
        .find("<!-- python-host -->")
        .expect("docs/hosts.md's Python section");
    let block = &readme[start..];
    let code = &block[block.find("```python\n").unwrap() + 10
        ..block.find("```\n<!-- /python-host -->").unwrap()];
    let printed = stdout_of(Command::new(python).args(["-c", code]).current_dir(root()));
    let (scenario, _) = tests::load_reference("pub-three-tanks-mixed");
    let r = eom_core::solve::simulate::simulate_json(&scenario, None).unwrap();
    let expected = format!(
        "({}, 3) peak rate {} rad/s\nrefused: /vehicle\n",
        r.t.len(),
        (r.summary.unwrap().peak_rate * 1e4).round() / 1e4
    );
    assert_eq!(printed, expected);
}
