//! Frequency responses in O(n²) a frequency (Laub, *Efficient multivariable frequency response
//! computations*, IEEE TAC 1981): `A = Q H Qᵀ` with `H` upper Hessenberg, once; then each
//! `(zI − A)⁻¹ b = Q (zI − H)⁻¹ Qᵀ b` is one elimination of a Hessenberg matrix (one row below
//! the diagonal to clear a column) and one back substitution. The same solve gives the
//! eigenvectors by inverse iteration, and, on the reversed transpose (upper Hessenberg again),
//! the left ones.

use nalgebra::{Complex, DMatrix, DVector};

/// A complex number.
pub type C64 = Complex<f64>;

/// `A` reduced to Hessenberg form.
#[derive(Clone, Debug)]
pub struct Hessenberg {
    /// The orthogonal `Q`.
    pub q: DMatrix<f64>,
    /// The upper Hessenberg `H = Qᵀ A Q`.
    pub h: DMatrix<f64>,
}

impl Hessenberg {
    /// The reduction of a square `a`.
    pub fn new(a: DMatrix<f64>) -> Self {
        let (q, h) = a.hessenberg().unpack();
        Hessenberg { q, h }
    }

    /// The order `n`.
    pub fn order(&self) -> usize {
        self.h.nrows()
    }

    /// `y` with `(zI − H) y = b` (`transposed`: `(zI − H)ᵀ y = b`), by elimination with
    /// pivoting between adjacent rows; `None` if `z` is an eigenvalue to working precision.
    pub fn solve(&self, z: C64, b: &[C64], transposed: bool) -> Option<Vec<C64>> {
        let n = self.order();
        // M = zI − H, or the reversal of its transpose (upper Hessenberg too):
        // M'[i][j] = M[n-1-j][n-1-i].
        let mut m = vec![C64::new(0.0, 0.0); n * n];
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                let (r, c) = if transposed {
                    (n - 1 - j, n - 1 - i)
                } else {
                    (i, j)
                };
                let h = self.h[(r, c)];
                m[i * n + j] = if r == c { z - h } else { C64::new(-h, 0.0) };
            }
        }
        let mut y: Vec<C64> = if transposed {
            b.iter().rev().copied().collect()
        } else {
            b.to_vec()
        };
        for k in 0..n.saturating_sub(1) {
            if m[(k + 1) * n + k].norm_sqr() > m[k * n + k].norm_sqr() {
                for j in k..n {
                    m.swap(k * n + j, (k + 1) * n + j);
                }
                y.swap(k, k + 1);
            }
            let pivot = m[k * n + k];
            if pivot.norm_sqr() == 0.0 {
                return None;
            }
            let f = m[(k + 1) * n + k] / pivot;
            if f.norm_sqr() != 0.0 {
                for j in k..n {
                    let v = m[k * n + j];
                    m[(k + 1) * n + j] -= f * v;
                }
                let v = y[k];
                y[k + 1] -= f * v;
            }
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for j in i + 1..n {
                s -= m[i * n + j] * y[j];
            }
            let d = m[i * n + i];
            if d.norm_sqr() == 0.0 || !s.re.is_finite() || !s.im.is_finite() {
                return None;
            }
            y[i] = s / d;
        }
        if transposed {
            y.reverse();
        }
        Some(y)
    }

    /// `c (zI − A)⁻¹ b` for real `c` (a row) and `b` (a column), given `Qᵀ b` and `c Q`.
    pub fn transfer(&self, z: C64, qt_b: &[C64], c_q: &[f64]) -> Option<C64> {
        let y = self.solve(z, qt_b, false)?;
        Some(y.iter().zip(c_q).map(|(y, c)| y * *c).sum())
    }

    /// `Qᵀ v` as complex numbers.
    pub fn qt(&self, v: &DVector<f64>) -> Vec<C64> {
        (self.q.transpose() * v)
            .iter()
            .map(|x| C64::new(*x, 0.0))
            .collect()
    }

    /// `c Q` for a row `c`.
    pub fn cq(&self, c: &DVector<f64>) -> Vec<f64> {
        (self.q.transpose() * c).iter().copied().collect()
    }

    /// The right and left eigenvectors (in `A`'s coordinates) of the eigenvalue `lambda`, by
    /// two steps of inverse iteration each, shifted off `lambda` by a hair so that the solve
    /// is defined.
    pub fn eigenvectors(&self, lambda: C64) -> Option<(Vec<C64>, Vec<C64>)> {
        let n = self.order();
        let shift = lambda + C64::new(1e-10 * (1.0 + lambda.norm()), 1e-10 * (1.0 + lambda.norm()));
        let iterate = |transposed: bool| -> Option<Vec<C64>> {
            // (λI − H) y = b: `solve` of z = λ (the sign does not matter to a direction).
            let mut y = vec![C64::new(1.0, 0.0); n];
            for _ in 0..2 {
                y = self.solve(shift, &y, transposed)?;
                let norm = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
                if !(norm.is_finite() && norm > 0.0) {
                    return None;
                }
                y.iter_mut().for_each(|v| *v /= norm);
            }
            // Back to A's coordinates: Q y.
            Some(
                (0..n)
                    .map(|i| (0..n).map(|k| y[k] * self.q[(i, k)]).sum())
                    .collect(),
            )
        };
        Some((iterate(false)?, iterate(true)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, -4.0, -0.4, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.0, -9.0, -0.1,
            ],
        )
    }

    /// The Hessenberg solve against a dense complex LU of `zI − A`, both ways round.
    #[test]
    fn the_hessenberg_solve_is_the_dense_one() {
        let a = matrix();
        let h = Hessenberg::new(a.clone());
        let z = C64::new(0.3, 1.7);
        let b = DVector::from_vec(vec![1.0, -2.0, 0.5, 3.0]);
        let c = DVector::from_vec(vec![0.2, 0.0, 1.0, -1.0]);
        let dense = (DMatrix::<C64>::identity(4, 4) * z - a.map(|x| C64::new(x, 0.0)))
            .lu()
            .solve(&b.map(|x| C64::new(x, 0.0)))
            .unwrap();
        let expected: C64 = dense.iter().zip(c.iter()).map(|(y, c)| y * *c).sum();
        let got = h.transfer(z, &h.qt(&b), &h.cq(&c)).unwrap();
        assert!(
            (got - expected).norm() < 1e-13 * expected.norm(),
            "{got} {expected}"
        );
        // The transposed solve: cᵀ (zI − A)⁻¹ = ((zI − A)ᵀ)⁻¹ c.
        let left = h.solve(z, &h.qt(&c), true).unwrap();
        let left: Vec<C64> = (0..4)
            .map(|i| (0..4).map(|k| left[k] * h.q[(i, k)]).sum())
            .collect();
        let via_left: C64 = left.iter().zip(b.iter()).map(|(y, b)| y * *b).sum();
        assert!((via_left - expected).norm() < 1e-13 * expected.norm());
    }

    /// Inverse iteration gives `A v = λ v` and `wᵀ A = λ wᵀ`.
    #[test]
    fn eigenvectors_by_inverse_iteration() {
        let a = matrix();
        let h = Hessenberg::new(a.clone());
        let lambda = a.clone().complex_eigenvalues()[0];
        let (v, w) = h.eigenvectors(lambda).unwrap();
        let ac = a.map(|x| C64::new(x, 0.0));
        let (v, w) = (DVector::from_vec(v), DVector::from_vec(w));
        assert!((&ac * &v - &v * lambda).norm() < 1e-8, "right");
        assert!((ac.transpose() * &w - &w * lambda).norm() < 1e-8, "left");
    }
}
