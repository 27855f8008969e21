//! The generated code against a hand-written oracle, against automatic differentiation, and
//! compile-time variants against run-time term sets.
//!
//! The oracle is the physics of `eom.rs` written plainly in nalgebra, with the pendulum's `J` and
//! `J̇ q̇` derived by hand; it evaluates the residuals `R(u̇)` for a term set, from which
//! `M = ∂R/∂u̇` (columns `R(eᵢ) − R(0)`, exact because R is linear in u̇) and `f = −R(0)`.

use eom_core::eom::slosh::{self, Analogy, ModeCoupling, ModeInputs, Term, TermSet, VehicleInputs};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use num_dual::DualSVec64;
use proptest::prelude::*;

type M6 = SMatrix<f64, 6, 6>;
type V6 = SVector<f64, 6>;

fn on(terms: TermSet, t: Term) -> f64 {
    if terms.contains(t) { 1.0 } else { 0.0 }
}

/// Hand-derived kinematics: ρ, J = ∂ρ/∂q, ρ̇ and the velocity-product part of ρ̈ (J̇ q̇).
fn oracle_kinematics(
    analogy: Analogy,
    md: &ModeInputs<f64>,
) -> (Vector3<f64>, SMatrix<f64, 3, 2>, Vector3<f64>, Vector3<f64>) {
    let (y, z, yd, zd) = (md.y, md.z, md.y_dot, md.z_dot);
    match analogy {
        Analogy::Msd => {
            let j = SMatrix::<f64, 3, 2>::new(0.0, 0.0, 1.0, 0.0, 0.0, 1.0);
            (
                md.anchor + Vector3::new(0.0, y, z),
                j,
                Vector3::new(0.0, yd, zd),
                Vector3::zeros(),
            )
        }
        Analogy::Pendulum => {
            // On the chart C: ρ = h + C (−s, y, z).
            let s = (md.length * md.length - y * y - z * z).sqrt();
            let j = SMatrix::<f64, 3, 2>::new(y / s, z / s, 1.0, 0.0, 0.0, 1.0);
            let p = y * yd + z * zd;
            // ẍ of x = −s at q̈ = 0: (ẏ² + ż²)/s + (y ẏ + z ż)²/s³
            let curvature = (yd * yd + zd * zd) / s + p * p / (s * s * s);
            let c = md.chart;
            (
                md.anchor + c * Vector3::new(-s, y, z),
                c * j,
                c * Vector3::new(p / s, yd, zd),
                c * Vector3::new(curvature, 0.0, 0.0),
            )
        }
    }
}

/// Residuals of the vehicle alone at the unknowns `u = (a_O, ω̇)`.
fn oracle_vehicle(terms: TermSet, v: &VehicleInputs<f64>, u: &V6) -> V6 {
    let (a_o, wd) = (
        Vector3::new(u[0], u[1], u[2]),
        Vector3::new(u[3], u[4], u[5]),
    );
    let w = v.omega;
    let a_c0 = a_o + wd.cross(&v.c0) + w.cross(&w.cross(&v.c0));
    let translation = v.m0 * (a_c0 - v.g) - v.thrust;
    let rotation = v.j0 * wd
        + on(terms, Term::Gyroscopic) * w.cross(&(v.j0 * w))
        + v.m0 * v.c0.cross(&(a_c0 - v.g))
        - v.thrust_point.cross(&v.thrust)
        - v.torque;
    V6::new(
        translation[0],
        translation[1],
        translation[2],
        rotation[0],
        rotation[1],
        rotation[2],
    )
}

