//! Rows of stage derivatives stored flat, and their linear combinations in one pass.

/// Row `i` of rows of length `n` stored flat.
pub(crate) fn row(rows: &[f64], n: usize, i: usize) -> &[f64] {
    &rows[i * n..(i + 1) * n]
}

/// Most terms one DOP853 combination has (a stage row, the weights, an error estimate).
const MAX_TERMS: usize = 16;

/// Coefficient and row index of each term of one combination of the rows of K.
pub(crate) struct Terms {
    list: [(f64, usize); MAX_TERMS],
    len: usize,
}

impl Terms {
    fn new() -> Self {
        Terms {
            list: [(0.0, 0); MAX_TERMS],
            len: 0,
        }
    }

    fn push(&mut self, c: f64, row: usize) {
        self.list[self.len] = (c, row);
        self.len += 1;
    }

    pub(crate) fn as_slice(&self) -> &[(f64, usize)] {
        &self.list[..self.len]
    }
}

impl FromIterator<(f64, usize)> for Terms {
    fn from_iter<I: IntoIterator<Item = (f64, usize)>>(iter: I) -> Self {
        let mut terms = Terms::new();
        for (c, row) in iter {
            terms.push(c, row);
        }
        terms
    }
}

/// `out[j] = init[j] + Σ c · rows[i][j]` over `terms` in order (`init` zero when `None`), for
/// every component `j < out.len()`, the rows stored flat with `stride` entries each (a state's
/// parameters past its dynamic part are left out: their derivative is zero).
///
/// The same sums in the same order as one AXPY per term, so bit-identical to them, but each
/// component of `out` is loaded and stored once instead of once per term, and the rows are read
/// four components at a time, which the compiler turns into vector operations.
#[inline(always)]
pub(crate) fn combine(
    out: &mut [f64],
    init: Option<&[f64]>,
    terms: &[(f64, usize)],
    rows: &[f64],
    stride: usize,
) {
    let (n, w) = (out.len(), stride);
    let mut j = 0;
    while j + 4 <= n {
        let mut acc = match init {
            Some(x) => [x[j], x[j + 1], x[j + 2], x[j + 3]],
            None => [0.0; 4],
        };
        for &(c, i) in terms {
            let k = &rows[i * w + j..i * w + j + 4];
            for (a, k) in acc.iter_mut().zip(k) {
                *a += c * k;
            }
        }
        out[j..j + 4].copy_from_slice(&acc);
        j += 4;
    }
    for (j, o) in out.iter_mut().enumerate().skip(j) {
        let mut a = init.map_or(0.0, |x| x[j]);
        for &(c, i) in terms {
            a += c * rows[i * w + j];
        }
        *o = a;
    }
}
