//! Attitude control through the gimbal (docs/campaigns.md), beyond the closed-loop reference: the
//! rigid vehicle's second-order response to its gains, the sampled controller, the actuator's
//! limits and lag, reaction control's limit cycle, and bad sections.

use eom_core::document::scenario::Scenario;
use eom_core::solve::simulate::simulate;
use serde_json::{Value, json};

/// A rigid lander (no slosh) thrusting 20 kN from 2 m behind its centre of mass, commanded
/// 1 mrad of pitch away from its initial attitude.
fn rigid(kp: f64, kd: f64) -> Value {
    let (s, c) = (0.5e-3_f64.sin(), 0.5e-3_f64.cos());
    let q0 = [
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        -std::f64::consts::FRAC_1_SQRT_2,
        0.0,
    ];
    // q_cmd = q0 ⊗ (cos ½θ, 0, sin ½θ, 0): 1 mrad about y_b.
    let q_cmd = [
        q0[0] * c - q0[2] * s,
        q0[3] * s,
        q0[0] * s + q0[2] * c,
        -q0[1] * s,
    ];
    json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 10000, "cg": [0, 0, 0], "inertia": [[20000, 0, 0], [0, 25000, 0], [0, 0, 25000]]},
        "thrust": {"point": [-2, 0, 0], "magnitude": 20000},
        "control": {"command": {"attitude": q_cmd}, "gimbal": {"kp": kp, "kd": kd}},
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": q0, "rates": [0, 0, 0]},
        "duration": 12, "output_interval": 0.05
    })
}

/// Under the PD law a rigid vehicle's pitch error obeys `I θ̈ + l F k_d θ̇ + l F k_p θ = 0`: a
/// second-order response with `ω_n² = l F k_p / I` and `2 ζ ω_n = l F k_d / I`. Gains for
/// ω_n = 1 rad/s, ζ = 0.5; the simulated error follows the closed form to 1e-3 of the step.
#[test]
fn a_rigid_vehicle_follows_the_second_order_response_of_its_gains() {
    let (l, f, i) = (2.0, 20000.0, 25000.0);
    let (wn, zeta) = (1.0_f64, 0.5_f64);
    let kp = wn * wn * i / (l * f);
    let kd = 2.0 * zeta * wn * i / (l * f);
    let system = Scenario::from_json(&rigid(kp, kd).to_string())
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&system, None).unwrap();
    assert_eq!(r.attitude_error.len(), r.t.len());
    assert_eq!(r.gimbal.len(), r.t.len());
    let theta0 = r.attitude_error[0][1];
    assert!(
        (theta0 + 1e-3).abs() < 1e-9,
        "starts 1 mrad behind: {theta0}"
    );
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let mut worst: f64 = 0.0;
    for (t, e) in r.t.iter().zip(&r.attitude_error) {
        let expected =
            theta0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
        worst = worst.max((e[1] - expected).abs());
    }
    assert!(
        worst < 1e-3 * 1e-3,
        "off the second-order response by {worst:e} rad"
    );
    // The gimbal angle is the law's, δ_p = −(k_p θ_y + k_d ω_y), at every sample.
    for ((g, e), w) in r.gimbal.iter().zip(&r.attitude_error).zip(&r.rates) {
        assert!((g[0] + kp * e[1] + kd * w[1]).abs() < 1e-15, "{g:?}");
    }
}

/// The pitch error's largest difference from the continuous law's over the run (rad).
fn sampled_error(rate: f64, kp: f64, kd: f64) -> f64 {
    let run = |control: Value| {
        let mut doc = rigid(kp, kd);
        doc["control"]["gimbal"] = control["gimbal"].clone();
        doc["control"]["sample_rate"] = control["sample_rate"].clone();
        let system = Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap();
        simulate(&system, None).unwrap()
    };
    let continuous = run(json!({"gimbal": {"kp": kp, "kd": kd}, "sample_rate": 0}));
    let sampled = run(json!({"gimbal": {"kp": kp, "kd": kd}, "sample_rate": rate}));
    continuous
        .attitude_error
        .iter()
        .zip(&sampled.attitude_error)
        .map(|(a, b)| (a[1] - b[1]).abs())
        .fold(0.0, f64::max)
}

