//! Laws and analytic cases the full model must obey, independent of the references:
//! conservation when undamped and unforced, the energy balance with damping, small-amplitude
//! frequencies against a hand-derived linear result, steady states, and the ablation of terms.

use eom_core::document::integrator::{Method, Settings};
use eom_core::document::scenario::Scenario;
use eom_core::eom::slosh::{Term, TermSet};
use eom_core::model::system::System;
use eom_core::solve::simulate::{SimulationResult, simulate};
use serde_json::{Value, json};
use std::f64::consts::FRAC_1_SQRT_2;
use tests::load_reference;

fn system(doc: &Value) -> System {
    Scenario::from_json(&doc.to_string())
        .expect("parses")
        .validate()
        .expect("valid")
}

fn tight(mut s: System) -> System {
    s.settings = Settings {
        rtol: 1e-12,
        atol: 1e-12,
        ..Settings::for_method(Method::Dop853)
    };
    s
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The largest relative drift of a result's energy and of its angular momentum about the CG
/// from their values at the start.
fn invariant_drift(r: &SimulationResult) -> (f64, f64) {
    let (e0, h0) = (r.energy[0], r.angular_momentum[0]);
    let e = r
        .energy
        .iter()
        .map(|e| ((e - e0) / e0).abs())
        .fold(0.0, f64::max);
    let h = r
        .angular_momentum
        .iter()
        .map(|h| norm(&[h[0] - h0[0], h[1] - h0[1], h[2] - h0[2]]) / norm(&h0))
        .fold(0.0, f64::max);
    (e, h)
}

/// Two MSDs and a pendulum on a tumbling vehicle, nothing applied but gravity. The pendulum hangs
/// aft of the CG, where the spin's centrifugal field holds the bob below its hinge (in free fall a
/// pendulum has no other restoring force and would whirl up to the horizontal).
fn coast(duration: f64, damping: f64, interval: f64) -> Value {
    json!({
        "gravity": [0.3, -0.2, -1.625],
        "vehicle": {"mass": 8000, "cg": [0.1, -0.05, 0.08], "inertia": [[11000, 300, -200], [300, 14000, 150], [-200, 150, 13000]]},
        "slosh": [
            {"type": "msd", "mass": 500, "position": [0.7, 1.1, 0.1], "stiffness": 2000, "damping": damping,
             "initial": {"displacement": [0.06, -0.02], "velocity": [0.0, 0.05]}},
            {"type": "msd", "mass": 350, "position": [0.5, -1.0, -0.2], "stiffness": 900, "damping": damping,
             "initial": {"displacement": [-0.03, 0.04]}},
            {"type": "pendulum", "mass": 300, "hinge": [-1.4, 0.0, 0.0], "length": 0.5, "damping": damping * 0.02,
             "initial": {"displacement": [0.1, 0.05], "velocity": [0.05, -0.03]}}
        ],
        "initial": {"position": [0, 0, 1500], "velocity": [1, 2, -30], "attitude": [0.9233805168766387, 0.10259783520851541, -0.3077935056255462, 0.20519567041703082], "rates": [0.04, 0.3, -0.25]},
        "duration": duration,
        "output_interval": interval
    })
}

#[test]
fn undamped_unforced_motion_conserves_energy_and_angular_momentum_for_100_s() {
    let sys = tight(system(&coast(100.0, 0.0, 0.1)));
    let r = simulate(&sys, None).unwrap();
    let (e0, h0) = (r.energy[0], r.angular_momentum[0]);
    let (worst_e, worst_h) = invariant_drift(&r);
    assert!(
        e0 > 100.0 && norm(&h0) > 100.0,
        "a non-trivial case: E {e0} J, |H| {}",
        norm(&h0)
    );
    assert!(worst_e < 1e-9, "energy drift {worst_e:e} relative");
    assert!(
        worst_h < 1e-9,
        "angular momentum drift {worst_h:e} relative"
    );
    // Linear momentum changes by (m0 + Σm) g t.
    let m_total = sys.total_mass();
    let p0 = r.linear_momentum[0];
    let scale = m_total * norm(sys.gravity.as_slice()) * 100.0;
    for (t, p) in r.t.iter().zip(&r.linear_momentum) {
        let expected = [0, 1, 2].map(|i| p0[i] + m_total * sys.gravity[i] * t);
        let err = norm(&[p[0] - expected[0], p[1] - expected[1], p[2] - expected[2]]);
        assert!(err < 1e-10 * scale, "momentum off by {err} N s at t = {t}");
    }
}

/// A coast in which two pendulums whirl round their hinges, through the horizontal and over
/// the top again and again (one starts with its rod above the hinge): energy and angular momentum
/// about the CG are conserved to 1e-9 over 100 s, across every re-centring of their charts, and
/// each rod visits both hemispheres.
#[test]
fn pendulums_tumbling_through_every_orientation_conserve_energy_and_angular_momentum() {
    use eom_core::eom::slosh::{self, Analogy};
    use eom_core::model::dynamics::{Dynamics, initial_state, mode_inputs};
    use eom_core::solve::integrate::{Budget, Sampling, solve};
    let doc = json!({
        "gravity": [0.3, -0.2, -1.625],
        "vehicle": {"mass": 6000, "cg": [0.1, -0.05, 0.08], "inertia": [[9000, 300, -200], [300, 11000, 150], [-200, 150, 10500]]},
        "slosh": [
            {"type": "pendulum", "mass": 400, "hinge": [1.0, 0.3, -0.2], "length": 0.5, "damping": 0,
             "initial": {"displacement": [0.1, 0.05], "velocity": [1.2, -0.6]}},
            {"type": "pendulum", "mass": 300, "hinge": [-0.8, -0.5, 0.4], "length": 0.4, "damping": 0,
             "initial": {"direction": [0.6, 0.0, 0.8], "velocity": [0.9, 0.0]}},
            {"type": "msd", "mass": 350, "position": [0.5, -1.0, -0.2], "stiffness": 900, "damping": 0,
             "initial": {"displacement": [-0.03, 0.04]}}
        ],
        "initial": {"position": [0, 0, 1500], "velocity": [1, 2, -30], "attitude": [0.9233805168766387, 0.10259783520851541, -0.3077935056255462, 0.20519567041703082], "rates": [0.05, 0.1, -0.08]},
        "duration": 100.0,
        "output_interval": 0.05
    });
    // Drift of energy and angular momentum (relative) at a tolerance.
    let drift = |tol: f64| {
        let mut sys = system(&doc);
        sys.settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::for_method(Method::Dop853)
        };
        let r = simulate(&sys, None).unwrap();
        let (e, h) = invariant_drift(&r);
        (e, h, r)
    };
    // The whirl is fast (energy 551 J, mostly the bobs'), so DOP853 needs 1e-13 to hold 1e-9
    // over 100 s; the drift falls tenfold per decade of tolerance (1.8e-9 at 1e-12), so it is
    // the integrator's, not a floor left by the re-centrings.
    let (worst_e, worst_h, r) = drift(1e-13);
    assert!(worst_e < 1e-9, "energy drift {worst_e:e} relative");
    assert!(
        worst_h < 1e-9,
        "angular momentum drift {worst_h:e} relative"
    );
    let (looser_e, _, _) = drift(1e-12);
    assert!(
        looser_e > 5.0 * worst_e,
        "drift {looser_e:e} at 1e-12 against {worst_e:e} at 1e-13: a floor that is not the integrator's"
    );
    let sys = tight(system(&doc));
    // The rods' axial components from the states themselves (the result reports the lateral
    // part only): each rod points both forward and aft of its hinge during the run.
    let mut axial = [(f64::MAX, f64::MIN); 2];
    let samples = sys.sample_count();
    let mut dynamics = Dynamics::new(&sys, TermSet::ALL);
    solve(
        &mut dynamics,
        &initial_state(&sys),
        &Sampling {
            interval: sys.output_interval,
            samples,
            breakpoints: &[],
        },
        &sys.settings,
        Budget {
            max_steps: 5_000_000,
            cancel: None,
        },
        |_, _, x| {
            for (j, range) in axial.iter_mut().enumerate() {
                let mode = &sys.modes[j];
                let kin = slosh::kinematics(Analogy::Pendulum, &mode_inputs(mode, x, j));
                let a = (kin.position - mode.anchor)[0] / mode.length;
                *range = (range.0.min(a), range.1.max(a));
            }
        },
    )
    .unwrap();
    for (j, (lo, hi)) in axial.iter().enumerate() {
        assert!(
            *lo < -0.9 && *hi > 0.9,
            "pendulum {j}: the rod stayed within axial {lo}..{hi} of its length"
        );
    }
    let (lo, hi) = (
        r.slosh[0]
            .displacement
            .iter()
            .map(|d| d[0].hypot(d[1]))
            .fold(f64::MAX, f64::min),
        r.slosh[0]
            .displacement
            .iter()
            .map(|d| d[0].hypot(d[1]))
            .fold(0.0, f64::max),
    );
    assert!(lo < 0.1 * 0.5 && hi > 0.99 * 0.5, "lateral {lo}..{hi}");
}

