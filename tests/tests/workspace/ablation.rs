//! What a switched-off term means, tested two independent ways.
//!
//! 1. **Origin-free.** The same physical lander described with the body origin O at three places
//!    (every body-frame point shifted, the initial position and velocity of O moved with it) gives
//!    the same motion, and every reduced model — each single-term ablation, each named variant,
//!    the integrated formulation — the same score and the same differences from the full model.
//!    A reduced model whose rotating-frame terms were measured from O would fail this at the
//!    percent level (the issue that asked for it measured 12.3 against 0.99).
//! 2. **The slides' meaning.** With the vehicle's centre of mass at O, `launch-vehicle` and each
//!    of `no euler`, `no centrifugal` and `no coriolis` match an independent reduced model written
//!    here by hand: the term dropped from the slosh equations only, the vehicle's Newton–Euler
//!    equations (about its centre of mass) whole, the pendulum on its lateral offsets, solved as
//!    one dense system and integrated with a plain RK4 at 0.25 ms.

use eom_core::analysis::compare::{
    CompareAnswer, CompareDocument, CompareVariant, ablation, compare,
};
use eom_core::document::scenario::{ModelOptions, Scenario};
use eom_core::solve::simulate::{SimulationResult, SloshTrack, simulate};
use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};
use serde_json::{Value, json};
use tests::{compare as metric, worst};

/// A 15 t lander with three off-axis tanks (two MSD, one pendulum), O at the gimbal, slewing in
/// pitch and yaw under a throttle step; `cg` is the dry vehicle's centre of mass.
fn lander(cg: [f64; 3]) -> Value {
    json!({
        "name": "origin-test",
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 12000, "cg": cg,
                    "inertia": [[18000, 150, -90], [150, 24000, 70], [-90, 70, 23000]]},
        "thrust": {"point": [0, 0, 0], "direction": [1, 0.004, -0.003],
                   "magnitude": {"t": [0, 4, 4.5, 12], "value": [24000, 24000, 36000, 36000]}},
        "torque": {"t": [0, 1, 1.2, 3, 3.2, 6, 6.2, 8, 8.2],
                   "value": [[0, 0, 0], [0, 0, 0], [0, 5000, 0], [0, 5000, 0], [0, -5000, 3000],
                             [0, -5000, 3000], [800, 0, -3000], [800, 0, -3000], [0, 0, 0]]},
        "slosh": [
            {"type": "msd", "mass": 900, "position": [2.6, 1.1, 0.2], "stiffness": 3600, "damping": 20,
             "initial": {"displacement": [0.04, -0.02], "velocity": [0, 0]}},
            {"type": "msd", "mass": 800, "position": [2.4, -1.0, 0.5], "stiffness": 2900, "damping": 15,
             "initial": {"displacement": [0.0, 0.03], "velocity": [0.01, 0]}},
            {"type": "pendulum", "mass": 700, "hinge": [3.4, 0.1, -1.1], "length": 0.6, "damping": 3,
             "initial": {"displacement": [0.05, 0.02], "velocity": [0, 0.02]}}
        ],
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, -30],
                    "attitude": [std::f64::consts::FRAC_1_SQRT_2, 0, -std::f64::consts::FRAC_1_SQRT_2, 0], "rates": [0.02, -0.01, 0.03]},
        "duration": 12, "output_interval": 0.02,
        "integrator": {"method": "dop853", "rtol": 1e-12, "atol": 1e-12}
    })
}

fn add(a: &Value, s: &Vector3<f64>, sign: f64) -> Value {
    let v: Vec<f64> = (0..3)
        .map(|i| a[i].as_f64().unwrap() + sign * s[i])
        .collect();
    json!(v)
}

