//! The "integrated dynamics" formulation of launch-vehicle practice, for comparison with the true
//! multibody system.
//!
//! Every slosh mass is lumped into the rigid vehicle at its neutral point `r` (the MSD's
//! `position`, a pendulum's `h − L x_b`): the vehicle is one rigid body of the total mass,
//! composite centre of mass and composite inertia. Each mode is driven by that body's motion
//! through its generated mode equation, and acts back on it only through
//!
//! * the **lateral** part of its relative inertial reaction, `S⊥ = P (T − T_rigid(r))`: `T` is the
//!   mode's generated translation share `m (a_j − g)`, `T_rigid(r)` the generated rigid-body rows
//!   of a point mass `m` at `r` (already carried by the lumped body), `P` drops the axial
//!   component; applied at the analog's **attachment point**: the MSD's `r`, the pendulum's
//!   hinge `h`;
//! * the moment of the displaced mass, `R − r × T` (`R` the generated rotation share): with every
//!   term on `δ × m (a_j − g)`, whose `offset_moment` part `m δ × (a_O − g)` is the practice's
//!   explicit "k3" term — switching `offset_moment` off removes it here as everywhere.
//!
//! The true system instead applies the whole reaction at the mass itself (`r × T + δ × m(a_j − g)`).
//! For an MSD the attachment point is the mass's neutral point, so the two agree to second order
//! in the slosh amplitude. For a pendulum hung from above its mass (case (a)) the lateral
//! reaction acts one rod length `L` further forward: the extra moment `L x_b × S⊥ ≈ L m ω² δ =
//! m a δ` is the k3 moment a second time — the double counting this formulation exists to show.
//! With the hinge at the MSD point (case (b)) the arm is right again.
//!
//! Every row comes from the generated code; nothing of the physics is written again here.
//! `slosh_reaction` off removes the feedback altogether.

use crate::document::scenario::Lump;
use crate::eom::slosh::{self, Analogy, ModeElimination, Term, TermSet, TermSource};
use crate::model::control::sampled::{Held, Sampler};
use crate::model::dynamics::{
    DynamicsError, Plant, SloshLoad, check_regular, damped_mode_inputs, recentre_charts, rotation,
    solve6, vehicle_inputs, write_derivative,
};
use crate::model::system::System;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

/// The integrated formulation of a [`System`] with a term source, a [`Plant`].
pub struct Integrated<'a, S: TermSource> {
    system: &'a System,
    /// The rigid body with every slosh mass lumped at its neutral point.
    lumped: System,
    /// With MSDs whose stiffness follows the acceleration: the system at the last evaluation.
    live: Option<Box<System>>,
    terms: S,
    /// Per mode: the last evaluation's feedback rows and elimination (sized once).
    rows: Vec<Feedback>,
    /// With a sampled controller: what it holds, sample by sample.
    sampler: Option<Sampler>,
}

/// One mode's share of the integrated vehicle equations, in residual form `M_v u̇ + M_q q̈ − f`,
/// with its elimination (`q̈ = free − gain u̇`).
#[derive(Clone, Copy, Debug)]
struct Feedback {
    m_v: SMatrix<f64, 6, 6>,
    m_q: SMatrix<f64, 6, 2>,
    f: SVector<f64, 6>,
    /// The rigid rows of the mode's mass lumped at its neutral point (`M u̇ − f`), which the
    /// lumped body carries: with the feedback, the whole load of the mode on the vehicle.
    rigid_m: SMatrix<f64, 6, 6>,
    rigid_f: SVector<f64, 6>,
    elimination: ModeElimination<f64>,
    qdd: Vector2<f64>,
}

