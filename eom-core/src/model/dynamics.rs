//! The coupled vehicle-plus-slosh dynamics: state layout, right-hand side and derived quantities.
//!
//! The state is `[p_N (3), v_N (3), q = (w, x, y, z) (4), ω (3)]`, then `[y, z, ẏ, ż]` per mode,
//! then one *chart* quaternion per mode (see below). Each call assembles the generated vehicle
//! blocks (see [`crate::eom`]) and solves `M u̇ = f`
//! in O(N): every mode's 2×2 block is eliminated into the vehicle's 6×6 block (Schur complement),
//!
//! ```text
//! (M_vv − Σ M_vq M_qq⁻¹ M_qv) u̇_v = f_v − Σ M_vq M_qq⁻¹ f_q,      q̈_j = M_qq⁻¹ (f_q − M_qv u̇_v)
//! ```
//!
//! then the 6×6 system is solved by LU and each mode is back-substituted. The elimination itself
//! is generated (`slosh::eliminate`): for a named variant the macro has done it symbolically, so
//! the MSD's diagonal `M_qq`, its half-empty `M_qv` and the entries that cancel exactly (its
//! lateral rows) cost nothing, and a mode's share of the condensed matrix is one outer product
//! (the mass pushes on the vehicle along its rod or tank axis only); any other term set
//! eliminates assembled blocks numerically.
//! Nothing is allocated per call: the per-mode elimination results live in a scratch buffer
//! sized once.
//!
//! ## The pendulum's chart: a rod that may point anywhere
//!
//! A spherical pendulum has two degrees of freedom on the sphere of rod directions, and no two
//! coordinates cover a sphere without a singularity (the lateral offset `(y, z)` of docs/model.md is
//! singular where the rod is horizontal). So a pendulum's `(y, z)` are taken on a *chart*: the
//! bob sits at `h + C (−√(L² − y² − z²), y, z)`, `C` a rotation from the chart's frame to B
//! stored as a unit quaternion in the state. Over a step `C` is constant (its derivative is zero,
//! and it is left out of the error norm: [`crate::solve::integrate::OdeSystem::dynamic_dim`]). After every accepted step
//! whose `|(y, z)|` passed [`RECENTRE_AT`]`·L` (44° from the chart's centre), the chart is
//! re-centred on the rod, like a multiplicative attitude error: `C ← C R`, `R` the smallest
//! rotation taking `−x` to the rod's direction in the chart, so `(y, z) = 0` and `(ẏ, ż)` are
//! the velocity's components in the new chart ([`recentre_charts`]). The physics is unchanged by
//! a re-centring, only its coordinates; the integrator then restarts its first stage there as it
//! does at a profile knot. A chart is valid up to 90° from its centre, so each step has 46° of
//! margin. An MSD's chart is the identity and is never read.
//!
//! The outputs are docs/model.md's, defined everywhere: the lateral part of (bob − hinge) in B and its
//! rate, from the generated kinematics.

use crate::eom::slosh::{
    self, Analogy, ModeElimination, ModeInputs, ShareFactors, Term, TermSource, VehicleInputs,
};
use crate::model::control::sampled::{Held, Sampler};
use crate::model::mode::Mode;
use crate::model::system::System;
use nalgebra::{Matrix3, RealField, SMatrix, SVector, UnitQuaternion, Vector3, convert};
use std::cmp::Ordering;

/// State entries of the vehicle.
pub(crate) const VEHICLE_STATE: usize = 13;
/// State entries of one mode's motion (`y, z, ẏ, ż`).
pub(crate) const MODE_STATE: usize = 4;
/// State entries of one mode's chart (a unit quaternion, constant over a step).
pub(crate) const CHART_STATE: usize = 4;
/// A pendulum's chart is re-centred after a step that left its `|(y, z)|` above this fraction
/// of the rod length (sin 44.4°).
pub const RECENTRE_AT: f64 = 0.7;

/// Index of the first state entry of mode `j`.
pub const fn mode_offset(j: usize) -> usize {
    VEHICLE_STATE + MODE_STATE * j
}

/// Length of the state of a system of `modes` modes.
pub const fn state_len(modes: usize) -> usize {
    VEHICLE_STATE + (MODE_STATE + CHART_STATE) * modes
}

/// The entries that are integrated (the charts follow them, constant over a step).
pub const fn dynamic_len(modes: usize) -> usize {
    VEHICLE_STATE + MODE_STATE * modes
}

/// Index of the chart quaternion of mode `j` in a system of `modes` modes.
pub const fn chart_offset(modes: usize, j: usize) -> usize {
    dynamic_len(modes) + CHART_STATE * j
}

/// Number of modes of a state of length `len`.
#[inline(always)]
pub const fn modes_of(len: usize) -> usize {
    (len - VEHICLE_STATE) / (MODE_STATE + CHART_STATE)
}

/// A state at rest for `modes` modes: identity attitude and charts, everything else zero.
pub fn rest_state<T: RealField + Copy>(modes: usize) -> Vec<T> {
    let mut x = vec![T::zero(); state_len(modes)];
    x[6] = T::one();
    for j in 0..modes {
        x[chart_offset(modes, j)] = T::one();
    }
    x
}

/// The initial state of a system: a pendulum's chart is the identity (the lateral offset as
/// given) unless the rod starts beyond [`RECENTRE_AT`] or its direction is given, in which case
/// the chart is centred on the rod.
pub fn initial_state(system: &System) -> Vec<f64> {
    let q = system.attitude.quaternion();
    let n = system.modes.len();
    let mut x = rest_state::<f64>(n);
    x[..3].copy_from_slice(system.position.as_slice());
    x[3..6].copy_from_slice(system.velocity.as_slice());
    x[6..10].copy_from_slice(&[q.w, q.i, q.j, q.k]);
    x[10..13].copy_from_slice(system.rates.as_slice());
    for (j, m) in system.modes.iter().enumerate() {
        let o = mode_offset(j);
        match (m.analogy, m.rod) {
            (Analogy::Pendulum, Some(rod)) => {
                let (chart, qd) = chart_on(&rod, &m.initial_rod_velocity());
                x[chart_offset(n, j)..chart_offset(n, j) + 4].copy_from_slice(&chart);
                x[o + 2..o + 4].copy_from_slice(&qd);
            }
            _ => x[o..o + 4].copy_from_slice(&[
                m.displacement[0],
                m.displacement[1],
                m.velocity[0],
                m.velocity[1],
            ]),
        }
    }
    x
}