/// The same lander with O moved by `s` (B): every body-frame point is `p − s`, and O's initial
/// position and velocity those of the new point.
fn shifted(doc: &Value, s: Vector3<f64>) -> Value {
    let mut d = doc.clone();
    d["vehicle"]["cg"] = add(&doc["vehicle"]["cg"], &s, -1.0);
    d["thrust"]["point"] = add(&doc["thrust"]["point"], &s, -1.0);
    for (i, m) in doc["slosh"].as_array().unwrap().iter().enumerate() {
        let key = if m["type"] == "msd" {
            "position"
        } else {
            "hinge"
        };
        d["slosh"][i][key] = add(&m[key], &s, -1.0);
    }
    let q: Vec<f64> = (0..4)
        .map(|i| doc["initial"]["attitude"][i].as_f64().unwrap())
        .collect();
    let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let w = Vector3::from_iterator((0..3).map(|i| doc["initial"]["rates"][i].as_f64().unwrap()));
    d["initial"]["position"] = add(&doc["initial"]["position"], &(r * s), 1.0);
    d["initial"]["velocity"] = add(&doc["initial"]["velocity"], &(r * w.cross(&s)), 1.0);
    d
}

/// Every single-term ablation, every named variant and the integrated formulation.
fn reduced_models(scenario: &Scenario) -> CompareDocument {
    let mut doc = ablation(scenario);
    for name in ["launch-vehicle", "one-way", "neutral-arms"] {
        doc.variants.push(CompareVariant {
            label: name.into(),
            baseline: false,
            model: Some(ModelOptions {
                variant: Some(name.into()),
                ..ModelOptions::default()
            }),
            analogy: None,
            formulation: None,
        });
    }
    doc.variants.push(CompareVariant {
        label: "integrated".into(),
        baseline: false,
        model: None,
        analogy: None,
        formulation: Some(eom_core::document::scenario::Formulation::Integrated),
    });
    doc
}

/// Every number of a compare answer that must not depend on O, by variant label.
fn invariant_numbers(answer: &CompareAnswer) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for v in &answer.variants {
        let d = &v.differences;
        let mut push = |what: &str, x: f64| out.push((format!("{} {what}", v.label), x));
        push("score", v.score);
        push("rates", d.rates.max_relative);
        push("attitude", d.attitude.max_relative);
        for (j, s) in d.slosh.iter().enumerate() {
            push(
                &format!("slosh {j} displacement"),
                s.displacement.max_relative,
            );
            push(&format!("slosh {j} force"), s.force.max_relative);
            push(&format!("slosh {j} moment about c0"), s.moment.max_relative);
        }
    }
    out
}

#[test]
fn every_reduced_model_is_the_same_wherever_the_body_origin_is() {
    let base = lander([2.5, 0.05, -0.03]);
    let system = Scenario::from_json(&base.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let composite = system.composite().cg;
    let origins = [Vector3::zeros(), composite, Vector3::new(1.3, -0.7, 0.4)];
    let mut answers = Vec::new();
    let mut motions: Vec<SimulationResult> = Vec::new();
    for s in origins {
        let doc = shifted(&base, s);
        let scenario = Scenario::from_json(&doc.to_string()).unwrap();
        motions.push(simulate(&scenario.validate().unwrap(), None).unwrap());
        answers.push(invariant_numbers(
            &compare(&reduced_models(&scenario), None).unwrap(),
        ));
    }
    // The full model's motion: rates, attitude and slosh the same (positions are of another
    // point). The attitude by the angle of q₁* q₂ from its vector part, which resolves 1e-12 rad
    // (the reference metric's acos form stops near 1e-8).
    let angle = |a: &[f64; 4], b: &[f64; 4]| {
        let qa = nalgebra::Quaternion::new(a[0], a[1], a[2], a[3]);
        let qb = nalgebra::Quaternion::new(b[0], b[1], b[2], b[3]);
        let d = qa.conjugate() * qb;
        2.0 * d.imag().norm().atan2(d.w.abs())
    };
    let peak = |xs: &[[f64; 3]]| {
        xs.iter()
            .map(|x| Vector3::from(*x).norm())
            .fold(0.0, f64::max)
    };
    for m in &motions[1..] {
        let r0 = &motions[0];
        let rates = m
            .rates
            .iter()
            .zip(&r0.rates)
            .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b)).norm())
            .fold(0.0, f64::max)
            / peak(&r0.rates);
        let attitude = m
            .attitude
            .iter()
            .zip(&r0.attitude)
            .map(|(a, b)| angle(a, b))
            .fold(0.0, f64::max)
            / r0.attitude
                .iter()
                .map(|q| angle(q, &r0.attitude[0]))
                .fold(0.0, f64::max);
        assert!(
            rates < 1e-9 && attitude < 1e-9,
            "full model moved with O: rates {rates:e}, attitude {attitude:e}"
        );
        for (a, b) in m.slosh.iter().zip(&r0.slosh) {
            let scale = b
                .displacement
                .iter()
                .map(|d| d[0].hypot(d[1]))
                .fold(0.0, f64::max);
            let err = a
                .displacement
                .iter()
                .zip(&b.displacement)
                .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
                .fold(0.0, f64::max);
            assert!(
                err < 1e-9 * scale,
                "slosh moved with O: {err:e} of {scale:e}"
            );
        }
    }
    let labels: Vec<&str> = answers[0].iter().map(|(l, _)| l.as_str()).collect();
    assert!(labels.contains(&"no euler score") && labels.contains(&"integrated score"));
    let mut worst_seen: f64 = 0.0;
    for other in &answers[1..] {
        for ((label, a), (_, b)) in answers[0].iter().zip(other) {
            // Relative, above the rounding noise of a number that is zero in exact arithmetic
            // (the baseline against itself: its attitude angle is ~1e-17).
            let scale = a.abs().max(b.abs());
            if scale > 1e-12 {
                worst_seen = worst_seen.max((a - b).abs() / scale);
            }
            assert!(
                (a - b).abs() <= 1e-9 * scale + 1e-15,
                "{label}: {a:e} with O at the gimbal, {b:e} elsewhere"
            );
        }
    }
    // The reduced models do differ from the full one, by far more than the tolerance above.
    let score = |l: &str| answers[0].iter().find(|(x, _)| x == l).unwrap().1;
    for l in [
        "no euler score",
        "no coriolis score",
        "no centrifugal score",
    ] {
        assert!(score(l) > 1e-2, "{l} {}", score(l));
    }
    eprintln!("worst relative change of a compare number with O: {worst_seen:e}");
}

