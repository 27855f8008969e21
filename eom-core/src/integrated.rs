//! The "integrated dynamics" formulation of launch-vehicle practice, for comparison with the true
//! multibody system.
//!
//! Every slosh mass is lumped into the rigid vehicle at its neutral point `r` (the MSD's
//! `position`, a pendulum's `h − L x_b`): the vehicle is one rigid body of the total mass,
//! composite centre of mass and composite inertia. Each mode is driven by that body's motion
//! through its generated mode equation, and acts back on it only through
//!
//! * the **lateral** part of its relative inertial reaction, `S⊥ = P m (a_j − a_rigid(r))`
//!   (`P` drops the axial component; `a_rigid(r)` is the acceleration of the body point `r`,
//!   already carried by the lumped mass), applied at the analog's **attachment point**: the
//!   MSD's `r`, the pendulum's hinge `h`;
//! * with `offset_moment` on, the moment of the displaced mass's proper acceleration,
//!   `m δ × (a_O − g)` (the practice's explicit "k3" term).
//!
//! The true system instead applies the whole reaction at the mass itself (`r × S + δ × m(a_j − g)`).
//! For an MSD the attachment point is the mass's neutral point, so the two agree to second order
//! in the slosh amplitude. For a pendulum hung from above its mass (case (a)) the lateral
//! reaction acts one rod length `L` further forward: the extra moment `L x_b × S⊥ ≈ L m ω² δ =
//! m a δ` is the k3 moment a second time — the double counting this formulation exists to show.
//! With the hinge at the MSD point (case (b)) the arm is right again.
//!
//! `slosh_reaction` off removes the feedback altogether.

use crate::dynamics::{
    DynamicsError, MODE_STATE, Plant, SloshLoad, VEHICLE_STATE, mode_inputs, normalise_attitude,
    rotation, solve6, vehicle_inputs, write_derivative,
};
use crate::eom::slosh::{self, Analogy, Term, TermSet, TermSource};
use crate::integrate::{OdeSystem, SolveError};
use crate::scenario::System;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use std::cmp::Ordering;

/// The integrated formulation of a [`System`] with a term source, as an [`OdeSystem`].
pub struct Integrated<'a, S: TermSource> {
    system: &'a System,
    /// The rigid body with every slosh mass lumped at its neutral point.
    lumped: System,
    terms: S,
    /// Per mode, the last evaluation's feedback rows (residual form) and `q̈`.
    rows: Vec<Feedback>,
}

/// One mode's share of the integrated vehicle equations, in residual form `M_v u̇ + M_q q̈ − f`.
#[derive(Clone, Copy, Debug, Default)]
struct Feedback {
    m_v: SMatrix<f64, 6, 6>,
    m_q: SMatrix<f64, 6, 2>,
    f: SVector<f64, 6>,
    qdd: Vector2<f64>,
}