/// A chart centred on the unit rod direction `rod` (B), as a quaternion `[w, x, y, z]`, and the
/// coordinate rates `(ẏ, ż)` there of the bob's velocity `rod_velocity` relative to B.
pub(crate) fn chart_on(rod: &Vector3<f64>, rod_velocity: &Vector3<f64>) -> ([f64; 4], [f64; 2]) {
    let centre = -Vector3::x();
    let r = UnitQuaternion::rotation_between(&centre, rod).unwrap_or_else(|| {
        // Straight up: half a turn about z_b.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    });
    let local = r.inverse_transform_vector(rod_velocity);
    let q = r.quaternion();
    ([q.w, q.i, q.j, q.k], [local[1], local[2]])
}

/// Re-centres every pendulum chart of `x` whose `|(y, z)|` is above [`RECENTRE_AT`]`·L` on the
/// rod (see the module documentation); `true` if any was. The bob's position and velocity in B
/// are unchanged.
pub fn recentre_charts(system: &System, x: &mut [f64]) -> bool {
    let n = system.modes.len();
    let mut any = false;
    for (j, mode) in system.modes.iter().enumerate() {
        if mode.analogy != Analogy::Pendulum || mode.mass == 0.0 {
            continue;
        }
        let o = mode_offset(j);
        let (y, z) = (x[o], x[o + 1]);
        let limit = RECENTRE_AT * mode.length;
        if y * y + z * z <= limit * limit {
            continue;
        }
        let c = chart_offset(n, j);
        let md = mode_inputs(mode, x, j);
        let kin = slosh::kinematics(Analogy::Pendulum, &md);
        let rod = (kin.position - mode.anchor) / mode.length;
        let chart = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            x[c],
            x[c + 1],
            x[c + 2],
            x[c + 3],
        ));
        // The rod and the velocity in the chart's own frame, re-centred there.
        let (local, qd) = chart_on(
            &chart.inverse_transform_vector(&rod).normalize(),
            &chart.inverse_transform_vector(&kin.velocity),
        );
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            local[0], local[1], local[2], local[3],
        ));
        let q = (chart * r).into_inner();
        x[c..c + 4].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        x[o..o + 4].copy_from_slice(&[0.0, 0.0, qd[0], qd[1]]);
        any = true;
    }
    any
}

/// The lateral displacement `(y, z)` of docs/model.md (MSD: offset from `position`; pendulum: bob −
/// hinge, in B) and its rate, of mode `j` at state `x`: defined for every rod direction.
pub fn lateral(mode: &Mode, x: &[f64], j: usize) -> ([f64; 2], [f64; 2]) {
    let md = mode_inputs(mode, x, j);
    if mode.analogy == Analogy::Msd {
        return ([md.y, md.z], [md.y_dot, md.z_dot]);
    }
    let kin = slosh::kinematics(mode.analogy, &md);
    let d = kin.position - mode.anchor;
    ([d[1], d[2]], [kin.velocity[1], kin.velocity[2]])
}

/// Rotation matrix `R(q)` (body → inertial) of a possibly unnormalised quaternion `[w, x, y, z]`:
/// the rotation of `q/|q|`, computed with one division and no square root (`s = 2/|q|²`).
#[inline(always)]
pub fn rotation<T: RealField + Copy>(q: &[T]) -> Matrix3<T> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let one = T::one();
    let s: T = convert::<f64, T>(2.0) / (w * w + x * x + y * y + z * z);
    Matrix3::new(
        one - s * (y * y + z * z),
        s * (x * y - w * z),
        s * (x * z + w * y),
        s * (x * y + w * z),
        one - s * (x * x + z * z),
        s * (y * z - w * x),
        s * (x * z - w * y),
        s * (y * z + w * x),
        one - s * (x * x + y * y),
    )
}

/// Per-mode results of the elimination, kept for back-substitution.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ModeScratch<T: nalgebra::Scalar> {
    /// `M_qq⁻¹ M_qv`, `M_qq⁻¹ f_q` and `det M_qq`, as the generated elimination left them.
    pub(crate) elimination: ModeElimination<T>,
    /// The mode's accelerations `q̈` once solved.
    pub qdd: [T; 2],
}

impl<T: RealField + Copy> Default for ModeScratch<T> {
    fn default() -> Self {
        ModeScratch {
            elimination: ModeElimination::zeros(),
            qdd: [T::zero(); 2],
        }
    }
}

/// Why the right-hand side could not be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A trial state took a pendulum 90° or more from the centre of its chart (a step too long
    /// for the swing; the integrator shortens it).
    #[error("pendulum mode {mode} left its chart (90° from the chart's centre within one step)")]
    OffChart {
        /// Mode index.
        mode: usize,
    },
    /// The assembled mass matrix is singular (a model variant that removes too much).
    #[error("the mass matrix is singular")]
    Singular,
}

