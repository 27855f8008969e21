//! The slosh effector in a host's loop (eom_core::model::effector): a rigid-body host written here —
//! its own Newton–Euler equations about O, integrated with its own RK4 at a fixed 1 ms — with the
//! slosh from the effector, reproduces the independent multibody reference. In the implicit form
//! (the host adds each mode's share `S_j, F_j` to its own equations) it is the full model, to the
//! references' tolerance; fed back as loads computed with the previous evaluation's
//! accelerations (the explicit one-step lag a host without a matrix interface is left with) it
//! is measurably off, and the test states by how much.

use eom_core::document::scenario::Scenario;
use eom_core::model::dynamics::{SloshLoad, lateral, rotation};
use eom_core::model::effector::{Kinematics, SloshEffector};
use eom_core::model::system::System;
use eom_core::solve::simulate::{SimulationResult, SloshTrack};
use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};
use tests::{compare, load_reference, worst};

type M6 = SMatrix<f64, 6, 6>;
type V6 = SVector<f64, 6>;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// How the host couples the slosh.
#[derive(Clone, Copy, PartialEq)]
enum Coupling {
    /// `(M_host + Σ S_j) u̇ = f_host + Σ F_j`.
    Implicit,
    /// `M_host u̇ = f_host + Σ load_j(u̇ of the previous evaluation)`.
    LaggedLoads,
}

/// The host: a rigid vehicle of the scenario's mass properties, thrust and torque, its state
/// `[p_N, v_N, q, ω]` followed by the effector's slosh state.
struct Host<'a> {
    system: &'a System,
    effector: SloshEffector,
    coupling: Coupling,
    /// The accelerations of the last evaluation (for the lagged loads).
    last_u: V6,
    loads: Vec<SloshLoad>,
}

impl Host<'_> {
    /// The host's own rigid-body rows about O, `M u̇ = f` with `u̇ = (a_O, ω̇)` in B.
    fn rigid_rows(&self, t: f64, r: &Matrix3<f64>, w: &Vector3<f64>) -> (M6, V6) {
        let s = self.system;
        let (m0, c0, j0) = (s.mass, s.cg, s.inertia);
        let g = r.transpose() * s.gravity;
        let thrust = s.thrust_direction * s.thrust.at(t);
        let torque = Vector3::from(s.torque.at(t));
        let sc = skew(&c0);
        let mut m = M6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m0));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sc * m0));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(sc * m0));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(j0 - sc * sc * m0));
        let centripetal = w.cross(&w.cross(&c0));
        let ft = thrust + g * m0 - centripetal * m0;
        let fr = s.thrust_point.cross(&thrust) + torque - w.cross(&(j0 * w)) + c0.cross(&g) * m0
            - c0.cross(&centripetal) * m0;
        let mut f = V6::zeros();
        f.fixed_rows_mut::<3>(0).copy_from(&ft);
        f.fixed_rows_mut::<3>(3).copy_from(&fr);
        (m, f)
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        // The time sets what follows the burn: a pendulum law's axial acceleration.
        self.effector.set_time(t);
        let r = rotation(&x[6..10]);
        let w = Vector3::new(x[10], x[11], x[12]);
        let kinematics = Kinematics {
            omega: w,
            gravity: r.transpose() * self.system.gravity,
            cg: self.system.cg,
        };
        let (mut m, mut f) = self.rigid_rows(t, &r, &w);
        let (mut s_sum, mut f_sum) = (M6::zeros(), V6::zeros());
        self.effector
            .condense(&kinematics, &x[13..], &mut s_sum, &mut f_sum)
            .unwrap();
        match self.coupling {
            Coupling::Implicit => {
                m += s_sum;
                f += f_sum;
            }
            Coupling::LaggedLoads => {
                self.effector.loads(&self.last_u, &mut self.loads).unwrap();
                for load in &self.loads {
                    f.fixed_rows_mut::<3>(0).add_assign(&load.force);
                    f.fixed_rows_mut::<3>(3).add_assign(&load.moment);
                }
            }
        }
        let u = DMatrix::from_iterator(6, 6, m.iter().copied())
            .lu()
            .solve(&nalgebra::DVector::from_iterator(6, f.iter().copied()))
            .unwrap();
        let u = V6::from_iterator(u.iter().copied());
        self.last_u = u;
        let a_n = r * Vector3::new(u[0], u[1], u[2]);
        let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
        dx[..3].copy_from_slice(&x[3..6]);
        dx[3..6].copy_from_slice(a_n.as_slice());
        dx[6] = -0.5 * (qx * w[0] + qy * w[1] + qz * w[2]);
        dx[7] = 0.5 * (qw * w[0] + qy * w[2] - qz * w[1]);
        dx[8] = 0.5 * (qw * w[1] + qz * w[0] - qx * w[2]);
        dx[9] = 0.5 * (qw * w[2] + qx * w[1] - qy * w[0]);
        dx[10..13].copy_from_slice(&u.as_slice()[3..]);
        self.effector.derivative(&u, &mut dx[13..]).unwrap();
    }
}