/// One mode's residual shares: (vehicle rows, mode rows) at unknowns `u` and `q̈`.
fn oracle_mode(
    analogy: Analogy,
    terms: TermSet,
    v: &VehicleInputs<f64>,
    md: &ModeInputs<f64>,
    u: &V6,
    qdd: &Vector2<f64>,
) -> (V6, Vector2<f64>) {
    let (a_o, wd) = (
        Vector3::new(u[0], u[1], u[2]),
        Vector3::new(u[3], u[4], u[5]),
    );
    let w = v.omega;
    let (rho, jac, rho_dot, jdot_qdot) = oracle_kinematics(analogy, md);
    let neutral = match analogy {
        Analogy::Msd => md.anchor,
        Analogy::Pendulum => md.anchor - Vector3::new(md.length, 0.0, 0.0),
    };
    let delta = rho - neutral;
    // Arms from the vehicle's own centre of mass, whose acceleration a_c0 carries the frame.
    let arm = (neutral - v.c0) + on(terms, Term::DisplacedArm) * delta;
    let rho_ddot = jac * qdd + jdot_qdot;
    // The rotating-frame terms as the slosh equations see them, and as the vehicle's do.
    let a_rel_with = |euler: Term, centrifugal: Term, coriolis: Term| {
        on(terms, euler) * wd.cross(&arm)
            + on(terms, centrifugal) * w.cross(&w.cross(&arm))
            + on(terms, coriolis) * 2.0 * w.cross(&rho_dot)
            + on(terms, Term::Relative) * rho_ddot
    };
    let a_rel = a_rel_with(Term::Euler, Term::Centrifugal, Term::Coriolis);
    let a_rel_v = a_rel_with(
        Term::EulerReaction,
        Term::CentrifugalReaction,
        Term::CoriolisReaction,
    );
    let a_c0 = a_o + wd.cross(&v.c0) + w.cross(&w.cross(&v.c0));
    let proper = a_c0 - v.g;
    let sr = on(terms, Term::SloshReaction);
    // The k3 moment is the MSD's term; a pendulum's rod force at the hinge carries it always.
    let k3 = match analogy {
        Analogy::Msd => on(terms, Term::OffsetMoment),
        Analogy::Pendulum => 1.0,
    };
    let translation = sr * md.m * (proper + a_rel_v);
    let rotation = sr
        * (md.m
            * (neutral.cross(&(proper + a_rel_v))
                + on(terms, Term::DisplacedArm) * delta.cross(&a_rel_v))
            + k3 * md.m * delta.cross(&proper));
    let (spring, damping) = match analogy {
        Analogy::Msd => (-md.k * delta, -md.c * rho_dot),
        Analogy::Pendulum => (
            Vector3::zeros(),
            -(md.c / (md.length * md.length)) * rho_dot,
        ),
    };
    let generalized = jac.transpose()
        * (md.m * (proper + a_rel)
            - on(terms, Term::Spring) * spring
            - on(terms, Term::Damping) * damping);
    (
        V6::new(
            translation[0],
            translation[1],
            translation[2],
            rotation[0],
            rotation[1],
            rotation[2],
        ),
        generalized,
    )
}

/// The oracle's blocks, from residual differences.
fn oracle_blocks(
    analogy: Analogy,
    terms: TermSet,
    v: &VehicleInputs<f64>,
    md: &ModeInputs<f64>,
) -> (M6, V6, ModeCoupling<f64>) {
    let zero_q = Vector2::zeros();
    let (r0v, r0q) = oracle_mode(analogy, terms, v, md, &V6::zeros(), &zero_q);
    let mut m_vv = M6::zeros();
    let mut out = ModeCoupling::zeros();
    for i in 0..6 {
        let (rv, rq) = oracle_mode(analogy, terms, v, md, &V6::ith(i, 1.0), &zero_q);
        m_vv.set_column(i, &(rv - r0v));
        out.m_qv.set_column(i, &(rq - r0q));
    }
    for i in 0..2 {
        let (rv, rq) = oracle_mode(analogy, terms, v, md, &V6::zeros(), &Vector2::ith(i, 1.0));
        out.m_vq.set_column(i, &(rv - r0v));
        out.m_qq.set_column(i, &(rq - r0q));
    }
    out.f_q = -r0q;
    (m_vv, -r0v, out)
}

fn close<const R: usize, const C: usize>(
    what: &str,
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
) -> Result<(), TestCaseError> {
    let scale = a.abs().max().max(b.abs().max()).max(1.0);
    let err = (a - b).abs().max();
    prop_assert!(
        err <= 1e-12 * scale,
        "{what}: generated {a} vs oracle {b} (error {err:e}, scale {scale:e})"
    );
    Ok(())
}

prop_compose! {
    fn vec3(range: f64)(x in -range..range, y in -range..range, z in -range..range) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }
}

prop_compose! {
    fn vehicle_inputs()(
        omega in vec3(0.8), g in vec3(2.0), m0 in 500.0..20_000.0f64, c0 in vec3(0.5),
        diag in (5_000.0..20_000.0f64, 5_000.0..20_000.0f64, 5_000.0..20_000.0f64), off in vec3(500.0),
        thrust in vec3(40_000.0), thrust_point in vec3(3.0), torque in vec3(5_000.0),
    ) -> VehicleInputs<f64> {
        let j0 = Matrix3::new(diag.0, off[0], off[1], off[0], diag.1, off[2], off[1], off[2], diag.2);
        VehicleInputs { omega, g, m0, c0, j0, thrust, thrust_point, torque }
    }
}

