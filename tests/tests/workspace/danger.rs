//! The danger zone against the literature's worked case (`docs/literature.md` §2.3, §3, §6):
//! the analytic bounds, the numerical sweep of the linearised generated full model, the
//! required damping, the limit cycle, the MSD–pendulum equivalence, a nonlinear closed-loop
//! simulation, and bad input.

use eom_core::analysis::danger::{
    DangerZoneDocument, Gains, Planar, closed_loop_response, danger_zone_json, eigenvalues,
    max_real_part, required_damping_ratio,
};
use eom_core::eom::slosh::Analogy;

/// The worked lander: m_T = 15 000 kg, I = 40 000 kg m², l_g = 2 m, k3 = 1.625 m/s², the §1.2
/// tank's first mode (ω = 1.722827 rad/s, m_s = 1503 kg), PD for ω_n = 1 rad/s, ζ = 0.7.
const WORKED: &str = r#"{
  "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
  "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5, "damping_ratio": 0.0}],
  "control": {"kp": 0.8205, "kd": 1.1487}
}"#;

/// The scenario's continuous PD gimbal law with the analysis's `gains`, holding the attitude
/// `[1, 0, 0, 0]`: the same law as the danger zone's.
pub(crate) fn gimbal_law(gains: Gains) -> eom_core::model::control::Control {
    use eom_core::document::profile::Profile;
    use eom_core::model::control::{Control, Gimbal};
    Control {
        command: Profile::Constant([1.0, 0.0, 0.0, 0.0]),
        gimbal: Some(Gimbal {
            kp: gains.kp,
            kd: gains.kd,
            limit: None,
            rate_limit: None,
            time_constant: None,
        }),
        rcs: None,
        period: None,
    }
}

pub(crate) fn worked() -> (Planar, Gains) {
    let (planar, gains, _) = DangerZoneDocument::from_json(WORKED)
        .unwrap()
        .validate()
        .unwrap();
    (planar, gains)
}

#[test]
fn analytic_bounds_match_the_worked_case() {
    let answer = danger_zone_json(WORKED, None).unwrap();
    let m = &answer.modes[0];
    // Closed forms: x_cp = I/(m_T l_g) = 4/3; aft = −k3 (m_T − m_s)/(m_T ω²).
    let aft = -1.625 * (15000.0 - 1503.0) / (15000.0 * 1.722827_f64.powi(2));
    assert!((answer.centre_of_percussion - 4.0 / 3.0).abs() < 1e-12);
    assert!((m.k3_extended[0] - aft).abs() < 1e-12);
    assert_eq!(m.classical, [0.0, answer.centre_of_percussion]);
    // The literature quotes (−0.49258, 1.33333) in §6 and (−0.4926, 1.3333) in §2.3; its own
    // formula gives −0.492625 — §6's fifth digit is 4.5e-5 off. Both hold to 1e-4.
    assert!((m.k3_extended[0] - -0.49258).abs() < 1e-4);
    assert!((m.k3_extended[1] - 1.33333).abs() < 1e-5);
    // Pendulum-hinge form: the same zone for the hinge, shifted by L = k3/ω² (μL aft bound).
    let l = 1.625 / 1.722827_f64.powi(2);
    assert!((m.pendulum_length - 0.547482).abs() < 1e-6);
    assert!((m.pendulum_hinge[0] - 1503.0 / 15000.0 * l).abs() < 1e-12);
    assert!((m.pendulum_hinge[1] - (l + 4.0 / 3.0)).abs() < 1e-12);
    assert!(m.inside);
    assert!((m.margin - (4.0 / 3.0 - 0.5)).abs() < 1e-12);
    assert!(!answer.stable);
    assert!(
        answer.notes.is_empty(),
        "one mode: the analytic bounds apply"
    );
}

#[test]
fn sweep_of_the_linearised_full_model_finds_the_analytic_bounds() {
    let answer = danger_zone_json(WORKED, None).unwrap();
    let zone = answer.modes[0].k3_extended;
    let [aft, fwd] = answer
        .sweep
        .unstable_interval
        .expect("an unstable interval");
    assert_eq!(answer.sweep.unstable_intervals.len(), 1);
    // The issue asks for ±0.01 m; the exact linearisation gives the bounds to ~1e-7.
    assert!((aft - zone[0]).abs() < 1e-6, "aft {aft} vs {}", zone[0]);
    assert!((fwd - zone[1]).abs() < 1e-6, "forward {fwd} vs {}", zone[1]);
}

