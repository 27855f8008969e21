//! Attitude control through the gimbal (CAMPAIGNS.md), beyond the closed-loop reference: the
//! rigid vehicle's second-order response to its gains, what the result carries, and what is
//! refused until it is built.

use eom_core::scenario::Scenario;
use eom_core::simulate::simulate;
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

/// What the contract has and the code does not yet: refused at the field, never run without.
#[test]
fn what_is_not_built_yet_is_refused_at_its_field() {
    let cases = [
        (
            "/control/gimbal/limit",
            json!({"gimbal": {"kp": 1, "kd": 1, "limit": 0.1}}),
        ),
        (
            "/control/gimbal/time_constant",
            json!({"gimbal": {"kp": 1, "kd": 1, "time_constant": 0.05}}),
        ),
        (
            "/control/rcs",
            json!({"rcs": {"axes": ["roll"], "torque": 400}}),
        ),
        (
            "/control/sample_rate",
            json!({"gimbal": {"kp": 1, "kd": 1}, "sample_rate": 50}),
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
    // With a gimbal, the thrust axis is x_b.
    let mut doc = rigid(1.0, 1.0);
    doc["thrust"]["direction"] = json!([1, 0.1, 0]);
    let err = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap_err();
    assert_eq!(err.errors[0].pointer, "/thrust/direction", "{err}");
}