/// The energy and damping power a result reports follow its term set: with `spring` off there is
/// no spring energy, with `damping` off no damping power; the kinetic part is the state's.
#[test]
fn reported_energy_and_damping_power_follow_the_term_set() {
    let with = |terms: &str| {
        let mut doc = coast(2.0, 20.0, 0.5);
        doc["model"] = serde_json::from_str(terms).unwrap();
        simulate(&system(&doc), None).unwrap()
    };
    let full = with(r#"{}"#);
    let no_spring = with(r#"{"terms": {"spring": false}}"#);
    let no_damping = with(r#"{"terms": {"damping": false}}"#);
    // At t = 0 the states agree: the energies differ by the initial spring energy exactly.
    let sys = system(&coast(2.0, 20.0, 0.5));
    let spring: f64 = sys
        .modes
        .iter()
        .filter(|m| m.stiffness > 0.0)
        .map(|m| 0.5 * m.stiffness * (m.displacement[0].powi(2) + m.displacement[1].powi(2)))
        .sum();
    assert!(spring > 1.0);
    assert!((full.energy[0] - no_spring.energy[0] - spring).abs() < 1e-9 * full.energy[0]);
    assert!(full.damping_power.iter().skip(1).all(|p| *p < 0.0));
    assert!(no_damping.damping_power.iter().all(|p| *p == 0.0));
}

#[test]
fn with_damping_energy_never_increases_and_falls_at_the_damping_power() {
    let dt = 0.002;
    let sys = tight(system(&coast(20.0, 150.0, dt)));
    let r = simulate(&sys, None).unwrap();
    let peak_power = r.damping_power.iter().map(|p| p.abs()).fold(0.0, f64::max);
    assert!(peak_power > 1.0, "the dampers work: peak {peak_power} W");
    for k in 1..r.t.len() - 1 {
        assert!(
            r.energy[k + 1] <= r.energy[k] + 1e-10 * r.energy[0],
            "energy rose at t = {}",
            r.t[k]
        );
        // dE/dt by central difference against the dampers' power, sample by sample.
        let rate = (r.energy[k + 1] - r.energy[k - 1]) / (2.0 * dt);
        let err = (rate - r.damping_power[k]).abs();
        assert!(
            err < 1e-4 * peak_power,
            "dE/dt = {rate} W but damping power {} W at t = {}",
            r.damping_power[k],
            r.t[k]
        );
    }
    let dissipated = r.energy[0] - r.energy.last().unwrap();
    assert!(dissipated > 5.0, "the dampers dissipate: {dissipated} J");
}

/// Frequency of a signal from its upward zero crossings (linear interpolation between samples).
fn frequency(t: &[f64], y: &[f64]) -> f64 {
    let mut crossings = Vec::new();
    for k in 1..y.len() {
        if y[k - 1] < 0.0 && y[k] >= 0.0 {
            crossings.push(t[k - 1] + (t[k] - t[k - 1]) * (-y[k - 1]) / (y[k] - y[k - 1]));
        }
    }
    assert!(crossings.len() >= 5, "too few oscillations");
    let periods = (crossings.len() - 1) as f64;
    2.0 * std::f64::consts::PI * periods / (crossings.last().unwrap() - crossings[0])
}

/// Hand-derived planar linearisation (vehicle CG at O, thrust T along x_b through the axis, no
/// gravity, slosh mass at station l on the axis). In the frame accelerating at A = T/(m0 + m):
///
///   Y: m0 Ÿ + m S = T θ,   θ: I0 θ̈ + m l S − A m l θ − A m y = 0,   y: m S + k y − A m θ = 0
///
/// with S = Ÿ + l θ̈ + ÿ the mass's lateral acceleration. Eliminating S gives Ÿ = A θ + k y/m0 and
/// θ̈ = (k l + A m) y / I0, hence a pure slosh oscillation
///
///   ω² = k (1/m + 1/m0 + l²/I0) + A m l / I0.
///
/// The last term is the offset (k3) moment. A pendulum (hinge h, rod L) is the same system with
/// k = A m / L and l = h − L.
fn linear_frequency(k: f64, m: f64, m0: f64, i0: f64, l: f64, a: f64) -> f64 {
    (k * (1.0 / m + 1.0 / m0 + l * l / i0) + a * m * l / i0).sqrt()
}

fn thrusting(mode: Value, m0: f64, i0: f64, thrust: f64) -> System {
    let mut s = tight(system(&json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": m0, "cg": [0, 0, 0], "inertia": [[0.8 * i0, 0, 0], [0, i0 * 1.1, 0], [0, 0, i0]]},
        "thrust": {"point": [-2.0, 0, 0], "magnitude": thrust},
        "slosh": [mode],
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 60.0,
        "output_interval": 0.005
    })));
    s.settings.rtol = 1e-11;
    s.settings.atol = 1e-13;
    s
}

#[test]
fn small_amplitude_msd_frequency_matches_the_coupled_linear_result_under_thrust() {
    let (m0, i0, thrust, m, k, l) = (6000.0, 9000.0, 20000.0, 800.0, 3000.0, 1.3);
    let sys = thrusting(
        json!({"type": "msd", "mass": m, "position": [l, 0, 0], "stiffness": k, "damping": 0,
                               "initial": {"displacement": [1e-4, 0]}}),
        m0,
        i0,
        thrust,
    );
    let r = simulate(&sys, None).unwrap();
    let y: Vec<f64> = r.slosh[0].displacement.iter().map(|d| d[0]).collect();
    let measured = frequency(&r.t, &y);
    let a = thrust / (m0 + m);
    let expected = linear_frequency(k, m, m0, i0, l, a);
    // The k3 term is what this checks: without it the frequency would be this far off.
    let without_k3 = linear_frequency(k, m, m0, i0, l, 0.0);
    assert!((expected - without_k3).abs() / expected > 1e-2);
    assert!(
        (measured - expected).abs() / expected < 1e-5,
        "measured {measured} rad/s, linear theory {expected} rad/s"
    );
}

#[test]
fn small_amplitude_pendulum_frequency_matches_the_coupled_linear_result_under_thrust() {
    let (m0, i0, thrust, m, length, h) = (6000.0, 9000.0, 20000.0, 800.0, 0.7, 1.6);
    let sys = thrusting(
        json!({"type": "pendulum", "mass": m, "hinge": [h, 0, 0], "length": length, "damping": 0,
                               "initial": {"displacement": [1e-4, 0]}}),
        m0,
        i0,
        thrust,
    );
    let r = simulate(&sys, None).unwrap();
    let y: Vec<f64> = r.slosh[0].displacement.iter().map(|d| d[0]).collect();
    let measured = frequency(&r.t, &y);
    let a = thrust / (m0 + m);
    let expected = linear_frequency(a * m / length, m, m0, i0, h - length, a);
    let uncoupled = (a / length).sqrt();
    assert!(
        (expected - uncoupled).abs() / expected > 1e-2,
        "coupling matters here"
    );
    assert!(
        (measured - expected).abs() / expected < 1e-5,
        "measured {measured} rad/s, linear theory {expected} rad/s"
    );
}

#[test]
fn under_steady_thrust_the_pendulum_hangs_below_its_hinge_and_the_msd_stays_centred() {
    // Thrust through the composite CG: from rest at the neutral points nothing moves relative to B,
    // and a damped, displaced pendulum on a heavy vehicle settles back to h − L x_b. The tanks sit
    // off the axis, on both sides, the dry CG offset to balance them and the inertia has products:
    // every lateral coupling is exercised, and only their exact balance keeps the lander still.
    let (m0, m1, m2) = (9000.0, 500.0, 400.0);
    let (r1, h2) = ([0.8, 1.1, 0.3], [1.2, -0.9, -0.4]);
    let cg = [
        0.05,
        -(m1 * r1[1] + m2 * h2[1]) / m0,
        -(m1 * r1[2] + m2 * h2[2]) / m0,
    ];
    let sys = tight(system(&json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": m0, "cg": cg, "inertia": [[12000, 150, -90], [150, 15000, 60], [-90, 60, 14500]]},
        "thrust": {"point": [-2, 0, 0], "magnitude": 30000},
        "slosh": [
            {"type": "msd", "mass": m1, "position": r1, "stiffness": 2000, "damping": 10},
            {"type": "pendulum", "mass": m2, "hinge": h2, "length": 0.6, "damping": 2}
        ],
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, -30], "attitude": [FRAC_1_SQRT_2, 0, -FRAC_1_SQRT_2, 0], "rates": [0, 0, 0]},
        "duration": 20.0, "output_interval": 0.5
    })));
    let r = simulate(&sys, None).unwrap();
    for s in &r.slosh {
        assert!(
            s.displacement
                .iter()
                .all(|d| d[0].abs() < 1e-12 && d[1].abs() < 1e-12),
            "{:?}",
            s.displacement.last()
        );
    }
    assert!(r.rates.iter().all(|w| norm(w) < 1e-12));
    let settling = tight(system(&json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": 1e7, "cg": [0, 0, 0], "inertia": [[1e9, 0, 0], [0, 1e9, 0], [0, 0, 1e9]]},
        "thrust": {"magnitude": 2e7},
        "slosh": [{"type": "pendulum", "mass": 100, "hinge": [1.0, 0, 0], "length": 0.5, "damping": 10,
                   "initial": {"displacement": [0.17, 0.0]}}],
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 120.0, "output_interval": 1.0
    })));
    let r = simulate(&settling, None).unwrap();
    let last = r.slosh[0].displacement.last().unwrap();
    assert!(norm(last) < 1e-4 * 0.17, "pendulum still at {last:?}");
}