impl Default for Feedback {
    fn default() -> Self {
        Feedback {
            m_v: SMatrix::zeros(),
            m_q: SMatrix::zeros(),
            f: SVector::zeros(),
            rigid_m: SMatrix::zeros(),
            rigid_f: SVector::zeros(),
            elimination: ModeElimination::zeros(),
            qdd: Vector2::zeros(),
        }
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// Where the integrated formulation lumps a mode's mass: an MSD's at its neutral point, a
/// pendulum's at its bob at rest (`h − L x_b`, [`Lump::Bob`]) or at its hinge ([`Lump::Hinge`]).
pub fn lump_point(mode: &crate::model::mode::Mode, lump: Lump) -> Vector3<f64> {
    match (mode.analogy, lump) {
        (Analogy::Pendulum, Lump::Hinge) => mode.anchor,
        _ => mode.neutral(),
    }
}

impl<'a, S: TermSource> Integrated<'a, S> {
    /// Lumps the slosh masses into the vehicle, each at its [`lump_point`].
    pub fn new(system: &'a System, terms: S) -> Self {
        let mut at_lumps = system.clone();
        for m in &mut at_lumps.modes {
            if m.analogy == Analogy::Pendulum && system.lump == Lump::Hinge {
                // A pendulum of no length is its mass at the hinge: its neutral point.
                m.length = 0.0;
            }
        }
        let composite = at_lumps.composite();
        let mut lumped = system.clone();
        lumped.mass = composite.mass;
        lumped.cg = composite.cg;
        lumped.inertia = composite.inertia;
        lumped.modes.clear();
        Integrated {
            system,
            lumped,
            live: system
                .follows_acceleration()
                .then(|| Box::new(system.clone())),
            terms,
            rows: vec![Feedback::default(); system.modes.len()],
            sampler: Sampler::for_control(system.control.as_ref()),
        }
    }

    /// Solves the integrated equations at `(t, x)`: `u̇_v`, with each mode's feedback rows and
    /// `q̈` left in `self.rows`. Allocates nothing.
    fn accelerations(
        &mut self,
        t: f64,
        x: &[f64],
        r: &Matrix3<f64>,
        held: Option<Held>,
    ) -> Result<SVector<f64, 6>, DynamicsError> {
        let held = held.as_ref();
        if let Some(live) = self.live.as_deref_mut() {
            self.system.tanks_at(t, live);
        }
        let current: &System = self.live.as_deref().unwrap_or(self.system);
        let v_lumped = vehicle_inputs(&self.lumped, t, x, r, held);
        let mut m_vv = SMatrix::<f64, 6, 6>::zeros();
        let mut f_v = SVector::<f64, 6>::zeros();
        slosh::vehicle(self.terms, &v_lumped, &mut m_vv, &mut f_v);
        // The modes feel the true vehicle inputs (the vehicle's own mass properties do not
        // enter the mode rows).
        let v = vehicle_inputs(self.system, t, x, r, held);
        let reaction = TermSet::from_bits(self.terms.bits()).contains(Term::SloshReaction);
        let lateral = Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0));
        for (j, (mode, fb)) in current.modes.iter().zip(self.rows.iter_mut()).enumerate() {
            let md = damped_mode_inputs(current, &v, &mut None, mode, x, j)?;
            let (mut share_m, mut share_f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::zeros());
            let cpl = slosh::mode(
                mode.analogy,
                self.terms,
                &v,
                &md,
                &mut share_m,
                &mut share_f,
            );
            *fb = Feedback::default();
            if reaction {
                // The rigid rows of a point mass at r: the generated vehicle rows of a body of
                // mass m centred at r, without inertia, thrust or torque.
                let rn = lump_point(mode, self.system.lump);
                let point = slosh::VehicleInputs {
                    m0: mode.mass,
                    c0: rn,
                    j0: Matrix3::zeros(),
                    thrust: Vector3::zeros(),
                    thrust_point: Vector3::zeros(),
                    torque: Vector3::zeros(),
                    ..v
                };
                let (mut rig_m, mut rig_f) = (SMatrix::<f64, 6, 6>::zeros(), SVector::zeros());
                slosh::vehicle(self.terms, &point, &mut rig_m, &mut rig_f);
                (fb.rigid_m, fb.rigid_f) = (rig_m, rig_f);
                let (arm, at_r) = (skew(&mode.anchor), skew(&rn));
                let t_m = share_m.fixed_rows::<3>(0);
                let t_q = cpl.m_vq.fixed_rows::<3>(0);
                let t_f = share_f.fixed_rows::<3>(0);
                let s_m = lateral * (t_m - rig_m.fixed_rows::<3>(0));
                let s_q = lateral * t_q;
                let s_f = lateral * (t_f - rig_f.fixed_rows::<3>(0));
                fb.m_v.fixed_rows_mut::<3>(0).copy_from(&s_m);
                fb.m_q.fixed_rows_mut::<3>(0).copy_from(&s_q);
                fb.f.fixed_rows_mut::<3>(0).copy_from(&s_f);
                fb.m_v
                    .fixed_rows_mut::<3>(3)
                    .copy_from(&(arm * s_m + share_m.fixed_rows::<3>(3) - at_r * t_m));
                fb.m_q
                    .fixed_rows_mut::<3>(3)
                    .copy_from(&(arm * s_q + cpl.m_vq.fixed_rows::<3>(3) - at_r * t_q));
                fb.f.fixed_rows_mut::<3>(3)
                    .copy_from(&(arm * s_f + share_f.fixed_rows::<3>(3) - at_r * t_f));
            }
            // Eliminate q̈ = M_qq⁻¹ (f_q − M_qv u̇) into the vehicle rows, with the mode's rows
            // as this formulation couples them (`m_q` in place of the multibody `M_vq`).
            let coupling = slosh::ModeCoupling {
                m_vq: fb.m_q,
                ..cpl
            };
            let (mut s, mut f) = (fb.m_v, fb.f);
            slosh::eliminate_blocks(&coupling, &mut s, &mut f, &mut fb.elimination);
            check_regular(&fb.elimination)?;
            m_vv += s;
            f_v += f;
        }
        let u = solve6(&m_vv, &f_v).ok_or(DynamicsError::Singular)?;
        for fb in &mut self.rows {
            fb.qdd = fb.elimination.accelerations(&u);
        }
        Ok(u)
    }
}

