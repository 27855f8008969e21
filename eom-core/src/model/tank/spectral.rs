//! One-dimensional spectral-element ingredients: Gauss–Legendre quadrature, the Gauss–Lobatto–
//! Legendre (GLL) nodes, and the Lagrange basis on those nodes with its derivative.
//!
//! Written here rather than taken from a crate: the solver needs the nodes to the last bit, the
//! GLL family (which the quadrature crates do not all carry) and the basis evaluated at arbitrary
//! points; it is forty lines of the textbook Newton iteration on Legendre polynomials.

/// A Newton step this small is in the quadratic regime: the next one lands on the root.
const CONVERGED: f64 = 1e-9;

/// Legendre polynomial `P_n(x)` and its derivative, by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let k = k as f64;
        let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    // P_n'(x) = n (x P_n − P_{n−1}) / (x² − 1), away from ±1 (Newton never lands there).
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// Rules and node sets kept once computed: every tank solver asks for the same few, and each
/// costs a Newton iteration per node (a fifth of building a small tank's flight table, before).
const KEPT: usize = 64;

/// The `n`-point Gauss–Legendre rule on [−1, 1]: nodes (ascending) and weights. Exact for
/// polynomials of degree `2n − 1`.
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    static RULES: [std::sync::OnceLock<(Vec<f64>, Vec<f64>)>; KEPT] =
        [const { std::sync::OnceLock::new() }; KEPT];
    match RULES.get(n) {
        Some(rule) => rule.get_or_init(|| compute_gauss_legendre(n)).clone(),
        None => compute_gauss_legendre(n),
    }
}

fn compute_gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        // Chebyshev-like first guess, then Newton on P_n.
        let mut xi = -(std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, d) = legendre(n, xi);
            let step = p / d;
            xi -= step;
            if step.abs() < CONVERGED {
                // Quadratic convergence: one more step is exact to the last bit (a test for
                // |step| < 1e-16 instead can wander between neighbouring doubles for ever).
                let (p, d) = legendre(n, xi);
                xi -= p / d;
                break;
            }
        }
        let (_, d) = legendre(n, xi);
        x[i] = xi;
        w[i] = 2.0 / ((1.0 - xi * xi) * d * d);
    }
    (x, w)
}

/// The `p + 1` Gauss–Lobatto–Legendre nodes on [−1, 1] (ascending): ±1 and the roots of
/// `P_p'`. They are the nodes of a degree-`p` element: continuity between elements is sharing an
/// end node, and the Lagrange basis on them is well conditioned.
pub(crate) fn gauss_lobatto_nodes(p: usize) -> Vec<f64> {
    static NODES: [std::sync::OnceLock<Vec<f64>>; KEPT] =
        [const { std::sync::OnceLock::new() }; KEPT];
    match NODES.get(p) {
        Some(nodes) => nodes.get_or_init(|| compute_gauss_lobatto_nodes(p)).clone(),
        None => compute_gauss_lobatto_nodes(p),
    }
}

fn compute_gauss_lobatto_nodes(p: usize) -> Vec<f64> {
    assert!(p >= 1, "a spectral element has degree at least 1");
    let mut x = vec![-1.0; p + 1];
    x[p] = 1.0;
    for (i, node) in x.iter_mut().enumerate().take(p).skip(1) {
        // Roots of P_p' by Newton on (1 − x²) P_p' = p (P_{p−1} − x P_p), from Chebyshev–Lobatto.
        let mut xi = -(std::f64::consts::PI * i as f64 / p as f64).cos();
        let step = |xi: f64| {
            let (pn, _) = legendre(p, xi);
            let (pm, _) = legendre(p - 1, xi);
            let f = pm - xi * pn; // ∝ (1 − x²) P_p'
            // d/dx (P_{p−1} − x P_p) = −(x P_p' − P_{p−1}') − P_p = −(p + 1) P_p.
            let df = -(p as f64 + 1.0) * pn;
            f / df
        };
        for _ in 0..100 {
            let s = step(xi);
            xi -= s;
            if s.abs() < CONVERGED {
                xi -= step(xi);
                break;
            }
        }
        *node = xi;
    }
    x
}

