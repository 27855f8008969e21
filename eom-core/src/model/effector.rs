//! The slosh math model in a host's loop: a slosh *effector* for a simulation that integrates
//! the vehicle itself (GLASS-like Simulink, a 6-DOF code, a notebook).
//!
//! The host owns the rigid vehicle: its state, its equations `M_host u̇ = f_host` (about O, in
//! B, with `u̇ = (a_O, ω̇)`), its thrust and torque. The effector owns the slosh modes' states
//! and gives, at the host's kinematics (`ω`, gravity in B):
//!
//! * **the implicit form** — each mode's share of the condensed vehicle equations, `S_j` and
//!   `F_j`, added by [`SloshEffector::condense`]: the host solves
//!   `(M_host + Σ S_j) u̇ = f_host + Σ F_j` in its own step, so slosh and vehicle accelerations
//!   are consistent — no algebraic loop, no lag. This is the form to use whenever the host can
//!   add a 6×6 matrix to its own: it is the full model, exactly (a host loop in the tests
//!   reproduces the multibody reference this way).
//! * **the loads**, `F_j − S_j u̇` ([`SloshEffector::loads`]): what each mode does to the vehicle
//!   (force, and moment about O, in B), for a host that can only add forces and moments — it
//!   then feeds back the loads computed with the accelerations of its previous step (an explicit
//!   one-step lag), whose error the tests measure and docs/hosts.md states;
//! * **the slosh state derivatives** at a given `u̇` ([`SloshEffector::derivative`]), for the
//!   host's integrator; pendulum charts are re-centred by [`SloshEffector::recentre`] after each
//!   host step, as the project's own integrators do.
//!
//! Nothing is allocated after [`SloshEffector::new`]. The state layout is that of the
//! simulator's modes: `(y, z, ẏ, ż)` per mode, then a chart quaternion per mode
//! (see [`crate::model::dynamics`]); [`SloshEffector::initial_state`] gives it for the modes' initial
//! conditions.

use crate::eom::slosh::{self, ModeElimination, TermSet, VehicleInputs};
use crate::model::dynamics::{
    DynamicsError, ModeScratch, ModeShare, SloshLoad, VEHICLE_STATE, check_regular,
    damped_mode_inputs, dynamic_len, mode_offset, recentre_charts, state_len,
};
use crate::model::system::System;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// What the effector needs of the vehicle at one instant, in B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Angular velocity ω (rad/s).
    pub omega: Vector3<f64>,
    /// Gravity (m/s²).
    pub gravity: Vector3<f64>,
    /// The rigid vehicle's centre of mass from O (m): the arms of the rotating-frame terms are
    /// measured from it.
    pub cg: Vector3<f64>,
}

/// The slosh of a vehicle, as an effector for a host's loop (see the module documentation).
pub struct SloshEffector {
    /// The modes, in a system with no vehicle of its own (mass properties unused).
    system: System,
    /// With tanks: the scenario's system, whose tanks give the modes at a time
    /// ([`SloshEffector::set_time`]).
    base: Option<Box<System>>,
    terms: TermSet,
    /// A whole simulator state, whose vehicle part is never read: the modes' inputs come from
    /// its slosh part, set by [`SloshEffector::condense`].
    x: Vec<f64>,
    scratch: Vec<ModeScratch<f64>>,
    shares: Vec<ModeShare<f64>>,
    /// The scenario's nominal axial acceleration at the last [`SloshEffector::set_time`] (m/s²):
    /// the proper acceleration a pendulum's damping law reads its frequency `√(k3/L)` at (the
    /// host's own is not among its kinematics).
    axial: f64,
    /// Whether the shares are of a [`SloshEffector::condense`] that succeeded: the loads and
    /// the derivative read them.
    condensed: bool,
}

/// Why an effector call gave no answer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EffectorError {
    /// The model could not be evaluated at the host's state.
    #[error("{0}")]
    Dynamics(#[from] DynamicsError),
    /// The loads or the derivative were asked for before a condense succeeded (they are those
    /// of the last condense's state).
    #[error(
        "call condense first: the loads and the derivative are those of its state, and it has not succeeded yet"
    )]
    NotCondensed,
    /// A number of the answer is not finite, though every input was.
    #[error("mode {mode}'s {what} is not finite: the host's inputs are out of any lander's range")]
    NonFinite {
        /// The mode.
        mode: usize,
        /// What of it (`share`, `load`, `derivative`).
        what: &'static str,
    },
}

impl SloshEffector {
    /// The effector of a validated system's modes and term set (its vehicle, thrust and
    /// torque are the host's).
    pub fn new(system: &System) -> Self {
        let n = system.modes.len();
        SloshEffector {
            system: system.clone(),
            base: (!system.tanks.is_empty() || system.follows_acceleration())
                .then(|| Box::new(system.clone())),
            terms: system.terms,
            x: vec![0.0; state_len(n)],
            scratch: vec![ModeScratch::default(); n],
            shares: vec![
                ModeShare {
                    s: SMatrix::zeros(),
                    f: SVector::zeros(),
                };
                n
            ],
            axial: system.nominal_acceleration(0.0),
            condensed: false,
        }
    }

    /// With tanks: takes the modes as the tanks are at time `t` of the scenario's burn (fill
    /// and axial acceleration, `System::tanks_at`); a dry tank's modes carry no mass and no
    /// load from then on. An MSD given by its frequency parameter takes its stiffness at the
    /// acceleration then. Otherwise the modes are fixed. In every case a pendulum's damping law
    /// takes its frequency `√(k3/L)` at the scenario's nominal axial acceleration then (thrust
    /// over mass; at t = 0 until this is called).
    pub fn set_time(&mut self, t: f64) {
        match self.base.as_deref() {
            Some(base) => {
                self.axial = base.tanks_at(t, &mut self.system);
            }
            None => self.axial = self.system.nominal_acceleration(t),
        }
    }