/// A sampled controller holds its command for one period `T`: on average a delay of `T/2`, so
/// the response departs from the continuous law's in proportion to `T` (first order), and the
/// integrator's stops at the samples keep that the only difference.
#[test]
fn a_sampled_controller_departs_from_the_continuous_law_at_first_order_in_its_period() {
    let (l, f, i) = (2.0, 20000.0, 25000.0);
    let (kp, kd) = (i / (l * f), i / (l * f));
    let e50 = sampled_error(50.0, kp, kd);
    let e100 = sampled_error(100.0, kp, kd);
    let e200 = sampled_error(200.0, kp, kd);
    eprintln!("sampled vs continuous: 50 Hz {e50:.3e}, 100 Hz {e100:.3e}, 200 Hz {e200:.3e}");
    for (coarse, fine) in [(e50, e100), (e100, e200)] {
        let ratio = coarse / fine;
        assert!((1.8..2.2).contains(&ratio), "halving T divides by {ratio}");
    }
    // At 50 Hz the 1 mrad step response is within 2 % of the step of the continuous one.
    assert!(e50 < 2e-2 * 1e-3, "{e50:e}");
}

/// The gimbal actuator against an independent integration of `δ̇ = sat_r((c − δ)/τ)`: RK4 at
/// 1 µs from the same start, for a pure lag, a rate-limited lag (ramp, knee, then exponential),
/// a pure rate limit and a plain hold, in both directions.
#[test]
fn the_actuator_closed_form_matches_an_integration_of_its_equation() {
    use eom_core::model::control::sampled::actuator;
    let integrate = |start: f64, c: f64, t: f64, tau: Option<f64>, r: Option<f64>| {
        let rate = |d: f64| {
            let v = match tau {
                Some(tau) => (c - d) / tau,
                None => return f64::NAN,
            };
            r.map_or(v, |r| v.clamp(-r, r))
        };
        let h = 1e-6;
        let mut d = start;
        for _ in 0..(t / h).round() as usize {
            let k1 = rate(d);
            let k2 = rate(d + 0.5 * h * k1);
            let k3 = rate(d + 0.5 * h * k2);
            let k4 = rate(d + h * k3);
            d += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        d
    };
    for (start, c) in [(0.0, 0.1), (0.05, -0.08)] {
        for (tau, r) in [(0.05, None), (0.05, Some(0.3)), (0.05, Some(10.0))] {
            for t in [0.004, 0.02, 0.1, 0.3] {
                let exact = integrate(start, c, t, Some(tau), r);
                let closed = actuator(start, c, t, Some(tau), r);
                assert!(
                    (exact - closed).abs() < 1e-9,
                    "τ {tau}, r {r:?}, t {t}: {closed} against {exact}"
                );
            }
        }
        // A pure rate limit ramps at r to the command and holds it; no actuator holds at once.
        let gap: f64 = c - start;
        assert!(
            (actuator(start, c, 0.1, None, Some(0.3)) - (start + 0.03 * gap.signum())).abs()
                < 1e-15
        );
        assert_eq!(actuator(start, c, 1.0, None, Some(0.3)), c);
        assert_eq!(actuator(start, c, 0.0, None, None), c);
    }
}

/// Where the rate limit lets go of the lag, the angle's acceleration jumps from 0 (the ramp) to
/// `∓r/τ` (the exponential's start): the kink a sampled hold reports to the integrator, per
/// angle, the earlier first, and nothing once both are past or beyond the hold.
#[test]
fn the_hold_reports_where_the_rate_limit_lets_go() {
    use eom_core::model::control::sampled::{Held, actuator};
    let control = sampled_lander(50.0, None).control.unwrap();
    let (tau, r) = (0.05, 0.3);
    let held = Held {
        t: 1.0,
        start: [0.0, 0.05],
        command: [0.1, -0.08],
        torque: [0.0; 3],
    };
    // The ramp lasts until the gap is down to r τ: (0.1 − 0.015)/0.3 and (0.13 − 0.015)/0.3.
    let first = held.kink_after(&control, 1.0).unwrap();
    assert!((first - (1.0 + 0.085 / 0.3)).abs() < 1e-15, "{first}");
    let second = held.kink_after(&control, first).unwrap();
    assert!((second - (1.0 + 0.115 / 0.3)).abs() < 1e-15, "{second}");
    assert_eq!(held.kink_after(&control, second), None);
    // The angle's second difference either side of each kink, from the closed form.
    for (i, kink) in [(0, first), (1, second)] {
        let angle = |t: f64| actuator(held.start[i], held.command[i], t - 1.0, Some(tau), Some(r));
        let e = 1e-4;
        let accel = |t: f64| (angle(t + e) - 2.0 * angle(t) + angle(t - e)) / (e * e);
        let sign = (held.command[i] - held.start[i]).signum();
        assert!(accel(kink - 2.0 * e).abs() < 1e-6, "ramp before the kink");
        let after = accel(kink + 2.0 * e);
        assert!(
            (after + sign * r / tau).abs() < 0.01 * r / tau,
            "{after} after"
        );
    }
    // A pure lag has no kink.
    let mut lag = control.clone();
    lag.gimbal.as_mut().unwrap().rate_limit = None;
    assert_eq!(held.kink_after(&lag, 1.0), None);
}

/// A rigid vehicle commanded 0.1 rad away: the law asks for more than the limits allow; the
/// angle stays within its limit and reaches it, and its rate within its rate limit and reaches
/// it.
#[test]
fn the_gimbal_stays_within_its_angle_and_rate_limits_and_reaches_them() {
    let (limit, rate_limit) = (0.02, 0.05);
    let mut doc = rigid(0.625, 0.625);
    // 0.1 rad about y_b from the initial attitude.
    let q0 = doc["initial"]["attitude"].clone();
    let q0: Vec<f64> = serde_json::from_value(q0).unwrap();
    let (s, c) = (0.05_f64.sin(), 0.05_f64.cos());
    let q_cmd = [
        q0[0] * c - q0[2] * s,
        q0[3] * s,
        q0[0] * s + q0[2] * c,
        -q0[1] * s,
    ];
    doc["control"] = json!({
        "command": {"attitude": q_cmd},
        "gimbal": {"kp": 0.625, "kd": 0.625, "limit": limit, "rate_limit": rate_limit, "time_constant": 0.05},
        "sample_rate": 50
    });
    doc["output_interval"] = json!(0.01);
    let system = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&system, None).unwrap();
    let peak = r.gimbal.iter().map(|g| g[0].abs()).fold(0.0, f64::max);
    assert!(peak <= limit + 1e-15, "the angle exceeds its limit: {peak}");
    assert!(
        peak > limit * (1.0 - 1e-6),
        "the limit is never reached: {peak}"
    );
    let peak_rate = r
        .gimbal
        .windows(2)
        .zip(r.t.windows(2))
        .map(|(g, t)| (g[1][0] - g[0][0]).abs() / (t[1] - t[0]))
        .fold(0.0, f64::max);
    assert!(peak_rate <= rate_limit * (1.0 + 1e-9), "{peak_rate}");
    assert!(
        peak_rate > rate_limit * 0.999,
        "the rate limit never acts: {peak_rate}"
    );
    // The saturated vehicle still settles on the command.
    let last = r.attitude_error.last().unwrap();
    assert!(last[1].abs() < 1e-3, "{last:?}");
}