/// The Lagrange basis on `nodes`: values and derivatives of every basis function at `x`
/// (barycentric form).
pub struct Lagrange {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl Lagrange {
    /// The basis on these (distinct) nodes.
    pub fn new(nodes: &[f64]) -> Self {
        let weights = (0..nodes.len())
            .map(|j| {
                1.0 / (0..nodes.len())
                    .filter(|&k| k != j)
                    .map(|k| nodes[j] - nodes[k])
                    .product::<f64>()
            })
            .collect();
        Lagrange {
            nodes: nodes.to_vec(),
            weights,
        }
    }

    /// Values `ℓ_j(x)` and derivatives `ℓ_j'(x)` of every basis function at `x`.
    pub fn eval(&self, x: f64, values: &mut [f64], derivatives: &mut [f64]) {
        let n = self.nodes.len();
        if let Some(k) = self.nodes.iter().position(|&xk| xk == x) {
            // At a node: ℓ_j = δ_jk; ℓ_j'(x_k) = (w_j/w_k)/(x_k − x_j), ℓ_k' = −Σ_{j≠k} ℓ_j'.
            let mut sum = 0.0;
            for j in 0..n {
                values[j] = if j == k { 1.0 } else { 0.0 };
                if j != k {
                    derivatives[j] = self.weights[j] / self.weights[k] / (x - self.nodes[j]);
                    sum += derivatives[j];
                }
            }
            derivatives[k] = -sum;
            return;
        }
        // ℓ(x) = Π (x − x_k); ℓ_j = ℓ w_j/(x − x_j); ℓ_j' = ℓ_j (Σ_{k≠j} 1/(x − x_k)).
        let l: f64 = self.nodes.iter().map(|&xk| x - xk).product();
        let inv_sum: f64 = self.nodes.iter().map(|&xk| 1.0 / (x - xk)).sum();
        for j in 0..n {
            let d = x - self.nodes[j];
            values[j] = l * self.weights[j] / d;
            derivatives[j] = values[j] * (inv_sum - 1.0 / d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_its_degree_exactly() {
        for n in [1, 2, 5, 12, 30] {
            let (x, w) = gauss_legendre(n);
            for degree in 0..2 * n {
                let got: f64 = x
                    .iter()
                    .zip(&w)
                    .map(|(x, w)| w * x.powi(degree as i32))
                    .sum();
                let exact = if degree % 2 == 1 {
                    0.0
                } else {
                    2.0 / (degree as f64 + 1.0)
                };
                assert!((got - exact).abs() < 1e-14, "n {n} degree {degree}: {got}");
            }
        }
        // The three-point rule's nodes are ±√(3/5) and 0.
        let (x, _) = gauss_legendre(3);
        assert!((x[2] - 0.6f64.sqrt()).abs() < 1e-16 && x[1].abs() < 1e-16);
    }

    #[test]
    fn lobatto_nodes_are_the_roots_of_the_legendre_derivative() {
        // Degree 4: 0 and ±√(3/7) inside.
        let x = gauss_lobatto_nodes(4);
        assert!((x[3] - (3.0f64 / 7.0).sqrt()).abs() < 1e-15 && x[2].abs() < 1e-15);
        for p in [2, 7, 16] {
            let x = gauss_lobatto_nodes(p);
            for &xi in &x[1..p] {
                assert!(legendre(p, xi).1.abs() < 1e-11, "p {p}: P' ≠ 0 at {xi}");
            }
            assert!(x.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn lagrange_basis_reproduces_a_polynomial_and_its_slope() {
        let nodes = gauss_lobatto_nodes(6);
        let basis = Lagrange::new(&nodes);
        let f = |x: f64| 3.0 * x.powi(6) - x.powi(3) + 0.5;
        let df = |x: f64| 18.0 * x.powi(5) - 3.0 * x * x;
        let (mut v, mut d) = (vec![0.0; 7], vec![0.0; 7]);
        for x in [-1.0, -0.3, 0.0, 0.77, nodes[2], 1.0] {
            basis.eval(x, &mut v, &mut d);
            let value: f64 = nodes.iter().zip(&v).map(|(n, v)| f(*n) * v).sum();
            let slope: f64 = nodes.iter().zip(&d).map(|(n, d)| f(*n) * d).sum();
            assert!(
                (value - f(x)).abs() < 1e-13 && (slope - df(x)).abs() < 1e-11,
                "{x}"
            );
        }
    }
}
