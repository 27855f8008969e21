//! The frequency-domain stability analysis (`eom_core::analysis::stability`) against what does
//! not share its code: the planar worked lander of the literature's §2.3 derived by hand (its
//! closed-loop characteristic polynomial and its plant `P(s) = θ/δ`), the danger zone's planar
//! sweep, central finite differences of the same right-hand side, and a nonlinear run started a
//! small perturbation away from the operating point.

use eom_core::analysis::stability::linearize::{OperatingPoint, linearize};
use eom_core::analysis::stability::{StabilityAnswer, StabilityDocument, run};
use nalgebra::Complex;
use serde_json::{Value, json};

type C64 = Complex<f64>;

/// The worked lander: m_T = 15 000 kg, I = 40 000 kg·m² about the composite CG (pitch and yaw),
/// l_g = 2 m, a = 1.625 m/s², one MSD of 1503 kg at 1.722827 rad/s at station `l_s`, damping
/// ratio `zeta`, PD for ω_n = 1 rad/s and ζ = 0.7 on the rigid body.
struct Worked {
    m_t: f64,
    m_s: f64,
    inertia: f64,
    l_g: f64,
    a: f64,
    omega: f64,
    kp: f64,
    kd: f64,
}

const WORKED: Worked = Worked {
    m_t: 15000.0,
    m_s: 1503.0,
    inertia: 40000.0,
    l_g: 2.0,
    a: 1.625,
    omega: 1.722827,
    kp: 0.0,
    kd: 0.0,
};

fn worked() -> Worked {
    let w = WORKED;
    let thrust = w.m_t * w.a;
    Worked {
        kp: w.inertia / (thrust * w.l_g),
        kd: 2.0 * 0.7 * w.inertia / (thrust * w.l_g),
        ..w
    }
}

impl Worked {
    fn stiffness(&self) -> f64 {
        self.m_s * self.omega * self.omega
    }

    fn damping(&self, zeta: f64) -> f64 {
        2.0 * self.m_s * self.omega * zeta
    }

    /// The scenario: the rigid part placed so that the composite CG is at the origin, its
    /// inertia so that the composite's is `inertia` about it.
    fn scenario(&self, l_s: f64, zeta: f64) -> Value {
        let m_r = self.m_t - self.m_s;
        let x_r = -self.m_s * l_s / m_r;
        let i_r = self.inertia - self.m_s * l_s * l_s * self.m_t / m_r;
        json!({
            "gravity": [0, 0, 0],
            "vehicle": {"mass": m_r, "cg": [x_r, 0, 0],
                        "inertia": [[30000, 0, 0], [0, i_r, 0], [0, 0, i_r]]},
            "thrust": {"magnitude": self.m_t * self.a, "point": [-self.l_g, 0, 0]},
            "slosh": [{"type": "msd", "mass": self.m_s, "stiffness": self.stiffness(),
                       "damping": self.damping(zeta), "position": [l_s, 0, 0]}],
            "control": {"gimbal": {"kp": self.kp, "kd": self.kd}},
            "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0],
                        "rates": [0, 0, 0]},
            "duration": 10, "output_interval": 0.1
        })
    }

    /// The hand-derived linear equations of §2.3 in `(Y, θ, η)` at `s`, with `δ` on the right:
    /// `M(s) (Y, θ, η) = r δ`.
    fn equations(&self, s: C64, l_s: f64, zeta: f64) -> ([[C64; 3]; 3], [C64; 3]) {
        let (m_t, m_s, a) = (self.m_t, self.m_s, self.a);
        let (k, c) = (self.stiffness(), self.damping(zeta));
        let s2 = s * s;
        let couple = s2 * (m_s * l_s) - m_s * a;
        (
            [
                [s2 * m_t, C64::new(-m_t * a, 0.0), s2 * m_s],
                [C64::new(0.0, 0.0), s2 * self.inertia, couple],
                [s2 * m_s, couple, s2 * m_s + s * c + k],
            ],
            [
                C64::new(-m_t * a, 0.0),
                C64::new(m_t * a * self.l_g, 0.0),
                C64::new(0.0, 0.0),
            ],
        )
    }

    /// `P(s) = θ/δ` by Cramer's rule on the hand equations.
    fn plant(&self, s: C64, l_s: f64, zeta: f64) -> C64 {
        let (m, r) = self.equations(s, l_s, zeta);
        let mut m_theta = m;
        for i in 0..3 {
            m_theta[i][1] = r[i];
        }
        det3(&m_theta) / det3(&m)
    }

    /// The closed loop's characteristic function: `det(M(s) + r K(s) e_θᵀ)` with
    /// `δ = −(k_p + k_d s) θ` moved to the left, divided by the drift's `s²`.
    fn characteristic(&self, s: C64, l_s: f64, zeta: f64) -> C64 {
        let (mut m, r) = self.equations(s, l_s, zeta);
        let k = s * self.kd + self.kp;
        for i in 0..3 {
            m[i][1] += r[i] * k;
        }
        det3(&m) / (s * s)
    }
}

