//! Frequency responses and eigenvectors from one real Schur form.
//!
//! `A = Q T Qᵀ` with `Q` orthogonal and `T` upper *quasi*-triangular: 1 × 1 blocks on the
//! diagonal for real eigenvalues, 2 × 2 blocks for complex pairs. The eigenvalues are the
//! blocks'. A transfer `c (zI − A)⁻¹ b` is `(cQ) (zI − T)⁻¹ (Qᵀb)`, and `(zI − T) y = Qᵀb` is
//! one back substitution, block by block (a 2 × 2 block's two unknowns by its determinant):
//! about n²/2 complex multiply-adds a frequency, with no elimination and no pivoting — the
//! Hessenberg method of Laub (*Efficient multivariable frequency response computations*, IEEE
//! TAC 1981) needs an elimination on top. The decomposition, done once, is backward stable as
//! Laub's is. The same substitution, shifted a hair off an eigenvalue, gives its right
//! eigenvector by inverse iteration, and the transposed one (a forward substitution) its left.

use nalgebra::{Complex, DMatrix, DVector};

/// A complex number.
pub type C64 = Complex<f64>;

/// Frequencies [`SchurForm::transfers`] solves for together.
pub const LANES: usize = 8;

/// `A` in real Schur form.
#[derive(Clone, Debug)]
pub struct SchurForm {
    /// The orthogonal `Q`.
    pub q: DMatrix<f64>,
    /// The upper quasi-triangular `T = Qᵀ A Q`, by rows.
    t: Vec<f64>,
    /// The first row of each diagonal block and its size (1 or 2), top to bottom.
    blocks: Vec<(usize, usize)>,
    /// The eigenvalues, a pair's upper one first.
    eigenvalues: Vec<C64>,
}

