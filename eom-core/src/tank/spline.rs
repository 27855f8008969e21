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
    dx: f64,
    n: usize,
    series: usize,
    /// `y[i * series + k]`.
    y: Vec<f64>,
    /// Second derivatives, same layout.
    m: Vec<f64>,
    /// Per interval and series the cubic in the local `t ∈ [0, 1]`, `[c0, c1, c2, c3]`
    /// (Horner at lookup).
    cubic: Vec<[f64; 4]>,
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
            for i in 0..inner {
                let (a, b, sup_i) = coefficients(i, inner);
                let denominator = b - if i > 0 { a * c[i - 1] } else { 0.0 };
                c[i] = sup_i / denominator;
                for k in 0..series {
                    let at = |j: usize| y[j * series + k];
                    let rhs = 6.0 * (at(i) - 2.0 * at(i + 1) + at(i + 2)) / (dx * dx);
                    let previous = if i > 0 {
                        a * d[(i - 1) * series + k]
                    } else {
                        0.0
                    };
                    d[i * series + k] = (rhs - previous) / denominator;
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
        let mut cubic = Vec::with_capacity(n.saturating_sub(1) * series);
        for i in 0..n.saturating_sub(1) {
            for k in 0..series {
                let (ya, yb) = (y[i * series + k], y[(i + 1) * series + k]);
                let (ma, mb) = (h2 * m[i * series + k], h2 * m[(i + 1) * series + k]);
                // (u³ − u) = −2t + 3t² − t³ ; (t³ − t).
                cubic.push([ya, yb - ya - 2.0 * ma - mb, 3.0 * ma, mb - ma]);
            }
        }
        Splines {
            x0,
            dx,
            n,
            series,
            y,
            m,
            cubic,
        }
    }

    /// The interval holding `x` (clamped to the grid): its cubics, one per series, and the
    /// local coordinate `t ∈ [0, 1]` to evaluate them at (`c0 + t (c1 + t (c2 + t c3))`). `None`
    /// for a one-node grid (then [`Splines::eval`]).
    #[inline]
    pub fn interval(&self, x: f64) -> Option<(&[[f64; 4]], f64)> {
        if self.n == 1 {
            return None;
        }
        let s = ((x - self.x0) / self.dx).clamp(0.0, (self.n - 1) as f64);
        let i = (s.floor() as usize).min(self.n - 2);
        Some((
            &self.cubic[i * self.series..(i + 1) * self.series],
            s - i as f64,
        ))
    }

    /// Every series at `x` (clamped to the grid) into `out`.
    #[inline]
    pub fn eval(&self, x: f64, out: &mut [f64]) {
        if self.n == 1 {
            out[..self.series].copy_from_slice(&self.y);
            return;
        }
        let s = ((x - self.x0) / self.dx).clamp(0.0, (self.n - 1) as f64);
        let i = (s.floor() as usize).min(self.n - 2);
        let t = s - i as f64;
        let row = &self.cubic[i * self.series..(i + 1) * self.series];
        for (o, c) in out.iter_mut().zip(row) {
            *o = c[0] + t * (c[1] + t * (c[2] + t * c[3]));
        }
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