/// The generated inputs of mode `j` at state `x` (a pendulum's chart read from the state).
#[inline(always)]
pub fn mode_inputs<T: RealField + Copy>(mode: &Mode, x: &[T], j: usize) -> ModeInputs<T> {
    let o = mode_offset(j);
    let chart = match mode.analogy {
        Analogy::Pendulum => {
            let c = chart_offset(modes_of(x.len()), j);
            rotation(&x[c..c + 4])
        }
        Analogy::Msd => Matrix3::identity(),
    };
    ModeInputs {
        chart,
        m: convert(mode.mass),
        k: convert(mode.stiffness),
        c: convert(mode.damping),
        anchor: mode.anchor.map(convert),
        length: convert(mode.length),
        y: x[o],
        z: x[o + 1],
        y_dot: x[o + 2],
        z_dot: x[o + 3],
    }
}

/// The generated vehicle inputs at time `t` and state `x`, `r` being [`rotation`] of its attitude;
/// `held`, what a sampled controller holds at `t` (`None`: continuous control or none).
#[inline(always)]
pub fn vehicle_inputs<T: RealField + Copy>(
    system: &System,
    t: f64,
    x: &[T],
    r: &Matrix3<T>,
    held: Option<&Held>,
) -> VehicleInputs<T> {
    let g_b = r.transpose() * system.gravity.map(convert::<f64, T>);
    let omega = Vector3::new(x[10], x[11], x[12]);
    let magnitude = system.thrust.at(t);
    let mut torque = Vector3::from(system.torque.at(t));
    // Closed loop: the gimbal turns the engine by the PD law of the state (crate::model::control), or
    // by the actuator following a sampled controller's held command.
    let direction = match (system.control.as_ref(), held) {
        (Some(c), Some(h)) => {
            torque += h.torque();
            c.gimbal
                .is_some()
                .then(|| crate::model::control::direction(h.angles(c, t)).map(convert::<f64, T>))
        }
        (Some(c), None) => c.thrust_direction(t, &x[6..10], &omega),
        (None, _) => None,
    };
    let thrust = match direction {
        Some(direction) => direction * convert::<f64, T>(magnitude),
        None => (system.thrust_direction * magnitude).map(convert),
    };
    VehicleInputs {
        omega,
        g: g_b,
        m0: convert(system.mass),
        c0: system.cg.map(convert),
        j0: system.inertia.map(convert),
        thrust,
        thrust_point: system.thrust_point.map(convert),
        torque: torque.map(convert),
    }
}

/// Solves `m u = b` by LU without pivoting (the mass matrix is positive-definite in the full
/// model and close to it in every reduced one), on plain arrays so that the loops unroll.
/// Returns `None` on a vanishing pivot.
// Inlined always, as the generated elimination is (see `eom_macros`' expansion): the blocks then
// stay in registers between assembly, solve and back-substitution.
#[inline(always)]
pub(crate) fn solve6<T: RealField + Copy>(
    m: &SMatrix<T, 6, 6>,
    b: &SVector<T, 6>,
) -> Option<SVector<T, 6>> {
    let tiny: T = convert(1e-300);
    let mut a: [[T; 6]; 6] = [[T::zero(); 6]; 6];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, e) in row.iter_mut().enumerate() {
            *e = m[(r, c)];
        }
    }
    let mut x: [T; 6] = [b[0], b[1], b[2], b[3], b[4], b[5]];
    let mut inv_pivot = [T::zero(); 6];
    for k in 0..6 {
        let pivot = a[k][k];
        if pivot.abs().partial_cmp(&tiny) != Some(Ordering::Greater) {
            return None;
        }
        let inv = T::one() / pivot;
        inv_pivot[k] = inv;
        let pivot_row = a[k];
        let xk = x[k];
        for i in k + 1..6 {
            let l = a[i][k] * inv;
            for j in k + 1..6 {
                a[i][j] -= l * pivot_row[j];
            }
            x[i] -= l * xk;
        }
    }
    for k in (0..6).rev() {
        let mut acc = x[k];
        for j in k + 1..6 {
            acc -= a[k][j] * x[j];
        }
        x[k] = acc * inv_pivot[k];
    }
    Some(SVector::<T, 6>::from(x))
}

/// Solves the coupled equations for the given vehicle inputs (from [`vehicle_inputs`], or e.g. with
/// a thrust direction that a control law computes from the state, in dual numbers for an exact
/// linearisation): returns `u̇_v = (a_O, ω̇)` (B) and leaves each mode's `q̈` in its scratch entry.
pub(crate) fn accelerations_from<T: RealField + Copy, S: TermSource>(
    system: &System,
    terms: S,
    v: &VehicleInputs<T>,
    x: &[T],
    scratch: &mut [ModeScratch<T>],
) -> Result<SVector<T, 6>, DynamicsError> {
    condense_and_solve(system, terms, v, x, scratch, None, None)
}

/// Mode `j`'s inputs at `x`, or why they are outside the model (a pendulum 90° or more from
/// the centre of its chart).
#[inline(always)]
pub(crate) fn checked_mode_inputs<T: RealField + Copy>(
    mode: &Mode,
    x: &[T],
    j: usize,
) -> Result<ModeInputs<T>, DynamicsError> {
    let md = mode_inputs(mode, x, j);
    let lateral = md.y * md.y + md.z * md.z;
    if mode.analogy == Analogy::Pendulum
        && lateral.partial_cmp(&(md.length * md.length)) != Some(Ordering::Less)
    {
        return Err(DynamicsError::OffChart { mode: j });
    }
    Ok(md)
}

