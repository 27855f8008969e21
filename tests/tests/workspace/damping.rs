//! Damping that grows with the slosh amplitude (docs/model.md, "Damping that grows with
//! amplitude"): the damper follows its law exactly (power and energy), a free decay follows the
//! averaged envelope, an MSD and a pendulum of one mode lose energy alike, a law of slope zero is
//! the constant, and inside the danger zone the worked lander settles on the limit cycle the
//! describing function predicts (docs/literature.md §3).

use eom_core::eom::slosh::Analogy;
use eom_core::model::mode::{AmplitudeLaw, LawKind};
use eom_core::solve::simulate::{SimulationResult, simulate, simulate_json};
use serde_json::{Value, json};

/// A body far heavier than its one slosh mode (so the mode is an oscillator on its own), no
/// gravity, and a thrust of `k3` per kilogram along `x_b`.
fn heavy(slosh: Value, k3: f64, duration: f64) -> Value {
    let mass = 1e9;
    json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": mass, "cg": [0, 0, 0], "inertia": [[1e12, 0, 0], [0, 1e12, 0], [0, 0, 1e12]]},
        "thrust": {"magnitude": mass * k3},
        "slosh": [slosh],
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": duration, "output_interval": 0.01,
        "integrator": {"rtol": 1e-11, "atol": 1e-13}
    })
}

fn run(doc: &Value) -> SimulationResult {
    simulate_json(&doc.to_string(), None).unwrap()
}

/// The envelope `√(|δ|² + |δ̇|²/ω²)` of mode 0 at every sample.
fn envelope(r: &SimulationResult, omega: f64) -> Vec<f64> {
    let s = &r.slosh[0];
    s.displacement
        .iter()
        .zip(&s.velocity)
        .map(|(d, v)| {
            ((d[0] * d[0] + d[1] * d[1]) + (v[0] * v[0] + v[1] * v[1]) / (omega * omega)).sqrt()
        })
        .collect()
}

fn law(kind: &str, ratio: f64, slope: f64) -> Value {
    json!({"ratio": ratio, "slope": slope, "law": kind})
}

/// `{"ratio": ζ, "slope": 0}` is the constant ratio ζ, to the bit: a run without a law is
/// today's run.
#[test]
fn a_law_of_slope_zero_is_the_constant_ratio_to_the_bit() {
    let mode = |damping: Value| {
        json!({"type": "mode", "mass": 2.0, "frequency": 3.0, "damping_ratio": damping,
               "position": [0.5, 0, 0], "initial": {"displacement": [0.02, 0.01]}})
    };
    let constant = run(&heavy(mode(json!(0.01)), 1.625, 5.0));
    let lawful = run(&heavy(mode(law("amplitude", 0.01, 0.0)), 1.625, 5.0));
    assert_eq!(
        serde_json::to_string(&constant).unwrap(),
        serde_json::to_string(&lawful).unwrap()
    );
}