/// Neutral point of a mode (B).
fn neutral(mode: &crate::scenario::Mode) -> Vector3<f64> {
    match mode.analogy {
        Analogy::Msd => mode.anchor,
        Analogy::Pendulum => mode.anchor - Vector3::x() * mode.length,
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

impl<'a, S: TermSource> Integrated<'a, S> {
    /// Lumps the slosh masses into the vehicle.
    pub fn new(system: &'a System, terms: S) -> Self {
        let total = system.total_mass();
        let mut cg = system.cg * system.mass;
        for m in &system.modes {
            cg += neutral(m) * m.mass;
        }
        cg /= total;
        let parallel = |mass: f64, d: Vector3<f64>| {
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass
        };
        let mut inertia = system.inertia + parallel(system.mass, system.cg - cg);
        for m in &system.modes {
            inertia += parallel(m.mass, neutral(m) - cg);
        }
        let mut lumped = system.clone();
        lumped.mass = total;
        lumped.cg = cg;
        lumped.inertia = inertia;
        lumped.modes.clear();
        Integrated {
            system,
            lumped,
            terms,
            rows: vec![Feedback::default(); system.modes.len()],
        }
    }

    fn on(&self, term: Term) -> bool {
        TermSet::from_bits(self.terms.bits()).contains(term)
    }

    /// Solves the integrated equations at `(t, x)`: `u̇_v`, with each mode's feedback rows and
    /// `q̈` left in `self.rows`.
    fn accelerations(
        &mut self,
        t: f64,
        x: &[f64],
        r: &Matrix3<f64>,
    ) -> Result<SVector<f64, 6>, DynamicsError> {
        let v_lumped = vehicle_inputs(&self.lumped, t, x, r);
        let mut m_vv = SMatrix::<f64, 6, 6>::zeros();
        let mut f_v = SVector::<f64, 6>::zeros();
        slosh::vehicle(self.terms, &v_lumped, &mut m_vv, &mut f_v);
        // The modes feel the true vehicle inputs (the vehicle's own mass properties do not
        // enter the mode rows).
        let v = vehicle_inputs(self.system, t, x, r);
        let reaction = self.on(Term::SloshReaction);
        let (euler, centrifugal, offset) = (
            self.on(Term::Euler),
            self.on(Term::Centrifugal),
            self.on(Term::OffsetMoment),
        );
        let lateral = Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0));
        let mut couplings = Vec::with_capacity(self.system.modes.len());
        for (j, mode) in self.system.modes.iter().enumerate() {
            let md = mode_inputs(mode, x, j);
            if mode.analogy == Analogy::Pendulum
                && (md.y * md.y + md.z * md.z).partial_cmp(&(md.length * md.length))
                    != Some(Ordering::Less)
            {
                return Err(DynamicsError::RodHorizontal { mode: j });
            }
            let (mut share_m, mut share_f) =
                (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
            let cpl = slosh::mode(
                mode.analogy,
                self.terms,
                &v,
                &md,
                &mut share_m,
                &mut share_f,
            );
            let mut fb = Feedback::default();
            if reaction {
                // The mass's translation residual m (a_j − g) minus its rigid part at r,
                // m (a_O + ω̇×r + ω×(ω×r) − g), with the same terms on.
                let rn = neutral(mode);
                let m = mode.mass;
                let mut rig_m = SMatrix::<f64, 3, 6>::zeros();
                rig_m
                    .fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&(Matrix3::identity() * m));
                if euler {
                    rig_m
                        .fixed_view_mut::<3, 3>(0, 3)
                        .copy_from(&(-skew(&rn) * m));
                }
                let mut rig_f = v.g * m;
                if centrifugal {
                    rig_f -= v.omega.cross(&v.omega.cross(&rn)) * m;
                }
                let s_m = lateral * (share_m.fixed_rows::<3>(0) - rig_m);
                let s_q = lateral * cpl.m_vq.fixed_rows::<3>(0);
                let s_f = lateral * (share_f.fixed_rows::<3>(0) - rig_f);
                let arm = skew(&mode.anchor);
                fb.m_v.fixed_rows_mut::<3>(0).copy_from(&s_m);
                fb.m_v.fixed_rows_mut::<3>(3).copy_from(&(arm * s_m));
                fb.m_q.fixed_rows_mut::<3>(0).copy_from(&s_q);
                fb.m_q.fixed_rows_mut::<3>(3).copy_from(&(arm * s_q));
                fb.f.fixed_rows_mut::<3>(0).copy_from(&s_f);
                fb.f.fixed_rows_mut::<3>(3).copy_from(&(arm * s_f));
                if offset {
                    let delta = slosh::kinematics(mode.analogy, &md).position - rn;
                    let d = skew(&delta) * m;
                    let mut block = fb.m_v.fixed_view_mut::<3, 3>(3, 0);
                    block += d;
                    let mut rows = fb.f.fixed_rows_mut::<3>(3);
                    rows += d * v.g;
                }
            }
            couplings.push((fb, cpl));
        }
        // Eliminate every mode's q̈ = M_qq⁻¹ (f_q − M_qv u̇) into the vehicle rows.
        let mut gains = Vec::with_capacity(couplings.len());
        for (fb, cpl) in &couplings {
            let inv = cpl.m_qq.try_inverse().ok_or(DynamicsError::Singular)?;
            let gain = inv * cpl.m_qv;
            let free = inv * cpl.f_q;
            m_vv += fb.m_v - fb.m_q * gain;
            f_v += fb.f - fb.m_q * free;
            gains.push((gain, free));
        }
        let u = solve6(&m_vv, &f_v).ok_or(DynamicsError::Singular)?;
        for (j, ((mut fb, _), (gain, free))) in couplings.into_iter().zip(gains).enumerate() {
            fb.qdd = free - gain * u;
            self.rows[j] = fb;
        }
        Ok(u)
    }
}

impl<S: TermSource> OdeSystem for Integrated<'_, S> {
    fn dim(&self) -> usize {
        VEHICLE_STATE + MODE_STATE * self.system.modes.len()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        let r = rotation(&x[6..10]);
        let u = self
            .accelerations(t, x, &r)
            .map_err(|e| SolveError::Dynamics(format!("{e} at t = {t} s")))?;
        write_derivative(
            x,
            &r,
            &u,
            self.rows.iter().map(|fb| [fb.qdd[0], fb.qdd[1]]),
            dx,
        );
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
}

impl<S: TermSource> Plant for Integrated<'_, S> {
    /// What each mode does to the vehicle in this formulation: minus its feedback residual (its
    /// lateral reaction at the attachment point and, with `offset_moment`, the k3 moment).
    fn slosh_loads(&mut self, t: f64, x: &[f64]) -> Result<Vec<SloshLoad>, DynamicsError> {
        let r = rotation(&x[6..10]);
        let u = self.accelerations(t, x, &r)?;
        Ok(self
            .rows
            .iter()
            .map(|fb| {
                let share = fb.m_v * u + fb.m_q * fb.qdd - fb.f;
                SloshLoad {
                    force: -Vector3::new(share[0], share[1], share[2]),
                    moment: -Vector3::new(share[3], share[4], share[5]),
                }
            })
            .collect())
    }
}
