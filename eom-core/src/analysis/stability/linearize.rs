//! The linear model of a scenario at a frozen time: `ẋ = A x + B u`, `y = C x + D u`, exact.
//!
//! **Operating point.** The scenario's parameters at `t` (the tanks' fills and modes, the mass
//! properties, the thrust `T(t)`), the vehicle at its commanded attitude with zero rates, every
//! mode at rest in its equilibrium (zero lateral displacement; a pendulum's rod along the
//! thrust's reaction), the gimbal trimmed to put the thrust through the composite centre of mass.
//! Gravity is uniform: it moves every mass alike and drops out of the attitude and slosh motion.
//!
//! **States** (in this order): the attitude error `θ` (rad, B; `q = q_cmd ⊗ q_err(θ)`), the rates
//! `ω` (rad/s, B), the body-frame velocity `v` (m/s, B), per mode `y, z, ẏ, ż`, and with the
//! actuator's lag its two angles `δ_p, δ_y` (rad, from the trim). **Inputs**: the gimbal commands
//! `δ_p`, `δ_y` (rad, from the trim) and a body torque (N·m, B). **Outputs**: `θ`, `ω`, and each
//! mode's lateral displacement `y, z` (m).
//!
//! **Exact derivatives.** `A` and `B` are the columns of the Jacobian of the right-hand side at
//! the operating point, each by one evaluation of the generated full model in dual numbers (the
//! danger zone's planar sweep does the same): no step size, no truncation. The attitude
//! kinematics `θ̇ = ω` and the lag `δ̇ = (δ_cmd − δ)/τ` are linear as written. An amplitude law's
//! growth is second order at rest: the linear model has each mode's `ζ₀`.

use crate::eom::slosh::VehicleInputs;
use crate::model::dynamics::{
    DynamicsError, ModeScratch, accelerations_from, mode_offset, rest_state, rotation,
    vehicle_inputs,
};
use crate::model::system::System;
use nalgebra::{DMatrix, RealField, Vector3, convert};
use num_dual::Dual64;

/// Where the states are: `θ` at 0, `ω` at 3, `v` at 6, mode `j` at `9 + 4j`, the actuator last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of slosh modes.
    pub modes: usize,
    /// Whether the actuator's lag adds its two states.
    pub lag: bool,
}

/// Index of the attitude error's first state.
pub const THETA: usize = 0;
/// Index of the rates' first state.
pub const OMEGA: usize = 3;
/// Index of the body velocity's first state.
pub const VELOCITY: usize = 6;
/// Index of the gimbal commands' first input.
pub const DELTA: usize = 0;
/// Index of the body torque's first input.
pub const TORQUE: usize = 2;
/// Number of inputs.
pub const INPUTS: usize = 5;

impl Layout {
    /// Index of mode `j`'s first state (`y`).
    pub fn mode(&self, j: usize) -> usize {
        9 + 4 * j
    }

    /// Index of the actuator's first state (with a lag).
    pub fn actuator(&self) -> usize {
        9 + 4 * self.modes
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        9 + 4 * self.modes + if self.lag { 2 } else { 0 }
    }

    /// Number of outputs: `θ`, `ω`, each mode's `y, z`.
    pub fn outputs(&self) -> usize {
        6 + 2 * self.modes
    }

    /// The states' names.
    pub fn state_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ["theta", "omega", "velocity"]
            .iter()
            .flat_map(|v| (0..3).map(move |i| format!("{v}[{i}]")))
            .collect();
        for j in 0..self.modes {
            for s in ["y", "z", "y_dot", "z_dot"] {
                names.push(format!("slosh[{j}].{s}"));
            }
        }
        if self.lag {
            names.extend(["gimbal.pitch".to_string(), "gimbal.yaw".to_string()]);
        }
        names
    }

    /// The inputs' names.
    pub fn input_names() -> Vec<String> {
        [
            "command.pitch",
            "command.yaw",
            "torque[0]",
            "torque[1]",
            "torque[2]",
        ]
        .map(String::from)
        .to_vec()
    }

    /// The outputs' names.
    pub fn output_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ["theta", "omega"]
            .iter()
            .flat_map(|v| (0..3).map(move |i| format!("{v}[{i}]")))
            .collect();
        for j in 0..self.modes {
            names.extend([format!("slosh[{j}].y"), format!("slosh[{j}].z")]);
        }
        names
    }
}