/// The damping power the run reports is the law's, `−c(A)|δ̇|²` with the MSD's
/// `c = 2m(ωζ₀ + α√(ω²|δ|² + |δ̇|²))` or `2mω(ζ₀ + α|δ|)`, at every sample; and the energy lost
/// is the integral of that power (no other force works on the free system).
#[test]
fn the_damper_does_the_laws_work() {
    let (m, omega) = (2.0_f64, 3.0_f64);
    for kind in ["amplitude", "instantaneous"] {
        let (z0, a) = (0.05, 0.4);
        let msd = json!({"type": "msd", "mass": m, "position": [0.5, 0.2, 0], "stiffness": m * omega * omega,
                         "damping": law(kind, 0.002, a), "initial": {"displacement": [0.0, z0], "velocity": [0.03, 0.0]}});
        // A light vehicle, free: the mode pushes it about, and energy moves between them.
        let mut doc = heavy(msd, 0.0, 10.0);
        doc["vehicle"] =
            json!({"mass": 50, "cg": [0, 0, 0], "inertia": [[20, 0, 0], [0, 30, 0], [0, 0, 40]]});
        let r = run(&doc);
        let s = &r.slosh[0];
        for k in 0..r.t.len() {
            let (d, v) = (s.displacement[k], s.velocity[k]);
            let (d2, v2) = (d[0] * d[0] + d[1] * d[1], v[0] * v[0] + v[1] * v[1]);
            let c = match kind {
                "amplitude" => 2.0 * m * (omega * 0.002 + a * (omega * omega * d2 + v2).sqrt()),
                _ => 2.0 * m * omega * (0.002 + a * d2.sqrt()),
            };
            let want = -c * v2;
            let got = r.damping_power[k];
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1e-12),
                "{kind} t = {}: {got} against {want}",
                r.t[k]
            );
        }
        // E(t) − E(0) = ∫ P dt, by Simpson's rule on the 10 ms samples (its error, about
        // (hω)⁴/180 of the integral, is far below 1e-6 of E).
        let (p, h) = (&r.damping_power, r.t[1] - r.t[0]);
        let mut work = 0.0;
        for k in (2..r.t.len()).step_by(2) {
            work += h / 3.0 * (p[k - 2] + 4.0 * p[k - 1] + p[k]);
            let lost = r.energy[k] - r.energy[0];
            assert!(
                (lost - work).abs() < 1e-6 * r.energy[0],
                "{kind} t = {}: {lost} against {work}",
                r.t[k]
            );
        }
        assert!(
            work < -0.3 * r.energy[0],
            "{kind}: the damper took only {work} of {}",
            r.energy[0]
        );
    }
}

/// A free decay with the amplitude law follows the averaged envelope
/// `dA/dt = −ζ(A) ω A = −ω(ζ₀A + αA²)`, whose solution is
/// `A(t) = ζ₀A₀e^{−ζ₀ωt} / (ζ₀ + αA₀(1 − e^{−ζ₀ωt}))`. Within a cycle the damper works at twice
/// the frequency, so the envelope ripples about the average by about `ζ/2` of itself: the bound
/// tested is `ζ(A₀)` of `A`, over 20 periods. The law matters: at the end the linear decay at
/// `ζ₀` is 30 % above it.
#[test]
fn a_free_decay_follows_the_averaged_envelope() {
    let (m, omega, z0, a0) = (1.0, std::f64::consts::TAU, 0.002, 0.05);
    let a_init = 0.1;
    let msd = json!({"type": "msd", "mass": m, "position": [0, 0, 0], "stiffness": m * omega * omega,
                     "damping": law("amplitude", z0, a0), "initial": {"displacement": [0.0, a_init]}});
    let r = run(&heavy(msd, 0.0, 20.0));
    let bound = z0 + a0 * a_init;
    for (t, got) in r.t.iter().zip(envelope(&r, omega)) {
        let e = (-z0 * omega * t).exp();
        let want = z0 * a_init * e / (z0 + a0 * a_init * (1.0 - e));
        assert!(
            (got - want).abs() <= bound * want,
            "t = {t}: {got} against {want}"
        );
    }
    let end = *envelope(&r, omega).last().unwrap();
    let linear = a_init * (-z0 * omega * 20.0).exp();
    assert!(linear > 1.3 * end, "{linear} against {end}");
}

/// One mode, as an MSD and as a case (a) pendulum (hinge `L = k3/ω²` above the mass), with the
/// same damping ratio, loses its energy at the same rate: their envelopes agree within 1 % over
/// 20 periods, for a constant ratio and for each law.
#[test]
fn an_msd_and_a_pendulum_of_one_mode_decay_alike() {
    let (omega, k3) = (2.0_f64, 1.625);
    let period = std::f64::consts::TAU / omega;
    for damping in [
        json!(0.01),
        law("amplitude", 0.002, 0.5),
        law("instantaneous", 0.002, 0.5),
    ] {
        let envelope_of = |analogy: &str| {
            let mode = json!({"type": "mode", "mass": 1.0, "frequency": omega, "damping_ratio": damping,
                              "position": [0, 0, 0], "initial": {"displacement": [0.0, 0.01]}});
            let mut doc = heavy(mode, k3, 20.0 * period);
            doc["model"] = json!({"analogy": analogy});
            envelope(&run(&doc), omega)
        };
        let (msd, pendulum) = (envelope_of("msd"), envelope_of("pendulum-mass-aligned"));
        for (k, (a, b)) in msd.iter().zip(&pendulum).enumerate() {
            assert!(
                (a - b).abs() < 0.01 * a,
                "{damping} sample {k}: msd {a}, pendulum {b}"
            );
        }
        // The decay is real: a fifth of the amplitude or more is gone.
        assert!(
            *msd.last().unwrap() < 0.8 * msd[0],
            "{damping}: {:?}",
            msd.last()
        );
    }
}