/// As [`checked_mode_inputs`], with the damping coefficient of the mode's law at the state, if
/// it has one ([`crate::model::mode::AmplitudeLaw::growth`] added to the linear part): `δ` and
/// `δ̇` the lateral displacement and rate of [`lateral`], `ω` the mode's natural frequency now
/// (an MSD's `√(k/m)`, a pendulum's `√(k3/L)` with the proper acceleration `k3 = |F|/m` of the
/// thrust in `v` over the system's whole mass).
#[inline(always)]
pub(crate) fn damped_mode_inputs<T: RealField + Copy>(
    system: &System,
    v: &VehicleInputs<T>,
    k3: &mut Option<T>,
    mode: &Mode,
    x: &[T],
    j: usize,
) -> Result<ModeInputs<T>, DynamicsError> {
    let mut md = checked_mode_inputs(mode, x, j)?;
    let Some(law) = mode.law else {
        return Ok(md);
    };
    md.c += match mode.analogy {
        Analogy::Msd => {
            let d2 = md.y * md.y + md.z * md.z;
            let v2 = md.y_dot * md.y_dot + md.z_dot * md.z_dot;
            law.msd_growth(md.m, md.k, d2, v2)
        }
        Analogy::Pendulum => {
            // The proper acceleration, once per evaluation.
            let k3 =
                *k3.get_or_insert_with(|| v.thrust.norm() / convert::<f64, T>(system.total_mass()));
            let [d2, v2] = pendulum_lateral(&md);
            law.pendulum_growth(md.m, k3.max(T::zero()), md.length, d2, v2)
        }
    };
    Ok(md)
}

/// A pendulum's lateral displacement and velocity (squared norms, rows y and z of B) from its
/// inputs: the bob at `chart · (−s, y, z)`, `s = √(L² − y² − z²)`, moving at
/// `chart · ((y ẏ + z ż)/s, ẏ, ż)`. While the chart is not turned off `x_b` (its first column
/// has no y or z: the rod near `−x_b`, the usual case) `s` is not needed.
#[inline(always)]
fn pendulum_lateral<T: RealField + Copy>(md: &ModeInputs<T>) -> [T; 2] {
    let (y, z, yd, zd) = (md.y, md.z, md.y_dot, md.z_dot);
    let c = &md.chart;
    let (mut dy, mut dz) = (c[(1, 1)] * y + c[(1, 2)] * z, c[(2, 1)] * y + c[(2, 2)] * z);
    let (mut vy, mut vz) = (
        c[(1, 1)] * yd + c[(1, 2)] * zd,
        c[(2, 1)] * yd + c[(2, 2)] * zd,
    );
    if c[(1, 0)] != T::zero() || c[(2, 0)] != T::zero() {
        let s = (md.length * md.length - y * y - z * z).sqrt();
        let s_dot = (y * yd + z * zd) / s;
        dy -= c[(1, 0)] * s;
        dz -= c[(2, 0)] * s;
        vy += c[(1, 0)] * s_dot;
        vz += c[(2, 0)] * s_dot;
    }
    [dy * dy + dz * dz, vy * vy + vz * vz]
}

/// An error when a mode's `M_qq` is singular.
#[inline(always)]
pub(crate) fn check_regular<T: RealField + Copy>(
    e: &ModeElimination<T>,
) -> Result<(), DynamicsError> {
    let tiny: T = convert(1e-300);
    if e.det.abs().partial_cmp(&tiny) != Some(Ordering::Greater) {
        return Err(DynamicsError::Singular);
    }
    Ok(())
}

/// The vehicle's own blocks `(M_vv, f_v)`, its mass block as assembled once when given.
#[inline(always)]
fn vehicle_system<T: RealField + Copy, S: TermSource>(
    terms: S,
    v: &VehicleInputs<T>,
    vehicle_mass: Option<&SMatrix<T, 6, 6>>,
) -> (SMatrix<T, 6, 6>, SVector<T, 6>) {
    let mut f_v = SVector::<T, 6>::zeros();
    let s_vv = match vehicle_mass {
        Some(m) => {
            slosh::vehicle_forcing(terms, v, &mut f_v);
            *m
        }
        None => {
            let mut m = SMatrix::<T, 6, 6>::zeros();
            slosh::vehicle(terms, v, &mut m, &mut f_v);
            m
        }
    };
    (s_vv, f_v)
}

/// One mode's share of the condensed vehicle system: `S_j = M_vv,j − M_vq,j M_qq⁻¹ M_qv` and
/// `F_j = f_v,j − M_vq,j M_qq⁻¹ f_q`.
///
/// With the mode's accelerations back-substituted, `q̈ = M_qq⁻¹ (f_q − M_qv u̇_v)`, the mode's
/// share of the vehicle residual is `M_vv,j u̇_v + M_vq,j q̈ − f_v,j = S_j u̇_v − F_j`: what the
/// vehicle does to the slosh mass. The load of the mass on the vehicle is its opposite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeShare<T: nalgebra::Scalar> {
    /// `S_j` (6×6; rows force then moment about O, columns `a_O` then `ω̇`).
    pub s: SMatrix<T, 6, 6>,
    /// `F_j` (6).
    pub f: SVector<T, 6>,
}

/// Condenses every mode into the vehicle's 6×6 system, solves it and back-substitutes each
/// mode. With `shares`, each mode's share is also kept there (eliminated into zeros, then added),
/// for the loads; without, it is eliminated straight into the sum, the right-hand side's path.
#[inline(always)]
fn condense_and_solve<T: RealField + Copy, S: TermSource>(
    system: &System,
    terms: S,
    v: &VehicleInputs<T>,
    x: &[T],
    scratch: &mut [ModeScratch<T>],
    mut shares: Option<&mut [ModeShare<T>]>,
    vehicle_mass: Option<&SMatrix<T, 6, 6>>,
) -> Result<SVector<T, 6>, DynamicsError> {
    let v = *v;
    // The vehicle's own blocks, then every mode eliminated into them by the generated code
    // (closed form for a named variant).
    let (mut s_vv, mut f_v) = vehicle_system(terms, &v, vehicle_mass);
    let mut k3 = None;
    for (j, (mode, s)) in system.modes.iter().zip(scratch.iter_mut()).enumerate() {
        if mode.mass == 0.0 {
            // A dry tank's mode: no mass, no share.
            if let Some(shares) = shares.as_deref_mut() {
                shares[j].s.fill(T::zero());
                shares[j].f.fill(T::zero());
            }
            continue;
        }
        let md = damped_mode_inputs(system, &v, &mut k3, mode, x, j)?;
        let e = &mut s.elimination;
        match shares.as_deref_mut() {
            None => slosh::eliminate(mode.analogy, terms, &v, &md, &mut s_vv, &mut f_v, e),
            Some(shares) => {
                let share = &mut shares[j];
                share.s.fill(T::zero());
                share.f.fill(T::zero());
                slosh::eliminate(mode.analogy, terms, &v, &md, &mut share.s, &mut share.f, e);
                s_vv += share.s;
                f_v += share.f;
            }
        }
        check_regular(e)?;
    }
    let u = solve6(&s_vv, &f_v).ok_or(DynamicsError::Singular)?;
    for (s, mode) in scratch.iter_mut().zip(&system.modes) {
        s.qdd = if mode.mass == 0.0 {
            [T::zero(); 2]
        } else {
            let qdd = s.elimination.accelerations(&u);
            [qdd[0], qdd[1]]
        };
    }
    Ok(u)
}