use std::ops::AddAssign;

/// Runs the host loop on the reference scenario `name` with RK4 at `h`; the result on the
/// reference's grid.
fn host_run(name: &str, coupling: Coupling, h: f64) -> SimulationResult {
    host_run_text(&load_reference(name).0, coupling, h)
}

/// Runs the host loop on the scenario `text` with RK4 at `h`, sampled as the scenario asks.
fn host_run_text(text: &str, coupling: Coupling, h: f64) -> SimulationResult {
    let system = Scenario::from_json(text).unwrap().validate().unwrap();
    for knot in system.breakpoints() {
        assert!(
            ((knot / h).round() * h - knot).abs() < 1e-9,
            "knot {knot} off the step grid"
        );
    }
    let effector = SloshEffector::new(&system);
    let n = system.modes.len();
    let mut host = Host {
        system: &system,
        coupling,
        last_u: V6::zeros(),
        loads: vec![SloshLoad::ZERO; n],
        effector,
    };
    let q0 = system.attitude.quaternion();
    let mut x: Vec<f64> = system.position.iter().copied().collect();
    x.extend(system.velocity.iter());
    x.extend([q0.w, q0.i, q0.j, q0.k]);
    x.extend(system.rates.iter());
    x.extend(host.effector.initial_state());
    let dim = x.len();
    let per_sample = (system.output_interval / h).round() as usize;
    let samples = system.sample_count();
    let mut out = SimulationResult {
        name: None,
        t: vec![],
        position: vec![],
        velocity: vec![],
        attitude: vec![],
        rates: vec![],
        slosh: (0..n)
            .map(|_| SloshTrack {
                label: String::new(),
                displacement: vec![],
                velocity: vec![],
                force: vec![],
                moment: vec![],
                point: vec![],
            })
            .collect(),
        energy: vec![],
        angular_momentum: vec![],
        linear_momentum: vec![],
        damping_power: vec![],
        gimbal: vec![],
        attitude_error: vec![],
        tanks: vec![],
        summary: None,
        notes: vec![],
    };
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
    );
    // Prime the lag with the accelerations at the start.
    host.rhs(0.0, &x, &mut k1);
    for k in 0..samples {
        let t0 = k as f64 * system.output_interval;
        out.t.push(t0);
        out.position.push([x[0], x[1], x[2]]);
        out.velocity.push([x[3], x[4], x[5]]);
        out.attitude.push([x[6], x[7], x[8], x[9]]);
        out.rates.push([x[10], x[11], x[12]]);
        for (j, track) in out.slosh.iter_mut().enumerate() {
            let (d, v) = lateral(&system.modes[j], &x, j);
            track.displacement.push(d);
            track.velocity.push(v);
        }
        if k + 1 == samples {
            break;
        }
        for i in 0..per_sample {
            let t = t0 + i as f64 * h;
            host.rhs(t, &x, &mut k1);
            let stage = |tmp: &mut Vec<f64>, k: &[f64], c: f64| {
                for j in 0..dim {
                    tmp[j] = x[j] + c * k[j];
                }
            };
            stage(&mut tmp, &k1, 0.5 * h);
            host.rhs(t + 0.5 * h, &tmp, &mut k2);
            stage(&mut tmp, &k2, 0.5 * h);
            host.rhs(t + 0.5 * h, &tmp, &mut k3);
            stage(&mut tmp, &k3, h);
            host.rhs(t + h, &tmp, &mut k4);
            for j in 0..dim {
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            let norm = x[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
            x[6..10].iter_mut().for_each(|v| *v /= norm);
            host.effector.recentre(&mut x[13..]);
        }
    }
    out
}

#[test]
fn a_host_loop_with_the_implicit_form_reproduces_the_reference() {
    let name = "pub-three-tanks-mixed";
    let ours = host_run(name, Coupling::Implicit, 1e-3);
    let reference: SimulationResult = serde_json::from_str(&load_reference(name).1).unwrap();
    let (signal, ratio) = worst(&compare(&ours, &reference));
    eprintln!("implicit host loop, RK4 1 ms: worst {signal} {ratio:.2e}");
    assert!(ratio < 1e-6, "{signal} at {ratio:e} of peak");
}

/// The same host loop with every mode's damping a law (two MSDs and a pendulum, whose law
/// reads its frequency at the scenario's axial acceleration through `set_time`, the thrust
/// stepping from 22 to 40 kN) is the simulator's run of the same scenario to 1e-6 of each
/// signal's peak; the law is not idle (the run without it differs by far more).
#[test]
fn a_host_loop_with_damping_laws_is_the_simulators_run() {
    let (text, _) = load_reference("pub-three-tanks-mixed");
    let lawful = |kind: &str| {
        let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        for entry in doc["slosh"].as_array_mut().unwrap() {
            entry["damping"] = serde_json::json!({"ratio": 0.01, "slope": 2.0, "law": kind});
        }
        doc.to_string()
    };
    for kind in ["amplitude", "instantaneous"] {
        let text = lawful(kind);
        let ours = host_run_text(&text, Coupling::Implicit, 1e-3);
        let simulator = eom_core::solve::simulate::simulate_json(&text, None).unwrap();
        let (signal, ratio) = worst(&compare(&ours, &simulator));
        assert!(ratio < 1e-6, "{kind}: {signal} at {ratio:e} of peak");
        let mut linear: serde_json::Value = serde_json::from_str(&text).unwrap();
        linear["model"] = serde_json::json!({"nonlinear_damping": false});
        let linear = eom_core::solve::simulate::simulate_json(&linear.to_string(), None).unwrap();
        let (_, off) = worst(&compare(&linear, &simulator));
        assert!(
            off > 1e-3,
            "{kind}: the law changes the run by {off:e} only"
        );
    }
}

#[test]
fn lagged_loads_are_measurably_off_the_reference() {
    let name = "pub-three-tanks-mixed";
    let reference: SimulationResult = serde_json::from_str(&load_reference(name).1).unwrap();
    let lagged = host_run(name, Coupling::LaggedLoads, 1e-3);
    let (signal, ratio) = worst(&compare(&lagged, &reference));
    eprintln!("lagged loads, RK4 1 ms: worst {signal} {ratio:.2e}");
    // The one-step lag of an explicit host is first order in its step: far beyond the
    // reference tolerance, and it shrinks when the step does.
    assert!(ratio > 1e-5, "{signal} {ratio:e}");
    let finer = host_run(name, Coupling::LaggedLoads, 2.5e-4);
    let (_, finer_ratio) = worst(&compare(&finer, &reference));
    eprintln!("lagged loads, RK4 0.25 ms: worst {finer_ratio:.2e}");
    assert!(
        finer_ratio < ratio / 2.0,
        "{finer_ratio:e} against {ratio:e}"
    );
}

/// An effector of a scenario with tanks follows the burn: at time `t` its modes are the tanks'
/// modes then (the same as the scenario frozen at `t`), lighter than at the start, and its
/// shares are those of an effector of the frozen system.
#[test]
fn an_effector_with_tanks_takes_the_modes_of_the_burn_at_a_time() {
    use eom_core::model::effector::{Kinematics, SloshEffector};
    use nalgebra::{SMatrix, SVector, Vector3};
    let system = eom_core::document::scenario::Scenario::from_json(eom_core::bundled::LANDER_TANKS)
        .unwrap()
        .validate()
        .unwrap();
    let mut effector = SloshEffector::new(&system);
    let start: Vec<f64> = effector.modes().iter().map(|m| m.mass).collect();
    effector.set_time(25.0);
    let frozen = system.frozen_at(25.0);
    assert_eq!(effector.modes(), &frozen.modes[..]);
    assert!(
        effector
            .modes()
            .iter()
            .zip(&start)
            .all(|(m, m0)| m.mass < *m0),
        "the tanks drained"
    );
    let kinematics = Kinematics {
        omega: Vector3::new(0.01, 0.02, -0.01),
        gravity: Vector3::new(-1.0, 0.2, -1.2),
        cg: Vector3::new(0.05, 0.0, 0.0),
    };
    let state = effector.initial_state();
    let mut alone = SloshEffector::new(&frozen);
    let (mut s1, mut f1) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
    let (mut s2, mut f2) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
    effector
        .condense(&kinematics, &state, &mut s1, &mut f1)
        .unwrap();
    alone
        .condense(&kinematics, &state, &mut s2, &mut f2)
        .unwrap();
    assert_eq!((s1, f1), (s2, f2));
}