fn det3(m: &[[C64; 3]; 3]) -> C64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

fn answer_of(doc: Value) -> StabilityAnswer {
    let doc: StabilityDocument = serde_json::from_value(doc).unwrap();
    run(&doc, None).unwrap()
}

/// The closed loop's eigenvalues are the roots of the hand-derived characteristic quartic,
/// twice (pitch and yaw), each to 1e-9 of its size; and `L(jω)` is `K(jω) P(jω)` of the hand
/// equations to 1e-9 over the grid, inside the zone and outside, damped and not.
#[test]
fn the_worked_lander_is_its_hand_derivation() {
    let w = worked();
    for (l_s, zeta) in [(0.5, 0.0), (0.5, 0.005), (-0.6, 0.01), (1.5, 0.0)] {
        let answer = answer_of(json!({"scenario": w.scenario(l_s, zeta)}));
        assert_eq!(answer.eigenvalues.len(), 8, "{:?}", answer.eigenvalues);
        for e in &answer.eigenvalues {
            let s = C64::new(e.re, e.im);
            // The quartic's value at a root, against its size there: |p4| |s|⁴ + … bounded by
            // the product of the magnitudes of its terms, taken as |f(|s|)| on the real axis.
            let scale = w
                .characteristic(C64::new(s.norm() + 1.0, 0.0), l_s, zeta)
                .norm();
            let residual = w.characteristic(s, l_s, zeta).norm() / scale;
            assert!(
                residual < 1e-9,
                "l_s {l_s}, ζ {zeta}: root {s}: {residual:e}"
            );
        }
        for (i, &f) in answer.response.frequency.iter().enumerate().step_by(7) {
            let s = C64::new(0.0, f);
            let hand = (s * w.kd + w.kp) * w.plant(s, l_s, zeta);
            let ours = C64::from_polar(
                10f64.powf(answer.response.magnitude_db[i] / 20.0),
                answer.response.phase_deg[i].to_radians(),
            );
            assert!(
                (ours - hand).norm() < 1e-9 * hand.norm(),
                "l_s {l_s}, ζ {zeta}, ω {f}: {ours} against {hand}"
            );
        }
    }
}

/// Inside the k3-extended zone (−0.4926, 1.3333) m the undamped slosh mode's closed-loop pole is
/// unstable, and classed so; outside it is not. The largest real part is the danger zone's
/// planar sweep's at the same station to 1e-9.
#[test]
fn the_slosh_pole_is_unstable_inside_the_zone_and_the_danger_zone_agrees() {
    let w = worked();
    for (l_s, inside) in [
        (-0.5026, false),
        (-0.4826, true),
        (0.0, true),
        (0.5, true),
        (1.3233, true),
        (1.3433, false),
    ] {
        let answer = answer_of(json!({"scenario": w.scenario(l_s, 0.0)}));
        let growth = answer
            .eigenvalues
            .iter()
            .map(|e| e.re)
            .fold(f64::NEG_INFINITY, f64::max);
        let peak = &answer.slosh_peaks[0];
        assert_eq!(
            peak.class == eom_core::analysis::stability::PeakClass::Unstable,
            inside,
            "l_s {l_s}: {peak:?}, growth {growth:e}"
        );
        assert_eq!(growth > 0.0, inside, "l_s {l_s}: {growth:e}");
        let danger: eom_core::analysis::danger::DangerZoneDocument =
            serde_json::from_value(json!({
                "vehicle": {"mass": w.m_t, "inertia": w.inertia, "gimbal_distance": w.l_g,
                            "axial_acceleration": w.a},
                "modes": [{"mass": w.m_s, "frequency": w.omega, "station": l_s}],
                "control": {"kp": w.kp, "kd": w.kd}
            }))
            .unwrap();
        let (planar, gains, _) = danger.validate().unwrap();
        let sweep = eom_core::analysis::danger::max_real_part(&planar, gains).unwrap();
        assert!(
            (growth - sweep).abs() < 1e-9,
            "l_s {l_s}: {growth:e} against {sweep:e}"
        );
    }
}