/// `model.nonlinear_damping: false` runs every law at its linear part: the run is that of the
/// constant ratio `ζ₀`.
#[test]
fn switching_the_nonlinearity_off_leaves_the_linear_part() {
    let mode = |damping: Value| {
        json!({"type": "mode", "mass": 2.0, "frequency": 3.0, "damping_ratio": damping,
               "position": [0.5, 0, 0], "initial": {"displacement": [0.05, 0.0]}})
    };
    let mut off = heavy(mode(law("amplitude", 0.01, 0.5)), 1.625, 5.0);
    off["model"] = json!({"nonlinear_damping": false});
    let on = run(&heavy(mode(law("amplitude", 0.01, 0.5)), 1.625, 5.0));
    let off = run(&off);
    let constant = run(&heavy(mode(json!(0.01)), 1.625, 5.0));
    assert_eq!(off.slosh[0].displacement, constant.slosh[0].displacement);
    // With the law on, the damping at 5 cm of amplitude is 3.5 times ζ₀: the slosh ends far
    // lower than the linear part alone leaves it.
    let end = |r: &SimulationResult| *envelope(r, 3.0).last().unwrap();
    assert!(
        end(&on) < 0.8 * end(&constant),
        "{} against {}",
        end(&on),
        end(&constant)
    );
}

/// A bad law is named at its field.
#[test]
fn a_bad_law_is_named_at_its_field() {
    let mode = json!({"type": "mode", "mass": 2.0, "frequency": 3.0, "position": [0.5, 0, 0],
                      "damping_ratio": {"ratio": -0.1, "slope": 0.2, "law": "cubic"}});
    let err = eom_core::document::scenario::Scenario::from_json(&heavy(mode, 1.0, 1.0).to_string())
        .unwrap_err();
    let pointers: Vec<&str> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
    assert!(pointers.contains(&"/slosh/0/damping_ratio/law"), "{err}");
    let mode = json!({"type": "msd", "mass": 2.0, "stiffness": 18, "position": [0.5, 0, 0],
                      "damping": {"ratio": -0.1, "slope": 0.2, "law": "amplitude"}});
    let err = eom_core::document::scenario::Scenario::from_json(&heavy(mode, 1.0, 1.0).to_string())
        .unwrap()
        .validate()
        .unwrap_err();
    assert_eq!(err.errors[0].pointer, "/slosh/0/damping/ratio", "{err}");
}

/// The worked lander in closed loop with the mode at `station`, its damping the law `kind`
/// (ζ₀ = 3e-4, α = 0.1 1/m), started `z0` off centre: the run's slosh displacement `z` and
/// rate, and the mode's ω.
fn limit_cycle_run(station: f64, kind: LawKind, z0: f64, duration: f64) -> (SimulationResult, f64) {
    let (planar, gains) = crate::danger::worked();
    let mut system = planar.with_station(0, station).system(Analogy::Msd);
    system.control = Some(crate::danger::gimbal_law(gains));
    system.modes[0].law = Some(AmplitudeLaw::linear(3e-4, 0.1, kind));
    // The law's linear part, as validation would set it: `2 m ω ζ₀`.
    let (m, k) = (system.modes[0].mass, system.modes[0].stiffness);
    system.modes[0].damping = 2.0 * 3e-4 * m * (k / m).sqrt();
    system.modes[0].displacement = [0.0, z0];
    system.duration = duration;
    system.output_interval = 0.05;
    let omega = (system.modes[0].stiffness / system.modes[0].mass).sqrt();
    (simulate(&system, None).unwrap(), omega)
}

