//! What every model the `eom!` macro generates shares, written once as ordinary generic Rust.
//!
//! A generated model (the lander's is [`crate::eom::slosh`]) is its equations: the functions that
//! add one mode's mass-matrix blocks and forcing, eliminate the mode into the vehicle rows, and
//! give its kinematics. The types those functions fill and the algebra around them do not depend
//! on the equations, only on two sizes: `NV`, the vehicle's unknowns (its equation rows), and
//! `NQ`, one mode's generalized coordinates. They live here, sized by const generics; each
//! generated module names them with its sizes (`slosh::ModeCoupling<T>` is
//! `ModeCoupling<T, 6, 2>`).
//!
//! # Eliminating a mode
//!
//! One mode's equations, with the vehicle's accelerations `u̇_v` and the mode's `q̈`, read
//!
//! ```text
//! M_vv u̇_v + M_vq q̈ = f_v        (its share of the vehicle rows)
//! M_qv u̇_v + M_qq q̈ = f_q        (its own rows)
//! ```
//!
//! The mode's rows give `q̈ = M_qq⁻¹ (f_q − M_qv u̇_v)`; put into the vehicle rows, the mode leaves
//! `(M_vv − M_vq M_qq⁻¹ M_qv) u̇_v = f_v − M_vq M_qq⁻¹ f_q`. Summed over the modes, that is the
//! condensed vehicle system the dynamics solves ([`eliminate_blocks`]); once `u̇_v` is known,
//! each mode's accelerations follow by back-substitution ([`ModeElimination::accelerations`]).

use core::fmt;
use core::hash::{Hash, Hasher};
use core::marker::PhantomData;
use nalgebra::{RealField, SMatrix, SVector, Scalar, Vector3};

/// The toggleable terms of one generated model: what a [`TermSet`] is a set of.
///
/// The generator implements it for the model's `Term` enum.
pub trait ModelTerm: Copy + 'static {
    /// Every term, in bit order.
    const ALL: &'static [Self];
    /// The bits of every term together.
    const ALL_BITS: u64;
    /// The term's bit.
    fn bit(self) -> u64;
}

/// A run-time set of enabled terms (one bit per term of the model's `Term` enum).
pub struct TermSet<K>(u64, PhantomData<K>);

impl<K: ModelTerm> TermSet<K> {
    /// Every term on: the full model.
    pub const ALL: Self = TermSet(K::ALL_BITS, PhantomData);
    /// Every term off.
    pub const NONE: Self = TermSet(0, PhantomData);

    /// The set with exactly these bits (bits beyond the last term are dropped).
    pub const fn from_bits(bits: u64) -> Self {
        TermSet(bits & K::ALL_BITS, PhantomData)
    }

    /// The set's bits.
    pub const fn bits(self) -> u64 {
        self.0
    }

    /// True when `term` is on.
    pub fn contains(self, term: K) -> bool {
        self.0 & term.bit() != 0
    }

    /// This set with `term` on.
    pub fn with(self, term: K) -> Self {
        TermSet(self.0 | term.bit(), PhantomData)
    }

    /// This set with `term` off.
    pub fn without(self, term: K) -> Self {
        TermSet(self.0 & !term.bit(), PhantomData)
    }

    /// The enabled terms, in bit order.
    pub fn iter(self) -> impl Iterator<Item = K> {
        K::ALL.iter().copied().filter(move |t| self.contains(*t))
    }
}

// By hand rather than derived: a derive would ask the same of `K`, which is only a marker here.
impl<K> Clone for TermSet<K> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<K> Copy for TermSet<K> {}

impl<K> PartialEq for TermSet<K> {
    fn eq(&self, other: &Self) -> bool {
        self.0 == other.0
    }
}

impl<K> Eq for TermSet<K> {}

impl<K> Hash for TermSet<K> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.0.hash(state);
    }
}

impl<K> fmt::Debug for TermSet<K> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("TermSet").field(&self.0).finish()
    }
}

/// Where the generated functions read the enabled terms from.
///
/// [`Static`] makes the set a compile-time constant (a model variant whose disabled terms
/// leave no code); [`TermSet`] is a run-time set. Both run the same code.
pub trait TermSource: Copy {
    /// The enabled terms' bits.
    fn bits(self) -> u64;
}

impl<K: ModelTerm> TermSource for TermSet<K> {
    #[inline(always)]
    fn bits(self) -> u64 {
        self.0
    }
}

/// A compile-time term set: the model variant with exactly the bits of `MASK`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Static<const MASK: u64>;