prop_compose! {
    fn mode_inputs()(
        m in 10.0..2_000.0f64, k in 0.0..5_000.0f64, c in 0.0..50.0f64, anchor in vec3(2.0),
        length in 0.2..2.0f64, ry in -0.7..0.7f64, rz in -0.7..0.7f64, rates in (-1.0..1.0f64, -1.0..1.0f64),
        tilt in vec3(3.0),
    ) -> ModeInputs<f64> {
        // Coordinates as a fraction of the rod length keep the pendulum below 82° of deflection
        // from its chart's centre; the chart itself is any rotation.
        let chart = nalgebra::Rotation3::new(tilt).into_inner();
        ModeInputs { m, k, c, anchor, length, chart, y: ry * length, z: rz * length, y_dot: rates.0, z_dot: rates.1 }
    }
}

fn term_sets() -> Vec<TermSet> {
    let mut sets = vec![TermSet::ALL];
    for t in Term::ALL {
        // Each term alone (with `relative`, without which the mode has no inertia), and all but it.
        sets.push(TermSet::NONE.with(t).with(Term::Relative));
        sets.push(TermSet::ALL.without(t));
    }
    // Every named variant, so the specialised (compiled-out) paths are checked too.
    sets.extend(slosh::VARIANTS.iter().map(|v| TermSet::from_bits(v.bits)));
    sets
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn generated_blocks_match_the_hand_written_oracle(v in vehicle_inputs(), md in mode_inputs(), pendulum in any::<bool>()) {
        let analogy = if pendulum { Analogy::Pendulum } else { Analogy::Msd };
        for terms in term_sets() {
            let (mut m_vv, mut f_v) = (M6::zeros(), V6::zeros());
            let generated = slosh::mode(analogy, terms, &v, &md, &mut m_vv, &mut f_v);
            let (om_vv, of_v, oracle) = oracle_blocks(analogy, terms, &v, &md);
            let label = format!("{analogy:?} {:?}", terms.iter().map(|t| t.name()).collect::<Vec<_>>());
            close(&format!("{label} m_vv"), &m_vv, &om_vv)?;
            close(&format!("{label} f_v"), &f_v, &of_v)?;
            close(&format!("{label} m_vq"), &generated.m_vq, &oracle.m_vq)?;
            close(&format!("{label} m_qv"), &generated.m_qv, &oracle.m_qv)?;
            close(&format!("{label} m_qq"), &generated.m_qq, &oracle.m_qq)?;
            close(&format!("{label} f_q"), &generated.f_q, &oracle.f_q)?;

            let (mut gv, mut gf) = (M6::zeros(), V6::zeros());
            slosh::vehicle(terms, &v, &mut gv, &mut gf);
            let r0 = oracle_vehicle(terms, &v, &V6::zeros());
            let ov = M6::from_fn(|r, c| oracle_vehicle(terms, &v, &V6::ith(c, 1.0))[r] - r0[r]);
            close(&format!("{label} vehicle m_vv"), &gv, &ov)?;
            close(&format!("{label} vehicle f_v"), &gf, &(-r0))?;
        }
    }

    #[test]
    fn closed_form_elimination_matches_the_numeric_schur_complement(v in vehicle_inputs(), md in mode_inputs(), pendulum in any::<bool>()) {
        let analogy = if pendulum { Analogy::Pendulum } else { Analogy::Msd };
        for terms in term_sets() {
            let label = format!("{analogy:?} {:?}", terms.iter().map(|t| t.name()).collect::<Vec<_>>());
            // The oracle's blocks, eliminated by nalgebra.
            let (om_vv, of_v, o) = oracle_blocks(analogy, terms, &v, &md);
            let Some(inv) = o.m_qq.try_inverse() else { continue };
            let gain = inv * o.m_qv;
            let free = inv * o.f_q;
            let schur = om_vv - o.m_vq * gain;
            let forcing = of_v - o.m_vq * free;
            // The generated elimination: closed form for a named variant, numeric otherwise.
            let (mut s_vv, mut f_v) = (M6::zeros(), V6::zeros());
            let mut e = slosh::ModeElimination::zeros();
            slosh::eliminate(analogy, terms, &v, &md, &mut s_vv, &mut f_v, &mut e);
            // Rounding is relative to what cancels: a Schur complement `a - b·x` is exact to a few
            // ulps of `|a| + |b|·|x|`, element by element (the forcing's product can be a hundred
            // times the blocks: a stiff spring's pull on a light mode).
            let cancels = |a: f64, b: f64| a.max(b).max(1.0);
            let scale = cancels(om_vv.abs().max(), (o.m_vq.abs() * gain.abs()).max());
            let within = |what: &str, err: f64, scale: f64| {
                prop_assert!(err <= 1e-11 * scale, "{label} {what}: error {err:e} at scale {scale:e}");
                Ok(())
            };
            within("S", (s_vv - schur).abs().max(), scale)?;
            within("f", (f_v - forcing).abs().max(), cancels(of_v.abs().max(), (o.m_vq.abs() * free.abs()).max()))?;
            within("gain", (e.gain - gain).abs().max(), gain.abs().max().max(1.0))?;
            within("free", (e.free - free).abs().max(), free.abs().max().max(1.0))?;
            within("det", (e.det - o.m_qq.determinant()).abs(), o.m_qq.abs().max().powi(2))?;
        }
    }

    #[test]
    fn symbolic_pendulum_jacobian_matches_automatic_differentiation(md in mode_inputs()) {
        let symbolic = slosh::kinematics_pendulum(&md);
        // Differentiate the generated position code itself, on dual numbers.
        let (position, jac) = num_dual::jacobian(
            |q: SVector<DualSVec64<2>, 2>| {
                let dual = ModeInputs::<DualSVec64<2>> {
                    m: md.m.into(), k: md.k.into(), c: md.c.into(), anchor: md.anchor.map(Into::into),
                    length: md.length.into(), chart: md.chart.map(Into::into), y: q[0], z: q[1], y_dot: md.y_dot.into(), z_dot: md.z_dot.into(),
                };
                slosh::kinematics_pendulum(&dual).position
            },
            &SVector::<f64, 2>::new(md.y, md.z),
        );
        close("position", &symbolic.position, &position)?;
        close("jacobian", &symbolic.jacobian, &jac)?;
        close("velocity = J q̇", &symbolic.velocity, &(jac * Vector2::new(md.y_dot, md.z_dot)))?;
    }

    /// Every named variant's closed-form code (the generator's specialised copy, and its copy
    /// with the chart folded to the identity) against the genuinely generic run-time path on
    /// the same term set — `mode_*_generic`, every term behind its mask test — to rounding.
    #[test]
    fn specialised_copies_match_the_generic_run_time_path(v in vehicle_inputs(), md in mode_inputs(), pendulum in any::<bool>(), usual_chart in any::<bool>()) {
        let analogy = if pendulum { Analogy::Pendulum } else { Analogy::Msd };
        let md = if usual_chart { ModeInputs { chart: Matrix3::identity(), ..md } } else { md };
        for variant in slosh::VARIANTS {
            let terms = TermSet::from_bits(variant.bits);
            let (mut a, mut fa, mut b, mut fb) = (M6::zeros(), V6::zeros(), M6::zeros(), V6::zeros());
            let special = slosh::mode(analogy, terms, &v, &md, &mut a, &mut fa);
            let generic = match analogy {
                Analogy::Msd => slosh::mode_msd_generic(terms, &v, &md, &mut b, &mut fb),
                Analogy::Pendulum => slosh::mode_pendulum_generic(terms, &v, &md, &mut b, &mut fb),
            };
            let label = format!("{} {analogy:?}", variant.name);
            let within = |what: &str, err: f64, scale: f64| {
                prop_assert!(err <= 1e-12 * scale.max(1.0), "{label} {what}: {err:e} at {scale:e}");
                Ok(())
            };
            within("m_vv", (a - b).amax(), b.amax())?;
            within("f_v", (fa - fb).amax(), fb.amax())?;
            within("m_qq", (special.m_qq - generic.m_qq).amax(), generic.m_qq.amax())?;
            within("m_qv", (special.m_qv - generic.m_qv).amax(), generic.m_qv.amax())?;
            within("m_vq", (special.m_vq - generic.m_vq).amax(), generic.m_vq.amax())?;
            within("f_q", (special.f_q - generic.f_q).amax(), generic.f_q.amax())?;
            // The closed-form elimination against the numeric one of the generic blocks.
            let (mut s1, mut f1, mut e1) = (M6::zeros(), V6::zeros(), slosh::ModeElimination::zeros());
            slosh::eliminate(analogy, terms, &v, &md, &mut s1, &mut f1, &mut e1);
            // The mode's own vehicle-row share (in `b`, `fb`) and its Schur complement.
            let (mut s2, mut f2, mut e2) = (b, fb, slosh::ModeElimination::zeros());
            slosh::eliminate_blocks(&generic, &mut s2, &mut f2, &mut e2);
            let scale = (b.amax() + generic.m_vq.amax()).max(1.0);
            within("S", (s1 - s2).amax(), 10.0 * scale)?;
            within("f", (f1 - f2).amax(), 10.0 * (fb.amax() + scale))?;
        }
    }
}