/// Writes `ẋ` from the solved accelerations: `ṗ = v`, `v̇ = R a_O`, `q̇ = ½ q ⊗ (0, ω)`,
/// `ω̇`, per mode `(ẏ, ż, ÿ, z̈)` and zero for the charts — the kinematics every formulation
/// shares.
#[inline(always)]
pub(crate) fn write_derivative<T: RealField + Copy>(
    x: &[T],
    r: &Matrix3<T>,
    u: &SVector<T, 6>,
    mode_accelerations: impl Iterator<Item = [T; 2]>,
    dx: &mut [T],
) {
    let a_n = r * Vector3::new(u[0], u[1], u[2]);
    let half: T = convert(0.5);
    let (w, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
    let (p, q, rr) = (x[10], x[11], x[12]);
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = a_n[0];
    dx[4] = a_n[1];
    dx[5] = a_n[2];
    dx[6] = -half * (qx * p + qy * q + qz * rr);
    dx[7] = half * (w * p + qy * rr - qz * q);
    dx[8] = half * (w * q + qz * p - qx * rr);
    dx[9] = half * (w * rr + qx * q - qy * p);
    dx[10] = u[3];
    dx[11] = u[4];
    dx[12] = u[5];
    for (j, qdd) in mode_accelerations.enumerate() {
        let o = mode_offset(j);
        dx[o] = x[o + 2];
        dx[o + 1] = x[o + 3];
        dx[o + 2] = qdd[0];
        dx[o + 3] = qdd[1];
    }
    // The charts are constant over a step.
    let n = modes_of(x.len());
    for d in &mut dx[dynamic_len(n)..] {
        *d = T::zero();
    }
}

/// Renormalises the attitude quaternion of a state (after an accepted step).
pub fn normalise_attitude(x: &mut [f64]) {
    let norm = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
    for q in &mut x[6..10] {
        *q /= norm;
    }
}

/// What one slosh mode does to the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SloshLoad {
    /// Force on the vehicle, B (N).
    pub force: Vector3<f64>,
    /// Moment on the vehicle about O, B (N·m).
    pub moment: Vector3<f64>,
}

impl SloshLoad {
    /// No force, no moment.
    pub const ZERO: SloshLoad = SloshLoad {
        force: Vector3::new(0.0, 0.0, 0.0),
        moment: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A load from the six vehicle rows `(force; moment)`.
    pub fn from_rows(rows: &SVector<f64, 6>) -> Self {
        SloshLoad {
            force: rows.fixed_rows::<3>(0).into(),
            moment: rows.fixed_rows::<3>(3).into(),
        }
    }
}

/// A [`System`] with a term source: the multibody right-hand side, a [`Plant`] (an
/// [`crate::solve::integrate::OdeSystem`] on `f64` through [`crate::solve::plant`]).
pub struct Dynamics<'a, S: TermSource> {
    system: &'a System,
    terms: S,
    scratch: Vec<ModeScratch<f64>>,
    /// Each mode's share of the condensed system, kept by [`Dynamics::loads`].
    shares: Vec<ModeShare<f64>>,
    /// Each mode's share as factors, kept by [`Dynamics::loads`] for a named variant.
    factors: Vec<ShareFactors<f64>>,
    /// The vehicle's own mass block, assembled once: it reads only the vehicle's mass, centre of
    /// mass and inertia (`slosh::VEHICLE_MASS_READS`), which are constant over a run without
    /// tanks.
    vehicle_mass: SMatrix<f64, 6, 6>,
    /// With tanks: the system as it is at the time of the last evaluation (the tanks' modes and
    /// the rigid body follow the fill, [`System::tanks_at`]); the mass block is then assembled
    /// at every evaluation.
    live: Option<Box<System>>,
    /// The time table's interval of the last evaluation (where the next lookup starts).
    interval: usize,
    /// With a sampled controller: what it holds, sample by sample.
    sampler: Option<Sampler>,
}

impl<'a, S: TermSource> Dynamics<'a, S> {
    /// Prepares the right-hand side (allocates the scratch once).
    pub fn new(system: &'a System, terms: S) -> Self {
        let x0 = initial_state(system);
        let v0 = vehicle_inputs(system, 0.0, &x0, &rotation(&x0[6..10]), None);
        let mut vehicle_mass = SMatrix::zeros();
        slosh::vehicle(terms, &v0, &mut vehicle_mass, &mut SVector::zeros());
        Dynamics {
            vehicle_mass,
            live: (!system.tanks.is_empty() || system.follows_acceleration())
                .then(|| Box::new(system.clone())),
            interval: 0,
            sampler: Sampler::for_control(system.control.as_ref()),
            factors: vec![ShareFactors::zeros(); system.modes.len()],
            system,
            terms,
            scratch: vec![ModeScratch::default(); system.modes.len()],
            shares: vec![
                ModeShare {
                    s: SMatrix::zeros(),
                    f: SVector::zeros(),
                };
                system.modes.len()
            ],
        }
    }