/// A roll axis under reaction control alone: started inside the deadband at the minimum-impulse
/// rate `ω₀ = T τ_on / (2 I)`, each firing of one minimum on-time reverses the rate, and the
/// vehicle rocks between the switching lines `θ_s = ±deadband·(1 − ω₀/rate_deadband)`: the
/// phase-plane estimate gives amplitude `θ_s` and period `4 θ_s / ω₀`. The simulation matches
/// both within 2 % (the sampling delays a firing by at most one period), and its totals count
/// one minimum pulse per half period.
#[test]
fn a_reaction_controlled_axis_holds_the_limit_cycle_of_its_phase_plane() {
    let (inertia, torque, deadband, rate_deadband, on) = (4000.0, 400.0, 0.005, 0.002, 0.02);
    let omega0 = torque * on / (2.0 * inertia);
    let doc = json!({
        "gravity": [0, 0, 0],
        "vehicle": {"mass": 10000, "cg": [0, 0, 0], "inertia": [[inertia, 0, 0], [0, 25000, 0], [0, 0, 25000]]},
        "thrust": {"point": [-2, 0, 0], "magnitude": 0},
        "control": {"rcs": {"axes": ["roll"], "torque": torque, "deadband": deadband,
                            "rate_deadband": rate_deadband, "min_on_time": on},
                    "sample_rate": 50},
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [omega0, 0, 0]},
        "duration": 60, "output_interval": 0.01
    });
    let system = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&system, None).unwrap();
    let switching = deadband * (1.0 - omega0 / rate_deadband);
    let period = 4.0 * switching / omega0;
    let roll: Vec<f64> = r.attitude_error.iter().map(|e| e[0]).collect();
    let amplitude = roll.iter().map(|v| v.abs()).fold(0.0, f64::max);
    // Upward zero crossings, linearly interpolated.
    let ups: Vec<f64> = (1..roll.len())
        .filter(|&k| roll[k - 1] < 0.0 && roll[k] >= 0.0)
        .map(|k| r.t[k - 1] + (r.t[k] - r.t[k - 1]) * roll[k - 1] / (roll[k - 1] - roll[k]))
        .collect();
    assert!(ups.len() >= 4, "{ups:?}");
    let measured = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
    eprintln!(
        "limit cycle: amplitude {amplitude:.4e} (estimate {switching:.4e}), period {measured:.4} s (estimate {period:.4} s)"
    );
    assert!(
        (amplitude / switching - 1.0).abs() < 0.02,
        "amplitude {amplitude}"
    );
    assert!((measured / period - 1.0).abs() < 0.02, "period {measured}");
    let totals = r.summary.as_ref().unwrap().rcs.clone().expect("RCS totals");
    let expected = (60.0 / (period / 2.0)).floor() as u64;
    assert!(
        totals.firings[0].abs_diff(expected) <= 1,
        "{} firings, {expected} expected",
        totals.firings[0]
    );
    assert!((totals.on_time[0] - totals.firings[0] as f64 * on).abs() < 1e-9);
    assert!((totals.impulse[0] - torque * totals.on_time[0]).abs() < 1e-9);
    assert_eq!(totals.firings[1..], [0, 0]);
}