/// A vehicle and a mode in a generic state: every term is nonzero (rotating, accelerating,
/// displaced, moving); the mode's chart is the identity.
fn generic_state() -> (VehicleInputs<f64>, ModeInputs<f64>) {
    let v = VehicleInputs {
        omega: Vector3::new(0.3, -0.2, 0.25),
        g: Vector3::new(-1.0, 0.4, -1.2),
        m0: 9000.0,
        c0: Vector3::new(0.1, 0.05, -0.08),
        j0: Matrix3::new(
            12000.0, 150.0, -80.0, 150.0, 15000.0, 60.0, -80.0, 60.0, 14000.0,
        ),
        thrust: Vector3::new(30000.0, 200.0, -100.0),
        thrust_point: Vector3::new(-2.0, 0.1, 0.0),
        torque: Vector3::new(100.0, 3000.0, -500.0),
    };
    let md = ModeInputs {
        m: 600.0,
        k: 2400.0,
        c: 15.0,
        anchor: Vector3::new(0.8, 1.2, 0.3),
        length: 0.55,
        chart: Matrix3::identity(),
        y: 0.12,
        z: -0.08,
        y_dot: 0.3,
        z_dot: 0.2,
    };
    (v, md)
}

#[test]
fn switching_any_term_off_changes_the_blocks() {
    // A generic state where every term is nonzero: rotating, accelerating, displaced, moving,
    // the pendulum on a chart that is not the identity.
    let (v, md) = generic_state();
    let md = ModeInputs {
        chart: nalgebra::Rotation3::new(Vector3::new(0.2, -0.4, 0.3)).into_inner(),
        ..md
    };
    for analogy in [Analogy::Msd, Analogy::Pendulum] {
        let eval = |terms: TermSet| {
            let (mut m, mut f) = (M6::zeros(), V6::zeros());
            slosh::vehicle(terms, &v, &mut m, &mut f);
            let c = slosh::mode(analogy, terms, &v, &md, &mut m, &mut f);
            (m, f, c)
        };
        let full = eval(TermSet::ALL);
        // The relative change of every block when a term is switched off. (`ALL` runs the
        // specialised `full` path, whose sums may associate differently from the run-time path
        // that any other set takes: a term that changes nothing changes the blocks by rounding.)
        let change = |t: Term| {
            let (m, f, c) = eval(TermSet::ALL.without(t));
            [
                (m - full.0).amax() / full.0.amax(),
                (f - full.1).amax() / full.1.amax(),
                (c.m_qv - full.2.m_qv).amax() / full.2.m_qv.amax(),
                (c.m_qq - full.2.m_qq).amax() / full.2.m_qq.amax(),
                (c.f_q - full.2.f_q).amax() / full.2.f_q.amax(),
            ]
            .into_iter()
            .fold(0.0_f64, f64::max)
        };
        for t in Term::ALL {
            // The pendulum has no spring (its restoring force is the proper acceleration) and
            // carries the k3 moment in its rod: those two leave its blocks as they are.
            let inert =
                analogy == Analogy::Pendulum && matches!(t, Term::Spring | Term::OffsetMoment);
            let c = change(t);
            if inert {
                assert!(
                    c < 1e-14,
                    "{analogy:?}: {} off changed the blocks by {c:e}",
                    t.name()
                );
            } else {
                assert!(
                    c > 1e-6,
                    "{analogy:?}: {} off changed the blocks by only {c:e}",
                    t.name()
                );
            }
        }
    }
}

