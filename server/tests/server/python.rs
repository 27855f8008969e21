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

/// The Python block of `page` between `<!-- marker -->` and `<!-- /marker -->`.
fn marked_python(page: &str, marker: &str) -> String {
    let text = std::fs::read_to_string(root().join(page)).unwrap();
    let start = (text.find(&format!("<!-- {marker} -->")))
        .unwrap_or_else(|| panic!("{page}'s {marker} section"));
    let block = &text[start..];
    let end = block.find(&format!("```\n<!-- /{marker} -->")).unwrap();
    block[block.find("```python\n").unwrap() + 10..end].to_string()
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
    let code = marked_python("docs/hosts.md", "python-host");
    let printed = stdout_of(Command::new(python).args(["-c", &code]).current_dir(root()));
    let (scenario, _) = tests::load_reference("pub-three-tanks-mixed");
    let r = eom_core::solve::simulate::simulate_json(&scenario, None).unwrap();
    let expected = format!(
        "({}, 3) peak rate {} rad/s\nrefused: /vehicle\n",
        r.t.len(),
        (r.summary.unwrap().peak_rate * 1e4).round() / 1e4
    );
    assert_eq!(printed, expected);
}

/// pandas (with pyarrow) loads the per-run table (Parquet and CSV) and the histories as an
/// analyst would, and every number equals the JSON answer's to the bit (Python's `json` and
/// `float` read decimals correctly rounded; pandas' CSV reader needs `float_precision=
/// "round_trip"` for that, as docs/campaigns.md says).
#[test]
fn pandas_reads_the_campaign_tables_to_the_bit() {
    let Some(python) = python() else { return };
    let dir = std::env::temp_dir().join(format!("slosh-pandas-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let at = |name: &str| dir.join(name).to_str().unwrap().to_string();
    std::fs::write(
        dir.join("campaign.json"),
        crate::tables::campaign().to_string(),
    )
    .unwrap();
    for table in ["runs.parquet", "runs.csv"] {
        let out = crate::cli::slosh(
            &[
                "monte-carlo",
                &at("campaign.json"),
                "-o",
                &at("answer.json"),
                "--table",
                &at(table),
                "--histories",
                &at("histories.parquet"),
            ],
            None,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let script = r#"
import json, math, sys
import pandas as pd
d = sys.argv[1]
answer = json.load(open(f"{d}/answer.json"))
runs = answer["runs"]
for table in (pd.read_parquet(f"{d}/runs.parquet"),
              pd.read_csv(f"{d}/runs.csv", float_precision="round_trip")):
    assert list(table["index"]) == [r["index"] for r in runs]
    assert list(table["status"]) == [r["status"] for r in runs]
    cells = 0
    for row, run in zip(table.to_dict("records"), runs):
        for name, value in row.items():
            if name in ("index", "status", "failure", "reason"):
                continue
            group = "inputs" if name.startswith("/") else "metrics"
            expected = run[group].get(name)
            if expected is None:
                assert math.isnan(value), (name, value)
            else:
                assert value == expected and value.hex() == float(expected).hex(), (name, value, expected)
                cells += 1
    assert cells > 30, cells
h = pd.read_parquet(f"{d}/histories.parquet")
envelopes = {e["signal"]: e for e in answer["envelopes"]}
ran = sorted(r["index"] for r in envelopes["rate"]["runs"])
assert sorted(set(h["run"])) == ran, (set(h["run"]), ran)
for run, group in h.groupby("run"):
    assert list(group["time"]) == envelopes["rate"]["t"]
    for signal in ("rate", "displacement/1"):
        overlay = next(r for r in envelopes[signal]["runs"] if r["index"] == run)
        assert list(group[signal]) == overlay["values"], (run, signal)
print(len(runs), len(h))
"#;
    let out = std::process::Command::new(python)
        .args(["-c", script, dir.to_str().unwrap()])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let answer: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("answer.json")).unwrap()).unwrap();
    let ok = (answer["runs"].as_array().unwrap().iter())
        .filter(|r| r["status"] == "ok")
        .count();
    assert_eq!(stdout.trim(), format!("9 {}", ok * 201));
    // docs/campaigns.md's pandas lines, on these files.
    let code = marked_python("docs/campaigns.md", "python-tables");
    let check = format!(
        "{code}\nassert len(worst) == 5 and len(one) == 201, (worst, one)\nprint(worst['peak_rate'].iloc[0])"
    );
    let out = std::process::Command::new(venv_python())
        .args(["-c", &check])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let worst = (answer["runs"].as_array().unwrap().iter())
        .filter_map(|r| r["metrics"]["peak_rate"].as_f64())
        .fold(0.0, f64::max);
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        worst.to_string()
    );
    std::fs::remove_dir_all(dir).ok();
}

/// The Kubernetes Indexed Job of docs/cluster is valid against Kubernetes' own schema
/// (kubernetes-validate, which carries the schemas: offline), strictly: no field it does not
/// know.
#[test]
fn the_kubernetes_job_is_valid_against_the_kubernetes_schema() {
    let Some(python) = python() else { return };
    let validate = python.with_file_name("kubernetes-validate");
    let Some(validate) = required(validate.exists(), &validate, "kubernetes-validate") else {
        return;
    };
    let out = Command::new(validate)
        .args(["--strict", "docs/cluster/kubernetes-job.yaml"])
        .current_dir(root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("passed for resource job/slosh-campaign"),
        "{stdout}"
    );
}
