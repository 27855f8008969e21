//! Ring baffles (docs/tanks.md, "Ring baffles"): Miles' damping `ζ = 2.83 e^{−4.6 d/R} β^{3/2}
//! (η/R)^{1/2}` with the wave `η` at the wall from the mode's amplitude through the tank
//! solver's `η/δ`, in `slosh tank` and in a run; held to the cylinder's closed form of `η/δ`
//! (`2ξ tanh(ξh/R)/(ξ² − 1)`), the literature's worked numbers and the averaged envelope of a
//! free decay whose damping grows as `√A`.

use eom_core::analysis::tank::tank_json;
use eom_core::document::scenario::Scenario;
use eom_core::model::mode::LawPower;
use eom_core::solve::simulate::simulate;
use serde_json::{Value, json};

/// `ξ₁`, the first root of `J₁′`.
const XI: f64 = 1.841_183_781_340_659;

/// The cylinder's wave at the wall per displacement of its first mode's slosh mass (the closed
/// form, not the solver's).
fn cylinder_wave(r: f64, h: f64) -> f64 {
    2.0 * XI * (XI * h / r).tanh() / (XI * XI - 1.0)
}

/// Miles' `2.83 e^{−4.6 d/R} β^{3/2}`, written out.
fn miles(d_over_r: f64, w_over_r: f64) -> f64 {
    let beta = w_over_r * (2.0 - w_over_r);
    2.83 * (-4.6 * d_over_r).exp() * beta.powf(1.5)
}

/// `slosh tank` of the §1.2 cylinder (R = 1 m, h = 1.5 m) with a ring 0.2 m below the surface,
/// 0.1 m wide: `η/δ` against the closed form (1e-6, modes 1–3), and `baffle_damping` is Miles'
/// per `(η/R)^{1/2}`, which at `η/R = 0.1` is the literature's 0.0295. A ring given by its
/// height is the same ring; one above the surface adds nothing; Coogan's factor deepens it.
#[test]
fn slosh_tank_reports_the_wave_and_the_baffles_damping() {
    let answer = |damping: Value| {
        let doc = json!({"shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
                         "density": 1000.0, "acceleration": 1.625, "modes": 3,
                         "fills": {"height": [1.5]}, "damping": damping});
        tank_json(&doc.to_string(), None).unwrap()
    };
    let a = answer(json!({"ratio": 3e-4, "baffles": [{"depth": 0.2, "width": 0.1}]}));
    let modes = &a.fills[0].modes;
    for (n, xi) in [
        1.841_183_781_340_659,
        5.331_442_773_525_033,
        8.536_316_366_346_285,
    ]
    .into_iter()
    .enumerate()
    {
        let want = 2.0 * xi * (xi * 1.5f64).tanh() / (xi * xi - 1.0);
        let got = modes[n].wave_per_displacement;
        assert!(
            (got / want - 1.0).abs() < 1e-6,
            "mode {}: {got} against {want}",
            n + 1
        );
    }
    let per_root = modes[0].baffle_damping.unwrap();
    assert!((per_root - miles(0.2, 0.1)).abs() < 1e-12, "{per_root}");
    assert!((per_root * 0.1f64.sqrt() - 0.0295).abs() < 5e-5);
    assert_eq!(modes[0].damping_ratio, Some(3e-4));
    let by_height = answer(json!({"baffles": [{"height": 1.3, "width": 0.1}]}));
    let z = by_height.fills[0].modes[0].baffle_damping.unwrap();
    assert!((z - per_root).abs() < 1e-12);
    let above = answer(json!({"baffles": [{"height": 1.6, "width": 0.1}]}));
    assert_eq!(above.fills[0].modes[0].baffle_damping, Some(0.0));
    let coogan = answer(json!({"baffles": [{"depth": 0.2, "width": 0.1}], "coogan_factor": 1.55}));
    let c = coogan.fills[0].modes[0].baffle_damping.unwrap();
    assert!((c - per_root * (-4.6 * 0.55 * 0.2f64).exp()).abs() < 1e-12);
}