impl<const MASK: u64> TermSource for Static<MASK> {
    #[inline(always)]
    fn bits(self) -> u64 {
        MASK
    }
}

/// A mode's coupling blocks: `M_vq` (vehicle rows × mode unknowns), `M_qv`, `M_qq` and `f_q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeCoupling<T: Scalar, const NV: usize, const NQ: usize> {
    /// Vehicle rows, mode-acceleration columns.
    pub m_vq: SMatrix<T, NV, NQ>,
    /// Mode rows, vehicle-acceleration columns.
    pub m_qv: SMatrix<T, NQ, NV>,
    /// Mode rows, mode-acceleration columns.
    pub m_qq: SMatrix<T, NQ, NQ>,
    /// Mode forcing.
    pub f_q: SVector<T, NQ>,
}

impl<T: RealField + Copy, const NV: usize, const NQ: usize> ModeCoupling<T, NV, NQ> {
    /// All blocks zero.
    pub fn zeros() -> Self {
        ModeCoupling {
            m_vq: SMatrix::zeros(),
            m_qv: SMatrix::zeros(),
            m_qq: SMatrix::zeros(),
            f_q: SVector::zeros(),
        }
    }
}

/// One mode eliminated into the vehicle rows: what back-substitution needs,
/// `q̈ = free − gain · u̇_v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeElimination<T: Scalar, const NV: usize, const NQ: usize> {
    /// `M_qq⁻¹ M_qv`: mode rows, vehicle-acceleration columns.
    pub gain: SMatrix<T, NQ, NV>,
    /// `M_qq⁻¹ f_q`.
    pub free: SVector<T, NQ>,
    /// `det M_qq`: the elimination means nothing when it vanishes.
    pub det: T,
}

impl<T: RealField + Copy, const NV: usize, const NQ: usize> ModeElimination<T, NV, NQ> {
    /// All zero.
    pub fn zeros() -> Self {
        ModeElimination {
            gain: SMatrix::zeros(),
            free: SVector::zeros(),
            det: T::zero(),
        }
    }

    /// The mode's accelerations once the vehicle's `u̇_v` is known.
    #[inline(always)]
    pub fn accelerations(&self, u: &SVector<T, NV>) -> SVector<T, NQ> {
        self.free - self.gain * u
    }
}

/// `M_qq`'s determinant and inverse, in closed form: a mode has one or two coordinates (the
/// generator refuses more, and so does this function's compile-time check). `NQ` is a constant,
/// so the other branch is compiled out. A singular `M_qq` gives a zero determinant and a
/// non-finite inverse, which [`ModeElimination::det`] reports.
#[inline(always)]
fn det_and_inverse<T: RealField + Copy, const NQ: usize>(
    m: &SMatrix<T, NQ, NQ>,
) -> (T, SMatrix<T, NQ, NQ>) {
    const { assert!(NQ == 1 || NQ == 2, "a mode has one or two coordinates") };
    let mut inv = SMatrix::<T, NQ, NQ>::zeros();
    if NQ == 1 {
        let det = m[(0, 0)];
        inv[(0, 0)] = T::one() / det;
        (det, inv)
    } else {
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        let inv_det = T::one() / det;
        inv[(0, 0)] = m[(1, 1)] * inv_det;
        inv[(0, 1)] = -(m[(0, 1)] * inv_det);
        inv[(1, 0)] = -(m[(1, 0)] * inv_det);
        inv[(1, 1)] = m[(0, 0)] * inv_det;
        (det, inv)
    }
}

/// Eliminates assembled blocks numerically: `s −= M_vq M_qq⁻¹ M_qv`, `f −= M_vq M_qq⁻¹ f_q`
/// (the mode's `M_vv` and `f_v` shares are already in `s` and `f`), and leaves in `e` what
/// back-substitution needs.
#[inline]
pub fn eliminate_blocks<T: RealField + Copy, const NV: usize, const NQ: usize>(
    c: &ModeCoupling<T, NV, NQ>,
    s: &mut SMatrix<T, NV, NV>,
    f: &mut SVector<T, NV>,
    e: &mut ModeElimination<T, NV, NQ>,
) {
    let (det, inv) = det_and_inverse(&c.m_qq);
    e.det = det;
    e.gain = inv * c.m_qv;
    e.free = inv * c.f_q;
    *s -= c.m_vq * e.gain;
    *f -= c.m_vq * e.free;
}