fn reference_run(name: &str, terms: TermSet) -> SimulationResult {
    let (scenario, _) = load_reference(name);
    let mut sys = Scenario::from_json(&scenario).unwrap().validate().unwrap();
    sys.terms = terms;
    simulate(&sys, None).unwrap()
}

/// Largest change of any slosh displacement over the run, divided by that mode's peak.
fn slosh_change(a: &SimulationResult, b: &SimulationResult) -> f64 {
    let mut worst: f64 = 0.0;
    for (sa, sb) in a.slosh.iter().zip(&b.slosh) {
        let peak = sb
            .displacement
            .iter()
            .map(|d| norm(d))
            .fold(0.0, f64::max)
            .max(1e-3);
        let change = sa
            .displacement
            .iter()
            .zip(&sb.displacement)
            .map(|(x, y)| norm(&[x[0] - y[0], x[1] - y[1]]))
            .fold(0.0, f64::max);
        worst = worst.max(change / peak);
    }
    worst
}

/// Every term of the catalogue, switched off alone, moves the slosh of the public pitch-slew
/// reference by far more than the references' 1e-6 — each by at least a tenth of what it was
/// measured to move it (`MEASURED`), so a term whose switch stopped working, or that lost most
/// of its effect, fails here. `relative` (the mass's own inertia) is structural: off, the
/// modes have no inertia of their own and the run is not a model of anything.
#[test]
fn every_named_term_matters_on_a_fast_manoeuvre() {
    let name = "pub-pitch-slew-two-tanks";
    let full = reference_run(name, TermSet::ALL);
    for term in Term::ALL {
        if term == Term::Relative {
            continue;
        }
        let measured = MEASURED
            .iter()
            .find(|(t, _)| *t == term.name())
            .unwrap_or_else(|| panic!("{}: no measured change", term.name()))
            .1;
        let reduced = reference_run(name, TermSet::ALL.without(term));
        let change = slosh_change(&reduced, &full);
        assert!(
            change > 0.1 * measured,
            "switching {} off changed the slosh by only {change:.3e} of its peak (measured {measured:.3e})",
            term.name()
        );
    }
}

