//! The Schur complement of a symmetric positive-definite block by a partial Cholesky.
//!
//! The tank solver condenses each slab onto its top layer: with the slab's unknowns split into
//! the eliminated ones `e` and the kept ones `t`, and its load `f`,
//!
//! ```text
//! [ K_ee  K_et  f_e ]            S = K_tt − K_te K_ee⁻¹ K_et     (the Dirichlet-to-Neumann matrix)
//! [ K_te  K_tt  f_t ]    ──→     g = f_t  − K_te K_ee⁻¹ f_e      (the load carried up)
//! [ f_eᵀ  f_tᵀ  0   ]            E =        f_eᵀ K_ee⁻¹ f_e      (the energy eliminated)
//! ```
//!
//! Running Cholesky's outer loop over the first `m` columns only leaves exactly
//! `[[S, g], [gᵀ, −E]]` in the trailing block (each step subtracts one rank-one term of
//! `K_te K_ee⁻¹ K_et`), so one sweep over one array gives all three — about `(N³ − k³)/6`
//! multiply–adds for `N` unknowns of which `k` are kept, against a full factorisation of `K_ee`
//! followed by `k + 1` pairs of triangular solves and two products.
//!
//! nalgebra factorises a whole matrix but has no partial factorisation; this one is the
//! right-looking loop on a column-major array, whose inner loop runs down a column (contiguous,
//! vectorised).

/// A pivot that should be positive was not: the eliminated block is not positive definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite;

/// Columns factorised together before the trailing block is updated: each pass over the
/// trailing block then subtracts a rank-`PANEL` term instead of a rank-one term (a quarter of the
/// memory traffic).
const PANEL: usize = 8;

/// Eliminates the first `m` unknowns of the symmetric matrix `a` (`dim × dim`, column-major; only
/// its lower triangle is read and written). Afterwards the lower triangle of the trailing
/// `(dim − m) × (dim − m)` block holds the Schur complement of the leading block, and the leading
/// block's lower triangle its Cholesky factor.
pub fn eliminate(a: &mut [f64], dim: usize, m: usize) -> Result<(), NotPositiveDefinite> {
    assert!(a.len() == dim * dim && m <= dim);
    for k0 in (0..m).step_by(PANEL) {
        let w = PANEL.min(m - k0);
        let (done, rest) = a.split_at_mut((k0 + w) * dim);
        let panel = &mut done[k0 * dim..];
        // The panel, left-looking: column c takes the panel's earlier columns, then is scaled.
        for c in 0..w {
            let k = k0 + c;
            let (left, right) = panel.split_at_mut(c * dim);
            let col = &mut right[..dim];
            for p in 0..c {
                let l = &left[p * dim..(p + 1) * dim];
                let lk = l[k];
                for (t, v) in col[k..].iter_mut().zip(&l[k..]) {
                    *t -= v * lk;
                }
            }
            let pivot = col[k];
            // Positive and finite (a NaN is neither).
            if !(pivot.is_finite() && pivot > 0.0) {
                return Err(NotPositiveDefinite);
            }
            let d = pivot.sqrt();
            col[k] = d;
            let inv = 1.0 / d;
            for v in &mut col[k + 1..] {
                *v *= inv;
            }
        }
        // The trailing block: column j less the panel's rank-w term.
        let panel = &panel[..w * dim];
        for j in k0 + w..dim {
            let target = &mut rest[(j - k0 - w) * dim + j..(j - k0 - w + 1) * dim];
            if w == PANEL {
                let len = target.len();
                let l: [&[f64]; PANEL] =
                    std::array::from_fn(|p| &panel[p * dim + j..p * dim + j + len]);
                let a: [f64; PANEL] = std::array::from_fn(|p| l[p][0]);
                for i in 0..len {
                    let mut t = target[i];
                    for p in 0..PANEL {
                        t = (-l[p][i]).mul_add(a[p], t);
                    }
                    target[i] = t;
                }
            } else {
                for p in 0..w {
                    let l = &panel[p * dim + j..(p + 1) * dim];
                    let lj = l[0];
                    for (t, v) in target.iter_mut().zip(l) {
                        *t -= v * lj;
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A symmetric positive-definite matrix with a spread of scales (a slab's stiffness spans
    /// several decades).
    fn spd(dim: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(dim, dim, |i, j| {
            ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.4 + if i == j { 1.0 } else { 0.0 }
        });
        let scale = DMatrix::from_fn(dim, dim, |i, j| {
            if i == j {
                10f64.powf(i as f64 / dim as f64 * 3.0)
            } else {
                0.0
            }
        });
        &scale * (&b * b.transpose() + DMatrix::identity(dim, dim)) * &scale
    }

    #[test]
    fn the_trailing_block_is_the_schur_complement_and_the_load_and_energy_follow() {
        let (dim, kept) = (23, 5);
        let m = dim - kept;
        let k = spd(dim);
        let f = nalgebra::DVector::from_fn(dim, |i, _| (i as f64 * 0.37).sin());
        // The augmented matrix [[K, f], [fᵀ, 0]].
        let n = dim + 1;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (dim, dim)).copy_from(&k);
        a.view_mut((0, dim), (dim, 1)).copy_from(&f);
        a.view_mut((dim, 0), (1, dim)).copy_from(&f.transpose());
        let mut flat = a.as_slice().to_vec();
        eliminate(&mut flat, n, m).unwrap();
        let out = DMatrix::from_column_slice(n, n, &flat);
        // The same by nalgebra: factorise K_ee, solve for K_et and f_e.
        let kee = k.view((0, 0), (m, m)).into_owned();
        let ket = k.view((0, m), (m, kept)).into_owned();
        let chol = kee.cholesky().unwrap();
        let x = chol.solve(&ket);
        let fe = f.rows(0, m).into_owned();
        let y = chol.solve(&fe);
        let s = k.view((m, m), (kept, kept)) - ket.transpose() * &x;
        let g = f.rows(m, kept) - ket.transpose() * &y;
        let energy = fe.dot(&y);
        let scale = s.amax();
        for i in 0..kept {
            for j in 0..=i {
                let got = out[(m + i, m + j)];
                assert!((got - s[(i, j)]).abs() <= 1e-12 * scale, "S[{i},{j}]");
            }
            assert!(
                (out[(dim, m + i)] - g[i]).abs() <= 1e-12 * g.amax(),
                "g[{i}]"
            );
        }
        assert!(
            (-out[(dim, dim)] - energy).abs() <= 1e-12 * energy,
            "energy"
        );
        // The leading block holds the Cholesky factor of K_ee.
        let l = chol.l();
        for i in 0..m {
            for j in 0..=i {
                assert!(
                    (out[(i, j)] - l[(i, j)]).abs() <= 1e-12 * l.amax(),
                    "L[{i},{j}]"
                );
            }
        }
    }

    #[test]
    fn an_indefinite_block_is_refused_not_factorised() {
        let mut k = spd(6);
        k[(2, 2)] = -1.0;
        let mut flat = k.as_slice().to_vec();
        assert_eq!(eliminate(&mut flat, 6, 4), Err(NotPositiveDefinite));
        // A NaN pivot too.
        let mut k = spd(6);
        k[(0, 0)] = f64::NAN;
        let mut flat = k.as_slice().to_vec();
        assert_eq!(eliminate(&mut flat, 6, 1), Err(NotPositiveDefinite));
        // Eliminating nothing changes nothing.
        let k = spd(6);
        let mut flat = k.as_slice().to_vec();
        eliminate(&mut flat, 6, 0).unwrap();
        assert_eq!(flat, k.as_slice());
    }
}
