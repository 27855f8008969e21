//! Cubic splines (not-a-knot) on a uniform grid, several series at once: the tank's parameters against
//! its liquid volume, read at every right-hand-side evaluation.
//!
//! Written here: the grid is uniform, so a lookup is one index computation and one cubic per
//! series, with nothing allocated; the second derivatives come from one tridiagonal solve at
//! build time. A spline (C², unlike linear interpolation) keeps the integrator's error control
//! free of the kinks a piecewise-linear table would put at every node.

/// Several series `y_k(x)` on the uniform grid `x_0 + i Δ`, `i = 0 … n − 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Splines {
    x0: f64,
    n: usize,
    series: usize,
    /// `y[i * series + k]`.
    y: Vec<f64>,
    /// Second derivatives, same layout.
    m: Vec<f64>,
    /// `1/dx`.
    inv_dx: f64,
    /// Lane groups per interval: `⌈series / LANES⌉`.
    groups: usize,
    /// Per interval and lane group the cubics in the local `t ∈ [0, 1]` of `LANES` series,
    /// `[c0, c1, c2, c3]` each a lane array (Horner at lookup, one vector per coefficient); the
    /// last group padded with zeros.
    cubic: Vec<[[f64; LANES]; 4]>,
}

/// Series evaluated together (one AVX-512 vector, two AVX2 ones).
pub const LANES: usize = 8;

/// Where a lookup falls: the interval and the local coordinate in it (none on a one-node grid).
#[derive(Clone, Copy, Debug)]
struct Located(Option<(usize, f64)>);

/// One lane group's cubics `[c0, c1, c2, c3]` at the local coordinate `t` (Horner, one vector
/// per coefficient).
#[inline(always)]
pub fn horner(group: &[[f64; LANES]; 4], t: f64) -> [f64; LANES] {
    let [c0, c1, c2, c3] = group;
    std::array::from_fn(|l| c0[l] + t * (c1[l] + t * (c2[l] + t * c3[l])))
}

impl Splines {
    /// Not-a-knot cubic splines through `values[i][k]` at `x0 + i dx` (four nodes or more; with
    /// two or three, linear between the nodes; with one, constant).
    pub fn new(x0: f64, dx: f64, values: &[Vec<f64>]) -> Self {
        let n = values.len();
        let series = values.first().map_or(0, Vec::len);
        let y: Vec<f64> = values.iter().flatten().copied().collect();
        let mut m = vec![0.0; n * series];
        if n > 3 {
            // m_{i−1} + 4 m_i + m_{i+1} = 6 (y_{i−1} − 2 y_i + y_{i+1}) / Δ² inside, closed by
            // not-a-knot ends: m_0 = 2 m_1 − m_2 (the third derivative continuous at x_1), which
            // turns the first row into 6 m_1 = r_1, and likewise at the other end. The Thomas
            // algorithm, the same factors for every series.
            let inner = n - 2;
            let mut c = vec![0.0; inner];
            let mut d = vec![0.0; inner * series];
            // Reciprocals once: a division per node and series costs more than the rest.
            let six_over_dx2 = 6.0 / (dx * dx);
            for i in 0..inner {
                let (a, b, sup_i) = coefficients(i, inner);
                let inverse = 1.0 / (b - if i > 0 { a * c[i - 1] } else { 0.0 });
                c[i] = sup_i * inverse;
                for k in 0..series {
                    let at = |j: usize| y[j * series + k];
                    let rhs = six_over_dx2 * (at(i) - 2.0 * at(i + 1) + at(i + 2));
                    let previous = if i > 0 {
                        a * d[(i - 1) * series + k]
                    } else {
                        0.0
                    };
                    d[i * series + k] = (rhs - previous) * inverse;
                }
            }
            for i in (0..inner).rev() {
                for k in 0..series {
                    let next = if i + 1 < inner {
                        m[(i + 2) * series + k]
                    } else {
                        0.0
                    };
                    m[(i + 1) * series + k] = d[i * series + k] - c[i] * next;
                }
            }
            for k in 0..series {
                m[k] = 2.0 * m[series + k] - m[2 * series + k];
                m[(n - 1) * series + k] = 2.0 * m[(n - 2) * series + k] - m[(n - 3) * series + k];
            }
        }
        // y(t) = u y_a + t y_b + Δ²/6 ((u³ − u) m_a + (t³ − t) m_b), u = 1 − t, as a cubic in t.
        let h2 = dx * dx / 6.0;
        let groups = series.div_ceil(LANES);
        let mut cubic = vec![[[0.0; LANES]; 4]; n.saturating_sub(1) * groups];
        for i in 0..n.saturating_sub(1) {
            for k in 0..series {
                let (ya, yb) = (y[i * series + k], y[(i + 1) * series + k]);
                let (ma, mb) = (h2 * m[i * series + k], h2 * m[(i + 1) * series + k]);
                // (u³ − u) = −2t + 3t² − t³ ; (t³ − t).
                let c = [ya, yb - ya - 2.0 * ma - mb, 3.0 * ma, mb - ma];
                let group = &mut cubic[i * groups + k / LANES];
                for (j, cj) in c.into_iter().enumerate() {
                    group[j][k % LANES] = cj;
                }
            }
        }
        Splines {
            x0,
            n,
            series,
            y,
            m,
            inv_dx: 1.0 / dx,
            groups,
            cubic,
        }
    }