/// A heavy vehicle (1e9 kg) carrying the §1.2 cylinder with one ring, its mode started 5 cm off
/// centre: the mode's damping is `κ √A` with `κ = miles · ((η/δ)/R)^{1/2}`, so the averaged
/// envelope obeys `dA/dt = −κ ω A^{3/2}`, `A(t)^{−1/2} = A₀^{−1/2} + κωt/2`. The envelope
/// follows it within `ζ(A₀)` of itself over 20 periods (the ripple about the average is about
/// `ζ/2`), while the amplitude falls to a seventh (0.0073 m); without the nonlinearity nothing damps it.
#[test]
fn a_baffled_tank_decays_as_mile_law_averages() {
    let (k3, rho, h) = (1.625, 1000.0, 1.5);
    let liquid = rho * std::f64::consts::PI * h;
    let mass = 1e9;
    let omega = (XI * (XI * h).tanh() * k3).sqrt();
    let period = std::f64::consts::TAU / omega;
    let scenario = |nonlinear: bool| {
        json!({
            "gravity": [0, 0, 0],
            "vehicle": {"mass": mass, "cg": [0, 0, 0], "inertia": [[1e12, 0, 0], [0, 1e12, 0], [0, 0, 1e12]]},
            "thrust": {"magnitude": (mass + liquid) * k3},
            "tanks": [{"shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
                       "position": [0, 0, 0], "density": rho, "liquid_mass": liquid,
                       "damping": {"baffles": [{"depth": 0.2, "width": 0.1}]}}],
            "model": {"nonlinear_damping": nonlinear},
            "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
            "duration": 20.0 * period, "output_interval": 0.02,
            "integrator": {"rtol": 1e-11, "atol": 1e-13}
        })
    };
    let run = |nonlinear: bool| {
        let s: Scenario = serde_json::from_value(scenario(nonlinear)).unwrap();
        let mut system = s.validate().unwrap();
        system.modes[0].displacement = [0.0, 0.05];
        let law = system.modes[0].law;
        (simulate(&system, None).unwrap(), law)
    };
    let (r, law) = run(true);
    let law = law.expect("a baffled mode has a law");
    assert_eq!(law.power, LawPower::SquareRoot);
    let kappa = miles(0.2, 0.1) * cylinder_wave(1.0, h).sqrt();
    let a0: f64 = 0.05;
    let bound = kappa * a0.sqrt();
    let s = &r.slosh[0];
    let mut last = 0.0;
    for (k, t) in r.t.iter().enumerate() {
        let (d, v) = (s.displacement[k], s.velocity[k]);
        let got =
            (d[0] * d[0] + d[1] * d[1] + (v[0] * v[0] + v[1] * v[1]) / (omega * omega)).sqrt();
        let want = (a0.powf(-0.5) + 0.5 * kappa * omega * t).powi(-2);
        assert!(
            (got - want).abs() <= bound * want,
            "t = {t}: {got} against {want}"
        );
        last = got;
    }
    assert!(last < a0 / 6.0, "{last}");
    let (linear, _) = run(false);
    let end = linear.slosh[0].displacement.last().unwrap();
    let peak = (linear.slosh[0].displacement.iter().rev().take(200))
        .map(|d| d[1].abs())
        .fold(0.0, f64::max);
    assert!((peak - a0).abs() < 1e-4 * a0, "{peak} {end:?}");
}

/// A draining tank whose ring emerges from the liquid during the run: before, the mode's slope
/// is `miles(d(t)) · ((η/δ)/R)^{1/2}` at the fill of the moment (the cylinder's closed form,
/// 1e-6); after, exactly 0. The run's time table reads the same slopes as the tanks composed
/// at each time (1e-6), and the ring's crossing is a breakpoint of the run.
#[test]
fn a_ring_stops_damping_once_the_surface_falls_below_it() {
    let (rho, h0, r) = (1000.0, 1.5, 1.0);
    let area = std::f64::consts::PI * r * r;
    let doc = json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": 9000.0, "cg": [0, 0, 0], "inertia": [[9000, 0, 0], [0, 12000, 0], [0, 0, 12000]]},
        "thrust": {"magnitude": 24000.0, "mass_flow": 40.0},
        "tanks": [{"shape": {"kind": "cylinder", "radius": r, "height": 3.0},
                   "position": [-1.0, 0, 0], "density": rho, "liquid_mass": rho * area * h0,
                   "outflow": 1.0, "damping": {"ratio": 1e-3, "baffles": [{"depth": 0.2, "width": 0.1}]}}],
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 30.0, "output_interval": 0.5
    });
    let s: Scenario = serde_json::from_value(doc).unwrap();
    let system = s.validate().unwrap();
    // The surface falls 40/(ρπR²) m/s and passes the ring (at 1.3 m) at t = 0.2 ρπR²/40.
    let crossing = 0.2 * rho * area / 40.0;
    assert!(
        system
            .tank_breakpoints()
            .iter()
            .any(|&t| (t - crossing).abs() < 1e-6),
        "{:?}",
        system.tank_breakpoints()
    );
    let table = system.time_table().expect("a time table");
    let (mut composed, mut read) = (system.clone(), system.clone());
    let mut hint = 0;
    for t in [0.0, 3.0, 7.0, crossing - 0.5, crossing + 0.5, 25.0] {
        system.tanks_at(t, &mut composed);
        system.tanks_from_table(&table, t, &mut read, &mut hint);
        let h = h0 - 40.0 * t / (rho * area);
        let want = if h >= 1.3 {
            miles((h - 1.3) / r, 0.1 / r) * (cylinder_wave(r, h) / r).sqrt()
        } else {
            0.0
        };
        let got = composed.modes[0].law.unwrap().slope;
        let tabled = read.modes[0].law.unwrap().slope;
        assert!(
            (got - want).abs() <= 1e-6 * want.max(1e-3),
            "t = {t}: {got} against {want}"
        );
        assert!(
            (tabled - got).abs() <= 1e-6 * got.max(1e-3),
            "t = {t}: table {tabled}, composed {got}"
        );
        if h < 1.3 {
            assert_eq!(got, 0.0);
        }
    }
}