/// What switching each term off changed the pitch-slew reference's slosh by (largest change over
/// its peak), measured 2026-12-20.
const MEASURED: [(&str, f64); 12] = [
    ("euler", 1.119),
    ("centrifugal", 1.377e-1),
    ("coriolis", 1.010),
    ("gyroscopic", 3.883e-3),
    ("offset_moment", 3.017e-1),
    ("displaced_arm", 4.021e-2),
    ("slosh_reaction", 3.033),
    ("spring", 3.471e2),
    ("damping", 3.585e-1),
    ("euler_reaction", 4.495e-1),
    ("centrifugal_reaction", 3.089e-3),
    ("coriolis_reaction", 9.987e-2),
];

/// The slosh loads in a result are what the vehicle feels: at every sample of the bundled
/// lander (thrust, torque profiles, a pitch slew, MSD and pendulum tanks), the rigid vehicle's
/// own Newton–Euler residuals, evaluated by hand from the accelerations the model solved for,
/// equal the sum of the modes' `force` and `moment` (about O, B).
#[test]
fn slosh_loads_balance_the_rigid_vehicles_own_equations() {
    use eom_core::model::dynamics::{Dynamics, mode_offset, rotation};
    use nalgebra::Vector3;
    let system = Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER)
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&system, None).unwrap();
    let mut dynamics = Dynamics::new(&system, TermSet::ALL);
    let n = system.modes.len();
    let dim = 13 + 8 * n;
    let scale = system.mass * system.gravity.norm();
    let mut worst: f64 = 0.0;
    for k in (0..r.t.len()).step_by(20) {
        let t = r.t[k];
        let mut x: Vec<f64> = [
            &r.position[k][..],
            &r.velocity[k][..],
            &r.attitude[k][..],
            &r.rates[k][..],
        ]
        .concat();
        for s in &r.slosh {
            x.extend_from_slice(&s.displacement[k]);
            x.extend_from_slice(&s.velocity[k]);
        }
        assert_eq!(mode_offset(n), x.len());
        // The bundled pendulum swings well inside its first chart, the identity, on which the
        // coordinates are the lateral offsets the result reports.
        for _ in 0..n {
            x.extend_from_slice(&[1.0, 0.0, 0.0, 0.0]);
        }
        assert_eq!(x.len(), dim);
        let mut dx = vec![0.0; dim];
        dynamics.eval(t, &x, &mut dx).unwrap();
        let rot = rotation(&x[6..10]);
        let a_o = rot.transpose() * Vector3::new(dx[3], dx[4], dx[5]);
        let omega_dot = Vector3::new(dx[10], dx[11], dx[12]);
        let omega = Vector3::new(x[10], x[11], x[12]);
        let g = rot.transpose() * system.gravity;
        let (c0, j0, m0) = (system.cg, system.inertia, system.mass);
        let thrust = system.thrust_direction * system.thrust.at(t);
        let a_c0 = a_o + omega_dot.cross(&c0) + omega.cross(&omega.cross(&c0));
        let translation = m0 * (a_c0 - g) - thrust;
        let rotation_residual =
            j0 * omega_dot + omega.cross(&(j0 * omega)) + m0 * c0.cross(&(a_c0 - g))
                - system.thrust_point.cross(&thrust)
                - Vector3::from(system.torque.at(t));
        let force: Vector3<f64> = r.slosh.iter().map(|s| Vector3::from(s.force[k])).sum();
        let moment: Vector3<f64> = r.slosh.iter().map(|s| Vector3::from(s.moment[k])).sum();
        assert!(force.norm() > 1e-3 * scale, "the tanks do push at t = {t}");
        worst = worst
            .max((translation - force).norm() / scale)
            .max((rotation_residual - moment).norm() / scale);
    }
    assert!(
        worst < 1e-10,
        "loads off the vehicle's balance by {worst:e} of m g"
    );
}
