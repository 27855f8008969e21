//! The closed loop linearised about steady thrusting flight: the state matrix by dual numbers
//! through the generated full model, its eigenvalues, the largest real part and the damping ratio
//! a mode needs.

use super::planar::*;
use crate::eom::slosh::{self, Analogy, VehicleInputs};
use crate::model::dynamics::{
    ModeScratch, accelerations_from, mode_offset, rest_state, rotation, vehicle_inputs,
};
use crate::model::system::System;
use nalgebra::{DMatrix, RealField, convert};
use num_dual::{Dual64, DualNum};

/// Growth rates below this (1/s) count as neutral, not unstable, in the sweep.
pub(crate) const NEUTRAL: f64 = 1e-9;

/// The vehicle inputs of a planar system at state `x` under PD control through the gimbal: the
/// thrust turns by `δ = −(K_p θ + K_d θ̇)` in the pitch plane (torque `+T l_g sin δ` about `y_b`).
pub(super) fn controlled_inputs<T: RealField + Copy>(
    system: &System,
    gains: Gains,
    x: &[T],
    theta: T,
) -> VehicleInputs<T> {
    let mut v = vehicle_inputs(system, 0.0, x, &rotation(&x[6..10]), None);
    let delta = crate::model::control::pd(gains.kp, gains.kd, theta, v.omega[1]);
    let thrust: T = convert(system.thrust.at(0.0));
    v.thrust = crate::model::control::direction([delta, T::zero()]) * thrust;
    v
}

/// The state matrix `A` of the closed loop linearised about steady thrusting flight, in the
/// state `(θ, θ̇, z_1, ż_1, …)`, with exact derivatives (dual numbers through the generated
/// full model).
pub(crate) fn state_matrix(system: &System, gains: Gains) -> Option<DMatrix<f64>> {
    let n = system.modes.len();
    let dim = 2 + 2 * n;
    let mut a = DMatrix::<f64>::zeros(dim, dim);
    let mut scratch = vec![ModeScratch::<Dual64>::default(); n];
    for col in 0..dim {
        let s: Vec<Dual64> = (0..dim)
            .map(|i| {
                if i == col {
                    Dual64::from_re(0.0).derivative()
                } else {
                    Dual64::from_re(0.0)
                }
            })
            .collect();
        let half = Dual64::from_re(0.5);
        let theta = s[0];
        let mut x = rest_state::<Dual64>(n);
        x[6] = (theta * half).cos();
        x[8] = (theta * half).sin();
        x[11] = s[1];
        for j in 0..n {
            let o = mode_offset(j);
            x[o + 1] = s[2 + 2 * j];
            x[o + 3] = s[3 + 2 * j];
        }
        let v = controlled_inputs(system, gains, &x, theta);
        let u = accelerations_from(system, slosh::Full::default(), &v, &x, &mut scratch).ok()?;
        let mut ds = vec![Dual64::from_re(0.0); dim];
        ds[0] = s[1];
        ds[1] = u[4];
        for j in 0..n {
            ds[2 + 2 * j] = s[3 + 2 * j];
            ds[3 + 2 * j] = scratch[j].qdd[1];
        }
        for (row, d) in ds.iter().enumerate() {
            a[(row, col)] = d.eps;
        }
    }
    Some(a)
}

/// Most QR sweeps the Schur decomposition may take (nalgebra's own default, 0, is unbounded).
/// A state matrix of a few dozen rows converges in tens; one that does not is refused.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// Closed-loop eigenvalues `(re, im)` of a planar system with MSD or pendulum modes; `None` when
/// the linear model cannot be built (a vanishing pivot, a rigid part with no inertia left) or its
/// Schur decomposition does not converge within [`MAX_SCHUR_ITERATIONS`].
pub fn eigenvalues(planar: &Planar, gains: Gains, analogy: Analogy) -> Option<Vec<(f64, f64)>> {
    if planar.rigid_part().inertia[(0, 0)] <= 0.0 {
        return None;
    }
    let a = state_matrix(&planar.system(analogy), gains)?;
    let schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, MAX_SCHUR_ITERATIONS)?;
    Some(
        schur
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect(),
    )
}

/// The largest real part of the closed-loop eigenvalues (1/s).
pub fn max_real_part(planar: &Planar, gains: Gains) -> Option<f64> {
    eigenvalues(planar, gains, Analogy::Msd)
        .map(|ev| ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max))
}

/// Smallest damping ratio of mode `j` (with the vehicle alone) that makes every root stable,
/// by bisection to 1e-7; 0 if it is stable undamped, `None` if ζ = 1 does not suffice.
pub fn required_damping_ratio(planar: &Planar, gains: Gains, j: usize) -> Option<f64> {
    let single = planar.alone(j);
    let unstable =
        |zeta: f64| max_real_part(&single.with_damping(0, zeta), gains).is_none_or(|r| r > NEUTRAL);
    if !unstable(0.0) {
        return Some(0.0);
    }
    if unstable(1.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-7 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}