/// A mode's share of the condensed vehicle system as factors: `S_j = left rightᵀ`, `F_j = f`.
///
/// A named variant whose share is rank one (or zero) leaves it so, and the dynamics then solves
/// the condensed system by rank-one updates instead of a factorisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShareFactors<T: Scalar, const NV: usize> {
    /// Left factor of `S_j`.
    pub left: SVector<T, NV>,
    /// Right factor of `S_j`.
    pub right: SVector<T, NV>,
    /// `F_j = f_v − M_vq M_qq⁻¹ f_q`.
    pub f: SVector<T, NV>,
}

impl<T: RealField + Copy, const NV: usize> ShareFactors<T, NV> {
    /// All zero.
    pub fn zeros() -> Self {
        ShareFactors {
            left: SVector::zeros(),
            right: SVector::zeros(),
            f: SVector::zeros(),
        }
    }

    /// What the mode does to the vehicle once `u̇_v` is known: `F_j − S_j u̇_v`.
    #[inline(always)]
    pub fn load(&self, u: &SVector<T, NV>) -> SVector<T, NV> {
        self.f - self.left * self.right.dot(u)
    }
}

/// A mode's kinematics in the body frame B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeKinematics<T: Scalar, const NQ: usize> {
    /// Mass position ρ(q).
    pub position: Vector3<T>,
    /// Mass velocity relative to B, ρ̇ = J q̇.
    pub velocity: Vector3<T>,
    /// J = ∂ρ/∂q.
    pub jacobian: SMatrix<T, 3, NQ>,
}

impl<T: RealField + Copy, const NQ: usize> ModeKinematics<T, NQ> {
    /// All zero.
    pub fn zeros() -> Self {
        ModeKinematics {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            jacobian: SMatrix::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, SMatrix};

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Two {
        A,
        B,
    }

    impl ModelTerm for Two {
        const ALL: &'static [Self] = &[Two::A, Two::B];
        const ALL_BITS: u64 = 0b11;
        fn bit(self) -> u64 {
            match self {
                Two::A => 1,
                Two::B => 2,
            }
        }
    }

    #[test]
    fn a_term_set_holds_only_the_models_bits() {
        let set = TermSet::<Two>::from_bits(0b111);
        assert_eq!(set.bits(), 0b11);
        assert_eq!(set.without(Two::A).iter().collect::<Vec<_>>(), vec![Two::B]);
        assert!(!TermSet::<Two>::NONE.contains(Two::B));
        assert_eq!(TermSet::<Two>::NONE.with(Two::A).with(Two::B), TermSet::ALL);
    }

    /// The closed-form inverses against nalgebra's LU, and the condensed system against the
    /// full one solved directly: `[M_vv M_vq; M_qv M_qq] [u̇; q̈] = [f_v; f_q]`.
    #[test]
    fn eliminating_a_mode_solves_the_full_system() {
        let full = SMatrix::<f64, 4, 4>::from_row_slice(&[
            5.0, 0.5, 0.3, -0.2, //
            0.5, 4.0, 0.1, 0.4, //
            0.3, 0.1, 2.0, 0.25, //
            -0.2, 0.4, 0.25, 1.5,
        ]);
        let rhs = SVector::<f64, 4>::new(1.0, -2.0, 0.5, 3.0);
        let direct = full.lu().solve(&rhs).unwrap();
        let c = ModeCoupling::<f64, 2, 2> {
            m_vq: full.fixed_view::<2, 2>(0, 2).into(),
            m_qv: full.fixed_view::<2, 2>(2, 0).into(),
            m_qq: full.fixed_view::<2, 2>(2, 2).into(),
            f_q: rhs.fixed_rows::<2>(2).into(),
        };
        let mut s: SMatrix<f64, 2, 2> = full.fixed_view::<2, 2>(0, 0).into();
        let mut f: SVector<f64, 2> = rhs.fixed_rows::<2>(0).into();
        let mut e = ModeElimination::zeros();
        eliminate_blocks(&c, &mut s, &mut f, &mut e);
        let u = s.lu().solve(&f).unwrap();
        let q = e.accelerations(&u);
        for (got, want) in u.iter().chain(q.iter()).zip(direct.iter()) {
            assert!((got - want).abs() < 1e-14, "{got} against {want}");
        }
        let m_qq: Matrix2<f64> = c.m_qq;
        assert!((e.det - m_qq.determinant()).abs() < 1e-14);
    }

    #[test]
    fn a_one_coordinate_mode_inverts_its_own_block() {
        let one = SMatrix::<f64, 1, 1>::new(4.0);
        assert_eq!(
            det_and_inverse(&one),
            (4.0, SMatrix::<f64, 1, 1>::new(0.25))
        );
    }
}