/// Bad control sections: each refused at its field.
#[test]
fn bad_control_is_refused_at_its_field() {
    let rcs = json!({"axes": ["roll"], "torque": 400, "deadband": 0.005});
    let cases = [
        (
            "/control/gimbal/limit",
            json!({"gimbal": {"kp": 1, "kd": 1, "limit": 0}}),
        ),
        // Past a right angle (3.2 rad was accepted).
        (
            "/control/gimbal/limit",
            json!({"gimbal": {"kp": 1, "kd": 1, "limit": 3.2}}),
        ),
        (
            "/control/gimbal/time_constant",
            json!({"gimbal": {"kp": 1, "kd": 1, "time_constant": 0.05}}),
        ),
        (
            "/control/gimbal/rate_limit",
            json!({"gimbal": {"kp": 1, "kd": 1, "rate_limit": 0.3}}),
        ),
        ("/control/rcs", json!({ "rcs": rcs })),
        (
            "/control/rcs/axes",
            json!({"rcs": {"axes": [], "torque": 400, "deadband": 0.005}, "sample_rate": 50}),
        ),
        (
            "/control/rcs/axes/1",
            json!({"rcs": {"axes": ["roll", "roll"], "torque": 400, "deadband": 0.005}, "sample_rate": 50}),
        ),
        (
            "/control/rcs/torque",
            json!({"rcs": {"axes": ["yaw"], "torque": -1, "deadband": 0.005}, "sample_rate": 50}),
        ),
        (
            "/control/rcs/min_on_time",
            json!({"rcs": {"axes": ["yaw"], "torque": 1, "deadband": 0.005, "min_on_time": -0.1}, "sample_rate": 50}),
        ),
        (
            "/control/sample_rate",
            json!({"gimbal": {"kp": 1, "kd": 1}, "sample_rate": -50}),
        ),
        // 12 s at 100 kHz: more samples than a run may stop at.
        (
            "/control/sample_rate",
            json!({"gimbal": {"kp": 1, "kd": 1}, "sample_rate": 100000}),
        ),
        ("/control/gimbal/kp", json!({"gimbal": {"kp": -1, "kd": 1}})),
        (
            "/control/command/attitude/0",
            json!({"command": {"attitude": [2, 0, 0, 0]}}),
        ),
    ];
    for (pointer, control) in cases {
        let mut doc = rigid(1.0, 1.0);
        doc["control"] = control;
        let err = Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(
            err.errors.iter().any(|e| e.pointer == pointer),
            "{pointer}: {err}"
        );
    }
    // An axis that is not one: a parse error naming it.
    let mut doc = rigid(1.0, 1.0);
    doc["control"] =
        json!({"rcs": {"axes": ["spin"], "torque": 1, "deadband": 0.1}, "sample_rate": 10});
    let err = Scenario::from_json(&doc.to_string()).unwrap_err();
    assert!(err.to_string().contains("rcs"), "{err}");
    // With a gimbal, the thrust axis is x_b.
    let mut doc = rigid(1.0, 1.0);
    doc["thrust"]["direction"] = json!([1, 0.1, 0]);
    let err = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap_err();
    assert_eq!(err.errors[0].pointer, "/thrust/direction", "{err}");
}