    /// Hands over a sampled controller's state (a host stepping the system keeps it between
    /// its steps: [`crate::solve::stepper`]).
    pub fn set_sampler(&mut self, sampler: Sampler) {
        self.sampler = Some(sampler);
    }

    /// Takes the sampled controller's state back.
    pub fn take_sampler(&mut self) -> Option<Sampler> {
        self.sampler.take()
    }

    /// With tanks, brings the live system to time `t`.
    #[inline]
    fn refresh(&mut self, t: f64) {
        if let Some(live) = self.live.as_deref_mut() {
            match &self.system.tank_times {
                Some(table) => {
                    self.system
                        .tanks_from_table(table, t, live, &mut self.interval);
                    if self.system.follows_acceleration() {
                        let a = self.system.nominal_acceleration(t);
                        self.system.follow_acceleration(a, live);
                    }
                }
                None => {
                    self.system.tanks_at(t, live);
                }
            }
        }
    }

    /// `ẋ = f(t, x)`.
    pub fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), DynamicsError> {
        self.refresh(t);
        let system = self.live.as_deref().unwrap_or(self.system);
        // The vehicle's mass properties change only with tanks.
        let vehicle_mass = self.system.tanks.is_empty().then_some(&self.vehicle_mass);
        let r = rotation(&x[6..10]);
        let held = self.sampler.as_ref().and_then(Sampler::current);
        let v = vehicle_inputs(system, t, x, &r, held);
        let u = condense_and_solve(
            system,
            self.terms,
            &v,
            x,
            &mut self.scratch,
            None,
            vehicle_mass,
        )?;
        write_derivative(x, &r, &u, self.scratch.iter().map(|s| s.qdd), dx);
        if self.live.is_some() {
            // A dry tank's modes stand still.
            for (j, m) in system.modes.iter().enumerate() {
                if m.mass == 0.0 {
                    dx[mode_offset(j)..mode_offset(j) + 4].fill(0.0);
                }
            }
        }
        Ok(())
    }

    /// The per-mode loads on the vehicle at `(t, x)`: force (B, N) and moment about O (B, N·m).
    ///
    /// Each is minus the mode's share of the vehicle residual, `F_j − S_j u̇_v` (see
    /// `ModeShare`), from the same elimination as the right-hand side: one solve per call. For a
    /// named variant the generated elimination leaves each share as its factors,
    /// `S_j = a bᵀ`, and a load costs `F_j − a (bᵀu̇_v)`; any other term set keeps the 6×6 shares.
    pub fn loads(&mut self, t: f64, x: &[f64]) -> Result<Vec<SloshLoad>, DynamicsError> {
        let mut out = vec![SloshLoad::ZERO; self.system.modes.len()];
        self.loads_into(t, x, &mut out)?;
        Ok(out)
    }

    /// As [`Dynamics::loads`], written into `out` (one entry per mode), without allocating.
    pub fn loads_into(
        &mut self,
        t: f64,
        x: &[f64],
        out: &mut [SloshLoad],
    ) -> Result<(), DynamicsError> {
        self.refresh(t);
        let r = rotation(&x[6..10]);
        let held = self.sampler.as_ref().and_then(|s| s.at(t));
        let v = vehicle_inputs(self.live.as_deref().unwrap_or(self.system), t, x, &r, held);
        if let Some(u) = self.factored(&v, x)? {
            let system = self.live.as_deref().unwrap_or(self.system);
            for ((fac, load), mode) in self.factors.iter().zip(out).zip(&system.modes) {
                *load = if mode.mass == 0.0 {
                    SloshLoad::ZERO
                } else {
                    SloshLoad::from_rows(&fac.load(&u))
                };
            }
            return Ok(());
        }
        self.loads_from_shares(&v, x, out)
    }

    /// The loads from each mode's 6×6 share kept during the solve: any term set.
    fn loads_from_shares(
        &mut self,
        v: &VehicleInputs<f64>,
        x: &[f64],
        out: &mut [SloshLoad],
    ) -> Result<(), DynamicsError> {
        let n = self.system.modes.len();
        let shares = &mut self.shares[..n];
        let u = condense_and_solve(
            self.live.as_deref().unwrap_or(self.system),
            self.terms,
            v,
            x,
            &mut self.scratch,
            Some(&mut *shares),
            self.system.tanks.is_empty().then_some(&self.vehicle_mass),
        )?;
        for (share, load) in shares.iter().zip(out) {
            *load = SloshLoad::from_rows(&(share.f - share.s * u));
        }
        Ok(())
    }

    /// The condensed solve with every mode's share kept as factors (`factors`), when the term
    /// set is a named variant whose shares are all rank one or zero: then a load is
    /// `F_j − a (bᵀu̇)` instead of a product with a kept 6×6 share. `None` otherwise.
    fn factored(
        &mut self,
        v: &VehicleInputs<f64>,
        x: &[f64],
    ) -> Result<Option<SVector<f64, 6>>, DynamicsError> {
        let system = self.live.as_deref().unwrap_or(self.system);
        let vehicle_mass = self.system.tanks.is_empty().then_some(&self.vehicle_mass);
        let (mut s_vv, mut f_v) = vehicle_system(self.terms, v, vehicle_mass);
        let mut k3 = None;
        let modes = system.modes.iter().zip(&mut self.scratch);
        for (j, ((mode, s), fac)) in modes.zip(&mut self.factors).enumerate() {
            if mode.mass == 0.0 {
                continue;
            }
            let md = damped_mode_inputs(system, v, &mut k3, mode, x, j)?;
            let e = &mut s.elimination;
            let kept = slosh::eliminate_factored(
                mode.analogy,
                self.terms,
                v,
                &md,
                &mut s_vv,
                &mut f_v,
                e,
                fac,
            );
            if !kept {
                return Ok(None);
            }
            check_regular(e)?;
        }
        solve6(&s_vv, &f_v).ok_or(DynamicsError::Singular).map(Some)
    }
}

