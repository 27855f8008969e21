//! Cubic splines (not-a-knot), several series at once: a tank's parameters against its fill
//! height, and the run's time table against time.
//!
//! Written here: a lookup is one interval search and one cubic per series, with nothing
//! allocated; the second derivatives come from one tridiagonal solve at build time. A spline (C²,
//! unlike linear interpolation) keeps the integrator's error control free of the kinks a
//! piecewise-linear table would put at every node. Nodes may be spaced unevenly (a tank's table
//! is graded towards a dome's apex, where its parameters change fastest).

/// Several series `y_k(x)` on the grid `x_0 < x_1 < … < x_{n−1}`.
#[derive(Clone, Debug, PartialEq)]
pub struct Splines {
    /// The nodes.
    x: Vec<f64>,
    n: usize,
    series: usize,
    /// `y[i * series + k]`.
    y: Vec<f64>,
    /// Lane groups per interval: `⌈series / LANES⌉`.
    groups: usize,
    /// Per interval and lane group the cubics in the local `t ∈ [0, 1]` of `LANES` series,
    /// `[c0, c1, c2, c3]` each a lane array (Horner at lookup, one vector per coefficient); the
    /// last group padded with zeros.
    cubic: Vec<[[f64; LANES]; 4]>,
}

/// Series evaluated together (one AVX-512 vector, two AVX2 ones).
pub(crate) const LANES: usize = 8;

/// Where a lookup falls: the interval and the local coordinate in it (none on a one-node grid).
#[derive(Clone, Copy, Debug)]
struct Located(Option<(usize, f64)>);

/// One lane group's cubics `[c0, c1, c2, c3]` at the local coordinate `t` (Horner, one vector
/// per coefficient).
#[inline(always)]
pub(crate) fn horner(group: &[[f64; LANES]; 4], t: f64) -> [f64; LANES] {
    let [c0, c1, c2, c3] = group;
    std::array::from_fn(|l| c0[l] + t * (c1[l] + t * (c2[l] + t * c3[l])))
}

