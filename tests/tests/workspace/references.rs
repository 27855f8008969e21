//! The full model against the independent multibody references (`tests/reference/`), with the
//! metric and tolerances of `tests/reference/README.md`: 1e-6 of each signal's scale for the
//! adaptive methods at their defaults, 1e-5 for RK4 at 1 ms. One test per scenario and method.

use eom_core::document::integrator::{Method, Settings};
use eom_core::document::scenario::Scenario;
use eom_core::solve::simulate::{SimulationResult, simulate};
use tests::{compare, load_reference, worst};

/// Tolerance for DOP853 and DP5(4) at their default settings.
const REFERENCE_TOLERANCE: f64 = 1e-6;
/// Tolerance for fixed-step RK4 at 1 ms.
const RK4_TOLERANCE: f64 = 1e-5;

fn check_reference(name: &str, method: Method, tolerance: f64) {
    let (scenario, reference) = load_reference(name);
    let scenario = Scenario::from_json(&scenario).expect("reference scenario parses");
    let mut system = scenario.validate().expect("reference scenario is valid");
    system.settings = Settings::for_method(method);
    let ours = simulate(&system, None).expect("simulation runs");
    let reference: SimulationResult =
        serde_json::from_str(&reference).expect("reference result parses");
    let ratios = compare(&ours, &reference);
    let (signal, ratio) = worst(&ratios);
    eprintln!("{name} {method:?}: worst {signal} {ratio:.2e}");
    assert!(
        ratio < tolerance,
        "{name} with {method:?}: worst signal {signal} at {ratio:.3e} of scale (tolerance {tolerance:e}); all: {ratios:?}"
    );
}

include!(concat!(env!("OUT_DIR"), "/reference_tests.rs"));