// ---------------------------------------------------------------------------------------------
// An independent reduced model, written plainly.

/// One mode of the hand-written model.
#[derive(Clone, Copy)]
struct HandMode {
    pendulum: bool,
    m: f64,
    k: f64,
    c: f64,
    /// MSD: r; pendulum: the hinge h.
    anchor: Vector3<f64>,
    length: f64,
}

/// The hand-written system: vehicle with its centre of mass at O, the modes, thrust and torque.
struct Hand {
    m0: f64,
    j0: Matrix3<f64>,
    g: Vector3<f64>,
    point: Vector3<f64>,
    direction: Vector3<f64>,
    thrust: eom_core::document::profile::Profile<f64>,
    torque: eom_core::document::profile::Profile<[f64; 3]>,
    modes: Vec<HandMode>,
    /// Which rotating-frame terms the slosh equations keep: (Euler, centrifugal, Coriolis).
    keep: (f64, f64, f64),
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

impl Hand {
    /// `ẋ` of `[p (3), v (3), q (4), ω (3), (y, z, ẏ, ż) per mode]`.
    fn rhs(&self, t: f64, x: &[f64]) -> Vec<f64> {
        let n = self.modes.len();
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(x[6], x[7], x[8], x[9]));
        let r = q.to_rotation_matrix().into_inner();
        let w = Vector3::new(x[10], x[11], x[12]);
        let g = r.transpose() * self.g;
        let f = self.direction * self.thrust.at(t);
        let tau = Vector3::from(self.torque.at(t));
        // Unknowns u = (a, ω̇, q̈_1, …): a the acceleration of O = the vehicle's CG (B).
        let dim = 6 + 2 * n;
        let mut a = DMatrix::<f64>::zeros(dim, dim);
        let mut b = DVector::<f64>::zeros(dim);
        // Translation: m0 a + Σ m a_j = F + (m0 + Σm) g.
        // Rotation about the CG: J0 ω̇ + ω × J0 ω + Σ m ρ × a_j = r_T × F + τ + Σ m ρ × g.
        for i in 0..3 {
            a[(i, i)] = self.m0;
        }
        let mut lin = f + self.m0 * g;
        let mut ang = self.point.cross(&f) + tau - w.cross(&(self.j0 * w));
        a.view_mut((3, 3), (3, 3)).copy_from(&self.j0);
        for (j, md) in self.modes.iter().enumerate() {
            let o = 13 + 4 * j;
            let (y, z, yd, zd) = (x[o], x[o + 1], x[o + 2], x[o + 3]);
            // ρ, J = ∂ρ/∂q and J̇ q̇, by hand.
            let (rho, jac, rho_dot, jdqd) = if md.pendulum {
                let s = (md.length * md.length - y * y - z * z).sqrt();
                let p = y * yd + z * zd;
                let jac = nalgebra::Matrix3x2::new(y / s, z / s, 1.0, 0.0, 0.0, 1.0);
                let curvature = (yd * yd + zd * zd) / s + p * p / (s * s * s);
                (
                    md.anchor + Vector3::new(-s, y, z),
                    jac,
                    Vector3::new(p / s, yd, zd),
                    Vector3::new(curvature, 0.0, 0.0),
                )
            } else {
                (
                    md.anchor + Vector3::new(0.0, y, z),
                    nalgebra::Matrix3x2::new(0.0, 0.0, 1.0, 0.0, 0.0, 1.0),
                    Vector3::new(0.0, yd, zd),
                    Vector3::zeros(),
                )
            };
            let col = 6 + 2 * j;
            // a_j = a − ρ × ω̇ + ω × (ω × ρ) + 2 ω × ρ̇ + J q̈ + J̇ q̇ (the CG at O: arms from O).
            let known = w.cross(&w.cross(&rho)) + 2.0 * w.cross(&rho_dot) + jdqd;
            // Vehicle rows: the whole acceleration.
            for i in 0..3 {
                a[(i, i)] += md.m;
            }
            let mut v = a.view_mut((0, 3), (3, 3));
            v -= md.m * skew(&rho);
            let mut v = a.view_mut((0, col), (3, 2));
            v += md.m * jac;
            lin += md.m * (g - known);
            let mut v = a.view_mut((3, 0), (3, 3));
            v += md.m * skew(&rho);
            let mut v = a.view_mut((3, 3), (3, 3));
            v -= md.m * skew(&rho) * skew(&rho);
            let mut v = a.view_mut((3, col), (3, 2));
            v += md.m * skew(&rho) * jac;
            ang += md.m * rho.cross(&(g - known));
            // The mode's rows: Jᵀ [m (a_j − g) − F_spring − F_damper] = 0, the dropped terms gone.
            let (ke, kc, kco) = self.keep;
            let known_slosh = kc * w.cross(&w.cross(&rho)) + kco * 2.0 * w.cross(&rho_dot) + jdqd;
            let (spring, damper) = if md.pendulum {
                (
                    Vector3::zeros(),
                    -(md.c / (md.length * md.length)) * rho_dot,
                )
            } else {
                (-md.k * Vector3::new(0.0, y, z), -md.c * rho_dot)
            };
            let jt = jac.transpose();
            a.view_mut((col, 0), (2, 3)).copy_from(&(md.m * jt));
            a.view_mut((col, 3), (2, 3))
                .copy_from(&(-ke * md.m * jt * skew(&rho)));
            a.view_mut((col, col), (2, 2)).copy_from(&(md.m * jt * jac));
            let rhs_q = jt * (md.m * (g - known_slosh) + spring + damper);
            b[col] = rhs_q[0];
            b[col + 1] = rhs_q[1];
        }
        for i in 0..3 {
            b[i] = lin[i];
            b[3 + i] = ang[i];
        }
        let u = a.lu().solve(&b).expect("regular");
        let mut dx = vec![0.0; x.len()];
        let acc_n = r * Vector3::new(u[0], u[1], u[2]);
        dx[..3].copy_from_slice(&x[3..6]);
        dx[3..6].copy_from_slice(acc_n.as_slice());
        let qd = q.quaternion() * nalgebra::Quaternion::new(0.0, w[0], w[1], w[2]);
        dx[6..10].copy_from_slice(&[0.5 * qd.w, 0.5 * qd.i, 0.5 * qd.j, 0.5 * qd.k]);
        dx[10..13].copy_from_slice(&[u[3], u[4], u[5]]);
        for j in 0..n {
            let o = 13 + 4 * j;
            dx[o] = x[o + 2];
            dx[o + 1] = x[o + 3];
            dx[o + 2] = u[6 + 2 * j];
            dx[o + 3] = u[7 + 2 * j];
        }
        dx
    }