/// The damping ratio the worked lander's loop needs with its mode at 0.5 m (the literature's
/// 0.01157, docs/literature.md §2.3), from the linearised generated model.
fn required() -> f64 {
    let (planar, gains) = crate::danger::worked();
    let zeta =
        eom_core::analysis::danger::required_damping_ratio(&planar.with_station(0, 0.5), gains, 0)
            .unwrap();
    assert!((zeta - 0.01157).abs() < 1e-5, "{zeta}");
    zeta
}

/// The samples of the last `window` seconds.
fn last(r: &SimulationResult, window: f64) -> std::ops::Range<usize> {
    let end = *r.t.last().unwrap();
    r.t.iter().position(|&t| t >= end - window).unwrap()..r.t.len()
}

/// Inside the danger zone (station 0.5 m) the loop needs `ζ_req = 0.01157` (docs/literature.md
/// §2.3); with the instantaneous law the slosh grows or shrinks until its first harmonic's
/// damping `ζ₀ + (4/(3π))αA` reaches it, and settles on `A* = (3π/4)(ζ_req − ζ₀)/α = 0.2655 m`
/// (the literature's planar run gives 0.2655 m too): the displacement amplitude over the last
/// 100 s, from 1 cm and from 0.5 m, within 1e-3 (the issue asked for 2 %; the full nonlinear
/// model gives 1.2e-4).
#[test]
fn inside_the_zone_the_instantaneous_law_settles_on_the_describing_functions_cycle() {
    let predicted = 3.0 * std::f64::consts::PI / 4.0 * (required() - 3e-4) / 0.1;
    assert!((predicted - 0.2655).abs() < 1e-3);
    for z0 in [0.01, 0.5] {
        let (r, _) = limit_cycle_run(0.5, LawKind::Instantaneous, z0, 900.0);
        let window = last(&r, 100.0);
        let amplitude = r.slosh[0].displacement[window]
            .iter()
            .map(|d| d[1].abs())
            .fold(0.0, f64::max);
        assert!(
            (amplitude - predicted).abs() < 1e-3 * predicted,
            "from {z0} m: {amplitude} m against {predicted} m"
        );
    }
}

/// With the amplitude law the cycle is where the law's own amplitude, weighted by the power the
/// damper takes, `⟨A|δ̇|²⟩/⟨|δ̇|²⟩`, is `(ζ_req − ζ₀)/α = 0.1127 m`, from below and from above,
/// within 1e-3 (2 % asked; 2e-4 found); the displacement amplitude comes out a few percent lower (the cycle runs at the
/// coupled frequency, not the mode's own ω that `A` divides by: docs/model.md).
#[test]
fn inside_the_zone_the_amplitude_law_settles_where_its_weighted_amplitude_needs() {
    let predicted = (required() - 3e-4) / 0.1;
    for z0 in [0.01, 0.3] {
        let (r, omega) = limit_cycle_run(0.5, LawKind::Amplitude, z0, 900.0);
        let window = last(&r, 100.0);
        let s = &r.slosh[0];
        let (mut weighted, mut power) = (0.0, 0.0);
        for k in window.clone() {
            let (d, v) = (s.displacement[k], s.velocity[k]);
            let v2 = v[0] * v[0] + v[1] * v[1];
            let a = ((d[0] * d[0] + d[1] * d[1]) + v2 / (omega * omega)).sqrt();
            weighted += a * v2;
            power += v2;
        }
        let law_amplitude = weighted / power;
        assert!(
            (law_amplitude - predicted).abs() < 1e-3 * predicted,
            "from {z0} m: {law_amplitude} m against {predicted} m"
        );
        let displacement = s.displacement[window]
            .iter()
            .map(|d| d[1].abs())
            .fold(0.0, f64::max);
        assert!(
            displacement < law_amplitude && displacement > 0.9 * law_amplitude,
            "{displacement} against {law_amplitude}"
        );
    }
}

