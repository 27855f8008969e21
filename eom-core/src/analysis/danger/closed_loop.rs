//! The nonlinear check: the planar system under the PD law in the time domain, with the generated
//! full model.

use super::linear::*;
use super::planar::*;
use crate::document::integrator::Settings;
use crate::eom::slosh::{self, Analogy};
use crate::model::dynamics::{
    ModeScratch, accelerations_from, dynamic_len, mode_offset, normalise_attitude, rest_state,
    rotation, state_len, write_derivative,
};
use crate::model::system::System;
use crate::solve::integrate::{Budget, OdeSystem, Sampling, SolveError, solve};

/// The nonlinear closed loop: the full model with the PD gimbal law, for checking the linear
/// prediction in the time domain.
pub(crate) struct ClosedLoop<'a> {
    system: &'a System,
    gains: Gains,
    scratch: Vec<ModeScratch<f64>>,
}

impl<'a> ClosedLoop<'a> {
    /// The closed loop of a planar system (from [`Planar::system`]).
    pub fn new(system: &'a System, gains: Gains) -> Self {
        ClosedLoop {
            system,
            gains,
            scratch: vec![ModeScratch::default(); system.modes.len()],
        }
    }
}

/// Pitch angle of a quaternion of pure pitch (rotation about `y_b`).
pub(super) fn pitch(x: &[f64]) -> f64 {
    2.0 * x[8].atan2(x[6])
}

impl OdeSystem for ClosedLoop<'_> {
    fn dim(&self) -> usize {
        state_len(self.system.modes.len())
    }

    fn dynamic_dim(&self) -> usize {
        dynamic_len(self.system.modes.len())
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        let v = controlled_inputs(self.system, self.gains, x, pitch(x));
        let u = accelerations_from(
            self.system,
            slosh::Full::default(),
            &v,
            x,
            &mut self.scratch,
        )
        .map_err(|error| SolveError::Dynamics { t, error })?;
        let r = rotation(&x[6..10]);
        write_derivative(x, &r, &u, self.scratch.iter().map(|s| s.qdd), dx);
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
}

/// Simulates the nonlinear closed loop of `planar` (MSD modes) for `duration` seconds from an
/// initial lateral displacement `z0` of every mode; returns `(t, z of every mode)` every
/// `interval` seconds.
pub fn closed_loop_response(
    planar: &Planar,
    gains: Gains,
    z0: f64,
    duration: f64,
    interval: f64,
) -> Result<Vec<(f64, Vec<f64>)>, SolveError> {
    let system = planar.system(Analogy::Msd);
    let n = system.modes.len();
    let mut x0 = rest_state::<f64>(n);
    for j in 0..n {
        x0[mode_offset(j) + 1] = z0;
    }
    let mut ode = ClosedLoop::new(&system, gains);
    let samples = crate::model::system::sample_count(duration, interval);
    let mut out = Vec::with_capacity(samples);
    solve(
        &mut ode,
        &x0,
        &Sampling {
            interval,
            samples,
            breakpoints: &[],
        },
        &Settings::default(),
        Budget {
            max_steps: 5_000_000,
            cancel: None,
        },
        |_, t, x| {
            out.push((t, (0..n).map(|j| x[mode_offset(j) + 1]).collect()));
        },
    )?;
    Ok(out)
}