/// The frozen scenario the linear model is taken about.
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    /// The system at `t`: tanks frozen, no control law (the loop is the analysis's), no
    /// amplitude laws (their growth is second order at rest).
    pub system: System,
    /// The time (s).
    pub time: f64,
    /// The commanded attitude at `t` (`[w, x, y, z]`).
    pub command: [f64; 4],
    /// The thrust magnitude at `t` (N).
    pub thrust: f64,
    /// The gimbal angles `[δ_p, δ_y]` that put the thrust through the composite centre of mass
    /// (rad).
    pub trim: [f64; 2],
    /// The actuator's time constant (s), if it lags.
    pub lag: Option<f64>,
    /// What the operating point leaves out (a torque at `t`, a slewing command).
    pub notes: Vec<String>,
    /// The modes' labels (a tank's name and mode, or the slosh entry's index).
    pub labels: Vec<String>,
}

impl OperatingPoint {
    /// The operating point of `system` (validated, with `control.gimbal`) at time `t`.
    pub fn new(system: &System, t: f64) -> OperatingPoint {
        let control = system.control.clone();
        let (mut frozen, labels) = system.frozen_labelled(t);
        frozen.control = None;
        for m in &mut frozen.modes {
            m.law = None;
        }
        let mut notes = Vec::new();
        let torque = system.torque.at(t);
        if torque.iter().any(|v| *v != 0.0) {
            notes.push(format!(
                "the scenario's torque at t = {t} s ({torque:?} N·m) is left out of the operating point"
            ));
        }
        let command = control.as_ref().map_or(
            [
                system.attitude.w,
                system.attitude.i,
                system.attitude.j,
                system.attitude.k,
            ],
            |c| c.command.at(t),
        );
        if let Some(c) = &control {
            let later = c.command.at((t + 1e-3).min(system.duration.max(t)));
            let earlier = c.command.at((t - 1e-3).max(0.0));
            if later != command || earlier != command {
                notes.push(format!(
                    "the command slews at t = {t} s: the operating point holds it at its value then"
                ));
            }
        }
        let composite = frozen.composite();
        let arm = composite.cg - frozen.thrust_point;
        let d = arm / arm.norm();
        let trim = [d.z.clamp(-1.0, 1.0).asin(), (-d.y).atan2(d.x)];
        if trim.iter().any(|a| a.abs() > 1e-12) {
            notes.push(format!(
                "the gimbal is trimmed by [{:.6}, {:.6}] rad to put the thrust through the centre of mass; the modes' equilibrium is taken at rest all the same",
                trim[0], trim[1]
            ));
        }
        let lag = control
            .as_ref()
            .and_then(|c| c.gimbal)
            .and_then(|g| g.time_constant);
        OperatingPoint {
            thrust: frozen.thrust.at(t),
            system: frozen,
            time: t,
            command,
            trim,
            lag,
            notes,
            labels,
        }
    }

    /// The layout of its states.
    pub fn layout(&self) -> Layout {
        Layout {
            modes: self.system.modes.len(),
            lag: self.lag.is_some(),
        }
    }