/// Euler, centrifugal and Coriolis off change the mode's own rows only, their reactions the
/// vehicle rows only: the generator gates one tagged piece per equation.
#[test]
fn a_rotating_frame_term_and_its_reaction_switch_different_equations() {
    let (v, md) = generic_state();
    for analogy in [Analogy::Msd, Analogy::Pendulum] {
        // Two run-time sets no variant names, so both take the generic path.
        let base = TermSet::ALL.without(Term::Gyroscopic);
        let eval = |terms: TermSet| {
            let (mut m, mut f) = (M6::zeros(), V6::zeros());
            let c = slosh::mode(analogy, terms, &v, &md, &mut m, &mut f);
            (m, f, c)
        };
        let (m0, f0, c0) = eval(base);
        for (slosh_side, vehicle_side) in [
            (Term::Euler, Term::EulerReaction),
            (Term::Centrifugal, Term::CentrifugalReaction),
            (Term::Coriolis, Term::CoriolisReaction),
        ] {
            let (m, f, c) = eval(base.without(slosh_side));
            assert_eq!(
                (m, f, c.m_vq),
                (m0, f0, c0.m_vq),
                "{analogy:?} {slosh_side:?}"
            );
            assert_ne!(
                (c.m_qv, c.f_q),
                (c0.m_qv, c0.f_q),
                "{analogy:?} {slosh_side:?}"
            );
            let (m, f, c) = eval(base.without(vehicle_side));
            assert_eq!((c.m_qv, c.m_qq, c.f_q), (c0.m_qv, c0.m_qq, c0.f_q));
            assert_ne!((m, f), (m0, f0), "{analogy:?} {vehicle_side:?}");
        }
    }
}