impl<S: TermSource> Plant for Integrated<'_, S> {
    fn plant_system(&self) -> &System {
        self.system
    }

    fn eval(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), DynamicsError> {
        let r = rotation(&x[6..10]);
        let held = self.sampler.as_ref().and_then(Sampler::current).copied();
        let u = self.accelerations(t, x, &r, held)?;
        write_derivative(
            x,
            &r,
            &u,
            self.rows.iter().map(|fb| [fb.qdd[0], fb.qdd[1]]),
            dx,
        );
        Ok(())
    }

    fn recentre(&mut self, x: &mut [f64]) -> bool {
        recentre_charts(self.system, x)
    }

    fn sample(&mut self, t: f64, x: &[f64]) -> bool {
        match (self.sampler.as_mut(), self.system.control.as_ref()) {
            (Some(s), Some(c)) => s.sample(c, t, x),
            _ => false,
        }
    }

    /// What each mode does to the vehicle in this formulation, the same quantity as the
    /// multibody load so that a compare sets like beside like: the reaction of its mass lumped at
    /// the neutral point (the rigid rows the lumped body carries) plus its feedback (the lateral
    /// reaction at the attachment point and, with `offset_moment`, the k3 moment).
    fn slosh_loads(
        &mut self,
        t: f64,
        x: &[f64],
        out: &mut [SloshLoad],
    ) -> Result<(), DynamicsError> {
        let r = rotation(&x[6..10]);
        let held = self.sampler.as_ref().and_then(|s| s.at(t)).copied();
        let u = self.accelerations(t, x, &r, held)?;
        for (fb, load) in self.rows.iter().zip(out) {
            let feedback = fb.m_v * u + fb.m_q * fb.qdd - fb.f;
            let rigid = fb.rigid_m * u - fb.rigid_f;
            *load = SloshLoad::from_rows(&-(feedback + rigid));
        }
        Ok(())
    }

    fn sampler(&self) -> Option<&Sampler> {
        self.sampler.as_ref()
    }
}