    /// RK4 at `h`, sampled every `interval` (a whole number of steps; the profile knots of the
    /// test scenario fall on steps too).
    fn run(&self, x0: Vec<f64>, duration: f64, interval: f64, h: f64) -> SimulationResult {
        let per = (interval / h).round() as usize;
        let samples = (duration / interval).round() as usize + 1;
        let n = self.modes.len();
        let mut out = SimulationResult {
            name: None,
            t: Vec::new(),
            position: Vec::new(),
            velocity: Vec::new(),
            attitude: Vec::new(),
            rates: Vec::new(),
            slosh: (0..n)
                .map(|_| SloshTrack {
                    label: String::new(),
                    displacement: Vec::new(),
                    velocity: Vec::new(),
                    force: Vec::new(),
                    moment: Vec::new(),
                    point: Vec::new(),
                })
                .collect(),
            energy: Vec::new(),
            angular_momentum: Vec::new(),
            linear_momentum: Vec::new(),
            damping_power: Vec::new(),
            gimbal: Vec::new(),
            attitude_error: Vec::new(),
            tanks: Vec::new(),
            summary: None,
            notes: Vec::new(),
        };
        let mut x = x0;
        let axpy = |x: &[f64], k: &[f64], c: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + c * b).collect()
        };
        for k in 0..samples {
            let t0 = k as f64 * interval;
            out.t.push(t0);
            out.position.push([x[0], x[1], x[2]]);
            out.velocity.push([x[3], x[4], x[5]]);
            out.attitude.push([x[6], x[7], x[8], x[9]]);
            out.rates.push([x[10], x[11], x[12]]);
            for (j, s) in out.slosh.iter_mut().enumerate() {
                let o = 13 + 4 * j;
                s.displacement.push([x[o], x[o + 1]]);
                s.velocity.push([x[o + 2], x[o + 3]]);
            }
            if k + 1 == samples {
                break;
            }
            for i in 0..per {
                let t = t0 + i as f64 * h;
                let k1 = self.rhs(t, &x);
                let k2 = self.rhs(t + 0.5 * h, &axpy(&x, &k1, 0.5 * h));
                let k3 = self.rhs(t + 0.5 * h, &axpy(&x, &k2, 0.5 * h));
                let k4 = self.rhs(t + h, &axpy(&x, &k3, h));
                for c in 0..x.len() {
                    x[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
                }
                let norm = x[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
                x[6..10].iter_mut().for_each(|v| *v /= norm);
            }
        }
        out
    }
}