/// Outside the zone there is no cycle: aft of the k3 limit (−0.7 m) and forward of the centre of
/// percussion (1.6 m) the slosh decays, whichever the law.
#[test]
fn outside_the_zone_the_slosh_decays_with_either_law() {
    for station in [-0.7, 1.6] {
        for kind in [LawKind::Amplitude, LawKind::Instantaneous] {
            let (r, _) = limit_cycle_run(station, kind, 0.1, 400.0);
            let end = r.slosh[0].displacement[last(&r, 20.0)]
                .iter()
                .map(|d| d[1].abs())
                .fold(0.0, f64::max);
            assert!(
                end < 0.5 * 0.1,
                "station {station}, {kind:?}: {end} m at the end"
            );
        }
    }
}

/// A scenario's damping law is the danger zone's slope: a mode inside the zone and under-damped
/// at its linear part gets the limit cycle `A* = (ζ_req − ζ₀)/α` (and `(3π/4)` of it for the
/// instantaneous law) with `ζ₀` the law's ratio; the same scenario without the law has none.
#[test]
fn the_danger_zone_of_a_scenario_with_a_law_predicts_its_limit_cycle() {
    use eom_core::analysis::danger::danger_zone_json;
    let zone = |slosh: Option<Value>| {
        let mut s: Value = serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
        if let Some(damping) = slosh {
            for entry in s["slosh"].as_array_mut().unwrap() {
                entry["damping"] = damping.clone();
            }
        }
        danger_zone_json(&json!({"scenario": s, "time": 0}).to_string(), None).unwrap()
    };
    let lawful = zone(Some(law("instantaneous", 0.0, 0.1)));
    let mut cycles = 0;
    for m in &lawful.modes {
        match (&m.limit_cycle, m.required_damping_ratio) {
            (Some(cycle), Some(req)) => {
                assert!(m.inside, "{}", m.label);
                assert!((cycle.amplitude - req / 0.1).abs() < 1e-12 * cycle.amplitude);
                let instantaneous = 0.75 * std::f64::consts::PI * cycle.amplitude;
                assert!((cycle.amplitude_instantaneous_law - instantaneous).abs() < 1e-12);
                cycles += 1;
            }
            (None, req) => assert!(!m.inside || req.is_none_or(|r| r <= 0.0), "{}", m.label),
            (Some(_), None) => panic!("{}: a cycle without a required ratio", m.label),
        }
    }
    assert!(
        cycles > 0,
        "no mode of the bundled lander is inside its zone"
    );
    assert!(zone(None).modes.iter().all(|m| m.limit_cycle.is_none()));
}

/// A campaign over the law's slope shows the distribution of limit cycles: on the bundled
/// worked lander (`eom-core/scenarios/worked-limit-cycle.json`, the instantaneous law), each
/// run's `settled_amplitude/0` over the last 100 s is its own `A* = (3π/4)(ζ_req − ζ₀)/α`
/// within 2e-3 (2 % asked), for slopes from 0.07 to 0.2 1/m (cycles from 0.38 m to 0.13 m).
#[test]
fn a_campaign_over_the_slope_settles_each_run_on_its_own_cycle() {
    use eom_core::analysis::campaign::CampaignDocument;
    let scenario: Value = serde_json::from_str(include_str!(
        "../../../eom-core/scenarios/worked-limit-cycle.json"
    ))
    .unwrap();
    let doc = json!({
        "scenario": scenario, "runs": 6, "seed": 7,
        "dispersions": [{"pointer": "/slosh/0/damping/slope", "uniform": {"low": 0.07, "high": 0.2}}],
        "output": {"runs": true, "settle_window": 100.0}
    });
    let answer = CampaignDocument::from_json(&doc.to_string()).unwrap().run();
    let zeta = required();
    let mut spread = (f64::INFINITY, 0.0f64);
    for run in &answer.runs {
        assert_eq!(run.status, "ok", "{:?}", run.reason);
        let alpha = run.inputs["/slosh/0/damping/slope"];
        let predicted = 0.75 * std::f64::consts::PI * (zeta - 3e-4) / alpha;
        let settled = run.metrics["settled_amplitude/0"];
        assert!(
            (settled - predicted).abs() < 2e-3 * predicted,
            "α = {alpha}: settled on {settled} m against {predicted} m"
        );
        spread = (spread.0.min(settled), spread.1.max(settled));
    }
    assert!(
        spread.1 > 1.5 * spread.0,
        "the draws span the cycles: {spread:?}"
    );
}
