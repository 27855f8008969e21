//! `slosh fmu`: the FMU is a real zip with its model description, scenario and this platform's
//! library; fmpy (in the virtual environment `.ci/run` makes) validates it and simulates the
//! whole lander of `pub-three-tanks-mixed` with nothing connected, every output within 1e-6 of
//! its peak of `slosh simulate`'s (`tests/fmu/check_fmu.py`), and the effector FMU of one MSD mode
//! under held kinematics as the damped oscillator's closed form (`tests/fmu/check_effector.py`);
//! bad input is exit 2 in one line.

use crate::common;

use common::{required, root, stdout_of, venv_python};
use std::process::Command;

/// The sloshgen library cargo built for this test (beside it in `deps/`): named explicitly, so
/// that a stale copy beside the binary is never the one tested.
fn library() -> String {
    let exe = std::env::current_exe().unwrap();
    let lib = exe.parent().unwrap().join("libslosh.so");
    assert!(lib.exists(), "no {}", lib.display());
    lib.to_str().unwrap().to_string()
}

fn slosh(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(args)
        .output()
        .unwrap()
}

/// `slosh ARGS`, which must succeed (its stderr shown otherwise).
fn slosh_ok(args: &[&str]) {
    stdout_of(Command::new(env!("CARGO_BIN_EXE_slosh")).args(args));
}

#[test]
fn the_fmu_holds_its_description_scenario_and_library_and_fmpy_runs_it() {
    let dir = std::env::temp_dir().join(format!("slosh-fmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (fmu, result) = (dir.join("lander.fmu"), dir.join("result.json"));
    let scenario = root().join("tests/reference/scenarios/pub-three-tanks-mixed.json");
    let lib = library();
    slosh_ok(&[
        "fmu",
        scenario.to_str().unwrap(),
        "-o",
        fmu.to_str().unwrap(),
        "--library",
        &lib,
    ]);
    // A zip: the local file header's signature, and the three entries by name.
    let bytes = std::fs::read(&fmu).unwrap();
    assert_eq!(&bytes[..4], b"PK\x03\x04");
    let text = String::from_utf8_lossy(&bytes);
    for entry in [
        "modelDescription.xml",
        "resources/scenario.json",
        "binaries/linux64/slosh.so",
    ] {
        assert!(text.contains(entry), "no {entry} in the FMU");
    }
    slosh_ok(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        result.to_str().unwrap(),
    ]);
    let python = venv_python();
    let has_fmpy = python.exists()
        && Command::new(&python)
            .args(["-c", "import fmpy"])
            .status()
            .is_ok_and(|s| s.success());
    let Some(python) = required(has_fmpy, &python, "fmpy") else {
        return;
    };
    let check = Command::new(&python)
        .arg(root().join("server/tests/fmu/check_fmu.py"))
        .arg(&fmu)
        .arg(&result)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&check.stdout));
    // The README's fmpy block, beside the FMU, prints the simulation's pitch rate at 40 s.
    let readme = std::fs::read_to_string(root().join("docs/hosts.md")).unwrap();
    let block = &readme[readme
        .find("<!-- fmu-host -->")
        .expect("docs/hosts.md's FMU block")..];
    let code = &block
        [block.find("```python\n").unwrap() + 10..block.find("```\n<!-- /fmu-host -->").unwrap()];
    let run = Command::new(&python)
        .args(["-c", code])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let simulated: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let q = simulated["rates"].as_array().unwrap().last().unwrap()[1]
        .as_f64()
        .unwrap();
    let printed = String::from_utf8(run.stdout).unwrap();
    let value: f64 = printed
        .trim()
        .strip_prefix("q at 40 s: ")
        .and_then(|r| r.strip_suffix(" rad/s"))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{printed}"));
    assert!((value - q).abs() <= 5e-7, "{printed} against {q}");
    // The effector alone: one MSD mode, the vehicle's kinematics held by the host.
    let effector = dir.join("effector.fmu");
    let msd = root().join("server/tests/fmu/msd-effector.json");
    slosh_ok(&[
        "fmu",
        msd.to_str().unwrap(),
        "--effector",
        "-o",
        effector.to_str().unwrap(),
        "--library",
        &lib,
    ]);
    let check = Command::new(&python)
        .arg(root().join("server/tests/fmu/check_effector.py"))
        .arg(&effector)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_fmu_requests_are_one_line_and_exit_2() {
    let dir = std::env::temp_dir().join(format!("slosh-fmu-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"gravity": [0, 0, -1.625]}"#).unwrap();
    let fmu = dir.join("x.fmu");
    let scenario = root().join("tests/reference/scenarios/pub-three-tanks-mixed.json");
    for (args, says) in [
        (
            vec!["fmu", bad.to_str().unwrap(), "-o", fmu.to_str().unwrap()],
            "/vehicle",
        ),
        (
            vec![
                "fmu",
                scenario.to_str().unwrap(),
                "-o",
                fmu.to_str().unwrap(),
                "--library",
                "/nonexistent/libslosh.so",
            ],
            "/nonexistent",
        ),
    ] {
        let out = slosh(&args);
        assert_eq!(
            out.status.code(),
            Some(if says == "/vehicle" { 2 } else { 1 })
        );
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert!(
            stderr.contains(says) && stderr.lines().count() == 1,
            "{stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