#[test]
fn reduced_models_drop_the_term_from_the_slosh_equations_only() {
    // The same lander, shorter, with the dry vehicle's centre of mass at O.
    let mut doc = lander([0.0, 0.0, 0.0]);
    doc["duration"] = json!(8);
    doc.as_object_mut().unwrap().remove("integrator");
    let scenario = Scenario::from_json(&doc.to_string()).unwrap();
    let system = scenario.validate().unwrap();
    let hand = |keep| Hand {
        m0: system.mass,
        j0: system.inertia,
        g: system.gravity,
        point: system.thrust_point,
        direction: system.thrust_direction,
        thrust: system.thrust.clone(),
        torque: system.torque.clone(),
        modes: system
            .modes
            .iter()
            .map(|m| HandMode {
                pendulum: m.analogy == eom_core::eom::slosh::Analogy::Pendulum,
                m: m.mass,
                k: m.stiffness,
                c: m.damping,
                anchor: m.anchor,
                length: m.length,
            })
            .collect(),
        keep,
    };
    let x0: Vec<f64> = {
        let x = eom_core::model::dynamics::initial_state(&system);
        x[..eom_core::model::dynamics::dynamic_len(system.modes.len())].to_vec()
    };
    let cases = [
        ("full", None, (1.0, 1.0, 1.0)),
        ("launch-vehicle", Some("launch-vehicle"), (0.0, 0.0, 0.0)),
        ("no euler", Some("euler"), (0.0, 1.0, 1.0)),
        ("no centrifugal", Some("centrifugal"), (1.0, 0.0, 1.0)),
        ("no coriolis", Some("coriolis"), (1.0, 1.0, 0.0)),
    ];
    let mut full_run = None;
    for (label, off, keep) in cases {
        let mut s = system.clone();
        match off {
            Some("launch-vehicle") => {
                s.terms = eom_core::model::validate::resolve_terms(
                    Some(&ModelOptions {
                        variant: Some("launch-vehicle".into()),
                        ..ModelOptions::default()
                    }),
                    "",
                    &mut Default::default(),
                )
                .0
            }
            Some(term) => {
                s.terms = s
                    .terms
                    .without(eom_core::eom::slosh::Term::from_name(term).unwrap())
            }
            None => {}
        }
        let ours = simulate(&s, None).unwrap();
        let theirs = hand(keep).run(x0.clone(), 8.0, 0.02, 2.5e-4);
        let ratios = metric(&ours, &theirs);
        let (signal, ratio) = worst(&ratios);
        eprintln!("{label}: worst {signal} {ratio:.2e}");
        assert!(ratio < 1e-6, "{label}: {signal} at {ratio:e} of peak");
        if label == "full" {
            full_run = Some(ours);
        } else {
            // …and the reduced model is a different motion, by far more than that.
            let (signal, ratio) = worst(&metric(&ours, full_run.as_ref().unwrap()));
            assert!(
                ratio > 1e-3,
                "{label} is the full model ({signal} {ratio:e})"
            );
        }
    }
}