#[test]
fn term_metadata_names_the_equations_each_term_enters() {
    let enters = |t: Term| t.info().enters;
    assert_eq!(enters(Term::Gyroscopic), &["rotation"]);
    assert_eq!(enters(Term::Spring), &["generalized"]);
    assert_eq!(enters(Term::OffsetMoment), &["rotation"]);
    // The rotating-frame terms are switched in the slosh equations, their reactions in the
    // vehicle's.
    for (slosh_side, vehicle_side) in [
        (Term::Euler, Term::EulerReaction),
        (Term::Centrifugal, Term::CentrifugalReaction),
        (Term::Coriolis, Term::CoriolisReaction),
    ] {
        assert_eq!(enters(slosh_side), &["generalized"]);
        assert_eq!(enters(vehicle_side), &["rotation", "translation"]);
    }
    for t in Term::ALL {
        assert_eq!(Term::from_name(t.name()), Some(t));
        assert!(!t.info().equation.is_empty() && !t.info().description.is_empty());
    }
    let lv = slosh::VARIANTS
        .iter()
        .find(|v| v.name == "launch-vehicle")
        .unwrap();
    assert_eq!(lv.disabled, &["coriolis", "centrifugal", "euler"]);
}

/// The copy the generator emits with the pendulum's chart folded to its usual value (the
/// identity) computes what the general copy computes with that chart, in every named variant.
#[test]
fn the_usual_chart_copy_equals_the_general_copy_at_the_identity() {
    let (v, md) = generic_state();
    let md = ModeInputs { k: 0.0, ..md };
    type Elim = fn(
        &VehicleInputs<f64>,
        &ModeInputs<f64>,
        &mut M6,
        &mut V6,
        &mut slosh::ModeElimination<f64>,
    );
    let pairs: [(&str, Elim, Elim); 4] = [
        (
            "full",
            slosh::eliminate_pendulum_full,
            slosh::eliminate_pendulum_full_usual,
        ),
        (
            "launch-vehicle",
            slosh::eliminate_pendulum_launch_vehicle,
            slosh::eliminate_pendulum_launch_vehicle_usual,
        ),
        (
            "one-way",
            slosh::eliminate_pendulum_one_way,
            slosh::eliminate_pendulum_one_way_usual,
        ),
        (
            "neutral-arms",
            slosh::eliminate_pendulum_neutral_arms,
            slosh::eliminate_pendulum_neutral_arms_usual,
        ),
    ];
    for (name, general, usual) in pairs {
        let run = |f: Elim| {
            let (mut s, mut fv, mut e) =
                (M6::zeros(), V6::zeros(), slosh::ModeElimination::zeros());
            f(&v, &md, &mut s, &mut fv, &mut e);
            (s, fv, e)
        };
        let (a, b) = (run(general), run(usual));
        let scale = a.0.amax().max(a.1.amax()).max(1.0);
        assert!((a.0 - b.0).amax() <= 1e-13 * scale, "{name}: S");
        assert!((a.1 - b.1).amax() <= 1e-13 * scale, "{name}: f");
        assert!(
            (a.2.gain - b.2.gain).amax() <= 1e-13 * a.2.gain.amax().max(1.0),
            "{name}: gain"
        );
        assert!(
            (a.2.free - b.2.free).amax() <= 1e-13 * a.2.free.amax().max(1.0),
            "{name}: free"
        );
    }
}