    /// Every series at `x` (clamped to the grid) into `out` (at least as long as a node's series).
    #[inline]
    pub fn eval(&self, x: f64, out: &mut [f64]) {
        self.eval_range(x, 0..self.series, out);
    }

    /// The series `range` at `x` (clamped to the grid) into `out[..range.len()]`: the lane
    /// groups that hold the range, evaluated whole.
    #[inline]
    pub fn eval_range(&self, x: f64, range: std::ops::Range<usize>, out: &mut [f64]) {
        let at = self.locate(x);
        let mut k = range.start;
        while k < range.end {
            let g = k / LANES;
            let v = self.group(at, g);
            let end = range.end.min((g + 1) * LANES);
            for j in k..end {
                out[j - range.start] = v[j - g * LANES];
            }
            k = end;
        }
    }

    /// Where `x` (clamped to the grid) falls, for [`Splines::group`].
    #[inline(always)]
    fn locate(&self, x: f64) -> Located {
        if self.n == 1 {
            return Located(None);
        }
        let s = ((x - self.x0) * self.inv_dx).clamp(0.0, (self.n - 1) as f64);
        let i = (s.floor() as usize).min(self.n - 2);
        Located(Some((i, s - i as f64)))
    }

    /// The series `g·LANES .. (g + 1)·LANES` at `at` (zero past the last series).
    #[inline(always)]
    fn group(&self, at: Located, g: usize) -> [f64; LANES] {
        match at.0 {
            Some((i, t)) => horner(&self.cubic[i * self.groups + g], t),
            None => {
                let mut v = [0.0; LANES];
                let end = self.series.min((g + 1) * LANES);
                for k in g * LANES..end {
                    v[k - g * LANES] = self.y[k];
                }
                v
            }
        }
    }

    /// The lane groups of interval `i` (`0 ≤ i < n − 1`; none on a one-node grid).
    pub fn interval_groups(&self, i: usize) -> &[[[f64; LANES]; 4]] {
        &self.cubic[i * self.groups..(i + 1) * self.groups]
    }
}

/// Row `i` of the inner system (sub, diagonal, super): `(1, 4, 1)`, and `(0, 6, 0)` at the two
/// not-a-knot ends.
fn coefficients(i: usize, inner: usize) -> (f64, f64, f64) {
    if i == 0 || i + 1 == inner {
        (0.0, 6.0, 0.0)
    } else {
        (1.0, 4.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spline_passes_through_its_nodes_and_reproduces_a_line() {
        let values: Vec<Vec<f64>> = (0..11)
            .map(|i| {
                let x = i as f64 * 0.1;
                vec![2.0 * x - 1.0, x.sin()]
            })
            .collect();
        let s = Splines::new(0.0, 0.1, &values);
        let mut out = [0.0; 2];
        for (i, v) in values.iter().enumerate() {
            s.eval(i as f64 * 0.1, &mut out);
            assert!((out[0] - v[0]).abs() < 1e-14 && (out[1] - v[1]).abs() < 1e-14);
        }
        s.eval(0.537, &mut out);
        assert!((out[0] - (2.0 * 0.537 - 1.0)).abs() < 1e-14);
        // Between nodes, fourth order: Δ⁴ |sin⁗| / 384 ≈ 2e-7 inside, a larger constant in the
        // end intervals (0.02 Δ⁴).
        for (x, tolerance) in [(0.537, 3e-7), (0.04, 3e-6), (0.97, 3e-6)] {
            s.eval(x, &mut out);
            assert!(
                (out[1] - x.sin()).abs() < tolerance,
                "{x}: {}",
                out[1] - x.sin()
            );
        }
        // A cubic is reproduced exactly (not-a-knot).
        let cubic: Vec<Vec<f64>> = (0..6)
            .map(|i| vec![(i as f64).powi(3) - 2.0 * i as f64])
            .collect();
        let c = Splines::new(0.0, 1.0, &cubic);
        c.eval(2.3, &mut out);
        assert!(
            (out[0] - (2.3f64.powi(3) - 4.6)).abs() < 1e-12,
            "{}",
            out[0]
        );
    }
}