impl Splines {
    /// Not-a-knot cubic splines through `values[i][k]` at the increasing nodes `x[i]` (four
    /// nodes or more; with two or three, linear between the nodes; with one, constant).
    pub fn through(x: &[f64], values: &[Vec<f64>]) -> Self {
        let n = values.len();
        assert_eq!(x.len(), n, "one node per row of values");
        let series = values.first().map_or(0, Vec::len);
        let y: Vec<f64> = values.iter().flatten().copied().collect();
        let width: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let mut m = vec![0.0; n * series];
        if n > 3 {
            // Inside, with h_i = x_{i+1} − x_i:
            //   h_{i−1} m_{i−1} + 2 (h_{i−1} + h_i) m_i + h_i m_{i+1} = 6 (s_i − s_{i−1}),
            // s_i the slope of interval i; closed by not-a-knot ends (the third derivative
            // continuous at x_1 and x_{n−2}): m_0 = m_1 + (h_0/h_1)(m_1 − m_2), which folds into
            // the first row, and likewise at the other end. The Thomas algorithm, the same
            // factors for every series.
            let inner = n - 2;
            let mut c = vec![0.0; inner];
            let mut d = vec![0.0; inner * series];
            // Reciprocals once: a division per node and series costs more than the rest.
            let inverse_width: Vec<f64> = width.iter().map(|w| 1.0 / w).collect();
            let slope = |i: usize, k: usize| {
                (y[(i + 1) * series + k] - y[i * series + k]) * inverse_width[i]
            };
            for i in 0..inner {
                let (sub, diag, sup) = row(&width, i, inner);
                let inverse = 1.0 / (diag - if i > 0 { sub * c[i - 1] } else { 0.0 });
                c[i] = sup * inverse;
                for k in 0..series {
                    let rhs = 6.0 * (slope(i + 1, k) - slope(i, k));
                    let previous = if i > 0 {
                        sub * d[(i - 1) * series + k]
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
            let (first, last) = (width[0] / width[1], width[n - 2] / width[n - 3]);
            for k in 0..series {
                let (m1, m2) = (m[series + k], m[2 * series + k]);
                let (a, b) = (m[(n - 2) * series + k], m[(n - 3) * series + k]);
                m[k] = m1 + first * (m1 - m2);
                m[(n - 1) * series + k] = a + last * (a - b);
            }
        }
        // y(t) = u y_a + t y_b + h²/6 ((u³ − u) m_a + (t³ − t) m_b), u = 1 − t, as a cubic in t.
        let groups = series.div_ceil(LANES);
        let mut cubic = vec![[[0.0; LANES]; 4]; n.saturating_sub(1) * groups];
        for i in 0..n.saturating_sub(1) {
            let h2 = width[i] * width[i] / 6.0;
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
            x: x.to_vec(),
            n,
            series,
            y,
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
        let last = self.n - 2;
        let i = self.x[1..=last].partition_point(|&k| k <= x).min(last);
        let t = ((x - self.x[i]) / (self.x[i + 1] - self.x[i])).clamp(0.0, 1.0);
        Located(Some((i, t)))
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

    /// The width of the interval holding `x` (clamped to the grid; `None` on a one-node grid).
    pub fn interval_width(&self, x: f64) -> Option<f64> {
        let (i, _) = self.locate(x).0?;
        Some(self.x[i + 1] - self.x[i])
    }

    /// The lane groups of interval `i` (`0 ≤ i < n − 1`; none on a one-node grid).
    pub fn interval_groups(&self, i: usize) -> &[[[f64; LANES]; 4]] {
        &self.cubic[i * self.groups..(i + 1) * self.groups]
    }
}

/// Row `i` of the inner system (sub, diagonal, super) for the interval widths `h`: `(h_{i−1},
/// 2 (h_{i−1} + h_i), h_i)`, with the not-a-knot ends folded into the first and last rows.
fn row(h: &[f64], i: usize, inner: usize) -> (f64, f64, f64) {
    let (a, b) = (h[i], h[i + 1]);
    let (mut sub, mut diag, mut sup) = (a, 2.0 * (a + b), b);
    if i == 0 {
        // m_0 = m_1 (1 + a/b) − m_2 a/b.
        diag += a * (1.0 + a / b);
        sup -= a * a / b;
        sub = 0.0;
    }
    if i + 1 == inner {
        // m_{n−1} = m_{n−2} (1 + b/a) − m_{n−3} b/a.
        diag += b * (1.0 + b / a);
        sub -= b * b / a;
        sup = 0.0;
    }
    (sub, diag, sup)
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
        let s = Splines::through(
            &(0..11).map(|i| i as f64 * 0.1).collect::<Vec<_>>(),
            &values,
        );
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
        let c = Splines::through(&(0..6).map(|i| i as f64).collect::<Vec<_>>(), &cubic);
        c.eval(2.3, &mut out);
        assert!(
            (out[0] - (2.3f64.powi(3) - 4.6)).abs() < 1e-12,
            "{}",
            out[0]
        );
    }

    /// On uneven nodes (graded as a tank's table is towards an apex): a cubic is reproduced
    /// exactly, four nodes give the one cubic through them, and the error on `sin` falls as the
    /// fourth power of the spacing.
    #[test]
    fn uneven_nodes_keep_the_spline_exact_for_cubics_and_fourth_order() {
        let graded = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let u = i as f64 / (n - 1) as f64;
                    1.0 - (1.0 - u) * (1.0 + 0.8 * u)
                })
                .collect()
        };
        let f = |x: f64| 3.0 * x * x * x - x * x + 0.5 * x - 2.0;
        for n in [4, 5, 9] {
            let x = graded(n);
            let rows: Vec<Vec<f64>> = x.iter().map(|&x| vec![f(x)]).collect();
            let s = Splines::through(&x, &rows);
            let mut out = [0.0];
            for k in 0..=50 {
                let at = k as f64 / 50.0;
                s.eval(at, &mut out);
                assert!(
                    (out[0] - f(at)).abs() < 1e-13,
                    "n {n}, x {at}: {}",
                    out[0] - f(at)
                );
            }
        }
        let error = |n: usize| -> f64 {
            let x = graded(n);
            let rows: Vec<Vec<f64>> = x.iter().map(|&x| vec![(3.0 * x).sin()]).collect();
            let s = Splines::through(&x, &rows);
            let mut out = [0.0];
            (0..=400)
                .map(|k| {
                    let at = k as f64 / 400.0;
                    s.eval(at, &mut out);
                    (out[0] - (3.0 * at).sin()).abs()
                })
                .fold(0.0, f64::max)
        };
        let (coarse, fine) = (error(11), error(21));
        let order = (coarse / fine).log2();
        assert!(order > 3.7 && order < 4.5, "order {order}");
    }
}