/// `offset_moment` is the MSD's k3 moment: a pendulum carries the effect in its rod's force at
/// the hinge (the slides' point), so on a lander whose slosh is all pendulums the term switched
/// off changes nothing (to 1e-12 of each signal's peak), the catalogue says it acts on `msd`
/// modes only, and the run's notes say which modes it left untouched. On the MSDs of the same
/// lander it does act (a wrong gate that switched it off nowhere would pass the first half).
#[test]
fn offset_moment_off_leaves_a_pendulum_untouched() {
    use eom_core::eom::slosh::Term;
    assert_eq!(Term::OffsetMoment.info().analogies, ["msd"]);
    assert_eq!(Term::Gyroscopic.info().analogies, [] as [&str; 0]);
    assert_eq!(Term::Coriolis.info().analogies, ["msd", "pendulum"]);
    let mut doc = lander([0.3, 0.05, -0.04]);
    let pendulum = doc["slosh"][2].clone();
    let run = |doc: &Value, k3: bool| {
        let mut d = doc.clone();
        d["model"] = json!({"terms": {"offset_moment": k3}});
        let system = Scenario::from_json(&d.to_string())
            .unwrap()
            .validate()
            .unwrap();
        (simulate(&system, None).unwrap(), system.notes())
    };
    let close = |a: &[[f64; 3]], b: &[[f64; 3]]| {
        let peak = b.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        let diff = a.iter().flatten().zip(b.iter().flatten());
        diff.fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / peak
    };
    // Both analogies: switching the term off changes the run (through the MSDs).
    let (full, _) = run(&doc, true);
    let (reduced, _) = run(&doc, false);
    assert!(close(&reduced.rates, &full.rates) > 1e-3);
    // Pendulums only: nothing changes.
    doc["slosh"] = json!([pendulum]);
    let (full, _) = run(&doc, true);
    let (reduced, notes) = run(&doc, false);
    assert!(close(&reduced.rates, &full.rates) < 1e-12);
    assert!(close(&reduced.position, &full.position) < 1e-12);
    for (a, b) in reduced.slosh.iter().zip(&full.slosh) {
        assert!(close(&a.moment, &b.moment) < 1e-12);
        assert!(close(&a.force, &b.force) < 1e-12);
    }
    assert!(
        notes
            .iter()
            .any(|n| n.contains("`offset_moment` is off") && n.contains("0 (pendulum)")),
        "{notes:?}"
    );
}