/// A model's right-hand side `ẋ = f(t, x)` with what a run needs of it: its state's size, the
/// steps after an accepted step (projection, a chart's re-centring, a sampled controller's
/// reading), and what each slosh mode does to the vehicle. The multibody [`Dynamics`] and the
/// integrated formulation are plants; [`crate::solve::plant`] makes any plant the integrators'
/// [`crate::solve::integrate::OdeSystem`].
pub trait Plant {
    /// The system the plant runs (its modes size the state).
    fn plant_system(&self) -> &System;
    /// State dimension ([`state_len`]).
    fn dim(&self) -> usize {
        state_len(self.plant_system().modes.len())
    }
    /// The leading components that evolve ([`dynamic_len`]); the charts after them are constant
    /// over a step.
    fn dynamic_dim(&self) -> usize {
        dynamic_len(self.plant_system().modes.len())
    }
    /// Writes `f(t, x)` into `dx`.
    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), DynamicsError>;
    /// After an accepted step: renormalises the attitude quaternion.
    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
    /// After an accepted step: re-centres the pendulums' charts on their rods when they have
    /// swung far; `true` if one was.
    fn recentre(&mut self, x: &mut [f64]) -> bool;
    /// At `t = 0` and at every stop: a sampled controller reads the state; `true` if what it
    /// holds changed.
    fn sample(&mut self, t: f64, x: &[f64]) -> bool;
    /// The next instant after `t` where the right-hand side kinks (a sampled actuator's rate
    /// limit letting go).
    fn next_kink(&self, _t: f64) -> Option<f64> {
        None
    }

    /// The per-mode loads on the vehicle at `(t, x)`, written into `out` (one entry per mode).
    fn slosh_loads(
        &mut self,
        t: f64,
        x: &[f64],
        out: &mut [SloshLoad],
    ) -> Result<(), DynamicsError>;

    /// The sampled controller's history of the run (`None`: continuous control or none).
    fn sampler(&self) -> Option<&Sampler> {
        None
    }

    /// With tanks, the system as the last evaluation or load saw it (its modes and rigid body
    /// at that time); `None` for a plant that keeps none.
    fn live(&self) -> Option<&System> {
        None
    }
}

impl<S: TermSource> Plant for Dynamics<'_, S> {
    fn plant_system(&self) -> &System {
        self.system
    }

    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), DynamicsError> {
        Dynamics::eval(self, t, x, dx)
    }

    fn recentre(&mut self, x: &mut [f64]) -> bool {
        recentre_charts(self.live.as_deref().unwrap_or(self.system), x)
    }

    fn sample(&mut self, t: f64, x: &[f64]) -> bool {
        match (self.sampler.as_mut(), self.system.control.as_ref()) {
            (Some(s), Some(c)) => s.sample(c, t, x),
            _ => false,
        }
    }

    fn next_kink(&self, t: f64) -> Option<f64> {
        let held = self.sampler.as_ref()?.current()?;
        held.kink_after(self.system.control.as_ref()?, t)
    }

    fn slosh_loads(
        &mut self,
        t: f64,
        x: &[f64],
        out: &mut [SloshLoad],
    ) -> Result<(), DynamicsError> {
        self.loads_into(t, x, out)
    }

    fn sampler(&self) -> Option<&Sampler> {
        self.sampler.as_ref()
    }

    fn live(&self) -> Option<&System> {
        self.live.as_deref()
    }
}

/// Mechanical invariants of one state.
///
/// Kinetic energy and momenta are those of the state's motion, whatever the model; the spring
/// energy and the damping power follow the system's term set (`spring` or `damping` off: none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Invariants {
    /// Kinetic energy about the system centre of mass plus spring energy (J).
    pub energy: f64,
    /// Angular momentum about the system centre of mass, N components (N·m·s).
    pub angular_momentum: Vector3<f64>,
    /// Linear momentum, N components (N·s).
    pub linear_momentum: Vector3<f64>,
    /// Power of the slosh dampers (≤ 0) (W).
    pub damping_power: f64,
    /// System centre of mass, N (m).
    pub centre_of_mass: Vector3<f64>,
}

