//! Dormand–Prince 5(4) with Shampine's order-4 continuous extension.

use super::OdeSystem;
use super::SolveError;
use super::adaptive::{Scheme, error_norm};
use super::rows::{Terms, combine, row};

/// Dormand–Prince 5(4), with the same flat row storage as [`super::dop853::Dop853`].
pub(crate) struct Dopri5 {
    n: usize,
    /// Entries in the error norm.
    m: usize,
    /// The 7 stage derivatives, row `i` at `k[i n..(i + 1) n]`.
    k: Vec<f64>,
    /// The stage argument, later the error estimate.
    tmp: Vec<f64>,
    /// The 4 rows of the continuous extension's coefficients.
    q: Vec<f64>,
    h: f64,
}

const DP5_C: [f64; 6] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0];
pub(super) const DP5_A: [[f64; 5]; 6] = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
];
pub(super) const DP5_B: [f64; 6] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
];
const DP5_E: [f64; 7] = [
    -71.0 / 57600.0,
    0.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
];
const DP5_P: [[f64; 4]; 7] = [
    [
        1.0,
        -8048581381.0 / 2820520608.0,
        8663915743.0 / 2820520608.0,
        -12715105075.0 / 11282082432.0,
    ],
    [0.0, 0.0, 0.0, 0.0],
    [
        0.0,
        131558114200.0 / 32700410799.0,
        -68118460800.0 / 10900136933.0,
        87487479700.0 / 32700410799.0,
    ],
    [
        0.0,
        -1754552775.0 / 470086768.0,
        14199869525.0 / 1410260304.0,
        -10690763975.0 / 1880347072.0,
    ],
    [
        0.0,
        127303824393.0 / 49829197408.0,
        -318862633887.0 / 49829197408.0,
        701980252875.0 / 199316789632.0,
    ],
    [
        0.0,
        -282668133.0 / 205662961.0,
        2019193451.0 / 616988883.0,
        -1453857185.0 / 822651844.0,
    ],
    [
        0.0,
        40617522.0 / 29380423.0,
        -110615467.0 / 29380423.0,
        69997945.0 / 29380423.0,
    ],
];

impl Scheme for Dopri5 {
    const ESTIMATOR_ORDER: f64 = 4.0;

    fn new(n: usize, m: usize) -> Self {
        Dopri5 {
            n,
            m,
            k: vec![0.0; 7 * n],
            tmp: vec![0.0; n],
            q: vec![0.0; 4 * n],
            h: 0.0,
        }
    }

    fn step<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        f0: &[f64],
        x_new: &mut [f64],
        f_new: &mut [f64],
        rtol: f64,
        atol: f64,
        evaluations: &mut u64,
    ) -> Result<f64, SolveError> {
        let (n, m) = (self.n, self.m);
        self.k[..n].copy_from_slice(f0);
        // The parameters past the dynamic part stay as they are over the step.
        self.tmp[m..].copy_from_slice(&x[m..]);
        x_new[m..].copy_from_slice(&x[m..]);
        for s in 1..6 {
            // tmp = x + h Σ a_si K_i, the sum taken first (in the tableau's order), as the
            // published scheme does.
            let (done, rest) = self.k.split_at_mut(s * n);
            let terms: Terms = DP5_A[s][..s]
                .iter()
                .enumerate()
                .map(|(i, &a)| (a, i))
                .collect();
            combine(&mut self.tmp[..m], None, terms.as_slice(), done, n);
            for (tj, xj) in self.tmp[..m].iter_mut().zip(x) {
                *tj = xj + h * *tj;
            }
            system.rhs(t + DP5_C[s] * h, &self.tmp, &mut rest[..n])?;
        }
        let weights: Terms = DP5_B.iter().enumerate().map(|(i, &b)| (b, i)).collect();
        combine(&mut self.tmp[..m], None, weights.as_slice(), &self.k, n);
        for ((xn, xj), acc) in x_new[..m].iter_mut().zip(x).zip(&self.tmp) {
            *xn = xj + h * acc;
        }
        system.rhs(t + h, x_new, f_new)?;
        *evaluations += 6;
        self.k[6 * n..].copy_from_slice(f_new);
        let mut e = std::mem::take(&mut self.tmp);
        let terms: Terms = DP5_E.iter().enumerate().map(|(i, &c)| (c, i)).collect();
        combine(&mut e[..m], None, terms.as_slice(), &self.k, n);
        let norm = error_norm(&e[..m], h, (x, x_new), rtol, atol);
        self.tmp = e;
        Ok(norm)
    }

    fn prepare_dense<S: OdeSystem>(
        &mut self,
        _system: &mut S,
        _t: f64,
        h: f64,
        _x: &[f64],
        _x_new: &[f64],
        _f0: &[f64],
        _f_new: &[f64],
        _evaluations: &mut u64,
    ) -> Result<(), SolveError> {
        self.h = h;
        let (n, m) = (self.n, self.m);
        let mut q = std::mem::take(&mut self.q);
        for (c, qc) in q.chunks_exact_mut(n).enumerate() {
            let terms: Terms = DP5_P.iter().enumerate().map(|(i, p)| (p[c], i)).collect();
            combine(&mut qc[..m], None, terms.as_slice(), &self.k, n);
        }
        self.q = q;
        Ok(())
    }

    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let p = [theta, theta * theta, theta.powi(3), theta.powi(4)];
        let q = |c| row(&self.q, n, c);
        let (q0, q1, q2, q3) = (q(0), q(1), q(2), q(3));
        let m = self.m;
        for j in 0..m {
            out[j] = x[j] + self.h * (q0[j] * p[0] + q1[j] * p[1] + q2[j] * p[2] + q3[j] * p[3]);
        }
        out[m..n].copy_from_slice(&x[m..n]);
    }
}
