//! A C program (`tests/c/driver.c`) compiled with the system's C compiler against the header
//! and the shared library, run, and its numbers checked against the Rust API: the same to the
//! bit (the same code runs behind the boundary), and every misuse answered with its status.

use eom_core::document::scenario::Scenario;
use eom_core::model::effector::{Kinematics, SloshEffector};
use eom_core::solve::stepper::Stepper;
use nalgebra::{SMatrix, SVector, Vector3};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>/deps`, where cargo builds the shared library beside this test.
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().to_path_buf()
}

/// Loads as the C ABI writes them: six numbers a mode, force then moment.
fn flat(loads: &[eom_core::model::dynamics::SloshLoad]) -> Vec<f64> {
    loads
        .iter()
        .flat_map(|l| l.force.iter().chain(l.moment.iter()).copied())
        .collect()
}

#[test]
fn a_c_host_gets_the_numbers_of_the_rust_api() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let lib = target_dir();
    assert!(
        lib.join("libslosh.so").exists() || lib.join("libslosh.dylib").exists(),
        "no shared library in {}",
        lib.display()
    );
    let exe = std::env::temp_dir().join(format!("slosh-driver-{}", std::process::id()));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1"])
        .arg(dir.join("tests/c/driver.c"))
        .arg("-I")
        .arg(dir.join("include"))
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-lslosh")
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("a C compiler (cc, or $CC)");
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let scenario = tests::reference_dir().join("scenarios/pub-three-tanks-mixed.json");
    let run = Command::new(&exe).arg(&scenario).output().unwrap();
    std::fs::remove_file(&exe).ok();
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(
        run.status.success(),
        "{}{}",
        stdout,
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.ends_with("errors ok\n"));
    let mut printed: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for line in stdout.lines().filter(|l| *l != "errors ok") {
        let mut parts = line.split(' ');
        let (kind, _, value) = (parts.next().unwrap(), parts.next(), parts.next().unwrap());
        printed
            .entry(kind)
            .or_default()
            .push(value.parse().unwrap());
    }
    // The same in Rust.
    let json = std::fs::read_to_string(&scenario).unwrap();
    let system = Scenario::from_json(&json).unwrap().validate().unwrap();
    let mut stepper = Stepper::new(system.clone()).unwrap();
    for _ in 0..50 {
        stepper.step(0.02, None).unwrap();
    }
    assert_eq!(printed["state"], stepper.state());
    let loads = flat(stepper.loads().unwrap());
    assert_eq!(printed["load"], loads);
    let mut effector = SloshEffector::new(&system);
    let (mut s, mut f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
    let kinematics = Kinematics {
        omega: Vector3::new(0.01, -0.02, 0.03),
        gravity: Vector3::new(0.2, 0.0, -1.6),
        cg: Vector3::new(0.0, -0.0385, -0.0165),
    };
    effector
        .condense(&kinematics, &effector.initial_state(), &mut s, &mut f)
        .unwrap();
    let share: Vec<f64> = (0..6)
        .flat_map(|r| (0..6).map(move |c| (r, c)))
        .map(|(r, c)| s[(r, c)])
        .chain(f.iter().copied())
        .collect();
    assert_eq!(printed["share"], share);
    let u = SVector::<f64, 6>::from([1.5, 0.01, -0.02, 0.001, 0.002, -0.001]);
    let mut dx = vec![0.0; effector.state_len()];
    effector.derivative(&u, &mut dx).unwrap();
    assert_eq!(printed["derivative"], dx);
    let mut out = vec![eom_core::model::dynamics::SloshLoad::ZERO; system.modes.len()];
    effector.loads(&u, &mut out).unwrap();
    assert_eq!(printed["effload"], flat(&out));
    // The model moved: the numbers are not the initial ones.
    assert!(printed["state"][2] != eom_core::model::dynamics::initial_state(&system)[2]);
}

/// The README's C host, compiled and run from the repository's root.
#[test]
fn the_readme_c_host_compiles_and_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("docs/hosts.md")).unwrap();
    let start = readme
        .find("<!-- c-host -->")
        .expect("docs/hosts.md's C host");
    let block = &readme[start..];
    let code =
        &block[block.find("```c\n").unwrap() + 5..block.find("```\n<!-- /c-host -->").unwrap()];
    let source = std::env::temp_dir().join(format!("slosh-host-{}.c", std::process::id()));
    let exe = source.with_extension("");
    std::fs::write(&source, code).unwrap();
    let lib = target_dir();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .arg(&source)
        .arg("-I")
        .arg(root.join("eom-ffi/include"))
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-lslosh")
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let run = Command::new(&exe).current_dir(&root).output().unwrap();
    std::fs::remove_file(&source).ok();
    std::fs::remove_file(&exe).ok();
    let out = String::from_utf8(run.stdout).unwrap();
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The pitch rate at 1 s is the simulation's.
    let (scenario, _) = tests::load_reference("pub-three-tanks-mixed");
    let mut system = Scenario::from_json(&scenario).unwrap().validate().unwrap();
    system.duration = 1.0;
    system.output_interval = 1.0;
    let result = eom_core::solve::simulate::simulate(&system, None).unwrap();
    let expected = format!("q = {:.6} rad/s", result.rates[1][1]);
    assert!(
        out.starts_with("t = 1.00 s: ") && out.contains(&expected),
        "{out} (expected {expected})"
    );
}