    /// The modes in force (with tanks, as at the last [`SloshEffector::set_time`]).
    pub fn modes(&self) -> &[crate::model::mode::Mode] {
        &self.system.modes
    }

    /// Number of slosh state entries: `(y, z, ẏ, ż)` and a chart quaternion per mode.
    pub fn state_len(&self) -> usize {
        state_len(self.system.modes.len()) - VEHICLE_STATE
    }

    /// The slosh state of the modes' initial conditions.
    pub fn initial_state(&self) -> Vec<f64> {
        crate::model::dynamics::initial_state(&self.system)[VEHICLE_STATE..].to_vec()
    }

    /// Each mode's share of the condensed vehicle equations at `kinematics` and slosh state
    /// `slosh`, added to the host's `s` and `f` (the implicit form) and kept for
    /// [`SloshEffector::loads`] and [`SloshEffector::derivative`]. On an error `s` and `f` are
    /// as they were.
    pub fn condense(
        &mut self,
        kinematics: &Kinematics,
        slosh: &[f64],
        s: &mut SMatrix<f64, 6, 6>,
        f: &mut SVector<f64, 6>,
    ) -> Result<(), EffectorError> {
        self.condensed = false;
        self.x[VEHICLE_STATE..].copy_from_slice(slosh);
        let (mut s_sum, mut f_sum) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
        let v = VehicleInputs {
            omega: kinematics.omega,
            g: kinematics.gravity,
            m0: 0.0,
            c0: kinematics.cg,
            j0: Matrix3::zeros(),
            thrust: Vector3::zeros(),
            thrust_point: Vector3::zeros(),
            torque: Vector3::zeros(),
        };
        let modes = self.system.modes.iter().zip(&mut self.scratch);
        for (j, ((mode, scratch), share)) in modes.zip(&mut self.shares).enumerate() {
            share.s.fill(0.0);
            share.f.fill(0.0);
            if mode.mass == 0.0 {
                // A dry tank's mode: no share, and it stands still.
                scratch.elimination = ModeElimination::zeros();
                continue;
            }
            // The host's thrust is not among the kinematics: a pendulum's law reads the
            // scenario's axial acceleration.
            let mut k3 = Some(self.axial.max(0.0));
            let md = damped_mode_inputs(&self.system, &v, &mut k3, mode, &self.x, j)?;
            let e = &mut scratch.elimination;
            slosh::eliminate(
                mode.analogy,
                self.terms,
                &v,
                &md,
                &mut share.s,
                &mut share.f,
                e,
            );
            check_regular(e)?;
            if !(share.s.iter().chain(share.f.iter()).all(|v| v.is_finite())) {
                return Err(EffectorError::NonFinite {
                    mode: j,
                    what: "share",
                });
            }
            s_sum += share.s;
            f_sum += share.f;
        }
        *s += s_sum;
        *f += f_sum;
        self.condensed = true;
        Ok(())
    }

    /// The shares kept by the last [`SloshEffector::condense`].
    pub fn shares(&self) -> &[ModeShare<f64>] {
        &self.shares
    }

    /// The loads of the modes on the vehicle at vehicle accelerations `u` (`a_O`, `ω̇`, B), from
    /// the last [`SloshEffector::condense`]: `F_j − S_j u`, force and moment about O in B.
    pub fn loads(&self, u: &SVector<f64, 6>, out: &mut [SloshLoad]) -> Result<(), EffectorError> {
        if !self.condensed {
            return Err(EffectorError::NotCondensed);
        }
        for (j, (share, load)) in self.shares.iter().zip(out).enumerate() {
            let rows = share.f - share.s * u;
            if !rows.iter().all(|v| v.is_finite()) {
                return Err(EffectorError::NonFinite {
                    mode: j,
                    what: "load",
                });
            }
            *load = SloshLoad::from_rows(&rows);
        }
        Ok(())
    }

    /// The slosh state derivative at vehicle accelerations `u`, from the last
    /// [`SloshEffector::condense`]: `(ẏ, ż, ÿ, z̈)` per mode, zero for the charts.
    pub fn derivative(&self, u: &SVector<f64, 6>, dx: &mut [f64]) -> Result<(), EffectorError> {
        if !self.condensed {
            return Err(EffectorError::NotCondensed);
        }
        let n = self.system.modes.len();
        for (j, scratch) in self.scratch.iter().enumerate() {
            let o = mode_offset(j) - VEHICLE_STATE;
            if self.system.modes[j].mass == 0.0 {
                dx[o..o + 4].fill(0.0);
                continue;
            }
            let qdd = scratch.elimination.accelerations(u);
            dx[o] = self.x[VEHICLE_STATE + o + 2];
            dx[o + 1] = self.x[VEHICLE_STATE + o + 3];
            dx[o + 2] = qdd[0];
            dx[o + 3] = qdd[1];
            if !dx[o..o + 4].iter().all(|v| v.is_finite()) {
                return Err(EffectorError::NonFinite {
                    mode: j,
                    what: "derivative",
                });
            }
        }
        dx[dynamic_len(n) - VEHICLE_STATE..].fill(0.0);
        Ok(())
    }

    /// Re-centres the pendulum charts of a slosh state after a host step (see
    /// [`crate::model::dynamics::recentre_charts`]); `true` if any was.
    pub fn recentre(&mut self, slosh: &mut [f64]) -> bool {
        self.x[VEHICLE_STATE..].copy_from_slice(slosh);
        let moved = recentre_charts(&self.system, &mut self.x);
        slosh.copy_from_slice(&self.x[VEHICLE_STATE..]);
        moved
    }
}