/// A nonlinear run of the worked lander at 0.5 m, its slosh mass displaced 0.1 mm, grows at the
/// largest real part of the linear closed loop (+2.2e-2 1/s) to 2 %: the envelope's peaks from
/// 40 s to 160 s, fitted in the log.
#[test]
fn a_nonlinear_run_grows_at_the_linear_rate() {
    let w = worked();
    let mut scenario = w.scenario(0.5, 0.0);
    let answer = answer_of(json!({"scenario": scenario.clone()}));
    let growth = answer.eigenvalues[0].re;
    scenario["slosh"][0]["initial"] = json!({"displacement": [0.0, 1e-4]});
    scenario["duration"] = json!(160);
    scenario["output_interval"] = json!(0.02);
    let result = eom_core::solve::simulate::simulate_json(&scenario.to_string(), None).unwrap();
    let z: Vec<f64> = result.slosh[0].displacement.iter().map(|d| d[1]).collect();
    let (slope, n) = tests::envelope_growth(&result.t, &z, 40.0);
    assert!(
        (slope - growth).abs() < 0.02 * growth,
        "nonlinear {slope:e} against linear {growth:e} over {n} peaks"
    );
}

/// The dual-number Jacobian against central differences of the same right-hand side (step
/// 1e-6), every column of `A` and `B`, to 1e-6 of each column's size: MSD and pendulum modes
/// off the centreline (coupling pitch, yaw and roll), tank modes, the actuator's lag, both
/// channels.
#[test]
fn the_linearisation_is_the_finite_differences_of_the_model() {
    let mixed: Value =
        serde_json::from_str(&tests::load_reference("pub-three-tanks-mixed").0).unwrap();
    let mut with_control = mixed.clone();
    with_control["control"] = json!({"gimbal": {"kp": 0.8, "kd": 1.1, "time_constant": 0.05},
                                     "sample_rate": 50});
    let cases = [
        (
            "three mixed tanks with a lagging gimbal",
            with_control,
            10.0,
        ),
        (
            "the bundled lander with tanks",
            serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap(),
            12.0,
        ),
    ];
    for (name, scenario, t) in cases {
        let system = eom_core::Scenario::from_json(&scenario.to_string())
            .unwrap()
            .validate()
            .unwrap();
        let op = OperatingPoint::new(&system, t);
        let model = linearize(&op).unwrap();
        let (ns, ni) = (model.a.nrows(), model.b.ncols());
        assert!(ns > 9 + 4, "{name}: {ns} states");
        let h = 1e-6;
        for col in 0..ns + ni {
            let shifted = |sign: f64| {
                let (mut s, mut u) = (vec![0.0; ns], vec![0.0; ni]);
                if col < ns {
                    s[col] = sign * h;
                } else {
                    u[col - ns] = sign * h;
                }
                op.derivative(&s, &u).unwrap()
            };
            let (plus, minus) = (shifted(1.0), shifted(-1.0));
            let exact: Vec<f64> = (0..ns)
                .map(|r| {
                    if col < ns {
                        model.a[(r, col)]
                    } else {
                        model.b[(r, col - ns)]
                    }
                })
                .collect();
            let size = exact.iter().fold(1e-3, |m: f64, v| m.max(v.abs()));
            for r in 0..ns {
                let fd = (plus[r] - minus[r]) / (2.0 * h);
                assert!(
                    (fd - exact[r]).abs() < 1e-6 * size,
                    "{name}: A/B column {col}, row {r}: {fd:e} against {:e}",
                    exact[r]
                );
            }
        }
    }
}

/// Bad documents name their field: a scenario without a gimbal, a time after the end, a grid
/// of one point, an empty frequency range, too many slices.
#[test]
fn bad_documents_name_their_fields() {
    let w = worked();
    let mut no_gimbal = w.scenario(0.5, 0.0);
    no_gimbal.as_object_mut().unwrap().remove("control");
    let cases = [
        (json!({"scenario": no_gimbal}), "/scenario/control/gimbal"),
        (
            json!({"scenario": w.scenario(0.5, 0.0), "time": 11.0}),
            "/time",
        ),
        (
            json!({"scenario": w.scenario(0.5, 0.0), "frequencies": {"from": 0.1, "to": 10, "points": 1}}),
            "/frequencies/points",
        ),
        (
            json!({"scenario": w.scenario(0.5, 0.0), "frequencies": {"from": 10, "to": 10, "points": 100}}),
            "/frequencies/to",
        ),
        (
            json!({"scenario": w.scenario(0.5, 0.0), "times": {"points": 100000}}),
            "/times/points",
        ),
        (
            json!({"scenario": w.scenario(0.5, 0.0), "loop": "roll"}),
            "/loop",
        ),
    ];
    for (doc, pointer) in cases {
        let error = eom_core::analysis::stability::stability_json(&doc.to_string(), None)
            .expect_err(pointer);
        let eom_core::analysis::stability::StabilityError::Invalid(e) = error else {
            panic!("{pointer}: {error}");
        };
        assert!(
            e.errors.iter().any(|f| f.pointer == pointer),
            "{pointer}: {e}"
        );
    }
}