impl SchurForm {
    /// The real Schur form of a square `a`; `None` if the QR iteration does not converge within
    /// `max_iterations`.
    pub fn new(a: DMatrix<f64>, max_iterations: usize) -> Option<Self> {
        let n = a.nrows();
        let schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, max_iterations)?;
        let (q, t) = schur.unpack();
        let mut blocks = Vec::new();
        let mut eigenvalues = Vec::with_capacity(n);
        let mut i = 0;
        while i < n {
            if i + 1 < n && t[(i + 1, i)] != 0.0 {
                let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
                let mean = 0.5 * (a + d);
                let disc = C64::new(0.25 * (a - d) * (a - d) + b * c, 0.0).sqrt();
                let (hi, lo) = (mean + disc, mean - disc);
                eigenvalues.extend(if hi.im >= lo.im { [hi, lo] } else { [lo, hi] });
                blocks.push((i, 2));
                i += 2;
            } else {
                eigenvalues.push(C64::new(t[(i, i)], 0.0));
                blocks.push((i, 1));
                i += 1;
            }
        }
        let t = (0..n * n).map(|k| t[(k / n, k % n)]).collect();
        Some(SchurForm {
            q,
            t,
            blocks,
            eigenvalues,
        })
    }

    /// The order `n`.
    pub fn order(&self) -> usize {
        self.q.nrows()
    }

    /// The eigenvalues of `A`.
    pub fn eigenvalues(&self) -> &[C64] {
        &self.eigenvalues
    }

    fn t(&self, i: usize, j: usize) -> f64 {
        self.t[i * self.order() + j]
    }

    /// One diagonal block's unknowns from its right-hand side `s` (its rows less what the
    /// solved unknowns give): a 1 × 1 block by division, a 2 × 2 block [[z − a, −b], [−c, z − d]]
    /// (transposed: b and c swapped) by its determinant; `None` at an eigenvalue.
    #[inline]
    fn block(
        &self,
        z: C64,
        i: usize,
        size: usize,
        transposed: bool,
        s0: C64,
        s1: C64,
    ) -> Option<(C64, C64)> {
        // One real division a block: `1/w = conj(w)/|w|²`.
        let inverse = |w: C64| {
            let n = w.norm_sqr();
            (n != 0.0).then(|| w.conj() * (1.0 / n))
        };
        if size == 1 {
            let d = inverse(z - self.t(i, i))?;
            return Some((s0 * d, C64::new(0.0, 0.0)));
        }
        let (a, d) = (z - self.t(i, i), z - self.t(i + 1, i + 1));
        let (b, c) = if transposed {
            (self.t(i + 1, i), self.t(i, i + 1))
        } else {
            (self.t(i, i + 1), self.t(i + 1, i))
        };
        let det = inverse(a * d - b * c)?;
        Some(((d * s0 + s1 * b) * det, (a * s1 + s0 * c) * det))
    }

    /// `y` with `(zI − T) y = b` (`transposed`: `(zI − T)ᵀ y = b`) in `y`, which holds `b` on
    /// entry; `false` if `z` is an eigenvalue to working precision (or the answer overflows).
    pub fn solve_in_place(&self, z: C64, y: &mut [C64], transposed: bool) -> bool {
        let n = self.order();
        let block = |i, size, s0, s1| self.block(z, i, size, transposed, s0, s1);
        // A block's entries of `y` (the second 0 for a 1 × 1 block), and its unknowns put back.
        let rows = |y: &[C64], i: usize, size: usize| {
            [
                y[i],
                if size == 2 {
                    y[i + 1]
                } else {
                    C64::new(0.0, 0.0)
                },
            ]
        };
        let put = |y: &mut [C64], i: usize, size: usize, (u, v): (C64, C64)| {
            y[i] = u;
            if size == 2 {
                y[i + 1] = v;
            }
        };
        let finite = |v: C64| v.re.is_finite() && v.im.is_finite();
        if transposed {
            // Lower quasi-triangular: top to bottom, row i of Tᵀ being column i of T.
            for &(i, size) in &self.blocks {
                let mut s = rows(y, i, size);
                for (r, s) in s.iter_mut().enumerate().take(size) {
                    for (j, yj) in y.iter().enumerate().take(i) {
                        *s += yj * self.t(j, i + r);
                    }
                }
                let Some(solved) = block(i, size, s[0], s[1]) else {
                    return false;
                };
                put(y, i, size, solved);
            }
        } else {
            for &(i, size) in self.blocks.iter().rev() {
                let mut s = rows(y, i, size);
                for (r, s) in s.iter_mut().enumerate().take(size) {
                    let row = &self.t[(i + r) * n + i + size..(i + r + 1) * n];
                    let (mut re, mut im) = (0.0, 0.0);
                    for (yj, tj) in y[i + size..].iter().zip(row) {
                        re += yj.re * tj;
                        im += yj.im * tj;
                    }
                    *s += C64::new(re, im);
                }
                let Some(solved) = block(i, size, s[0], s[1]) else {
                    return false;
                };
                put(y, i, size, solved);
            }
        }
        y.iter().all(|v| finite(*v))
    }

    /// `c (zI − A)⁻¹ b` for real `c` (a row) and `b` (a column), given `Qᵀ b` and `c Q`, in
    /// `scratch` (as long as `b`).
    pub fn transfer(&self, z: C64, qt_b: &[C64], c_q: &[f64], scratch: &mut [C64]) -> Option<C64> {
        scratch.copy_from_slice(qt_b);
        self.solve_in_place(z, scratch, false)
            .then(|| scratch.iter().zip(c_q).map(|(y, c)| y * *c).sum())
    }

    /// [`SchurForm::transfer`] at each of `zs`: the same substitution for [`LANES`] frequencies
    /// at a time, each row of `T` read once for all of them (the multiply-adds of the lanes are
    /// independent, so they run side by side in the vector units). Equal to `transfer` at each
    /// `z` to the last bit but the order of additions.
    pub fn transfers(&self, zs: &[C64], qt_b: &[C64], c_q: &[f64]) -> Vec<Option<C64>> {
        let n = self.order();
        let mut out = Vec::with_capacity(zs.len());
        let (mut re, mut im) = (vec![[0.0; LANES]; n], vec![[0.0; LANES]; n]);
        for chunk in zs.chunks(LANES) {
            let mut ok = [true; LANES];
            for k in 0..n {
                re[k] = [qt_b[k].re; LANES];
                im[k] = [qt_b[k].im; LANES];
            }
            for &(i, size) in self.blocks.iter().rev() {
                // The block's rows less what the solved unknowns give, lane by lane.
                let mut s = [[C64::new(0.0, 0.0); LANES]; 2];
                for (r, s) in s.iter_mut().enumerate().take(size) {
                    let row = &self.t[(i + r) * n + i + size..(i + r + 1) * n];
                    let (mut sr, mut si) = (re[i + r], im[i + r]);
                    for ((yr, yi), t) in re[i + size..].iter().zip(&im[i + size..]).zip(row) {
                        for l in 0..LANES {
                            sr[l] += yr[l] * t;
                            si[l] += yi[l] * t;
                        }
                    }
                    for l in 0..LANES {
                        s[l] = C64::new(sr[l], si[l]);
                    }
                }
                for (l, &z) in chunk.iter().enumerate() {
                    match self.block(z, i, size, false, s[0][l], s[1][l]) {
                        Some((u, v)) => {
                            (re[i][l], im[i][l]) = (u.re, u.im);
                            if size == 2 {
                                (re[i + 1][l], im[i + 1][l]) = (v.re, v.im);
                            }
                        }
                        None => ok[l] = false,
                    }
                }
            }
            for (l, _) in chunk.iter().enumerate() {
                let (mut lr, mut li) = (0.0, 0.0);
                for k in 0..n {
                    lr += re[k][l] * c_q[k];
                    li += im[k][l] * c_q[k];
                }
                let v = C64::new(lr, li);
                out.push((ok[l] && v.re.is_finite() && v.im.is_finite()).then_some(v));
            }
        }
        out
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
    /// one step of inverse iteration each, shifted off `lambda` by a hair so that the solve is
    /// defined: the step multiplies the eigenvector's share of the start by about 1e10 against
    /// that of an eigenvalue 1e-6 away, which is all the participation factors need.
    pub fn eigenvectors(&self, lambda: C64) -> Option<(Vec<C64>, Vec<C64>)> {
        let n = self.order();
        let hair = 1e-10 * (1.0 + lambda.norm());
        let shift = lambda + C64::new(hair, hair);
        let iterate = |transposed: bool| -> Option<Vec<C64>> {
            let mut y = vec![C64::new(1.0, 0.0); n];
            if !self.solve_in_place(shift, &mut y, transposed) {
                return None;
            }
            let norm = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            y.iter_mut().for_each(|v| *v /= norm);
            // Back to A's coordinates: Q y, its real and imaginary parts by two products.
            let re = &self.q * DVector::from_iterator(n, y.iter().map(|v| v.re));
            let im = &self.q * DVector::from_iterator(n, y.iter().map(|v| v.im));
            Some(
                re.iter()
                    .zip(im.iter())
                    .map(|(r, i)| C64::new(*r, *i))
                    .collect(),
            )
        };
        Some((iterate(false)?, iterate(true)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two coupled oscillators (a complex pair each: two 2 × 2 blocks) and a real pole.
    fn matrix() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            5,
            5,
            &[
                0.0, 1.0, 0.0, 0.0, 0.0, //
                -4.0, -0.4, 1.0, 0.0, 0.3, //
                0.0, 0.0, 0.0, 1.0, 0.0, //
                0.5, 0.0, -9.0, -0.1, 0.0, //
                0.2, 0.0, 0.0, 0.7, -2.0,
            ],
        )
    }

    fn dense(a: &DMatrix<f64>, z: C64, b: &DVector<f64>) -> DVector<C64> {
        (DMatrix::<C64>::identity(a.nrows(), a.ncols()) * z - a.map(|x| C64::new(x, 0.0)))
            .lu()
            .solve(&b.map(|x| C64::new(x, 0.0)))
            .unwrap()
    }

    /// The quasi-triangular substitution against a dense complex LU of `zI − A`, both ways
    /// round, and the blocks' eigenvalues against nalgebra's.
    #[test]
    fn the_schur_solve_is_the_dense_one() {
        let a = matrix();
        let s = SchurForm::new(a.clone(), 200).unwrap();
        assert!(
            s.blocks.iter().filter(|b| b.1 == 2).count() == 2,
            "{:?}",
            s.blocks
        );
        let z = C64::new(0.3, 1.7);
        let b = DVector::from_vec(vec![1.0, -2.0, 0.5, 3.0, -1.0]);
        let c = DVector::from_vec(vec![0.2, 0.0, 1.0, -1.0, 0.4]);
        let expected: C64 = dense(&a, z, &b)
            .iter()
            .zip(c.iter())
            .map(|(y, c)| y * *c)
            .sum();
        let mut scratch = vec![C64::new(0.0, 0.0); 5];
        let got = s.transfer(z, &s.qt(&b), &s.cq(&c), &mut scratch).unwrap();
        assert!(
            (got - expected).norm() < 1e-13 * expected.norm(),
            "{got} {expected}"
        );
        // The transposed solve: cᵀ (zI − A)⁻¹ = ((zI − A)ᵀ)⁻¹ c.
        let mut left = s.qt(&c);
        assert!(s.solve_in_place(z, &mut left, true));
        let left: Vec<C64> = (0..5)
            .map(|i| (0..5).map(|k| left[k] * s.q[(i, k)]).sum())
            .collect();
        let via_left: C64 = left.iter().zip(b.iter()).map(|(y, b)| y * *b).sum();
        assert!((via_left - expected).norm() < 1e-13 * expected.norm());
        let mut ours: Vec<C64> = s.eigenvalues().to_vec();
        let mut theirs: Vec<C64> = a.complex_eigenvalues().iter().copied().collect();
        for v in [&mut ours, &mut theirs] {
            v.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        }
        for (x, y) in ours.iter().zip(&theirs) {
            assert!((x - y).norm() < 1e-12, "{x} {y}");
        }
    }

    /// The frequencies solved together are each one solved alone, to rounding (the order of
    /// the additions differs), a chunk short of [`LANES`] and an eigenvalue among them included.
    #[test]
    fn transfers_are_each_transfer() {
        let a = matrix();
        let s = SchurForm::new(a, 200).unwrap();
        let (b, c) = (
            s.qt(&DVector::from_vec(vec![1.0, -2.0, 0.5, 3.0, -1.0])),
            s.cq(&DVector::from_vec(vec![0.2, 0.0, 1.0, -1.0, 0.4])),
        );
        let mut zs: Vec<C64> = (0..11)
            .map(|k| C64::new(0.01 * k as f64, 0.3 * k as f64))
            .collect();
        zs.push(C64::new(-2.0, 0.0));
        let real = s
            .eigenvalues()
            .iter()
            .find(|l| l.im == 0.0)
            .copied()
            .unwrap();
        zs[5] = real;
        let together = s.transfers(&zs, &b, &c);
        assert_eq!(together.len(), zs.len());
        let mut scratch = b.clone();
        for (z, t) in zs.iter().zip(&together) {
            match (s.transfer(*z, &b, &c, &mut scratch), t) {
                (Some(x), Some(y)) => assert!((x - y).norm() <= 1e-14 * x.norm(), "{z}: {x} {y}"),
                (None, None) => {}
                (x, y) => panic!("{z}: {x:?} {y:?}"),
            }
        }
        assert!(together[5].is_none(), "at the eigenvalue {real}");
    }

    /// At an eigenvalue the solve says so instead of dividing by zero.
    #[test]
    fn an_eigenvalue_is_refused() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -3.0]);
        let s = SchurForm::new(a, 200).unwrap();
        let mut y = vec![C64::new(1.0, 0.0); 2];
        assert!(!s.solve_in_place(C64::new(-3.0, 0.0), &mut y, false));
    }

    /// Inverse iteration gives `A v = λ v` and `wᵀ A = λ wᵀ`.
    #[test]
    fn eigenvectors_by_inverse_iteration() {
        let a = matrix();
        let s = SchurForm::new(a.clone(), 200).unwrap();
        let ac = a.map(|x| C64::new(x, 0.0));
        for &lambda in s.eigenvalues() {
            let (v, w) = s.eigenvectors(lambda).unwrap();
            let (v, w) = (DVector::from_vec(v), DVector::from_vec(w));
            assert!((&ac * &v - &v * lambda).norm() < 1e-8, "right {lambda}");
            assert!(
                (ac.transpose() * &w - &w * lambda).norm() < 1e-8,
                "left {lambda}"
            );
        }
    }
}