    /// The time derivative of the linear model's state `s` under inputs `u`, in any real field
    /// (dual numbers for the Jacobian, `f64` for finite differences), through the generated
    /// full model.
    pub fn derivative<T: RealField + Copy>(
        &self,
        s: &[T],
        u: &[T],
    ) -> Result<Vec<T>, DynamicsError> {
        let layout = self.layout();
        let n = layout.modes;
        let half: T = convert(0.5);
        // q = q_cmd ⊗ q_err, q_err = (1, θ/2) normalised.
        let e = Vector3::new(s[0], s[1], s[2]) * half;
        let norm = (T::one() + e.norm_squared()).sqrt();
        let (ew, ex, ey, ez) = (T::one() / norm, e.x / norm, e.y / norm, e.z / norm);
        let [cw, cx, cy, cz] = self.command.map(convert::<f64, T>);
        let q = [
            cw * ew - cx * ex - cy * ey - cz * ez,
            cw * ex + cx * ew + cy * ez - cz * ey,
            cw * ey - cx * ez + cy * ew + cz * ex,
            cw * ez + cx * ey - cy * ex + cz * ew,
        ];
        let mut x = rest_state::<T>(n);
        x[6..10].copy_from_slice(&q);
        let r = rotation(&x[6..10]);
        let omega = Vector3::new(s[3], s[4], s[5]);
        let v_b = Vector3::new(s[6], s[7], s[8]);
        let v_n = r * v_b;
        x[3..6].copy_from_slice(v_n.as_slice());
        x[10..13].copy_from_slice(omega.as_slice());
        for j in 0..n {
            let (o, k) = (mode_offset(j), layout.mode(j));
            x[o..o + 4].copy_from_slice(&s[k..k + 4]);
        }
        let angles = if layout.lag {
            [s[layout.actuator()], s[layout.actuator() + 1]]
        } else {
            [u[DELTA], u[DELTA + 1]]
        };
        let delta = [
            angles[0] + convert(self.trim[0]),
            angles[1] + convert(self.trim[1]),
        ];
        let mut v: VehicleInputs<T> = vehicle_inputs(&self.system, self.time, &x, &r, None);
        v.thrust = crate::model::control::direction(delta) * convert::<f64, T>(self.thrust);
        v.torque = Vector3::new(u[TORQUE], u[TORQUE + 1], u[TORQUE + 2]);
        let mut scratch = vec![ModeScratch::<T>::default(); n];
        let acc = accelerations_from(&self.system, self.system.terms, &v, &x, &mut scratch)?;
        let mut ds = vec![T::zero(); layout.states()];
        ds[THETA..THETA + 3].copy_from_slice(omega.as_slice());
        ds[OMEGA..OMEGA + 3].copy_from_slice(&[acc[3], acc[4], acc[5]]);
        let a_b = Vector3::new(acc[0], acc[1], acc[2]) - omega.cross(&v_b);
        ds[VELOCITY..VELOCITY + 3].copy_from_slice(a_b.as_slice());
        for (j, m) in scratch.iter().enumerate() {
            let k = layout.mode(j);
            ds[k] = s[k + 2];
            ds[k + 1] = s[k + 3];
            ds[k + 2] = m.qdd[0];
            ds[k + 3] = m.qdd[1];
        }
        if let Some(tau) = self.lag {
            let a = layout.actuator();
            let tau: T = convert(tau);
            ds[a] = (u[DELTA] - s[a]) / tau;
            ds[a + 1] = (u[DELTA + 1] - s[a + 1]) / tau;
        }
        Ok(ds)
    }
}

/// A linear model with the names of its states, inputs and outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearModel {
    /// How its states are laid out.
    pub layout: Layout,
    /// `A` (states × states).
    pub a: DMatrix<f64>,
    /// `B` (states × inputs).
    pub b: DMatrix<f64>,
    /// `C` (outputs × states).
    pub c: DMatrix<f64>,
    /// `D` (outputs × inputs).
    pub d: DMatrix<f64>,
}

/// The linear model at the operating point; an error where the model cannot be evaluated
/// there (a singular mass matrix).
pub fn linearize(op: &OperatingPoint) -> Result<LinearModel, DynamicsError> {
    let layout = op.layout();
    let (ns, no) = (layout.states(), layout.outputs());
    let mut a = DMatrix::zeros(ns, ns);
    let mut b = DMatrix::zeros(ns, INPUTS);
    let zero = Dual64::from_re(0.0);
    for col in 0..ns + INPUTS {
        let mut s = vec![zero; ns];
        let mut u = vec![zero; INPUTS];
        if col < ns {
            s[col] = zero.derivative();
        } else {
            u[col - ns] = zero.derivative();
        }
        let ds = op.derivative(&s, &u)?;
        for (row, d) in ds.iter().enumerate() {
            if col < ns {
                a[(row, col)] = d.eps;
            } else {
                b[(row, col - ns)] = d.eps;
            }
        }
    }
    let mut c = DMatrix::zeros(no, ns);
    for i in 0..6 {
        c[(i, i)] = 1.0;
    }
    for j in 0..layout.modes {
        c[(6 + 2 * j, layout.mode(j))] = 1.0;
        c[(7 + 2 * j, layout.mode(j) + 1)] = 1.0;
    }
    Ok(LinearModel {
        layout,
        a,
        b,
        c,
        d: DMatrix::zeros(no, INPUTS),
    })
}