/// The bundled closed-loop lander with its gain and tank load dispersed, `runs` runs, its
/// stability measured at `time`.
fn stability_campaign(runs: usize, time: f64) -> Value {
    let scenario: Value = serde_json::from_str(eom_core::bundled::LANDER_CLOSED_LOOP).unwrap();
    json!({
        "scenario": scenario, "runs": runs, "seed": 11,
        "dispersions": [
            {"pointer": "/control/gimbal/kp", "uniform": {"low": 0.2, "high": 0.4}},
            {"pointer": "/control/gimbal/kd", "uniform": {"low": 0.3, "high": 0.6}},
            {"pointer": "/tanks/2/liquid_mass", "uniform": {"low": 1800.0, "high": 2200.0}}],
        "output": {"stability": {"time": time, "loop": "pitch"}}
    })
}

/// A campaign's stability metrics are each run's own analysis: run `i`'s drawn inputs put into
/// the scenario and analysed alone (`POST /v1/stability` of it) give its smallest gain and
/// phase margins and largest real part to the bit; the draws move them (the runs differ).
#[test]
fn a_campaigns_stability_metrics_are_each_runs_own_analysis() {
    use eom_core::analysis::campaign::CampaignDocument;
    let doc = stability_campaign(6, 12.0);
    let campaign = CampaignDocument::from_json(&doc.to_string()).unwrap();
    campaign.validate().unwrap();
    let answer = campaign.run();
    assert_eq!(answer.failures, 0, "{:?}", answer.failure_reasons);
    let mut seen = Vec::new();
    for run in &answer.runs {
        let mut scenario = doc["scenario"].clone();
        for (pointer, v) in &run.inputs {
            *scenario.pointer_mut(pointer).unwrap() = json!(v);
        }
        let alone = answer_of(json!({"scenario": scenario, "time": 12.0, "loop": "pitch"}));
        let smallest = |v: Vec<f64>| v.into_iter().min_by(|a, b| a.abs().total_cmp(&b.abs()));
        let expected = [
            smallest(alone.margins.gain.iter().map(|g| g.margin_db).collect()),
            smallest(alone.margins.phase.iter().map(|p| p.margin_deg).collect()),
            alone.eigenvalues.iter().map(|e| e.re).reduce(f64::max),
        ];
        for (name, want) in eom_core::analysis::campaign::stability::METRICS
            .iter()
            .zip(expected)
        {
            assert_eq!(
                run.metrics.get(*name).copied(),
                want,
                "run {} {name}",
                run.index
            );
        }
        seen.push(run.metrics["stability/phase_margin_deg"]);
        assert!(
            run.metrics.contains_key("peak_rate"),
            "the simulation's metrics stay"
        );
    }
    seen.sort_by(f64::total_cmp);
    seen.dedup();
    assert_eq!(
        seen.len(),
        answer.runs.len(),
        "the draws move the margins: {seen:?}"
    );
    let stats = &answer.statistics["stability/gain_margin_db"];
    assert_eq!(stats.count, 6);
}

/// A campaign's stability section is checked before any run, naming its field: a time after the
/// scenario's end, an empty grid, a scenario with no gimbal.
#[test]
fn bad_campaign_stability_sections_name_their_fields() {
    use eom_core::analysis::campaign::CampaignDocument;
    let late = stability_campaign(2, 1e4);
    let mut grid = stability_campaign(2, 1.0);
    grid["output"]["stability"]["frequencies"] = json!({"from": 5, "to": 1, "points": 50});
    let mut no_gimbal = stability_campaign(2, 1.0);
    no_gimbal["scenario"]["control"]
        .as_object_mut()
        .unwrap()
        .remove("gimbal");
    no_gimbal["dispersions"] =
        json!([{"pointer": "/tanks/2/liquid_mass", "uniform": {"low": 1800.0, "high": 2200.0}}]);
    for (doc, pointer) in [
        (late, "/output/stability/time"),
        (grid, "/output/stability/frequencies/to"),
        (no_gimbal, "/output/stability"),
    ] {
        let e = CampaignDocument::from_json(&doc.to_string())
            .and_then(|c| c.validate())
            .expect_err(pointer);
        assert!(
            e.errors.iter().any(|f| f.pointer == pointer),
            "{pointer}: {e}"
        );
    }
}