/// Energy, momenta and damping power of a state at time `t` (the time sets the thrust that a
/// pendulum's damping law reads its frequency from).
pub fn invariants(system: &System, t: f64, x: &[f64]) -> Invariants {
    let r = rotation(&x[6..10]);
    let v = vehicle_inputs(system, t, x, &r, None);
    let p_o = Vector3::new(x[0], x[1], x[2]);
    let v_o = Vector3::new(x[3], x[4], x[5]);
    let omega = Vector3::new(x[10], x[11], x[12]);
    let mut points = Vec::with_capacity(system.modes.len() + 1);
    points.push((
        system.mass,
        p_o + r * system.cg,
        v_o + r * omega.cross(&system.cg),
    ));
    let mut spring = 0.0;
    let mut damping_power = 0.0;
    for (j, mode) in system.modes.iter().enumerate() {
        if mode.mass == 0.0 {
            continue;
        }
        // Off the chart the state means nothing; the run has stopped there already.
        let md = damped_mode_inputs(system, &v, &mut None, mode, x, j)
            .unwrap_or_else(|_| mode_inputs(mode, x, j));
        let kin = slosh::kinematics(mode.analogy, &md);
        points.push((
            mode.mass,
            p_o + r * kin.position,
            v_o + r * (omega.cross(&kin.position) + kin.velocity),
        ));
        let rel2 = kin.velocity.norm_squared();
        // The damper's coefficient now (its law's at this state): `c` on the MSD's velocity, the
        // hinge's `c/L²` on the bob's.
        let coefficient = match mode.analogy {
            Analogy::Msd => md.c,
            Analogy::Pendulum => md.c / (mode.length * mode.length),
        };
        if mode.analogy == Analogy::Msd && system.terms.contains(Term::Spring) {
            spring += 0.5 * mode.stiffness * (md.y * md.y + md.z * md.z);
        }
        if system.terms.contains(Term::Damping) {
            damping_power -= coefficient * rel2;
        }
    }
    let total: f64 = points.iter().map(|p| p.0).sum();
    let cm = points.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / total;
    let vcm = points.iter().map(|p| p.2 * p.0).sum::<Vector3<f64>>() / total;
    let spin = system.inertia * omega;
    let mut kinetic = 0.5 * omega.dot(&spin);
    let mut h = r * spin;
    for (m, p, v) in &points {
        let (dp, dv) = (p - cm, v - vcm);
        kinetic += 0.5 * m * dv.norm_squared();
        h += (dp * *m).cross(&dv);
    }
    Invariants {
        energy: kinetic + spring,
        angular_momentum: h,
        linear_momentum: vcm * total,
        damping_power,
        centre_of_mass: cm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pendulum's damping law reads the bob's lateral motion from its chart by hand (the
    /// generated kinematics would also build the Jacobian, and cost the law its budget): it is
    /// the generated kinematics' `y` and `z` rows, on the identity chart and on turned ones.
    #[test]
    fn the_laws_pendulum_lateral_is_the_generated_kinematics() {
        use nalgebra::{Matrix3, UnitQuaternion, Vector3};
        let charts = [
            Matrix3::identity(),
            *UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7)
                .to_rotation_matrix()
                .matrix(),
            *UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 0.4))
                .to_rotation_matrix()
                .matrix(),
        ];
        for chart in charts {
            let md: ModeInputs<f64> = ModeInputs {
                chart,
                m: 2.0,
                k: 0.0,
                c: 0.0,
                anchor: Vector3::new(1.0, 0.2, -0.3),
                length: 0.8,
                y: 0.31,
                z: -0.22,
                y_dot: 0.5,
                z_dot: 0.7,
            };
            let kin = slosh::kinematics(Analogy::Pendulum, &md);
            let d = kin.position - md.anchor;
            let want = [
                d[1] * d[1] + d[2] * d[2],
                kin.velocity[1].powi(2) + kin.velocity[2].powi(2),
            ];
            let got = pendulum_lateral(&md);
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-15, "{chart}: {got:?} against {want:?}");
            }
        }
    }

    /// `Dynamics` assembles the vehicle's own mass block once per run. That is right only
    /// because the block reads nothing that changes during a run: the vehicle's mass, centre of
    /// mass and inertia, which a `System` holds constant.
    #[test]
    fn the_vehicle_mass_block_reads_only_what_a_run_holds_constant() {
        assert_eq!(slosh::VEHICLE_MASS_READS, ["c0", "j0", "m0"]);
    }

    /// For every named variant with a rank-one share the loads come from the factored shares, and
    /// they equal the
    /// loads from the kept 6×6 shares to rounding, on a moving, rotating lander with an MSD and
    /// a pendulum displaced and swinging.
    #[test]
    fn factored_loads_equal_the_loads_from_kept_shares_in_every_variant() {
        let doc = serde_json::json!({
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0.05, 0.02, -0.01], "inertia": [[12000, 100, 0], [100, 15000, 50], [0, 50, 14000]]},
            "thrust": {"point": [-2, 0, 0], "magnitude": 30000},
            "torque": [100, 2000, -300],
            "slosh": [
                {"type": "msd", "mass": 400, "position": [0.4, 1.1, 0.2], "stiffness": 2000, "damping": 10,
                 "initial": {"displacement": [0.03, -0.02], "velocity": [0.05, 0.01]}},
                {"type": "pendulum", "mass": 350, "hinge": [1.1, -1.1, -0.2], "length": 0.5, "damping": 3,
                 "initial": {"displacement": [0.3, 0.2], "velocity": [-0.3, 0.2]}}
            ],
            "initial": {"position": [0, 0, 1500], "velocity": [10, 0, -30], "attitude": [0.7026398585198939, 0.10037712264569913, -0.7026398585198939, 0.050188561322849566], "rates": [0.1, 0.2, -0.05]},
            "duration": 1.0, "output_interval": 0.1
        });
        let system = crate::document::scenario::Scenario::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap();
        let x = initial_state(&system);
        for variant in slosh::VARIANTS {
            let mut d = Dynamics::new(&system, slosh::TermSet::from_bits(variant.bits));
            let r = rotation(&x[6..10]);
            let v = vehicle_inputs(&system, 0.3, &x, &r, None);
            // Rank one where every moment is the mass's arm times its force; `launch-vehicle`
            // drops terms from the slosh rows only, and `neutral-arms` keeps the pendulum's k3
            // lever (its rod's force at the hinge) with a neutral arm, so their shares are
            // general and kept 6×6.
            assert_eq!(
                d.factored(&v, &x).unwrap().is_some(),
                !["launch-vehicle", "neutral-arms"].contains(&variant.name),
                "{}: factored",
                variant.name
            );
            let mut fast = [SloshLoad::ZERO; 2];
            let mut kept = [SloshLoad::ZERO; 2];
            d.loads_into(0.3, &x, &mut fast).unwrap();
            d.loads_from_shares(&v, &x, &mut kept).unwrap();
            for (a, b) in fast.iter().zip(&kept) {
                let scale = b.force.norm() + b.moment.norm() + 1.0;
                let err = (a.force - b.force).norm() + (a.moment - b.moment).norm();
                assert!(err <= 1e-13 * scale, "{}: {a:?} vs {b:?}", variant.name);
            }
        }
    }
}