/// The three-tank reference lander under the contract's example controller sampled at `rate`,
/// its `integrator` section as given.
fn sampled_lander(rate: f64, integrator: Option<Value>) -> eom_core::model::system::System {
    let text = include_str!("../../reference/scenarios/pub-three-tanks-mixed.json");
    let mut doc: Value = serde_json::from_str(text).unwrap();
    doc["control"] = json!({
        "gimbal": {"kp": 0.8205, "kd": 1.1487, "limit": 0.12, "rate_limit": 0.3, "time_constant": 0.05},
        "rcs": {"axes": ["roll"], "torque": 400.0, "deadband": 0.005, "rate_deadband": 0.002, "min_on_time": 0.02},
        "sample_rate": rate
    });
    if let Some(i) = integrator {
        doc["integrator"] = i;
    }
    Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap()
}

/// The worst difference of the body rates and of the slosh displacements between two runs, each
/// relative to its peak in `truth`.
fn rate_and_slosh_error(
    run: &eom_core::solve::simulate::SimulationResult,
    truth: &eom_core::solve::simulate::SimulationResult,
) -> (f64, f64) {
    let peak = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0, |m: f64, x| m.max(x.abs()));
    let rate_peak = peak(&mut truth.rates.iter().flatten().copied());
    let rate = peak(
        &mut run
            .rates
            .iter()
            .flatten()
            .zip(truth.rates.iter().flatten())
            .map(|(a, b)| a - b),
    );
    let slosh = |r: &eom_core::solve::simulate::SimulationResult| -> Vec<f64> {
        r.slosh
            .iter()
            .flat_map(|s| s.displacement.iter().flatten().copied())
            .collect()
    };
    let (ours, theirs) = (slosh(run), slosh(truth));
    let slosh_peak = peak(&mut theirs.iter().copied());
    let slosh_error = peak(&mut ours.iter().zip(&theirs).map(|(a, b)| a - b));
    (rate / rate_peak, slosh_error / slosh_peak)
}

/// A controller sampled at 40 Hz or faster caps every step below DOP853's, so a document naming
/// no method runs on Verner's 6(5) pair, and one naming a method gets it. The default meets its
/// tolerance against a run at 1e-13 in eight evaluations a step where DOP853 takes twelve. The
/// actuator's rate limit letting go inside a sample period is a kink the integrator stops at:
/// stepping across it instead, the same run missed by 3e-8 of the peak rate and rejected 58
/// steps.
#[test]
fn a_fast_sampled_controller_runs_on_verners_pair_unless_a_method_is_named() {
    let method = |s: &eom_core::model::system::System| s.settings.method.name();
    assert_eq!(method(&sampled_lander(50.0, None)), "vern6");
    assert_eq!(method(&sampled_lander(40.0, None)), "vern6");
    assert_eq!(method(&sampled_lander(20.0, None)), "dop853");
    let named = sampled_lander(50.0, Some(json!({"method": "dop853"})));
    assert_eq!(method(&named), "dop853");
    let tight = sampled_lander(
        50.0,
        Some(json!({"method": "dop853", "rtol": 1e-13, "atol": 1e-13})),
    );
    let truth = simulate(&tight, None).unwrap();
    let default = simulate(&sampled_lander(50.0, None), None).unwrap();
    let dop853 = simulate(&named, None).unwrap();
    let (rates, slosh) = rate_and_slosh_error(&default, &truth);
    eprintln!("against 1e-13: rates {rates:.2e}, slosh {slosh:.2e} of their peaks");
    assert!(
        rates < 1e-10 && slosh < 1e-10,
        "rates {rates:e}, slosh {slosh:e}"
    );
    let (ours, theirs) = (
        default.summary.as_ref().unwrap(),
        dop853.summary.as_ref().unwrap(),
    );
    assert_eq!(ours.method, eom_core::Method::Vern6);
    assert!(
        (ours.evaluations as f64) < 0.7 * theirs.evaluations as f64,
        "vern6 {} evaluations in {} steps, dop853 {} in {}",
        ours.evaluations,
        ours.steps,
        theirs.evaluations,
        theirs.steps
    );
}