/// The danger zone of a scenario whose tank is baffled: the mode's law is `ζ₀ + κ√A`, so its
/// limit cycle is `A* = ((ζ_req − ζ₀)/κ)²`, and `((ζ_req − ζ₀)/(c κ))²` with the instantaneous
/// describing factor `c = 2B(3/4, 3/2)/π`; `κ` from the closed forms. A station outside the
/// zone says so.
#[test]
fn the_danger_zone_of_a_baffled_tank_solves_for_its_cycle() {
    use eom_core::analysis::danger::{NoLimitCycle, danger_zone_json};
    let (rho, h) = (1061.0, 1.5);
    let liquid = rho * std::f64::consts::PI * h;
    let zone = |x: f64| {
        let scenario = json!({
            "gravity": [0, 0, 0],
            "vehicle": {"mass": 10000.0, "cg": [0, 0, 0], "inertia": [[30000, 0, 0], [0, 40000, 0], [0, 0, 40000]]},
            "thrust": {"magnitude": (10000.0 + liquid) * 1.625, "point": [-2.0, 0, 0]},
            "tanks": [{"shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
                       "position": [x, 0, 0], "density": rho, "liquid_mass": liquid,
                       "damping": {"ratio": 3e-4, "baffles": [{"depth": 0.2, "width": 0.1}]}}],
            "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
            "duration": 10.0, "output_interval": 0.5
        });
        danger_zone_json(&json!({"scenario": scenario, "time": 0}).to_string(), None).unwrap()
    };
    let inside = zone(-0.2);
    let m = &inside.modes[0];
    assert!(m.inside, "{m:?}");
    let req = m.required_damping_ratio.unwrap();
    let kappa = miles(0.2, 0.1) * cylinder_wave(1.0, h).sqrt();
    let cycle = m.limit_cycle.expect("a cycle inside the zone");
    let want = ((req - 3e-4) / kappa).powi(2);
    assert!(
        (cycle.amplitude / want - 1.0).abs() < 1e-6,
        "{cycle:?} against {want}"
    );
    let c = LawPower::SquareRoot.describing_factor();
    let want = ((req - 3e-4) / (c * kappa)).powi(2);
    assert!((cycle.amplitude_instantaneous_law / want - 1.0).abs() < 1e-6);
    let outside = zone(-3.0);
    assert!(!outside.modes[0].inside);
    assert_eq!(
        outside.modes[0].no_limit_cycle,
        Some(NoLimitCycle::OutsideZone)
    );
}

/// Bad rings and laws are named at their field, every one at once.
#[test]
fn bad_baffles_are_named_at_their_field() {
    let doc = json!({"shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
                     "density": 1000.0, "acceleration": 1.625, "fills": {"height": [1.5]},
                     "damping": {"ratio": 1e-3, "slope": 0.1, "coogan_factor": 4.0,
                                 "baffles": [{"depth": 0.2, "height": 1.0, "width": 0.1},
                                             {"width": 1.5}, {"depth": -0.1, "width": 0.1}]}});
    let err = match tank_json(&doc.to_string(), None) {
        Err(eom_core::analysis::tank::TankError::Invalid(e)) => e,
        other => panic!("{other:?}"),
    };
    let pointers: Vec<&str> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
    for want in [
        "/damping/law",
        "/damping/coogan_factor",
        "/damping/baffles",
        "/damping/baffles/0/height",
        "/damping/baffles/1/depth",
        "/damping/baffles/1/width",
        "/damping/baffles/2/depth",
    ] {
        assert!(pointers.contains(&want), "{want} not in {pointers:?}");
    }
    let scenario = json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 9000.0, "cg": [0, 0, 0], "inertia": [[9000, 0, 0], [0, 12000, 0], [0, 0, 12000]]},
        "thrust": {"magnitude": 24000.0},
        "tanks": [{"shape": {"kind": "sphere", "radius": 1.0}, "position": [-1.0, 0, 0],
                   "density": 1000.0, "liquid_mass": 2000.0, "damping": {"coogan_factor": 1.55}}],
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 1.0, "output_interval": 0.5
    });
    let s: Scenario = serde_json::from_value(scenario).unwrap();
    let err = s.validate().unwrap_err();
    let pointers: Vec<&str> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
    assert!(
        pointers.contains(&"/tanks/0/damping/coogan_factor"),
        "{pointers:?}"
    );
}