#[test]
fn growth_rates_match_the_literature_table() {
    let (planar, gains) = worked();
    // §2.3: largest real part at six stations, three significant digits.
    for (station, expected) in [
        (-0.5026, -4.94e-4),
        (-0.4826, 4.88e-4),
        (0.0, 1.75e-2),
        (0.5, 2.22e-2),
        (1.3233, 5.24e-4),
        (1.3433, -5.31e-4),
    ] {
        let got = max_real_part(&planar.with_station(0, station), gains).unwrap();
        assert!(
            (got - expected).abs() <= 0.01 * expected.abs(),
            "station {station}: {got:e} vs {expected:e}"
        );
    }
}

#[test]
fn bounds_do_not_depend_on_the_gains() {
    let answer = danger_zone_json(WORKED, None).unwrap();
    let zone = answer.modes[0].k3_extended;
    for (bandwidth, damping) in [(0.5, 0.5), (2.0, 0.9), (1.0, 0.3)] {
        let doc = WORKED.replace(
            r#""control": {"kp": 0.8205, "kd": 1.1487}"#,
            &format!(r#""control": {{"bandwidth": {bandwidth}, "damping": {damping}}}"#),
        );
        let other = danger_zone_json(&doc, None).unwrap();
        assert_ne!(other.control, answer.control);
        let [aft, fwd] = other.sweep.unstable_interval.unwrap();
        // The README's claim: the analytic bounds to 1e-7 m, whatever the gains (the
        // bisection stops within 1e-7 m of the sign change).
        assert!(
            (aft - zone[0]).abs() < 1e-7 && (fwd - zone[1]).abs() < 1e-7,
            "gains ({bandwidth}, {damping}): [{aft}, {fwd}] vs {zone:?}"
        );
    }
}

#[test]
fn chosen_gains_follow_the_bandwidth_rule() {
    let doc = WORKED.replace(
        r#""control": {"kp": 0.8205, "kd": 1.1487}"#,
        r#""control": {"bandwidth": 1.0, "damping": 0.7}"#,
    );
    let answer = danger_zone_json(&doc, None).unwrap();
    // K_p = ω_n² I/(T l_g), K_d = 2 ζ ω_n I/(T l_g): the literature's 0.8205 and 1.1487.
    assert!((answer.control.kp - 0.8205).abs() < 1e-4);
    assert!((answer.control.kd - 1.1487).abs() < 1e-4);
}

#[test]
fn msd_and_pendulum_linear_models_have_identical_roots() {
    let (planar, gains) = worked();
    let l = 1.625 / 1.722827_f64.powi(2);
    for hinge in [0.3, 1.0, 2.2] {
        let p = planar.with_station(0, hinge - l);
        let sorted = |mut v: Vec<(f64, f64)>| {
            v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            v
        };
        let msd = sorted(eigenvalues(&p, gains, Analogy::Msd).unwrap());
        let pend = sorted(eigenvalues(&p, gains, Analogy::Pendulum).unwrap());
        for (a, b) in msd.iter().zip(&pend) {
            let scale = a.0.hypot(a.1).max(1e-3);
            assert!(
                (a.0 - b.0).abs() <= 1e-9 * scale && (a.1 - b.1).abs() <= 1e-9 * scale,
                "hinge {hinge}: {a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn required_damping_matches_the_literature() {
    let (planar, gains) = worked();
    // §2.3, quoted to the digits given (±half a unit of the last one, plus bisection 1e-7).
    for (station, expected, digits) in [
        (-0.4, 0.00226, 1e-5),
        (0.0, 0.00921, 1e-5),
        (0.5, 0.01157, 1e-5),
        (1.0, 0.00695, 1e-5),
        (1.3, 0.00083, 1e-5),
    ] {
        let got = required_damping_ratio(&planar.with_station(0, station), gains, 0).unwrap();
        assert!(
            (got - expected).abs() <= 0.5 * digits + 2e-7,
            "station {station}: ζ_req {got} vs {expected}"
        );
    }
    // Outside the zone no damping is needed; with ζ = 0.05 the whole zone is stable (§2.3).
    assert_eq!(
        required_damping_ratio(&planar.with_station(0, 2.0), gains, 0),
        Some(0.0)
    );
    let damped = planar.with_damping(0, 0.05);
    for station in [-0.4, 0.0, 0.5, 1.0, 1.3] {
        assert!(max_real_part(&damped.with_station(0, station), gains).unwrap() < 0.0);
    }
}

#[test]
fn limit_cycle_amplitude_from_the_damping_slope() {
    let doc = WORKED.replace(
        r#""damping_ratio": 0.0}"#,
        r#""damping_ratio": 0.0003, "damping_slope": 0.1}"#,
    );
    let answer = danger_zone_json(&doc, None).unwrap();
    let cycle = answer.modes[0]
        .limit_cycle
        .expect("inside and under-damped");
    // §3: the amplitude law gives 0.1127 m at 0.5 m; the instantaneous |x| law 0.2655 m (which
    // the literature confirmed by a 3000 s simulation to four digits).
    assert!(
        (cycle.amplitude - 0.1127).abs() < 1e-4,
        "{}",
        cycle.amplitude
    );
    assert!((cycle.amplitude_instantaneous_law - 0.2655).abs() < 1e-4);
    assert_eq!(answer.modes[0].no_limit_cycle, None);
    // No cycle, and why: outside the zone; inside but damped at ζ₀ ≥ ζ_req; inside, under-damped
    // and linear (the linear analysis grows without bound).
    use eom_core::analysis::danger::NoLimitCycle;
    for (from, to, why) in [
        (
            r#""station": 0.5"#,
            r#""station": 2.0"#,
            NoLimitCycle::OutsideZone,
        ),
        (
            r#""damping_ratio": 0.0003"#,
            r#""damping_ratio": 0.02"#,
            NoLimitCycle::DampedEnough,
        ),
        (r#", "damping_slope": 0.1"#, "", NoLimitCycle::LinearDamping),
    ] {
        assert!(doc.contains(from));
        let m = &danger_zone_json(&doc.replace(from, to), None)
            .unwrap()
            .modes[0];
        assert_eq!((m.limit_cycle, m.no_limit_cycle), (None, Some(why)), "{to}");
    }
}

/// Largest |z| over a window of a response, and when it occurs.
fn envelope(resp: &[(f64, Vec<f64>)], from: f64, to: f64) -> (f64, f64) {
    resp.iter()
        .filter(|(t, _)| *t >= from && *t <= to)
        .map(|(t, z)| (z[0].abs(), *t))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn nonlinear_closed_loop_grows_inside_and_decays_outside() {
    let (planar, gains) = worked();
    // Inside (0.5 m): from 1 cm the slosh grows at the linear rate.
    let check = |station: f64| {
        let rate = max_real_part(&planar.with_station(0, station), gains).unwrap();
        let resp = closed_loop_response(&planar.with_station(0, station), gains, 0.01, 150.0, 0.02)
            .unwrap();
        let (early, t0) = envelope(&resp, 0.0, 20.0);
        let (late, t1) = envelope(&resp, 130.0, 150.0);
        // Between the two peaks the amplitude follows e^(rate Δt), to 10 % in the exponent's
        // result (the other roots' transients and the peaks' sampling make up the rest).
        let predicted = (rate * (t1 - t0)).exp();
        let measured = late / early;
        assert!(
            (measured / predicted).ln().abs() < 0.1,
            "station {station}: amplitude ratio {measured}, linear prediction {predicted}"
        );
        (rate, measured)
    };
    let (rate, grew) = check(0.5);
    assert!(rate > 0.02 && grew > 10.0, "inside: rate {rate}, ×{grew}");
    // Outside (2.0 m, forward of the centre of percussion): it decays.
    let (rate, shrank) = check(2.0);
    assert!(
        rate < 0.0 && shrank < 0.01,
        "outside: rate {rate}, ×{shrank}"
    );
}

#[test]
fn several_modes_say_that_only_the_sweep_couples_them() {
    let doc = WORKED.replace(
        r#""modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5, "damping_ratio": 0.0}]"#,
        r#""modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5},
                     {"mass": 800, "frequency": 2.1, "station": -1.5, "damping_ratio": 0.01}]"#,
    );
    let answer = danger_zone_json(&doc, None).unwrap();
    assert_eq!(answer.modes.len(), 2);
    assert_eq!(answer.notes.len(), 1);
    assert!(answer.notes[0].contains("only the numerical sweep"));
    assert!(!answer.modes[1].inside);
}

#[test]
fn bad_documents_name_the_field() {
    let cases = [
        (
            r#""inertia": 40000"#,
            r#""inertia": -5"#,
            "/vehicle/inertia",
        ),
        (
            r#""gimbal_distance": 2.0"#,
            r#""gimbal_distance": 0"#,
            "/vehicle/gimbal_distance",
        ),
        (
            r#""frequency": 1.722827"#,
            r#""frequency": 0"#,
            "/modes/0/frequency",
        ),
        (
            r#""station": 0.5"#,
            r#""station": 1e400"#,
            "/modes/0/station",
        ),
        (
            r#""axial_acceleration": 1.625}"#,
            r#""axial_acceleration": 1.625, "length": 6}"#,
            "",
        ),
        (
            r#""station": 0.5"#,
            r#""station": 0.5, "extra": 1"#,
            "/modes/0/extra",
        ),
        (
            r#""kd": 1.1487"#,
            r#""kd": 1.1487, "bandwidth": 1"#,
            "/control",
        ),
        (
            r#""inertia": 40000"#,
            r#""inertia": 100"#,
            "/vehicle/inertia",
        ),
    ];
    for (from, to, pointer) in cases {
        let doc = WORKED.replace(from, to);
        assert_ne!(doc, WORKED);
        let result = danger_zone_json(&doc, None);
        if pointer.is_empty() {
            assert!(
                result.is_ok(),
                "a length that holds every station is fine: {result:?}"
            );
            continue;
        }
        let err = result.expect_err(&doc).to_string();
        assert!(err.contains(pointer), "{doc}\n→ {err}");
    }
    // A station off the vehicle when its length is given.
    let doc = WORKED
        .replace(
            r#""axial_acceleration": 1.625}"#,
            r#""axial_acceleration": 1.625, "length": 6, "cg_height": 2.5}"#,
        )
        .replace(r#""station": 0.5"#, r#""station": 3.6"#);
    let err = danger_zone_json(&doc, None).unwrap_err().to_string();
    assert!(
        err.contains("/modes/0/station") && err.contains("off the vehicle"),
        "{err}"
    );
}

/// A scenario read after a throttle change: the MSD keeps the frequency of its stiffness while
/// a pendulum's follows the acceleration, and the answer says so.
#[test]
fn a_later_time_with_another_acceleration_says_that_msd_frequencies_are_fixed() {
    let at = |t: f64| {
        let doc = format!(
            r#"{{"scenario": {}, "time": {t}, "plane": "pitch"}}"#,
            eom_core::bundled::LANDER_PITCHOVER
        );
        danger_zone_json(&doc, None).unwrap()
    };
    assert!(at(0.0).notes.iter().all(|n| !n.contains("fixed stiffness")));
    let system =
        eom_core::document::scenario::Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER)
            .unwrap()
            .validate()
            .unwrap();
    let later = (1..300)
        .map(|k| k as f64 * 0.1)
        .find(|&t| (system.thrust.at(t) - system.thrust.at(0.0)).abs() > 1.0)
        .expect("the bundled burn throttles");
    let answer = at(later);
    assert!(
        answer
            .notes
            .iter()
            .any(|n| n.contains("fixed stiffness") && n.contains("MSD mode(s) 0, 1")),
        "{:?}",
        answer.notes
    );
}

#[test]
fn the_bundled_scenario_gives_its_zone() {
    let doc = format!(
        r#"{{"scenario": {}, "time": 0.0, "plane": "pitch"}}"#,
        eom_core::bundled::LANDER_PITCHOVER
    );
    let answer = danger_zone_json(&doc, None).unwrap();
    let system =
        eom_core::document::scenario::Scenario::from_json(eom_core::bundled::LANDER_PITCHOVER)
            .unwrap()
            .validate()
            .unwrap();
    assert!((answer.mass - system.total_mass()).abs() < 1e-9);
    assert_eq!(answer.modes.len(), system.modes.len());
    assert!(
        (answer.axial_acceleration - system.thrust.at(0.0) / system.total_mass()).abs() < 1e-12
    );
    assert!(
        answer
            .modes
            .iter()
            .all(|m| m.required_damping_ratio.is_some())
    );
}

/// A sweep wide enough that, with the mode at its ends, the rigid vehicle would have no pitch
/// inertia left (the total inertia is held): those stations are skipped with a note, never
/// reported as numbers. For the worked lander that is |station| ≥ √(I / (m (1 + m/m_r))) = 4.894 m.
#[test]
fn sweep_stations_without_rigid_inertia_are_skipped_with_a_note() {
    let doc = WORKED.replace(
        r#""control": {"kp": 0.8205, "kd": 1.1487}"#,
        r#""control": {"kp": 0.8205, "kd": 1.1487}, "sweep": {"from": -6, "to": 6, "points": 121}"#,
    );
    let answer = danger_zone_json(&doc, None).unwrap();
    let (m, m_r, i) = (1503.0_f64, 15000.0 - 1503.0, 40000.0);
    let edge = (i / (m * (1.0 + m / m_r))).sqrt();
    assert!((edge - 4.894).abs() < 1e-3, "{edge}");
    let curve = &answer.sweep.max_real_part;
    assert!(curve.iter().all(|[s, g]| s.abs() < edge && g.is_finite()));
    // 0.1 m apart from −6 to 6: the stations at |s| ≥ 4.9 are gone, 2 × 12 of them.
    assert_eq!(curve.len(), 121 - 24, "{:?}", curve.first());
    assert!(
        answer
            .notes
            .iter()
            .any(|n| n.contains("24 sweep stations") && n.contains("no pitch inertia")),
        "{:?}",
        answer.notes
    );
    // The analytic bounds are unaffected, and the sweep still finds them.
    let [a, b] = answer.sweep.unstable_interval.unwrap();
    assert!(
        (a + 0.4926245).abs() < 1e-6 && (b - 1.3333333).abs() < 1e-6,
        "[{a}, {b}]"
    );
}

/// The scenario's closed loop (`control.gimbal`, docs/campaigns.md) and the danger-zone analysis are
/// the same law: the worked lander written as a scenario with the analysis's gains, started
/// with 1 cm of slosh, grows inside the zone and decays outside it at the rate the linearised
/// model's `max_real_part` predicts — the slope of ln(peak |z|) against time, fitted over the
/// run's peaks, within 5 %.
#[test]
fn a_scenario_under_gimbal_control_grows_and_decays_at_the_predicted_rate() {
    let (planar, gains) = worked();
    let fitted_rate = |station: f64| {
        let p = planar.with_station(0, station);
        let mut system = p.system(Analogy::Msd);
        system.control = Some(gimbal_law(gains));
        system.modes[0].displacement = [0.0, 0.01];
        system.duration = 120.0;
        system.output_interval = 0.01;
        let r = eom_core::solve::simulate::simulate(&system, None).unwrap();
        let z: Vec<f64> = r.slosh[0].displacement.iter().map(|d| d[1]).collect();
        let (slope, peaks) = tests::envelope_growth(&r.t, &z, 20.0);
        assert!(peaks > 20, "{peaks} peaks");
        (slope, max_real_part(&p, gains).unwrap())
    };
    for station in [0.5, 2.0] {
        let (fitted, predicted) = fitted_rate(station);
        assert!(
            (fitted - predicted).abs() < 0.05 * predicted.abs(),
            "station {station}: fitted {fitted}, predicted {predicted}"
        );
        // Inside the zone it grows, forward of the centre of percussion it decays.
        assert_eq!(fitted > 0.0, station < 1.0, "station {station}: {fitted}");
    }
}

/// The bundled lander with `control.gimbal` merged in (and whatever else `control` is given).
fn with_gimbal(control: &str) -> String {
    let mut s: serde_json::Value =
        serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).unwrap();
    s["control"] = serde_json::from_str(control).unwrap();
    s.to_string()
}

/// A scenario flown under its own gimbal law is analysed with that law's gains (the analyst's
/// finding: the default 1 rad/s, 0.7 gains were used whatever the scenario flew). The answer
/// with the scenario's kp 2 / kd 3 equals, to the bit, the answer for the same scenario without
/// control given those gains in the document, differs from the default gains' answer, and says
/// where its gains came from; the burn sweep uses them too.
#[test]
fn a_scenario_with_a_gimbal_law_is_analysed_with_its_gains() {
    use eom_core::analysis::danger::GainsSource;
    let flown = danger_zone_json(
        &format!(
            r#"{{"scenario": {}, "time": 0, "burn": {{"points": 3}}}}"#,
            with_gimbal(r#"{"gimbal": {"kp": 2, "kd": 3}}"#)
        ),
        None,
    )
    .unwrap();
    let given = danger_zone_json(
        &format!(
            r#"{{"scenario": {}, "time": 0, "control": {{"kp": 2, "kd": 3}}, "burn": {{"points": 3}}}}"#,
            eom_core::bundled::LANDER_PITCHOVER
        ),
        None,
    )
    .unwrap();
    let default = danger_zone_json(
        &format!(
            r#"{{"scenario": {}, "time": 0}}"#,
            eom_core::bundled::LANDER_PITCHOVER
        ),
        None,
    )
    .unwrap();
    assert_eq!((flown.control.kp, flown.control.kd), (2.0, 3.0));
    assert_eq!(flown.control.source, GainsSource::Scenario);
    assert_eq!(given.control.source, GainsSource::Document);
    assert_eq!(default.control.source, GainsSource::Bandwidth);
    let zeta = |a: &eom_core::analysis::danger::DangerZoneAnswer| -> Vec<Option<f64>> {
        a.modes.iter().map(|m| m.required_damping_ratio).collect()
    };
    assert_eq!(zeta(&flown), zeta(&given));
    assert_eq!(flown.max_real_part, given.max_real_part);
    assert_eq!(flown.sweep.max_real_part, given.sweep.max_real_part);
    assert_eq!(flown.burn, given.burn);
    // The default gains give another required damping for the mode inside the zone.
    let inside = default.modes.iter().position(|m| m.inside).unwrap();
    let (a, b) = (
        zeta(&flown)[inside].unwrap(),
        zeta(&default)[inside].unwrap(),
    );
    assert!((a - b).abs() > 1e-3 * b, "{a} against {b}");
    // The burn's first point is the analysis at t = 0 with the same gains.
    let burn = flown.burn.as_ref().unwrap();
    for (m, z) in burn[0].modes.iter().zip(zeta(&flown)) {
        assert_eq!(m.required_damping_ratio, z);
    }
}

/// Gains in both places are refused at `/control`; what the linear analysis leaves out of the
/// scenario's law (lag, limits, sampling) is named in the notes.
#[test]
fn a_scenario_law_with_a_lag_is_noted_and_gains_in_two_places_refused() {
    let both = format!(
        r#"{{"scenario": {}, "control": {{"kp": 1, "kd": 1}}}}"#,
        with_gimbal(r#"{"gimbal": {"kp": 2, "kd": 3}}"#)
    );
    let err = danger_zone_json(&both, None).unwrap_err().to_string();
    assert!(
        err.contains("/control: the scenario's control.gimbal sets the gains"),
        "{err}"
    );
    let lagged = format!(
        r#"{{"scenario": {}}}"#,
        with_gimbal(
            r#"{"gimbal": {"kp": 2, "kd": 3, "limit": 0.1, "time_constant": 0.05}, "sample_rate": 50}"#
        )
    );
    let answer = danger_zone_json(&lagged, None).unwrap();
    let note = answer
        .notes
        .iter()
        .find(|n| n.contains("scenario's gimbal gains"))
        .unwrap_or_else(|| panic!("{:?}", answer.notes));
    for part in ["actuator lag (0.05 s)", "angle limit (0.1 rad)", "50 Hz"] {
        assert!(note.contains(part), "{note}");
    }
}

/// The zones are named by the scenario's mode labels: its `slosh` entries as `slosh j`, a tank's
/// modes by the tank; planar parameters as `mode j`.
#[test]
fn each_zone_carries_its_modes_label() {
    let tanks = danger_zone_json(
        &format!(r#"{{"scenario": {}}}"#, eom_core::bundled::LANDER_TANKS),
        None,
    )
    .unwrap();
    let labels: Vec<&str> = tanks.modes.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "fuel-left mode 1",
            "fuel-right mode 1",
            "oxidiser mode 1",
            "oxidiser mode 2"
        ]
    );
    let fixed = danger_zone_json(
        &format!(r#"{{"scenario": {}}}"#, eom_core::bundled::LANDER_PITCHOVER),
        None,
    )
    .unwrap();
    assert_eq!(fixed.modes[1].label, "slosh 1");
    assert_eq!(
        danger_zone_json(WORKED, None).unwrap().modes[0].label,
        "mode 0"
    );
}
