//! The lateral sloshing modes of an axisymmetric tank by spectral elements, and their mechanical
//! analog.
//!
//! # The eigenproblem
//!
//! Linear potential flow: the liquid's velocity potential `Φ` is harmonic, has no normal velocity
//! at the wall, and on the flat free surface `z = h` obeys `∂Φ/∂z = λ Φ` with `λ = ω²/a`. The
//! lateral modes are the first azimuthal harmonic, `Φ = ψ(r, z) cos θ`, and `ψ` is an eigenfunction
//! of the Steklov problem on the meridian section Ω:
//!
//! ```text
//! ∫Ω (ψ_r v_r + ψ_z v_z + ψ v / r²) r dr dz  =  λ ∫F ψ v r dr      for every v (v = 0 on the axis)
//! ```
//!
//! # The discretisation
//!
//! Ω is mapped from a stack of slabs: a slab covers a stretch `τ ∈ [−1, 1]` of one wall piece, and
//! its point `(s, τ)` is `r = s ρ(τ)`, `z = ζ(τ)` — the horizontal line from the axis to the wall at
//! the wall point `(ρ(τ), ζ(τ))`. Then `∂/∂r = ∂_s/ρ`, `∂/∂z = (∂_τ − s (ρ'/ρ) ∂_s)/ζ'`, and the
//! stiffness integrand becomes
//!
//! ```text
//! ζ' (s ψ_s v_s + ψ v / s) + (ρ²/ζ') s ψ_τ v_τ − (ρρ'/ζ') s² (ψ_s v_τ + ψ_τ v_s) + (ρ'²/ζ') s³ ψ_s v_s,
//! ```
//!
//! a sum of products of a function of `s` and a function of `τ`: every slab matrix is a sum of five
//! Kronecker products of small one-dimensional matrices (Gauss–Legendre quadrature, Lagrange bases
//! on Gauss–Lobatto nodes of degree `p_s` across, `p_τ` along). On a wall that starts on the axis
//! (a dome, a cone) the lowest slab's bottom edge is the axis point, where `ψ = 0`. The map is
//! smooth (an arc is parametrised by its angle), so for the smooth solution of a cylinder the error
//! falls exponentially with the degrees: this is a p-version (spectral-element) method, not a
//! low-order FEM. Where the free surface meets a wall that leans in (a sphere more than half
//! full), the solution has the corner singularity `ρ^{π/α}` of the contact angle α and the
//! convergence is algebraic; the two slabs next to the surface are therefore graded towards it.
//! A slab shorter than a tenth of the tank's radius (a profile of many short segments) takes a
//! proportionally lower axial degree.
//!
//! The slabs are condensed from the bottom up: each slab's lower and interior layers are
//! eliminated (one partial Cholesky of the slab's stiffness with its load appended, `schur`),
//! leaving the Dirichlet-to-Neumann matrix `S` on its top layer, so only the free surface's `p_s`
//! unknowns remain and the modes are the generalised eigenpairs of `S x = λ M x` (`M` the free
//! surface's mass matrix). The same sweep carries the load of the Stokes–Joukowski problem
//! (below), so one pass gives both. The slabs below a fill's graded layer do not depend on the
//! fill: they are condensed once ([`Solver::new`]); a flight table's rising fills also carry the
//! liquid between one fill's graded layer and the next up ([`Solver::solve_rising`]).
//!
//! # The analog (mass from the force, height from the moment)
//!
//! For a lateral translation `X(t)` of the tank, mode `n` with `P_n = ∫F x ψ_n dA` and
//! `N_n = ∫F ψ_n² dA` is driven as a spring–mass with relative displacement `x_n`
//! (`ẍ_n + ω_n² x_n = −Ẍ`) and the liquid's momentum gives the force of a slosh mass
//!
//! ```text
//! m_n = ρ λ_n P_n² / N_n .
//! ```
//!
//! The surface rises by `η = (λ_n P_n/N_n) x_n ψ_n cos θ`: the wave at the wall per displacement
//! of the slosh mass is `η_n/δ_n = λ_n P_n ψ_n(wall)/N_n`, what a ring baffle's damping needs
//! ([`super::damping::miles`]). (For the cylinder, `2ξ_n tanh(ξ_n h/R)/(ξ_n² − 1)`.)
//!
//! Its height comes from the kinetic energy's coupling of pitch `θ` with the mode, through the
//! Stokes–Joukowski potential `Ω` of the liquid domain (`∂Ω/∂n = (r × n)_y` on the whole boundary,
//! the free surface as a lid): `z_n = ∫F Ω ψ_n dA / P_n`, the spring height above the datum.
//! (Expressed through the wall pressure, `z_n = (W_n/P_n − 1)/λ_n` with `W_n` the wall integral of
//! `ψ_n (z n_x − x n_z)`; the `−1/λ_n` is the moment of the axial acceleration on the displaced
//! mass, the `m_n a x_n` that a spring–mass must carry.) On a sphere `W_n = z_c λ_n P_n`, so every
//! hinge `z_n + 1/λ_n` is at the centre. The fixed mass and height balance the liquid's mass and
//! static moment, and the fixed part's pitch inertia about its own centre is
//! `I_0 = I_SJ − m_0 z_0² − Σ m_n z_n²` with `I_SJ = ρ ∫∂Ω Ω (r × n)_y dA`, the liquid's inertia in
//! pitch about the datum (less than the frozen liquid's: Kelvin's minimum energy).

use super::geometry::{Piece, Wall};
use super::spectral::{Lagrange, gauss_legendre, gauss_lobatto_nodes};
use nalgebra::{DMatrix, DVector};

/// The mesh: degrees and slab sizes. [`Discretisation::default`] meets the accuracy the tank
/// solver's tests hold (cylinder closed forms to 1e-6 for modes 1–3 at h/R 0.2 … 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discretisation {
    /// Polynomial degree across (from the axis to the wall).
    pub radial_degree: usize,
    /// Polynomial degree along each slab.
    pub axial_degree: usize,
    /// Longest slab, as a fraction of the tank's largest radius.
    pub slab: f64,
    /// Slabs the top `surface_depth` is split into, each `grading` times the one below it.
    pub surface_slabs: usize,
    /// Depth of the graded layer below the free surface, as a fraction of the largest radius.
    pub surface_depth: f64,
    /// Ratio of successive slab thicknesses in the graded layer (< 1: thinner upwards).
    pub grading: f64,
}

impl Default for Discretisation {
    fn default() -> Self {
        Discretisation {
            radial_degree: 12,
            axial_degree: 8,
            slab: 0.5,
            surface_slabs: 2,
            surface_depth: 0.4,
            grading: 0.4,
        }
    }
}

/// A discrete matrix that should be positive definite was not (a wall too extreme for the
/// mesh): the named part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the tank solver failed: {0} is not positive definite at this mesh")]
pub struct EigenError(pub &'static str);

/// The lowest axial degree of a slab.
pub(crate) const MIN_AXIAL_DEGREE: usize = 3;

/// Slabs at least this long (a fraction of the largest radius) take the full axial degree.
pub const FULL_DEGREE_LENGTH: f64 = 0.1;

/// One fill's modes and analog, per unit density (masses in m³, inertias in m⁵).
#[derive(Clone, Debug, PartialEq)]
pub struct FillModes {
    /// Fill height (m).
    pub height: f64,
    /// Free-surface radius (m).
    pub surface_radius: f64,
    /// Liquid volume (m³).
    pub volume: f64,
    /// Liquid centre-of-mass height (m).
    pub cg_height: f64,
    /// Frozen liquid's pitch inertia about the datum, per density (m⁵).
    pub frozen_inertia: f64,
    /// Liquid's pitch inertia about the datum in potential flow with the surface as a lid (m⁵).
    pub lid_inertia: f64,
    /// `λ_n = ω_n²/a` (1/m), ascending.
    pub lambda: Vec<f64>,
    /// Slosh volumes `m_n/ρ` (m³).
    pub mass: Vec<f64>,
    /// Spring heights `z_n` (m).
    pub spring_height: Vec<f64>,
    /// Wave height at the wall per lateral displacement of the slosh mass, `η_n/δ_n`
    /// (dimensionless, ≥ 0): [the module's](self) `λ_n P_n ψ_n(wall)/N_n`.
    pub wave: Vec<f64>,
}

/// One-dimensional matrices across (in `s`), shared by every slab.
struct Radial {
    n: usize,
    /// ∫ s φ'φ' + ∫ φφ/s
    a10: DMatrix<f64>,
    /// ∫ s φφ
    a2: DMatrix<f64>,
    /// `L₂⁻¹` of `A₂ = L₂ L₂ᵀ` (the free surface's mass matrix, but for its radius squared).
    a2_l_inv: Option<DMatrix<f64>>,
    /// C[i][j] = ∫ s² φ_i' φ_j
    c: DMatrix<f64>,
    /// Cᵀ (read down its columns in the assembly).
    c_t: DMatrix<f64>,
    /// ∫ s³ φ'φ'
    a4: DMatrix<f64>,
    /// ∫ s² φ
    a_s: DVector<f64>,
}

impl Radial {
    fn new(p: usize) -> Self {
        let nodes = gauss_lobatto_nodes(p);
        let basis = Lagrange::new(&nodes);
        let (qx, qw) = gauss_legendre(p + 3);
        let n = p; // node 0 (the axis) carries ψ = 0
        let m = |_: ()| DMatrix::<f64>::zeros(n, n);
        let (mut a10, mut a2, mut c, mut a4) = (m(()), m(()), m(()), m(()));
        let mut a_s = DVector::zeros(n);
        let (mut v, mut d) = (vec![0.0; p + 1], vec![0.0; p + 1]);
        for (x, w) in qx.iter().zip(&qw) {
            let s = 0.5 * (1.0 + x);
            let w = 0.5 * w;
            basis.eval(*x, &mut v, &mut d);
            for di in d.iter_mut() {
                *di *= 2.0; // d/ds = 2 d/dx
            }
            for i in 0..n {
                let (vi, di) = (v[i + 1], d[i + 1]);
                a_s[i] += w * s * s * vi;
                for j in 0..n {
                    let (vj, dj) = (v[j + 1], d[j + 1]);
                    a10[(i, j)] += w * (s * di * dj + vi * vj / s);
                    a2[(i, j)] += w * s * vi * vj;
                    c[(i, j)] += w * s * s * di * vj;
                    a4[(i, j)] += w * s * s * s * di * dj;
                }
            }
        }
        let a2_l_inv = a2.clone().cholesky().and_then(|c| c.l().try_inverse());
        Radial {
            n,
            a2_l_inv,
            a10,
            a2,
            c_t: c.transpose(),
            c,
            a4,
            a_s,
        }
    }
}

/// A Gauss rule: nodes and weights on [−1, 1].
type Rule = (Vec<f64>, Vec<f64>);

/// A stretch `[u0, u1]` of one wall piece.
#[derive(Clone, Copy, Debug)]
struct Slab {
    piece: Piece,
    u0: f64,
    u1: f64,
}

/// The axial matrices of one slab (in `τ`), and its wall load.
struct Axial {
    b1: DMatrix<f64>,
    b2: DMatrix<f64>,
    d: DMatrix<f64>,
    b4: DMatrix<f64>,
    wall: DVector<f64>,
}

/// The liquid below a layer of nodes, condensed onto it: the Dirichlet-to-Neumann matrix, the
/// Stokes–Joukowski load carried up, and the energy `fᵀK⁻¹f` of what was eliminated.
#[derive(Clone, Debug)]
struct Interface {
    dtn: DMatrix<f64>,
    load: DVector<f64>,
    energy: f64,
    /// Nothing below yet and the wall starts on the axis: the first layer is the axis point.
    pinned: bool,
}

/// The tank solver for one wall and mesh: build once, solve any number of fills (the slabs below
/// a fill's graded layer are condensed once and shared by every fill).
pub struct Solver {
    wall: Wall,
    mesh: Discretisation,
    radial: Radial,
    /// Per axial degree 0..=axial_degree: the Lagrange basis and its Gauss rule (degrees below
    /// [`MIN_AXIAL_DEGREE`] are unused).
    axial: Vec<(Lagrange, Rule)>,
    scale: f64,
    fixed: Vec<(Slab, f64)>,
    prefix: std::sync::OnceLock<Result<Vec<Interface>, EigenError>>,
}

/// Column `j` of an `n × n` matrix, as a slice.
fn column(m: &DMatrix<f64>, n: usize, j: usize) -> &[f64] {
    &m.as_slice()[j * n..(j + 1) * n]
}

impl Solver {
    /// The solver for `wall` with `mesh`.
    pub fn new(wall: Wall, mesh: Discretisation) -> Self {
        let axial = (0..=mesh.axial_degree)
            .map(|p| {
                let p = p.max(1);
                (
                    Lagrange::new(&gauss_lobatto_nodes(p)),
                    gauss_legendre(p + 6),
                )
            })
            .collect();
        let scale = wall.max_radius();
        Solver {
            radial: Radial::new(mesh.radial_degree),
            axial,
            fixed: Self::fixed_slabs(&wall, &mesh, scale),
            prefix: std::sync::OnceLock::new(),
            scale,
            mesh,
            wall,
        }
    }

    /// The solver for fills up to `top` only: the shared lower slabs stop there (a table that
    /// never fills the tank need not condense its upper part).
    pub fn below(wall: Wall, mesh: Discretisation, top: f64) -> Self {
        let mut s = Self::new(wall, mesh);
        s.fixed.retain(|(_, z)| *z <= top);
        s
    }

    /// The solver for fills from `lowest` to `top` only (a flight table's range): the shared
    /// lower slabs end exactly where the lowest fill's graded layer begins, so each fill adds
    /// its graded layer and, above the lowest, one slab as long as its rise — at an axial degree
    /// in proportion ([`FULL_DEGREE_LENGTH`]) — instead of one up from the last fixed slab.
    pub fn for_fills(wall: Wall, mesh: Discretisation, lowest: f64, top: f64) -> Self {
        let mut s = Self::below(wall, mesh, top);
        let cut = lowest - mesh.surface_depth * s.scale;
        s.fixed.retain(|(slab, _)| slab.piece.at(slab.u0).z < cut);
        if let Some((slab, z)) = s.fixed.last_mut()
            && *z > cut
        {
            slab.u1 = slab.piece.u_at(cut);
            *z = cut;
        }
        s
    }

    /// The fill-independent slabs: every wall piece cut into equal stretches no longer than
    /// `mesh.slab`, lowest first, with the height of each one's top.
    fn fixed_slabs(wall: &Wall, mesh: &Discretisation, scale: f64) -> Vec<(Slab, f64)> {
        let mut out = Vec::new();
        for piece in &wall.pieces {
            let count = (piece.length() / (mesh.slab * scale)).ceil().max(1.0) as usize;
            for k in 0..count {
                let u0 = k as f64 / count as f64;
                let u1 = (k + 1) as f64 / count as f64;
                out.push((
                    Slab {
                        piece: *piece,
                        u0,
                        u1,
                    },
                    piece.at(u1).z,
                ));
            }
        }
        out
    }

    /// The slabs of the fill `h`: how many of the fixed slabs lie wholly below the graded layer
    /// (their condensed interface is computed once, [`Solver::prefix`]), and the fill's own slabs
    /// above them — one to the bottom of the graded layer, then `surface_slabs` thinning towards
    /// the surface in the ratio `grading`, each cut where a wall piece ends.
    fn slabs(&self, h: f64) -> (usize, Vec<Slab>) {
        let mesh = &self.mesh;
        let graded_from = (h - mesh.surface_depth * self.scale).max(0.0);
        let below = self
            .fixed
            .iter()
            .take_while(|(_, top)| *top <= graded_from)
            .count();
        let base = if below == 0 {
            0.0
        } else {
            self.fixed[below - 1].1
        };
        let mut bounds = vec![base];
        bounds.extend(self.graded_bounds(graded_from, h));
        (below, self.stretch(bounds, base, h))
    }

    /// The graded layer's bounds from `graded_from` to the surface `h`: `surface_slabs`
    /// thinning upwards in the ratio `grading` (both ends included).
    fn graded_bounds(&self, graded_from: f64, h: f64) -> Vec<f64> {
        let mesh = &self.mesh;
        let n = mesh.surface_slabs.max(1);
        let total: f64 = (0..n).map(|k| mesh.grading.powi(k as i32)).sum();
        let mut bounds = vec![graded_from];
        let mut z = graded_from;
        for k in 0..n - 1 {
            z += (h - graded_from) * mesh.grading.powi(k as i32) / total;
            bounds.push(z);
        }
        bounds.push(h);
        bounds
    }

    /// The slabs between `bounds` (from `from` to `to`), each also cut where a wall piece ends;
    /// bounds closer than 1e-12 of the radius are one.
    fn stretch(&self, mut bounds: Vec<f64>, from: f64, to: f64) -> Vec<Slab> {
        for piece in &self.wall.pieces {
            let (z0, z1) = piece.z_range();
            for z in [z0, z1] {
                if z > from && z < to {
                    bounds.push(z);
                }
            }
        }
        bounds.sort_by(f64::total_cmp);
        bounds.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * self.scale);
        bounds
            .windows(2)
            .map(|w| {
                let (_, piece) = self.wall.piece_at(0.5 * (w[0] + w[1]));
                Slab {
                    piece: *piece,
                    u0: piece.u_at(w[0]),
                    u1: piece.u_at(w[1]),
                }
            })
            .collect()
    }

    /// The condensed interface on top of each fixed slab, computed on first use and kept.
    fn prefix(&self) -> Result<&[Interface], EigenError> {
        let prefix = self.prefix.get_or_init(|| {
            let mut state = self.bottom();
            let mut scratch = Vec::new();
            self.fixed
                .iter()
                .map(|(slab, _)| {
                    state = self.condense(&state, slab, &mut scratch)?;
                    Ok(state.clone())
                })
                .collect()
        });
        prefix.as_deref().map_err(|e| *e)
    }

    /// The interface below the lowest slab: nothing condensed yet, the flat bottom's lid load.
    fn bottom(&self) -> Interface {
        let n = self.radial.n;
        let r_bottom = self.wall.bottom_radius();
        Interface {
            dtn: DMatrix::zeros(n, n),
            // A flat bottom carries the lid load g = r (n = −e_z): ∫ r² v dr at z = 0.
            load: &self.radial.a_s * r_bottom.powi(3),
            energy: 0.0,
            pinned: r_bottom == 0.0,
        }
    }

    /// The axial degree of a slab: the mesh's for a slab longer than [`FULL_DEGREE_LENGTH`] of
    /// the largest radius, proportionally less for a shorter one (a profile of many short
    /// segments), never below [`MIN_AXIAL_DEGREE`].
    fn degree(&self, slab: &Slab) -> usize {
        let p = self.mesh.axial_degree;
        let fraction =
            slab.piece.length() * (slab.u1 - slab.u0) / (FULL_DEGREE_LENGTH * self.scale);
        ((p as f64 * fraction).ceil() as usize).clamp(MIN_AXIAL_DEGREE.min(p), p)
    }

    fn axial(&self, slab: &Slab) -> Axial {
        let p = self.degree(slab);
        let q = p + 1;
        let (basis, (qx, qw)) = &self.axial[p];
        let z = |_: ()| DMatrix::<f64>::zeros(q, q);
        let (mut b1, mut b2, mut d, mut b4) = (z(()), z(()), z(()), z(()));
        let mut wall = DVector::zeros(q);
        let (mut v, mut dv) = (vec![0.0; q], vec![0.0; q]);
        let half = 0.5 * (slab.u1 - slab.u0);
        for (x, w) in qx.iter().zip(qw) {
            let p = slab.piece.at(slab.u0 + half * (1.0 + x));
            let (rho, drho, dzeta) = (p.r, p.dr * half, p.dz * half);
            basis.eval(*x, &mut v, &mut dv);
            let (k1, k2, k3, k4) = (
                dzeta,
                rho * rho / dzeta,
                rho * drho / dzeta,
                drho * drho / dzeta,
            );
            let load = (p.z * dzeta + rho * drho) * rho;
            for k in 0..q {
                wall[k] += w * load * v[k];
                for l in 0..q {
                    b1[(k, l)] += w * k1 * v[k] * v[l];
                    b2[(k, l)] += w * k2 * dv[k] * dv[l];
                    d[(k, l)] += w * k3 * v[k] * dv[l];
                    b4[(k, l)] += w * k4 * v[k] * v[l];
                }
            }
        }
        Axial {
            b1,
            b2,
            d,
            b4,
            wall,
        }
    }

    /// Adds `slab` on top of the interface `below` and eliminates all but the slab's top layer:
    /// the slab's stiffness and load assembled into one augmented array, lower triangle only,
    /// and condensed by one partial Cholesky ([`super::schur`]).
    fn condense(
        &self,
        below: &Interface,
        slab: &Slab,
        scratch: &mut Vec<f64>,
    ) -> Result<Interface, EigenError> {
        let n = self.radial.n;
        let rad = &self.radial;
        let ax = self.axial(slab);
        let q = ax.b1.nrows();
        // The pinned axis point (ψ = 0) is not an unknown: layer 0 is left out.
        let first = usize::from(below.pinned);
        let layers = q - first;
        let size = layers * n;
        // Unknowns `[layers first..q] × [radial 0..n]`, then the load; column-major.
        let dim = size + 1;
        // Only the lower triangle is read: the K block is written whole below, the load row
        // (summed into) is cleared, and nothing else of a reused array matters.
        scratch.resize(dim * dim, 0.0);
        let a = &mut scratch[..dim * dim];
        for c in 0..dim {
            a[c * dim + size] = 0.0;
        }
        for bl in 0..layers {
            let b = bl + first;
            for al in bl..layers {
                let a_ = al + first;
                let (b1, b2, b4) = (ax.b1[(a_, b)], ax.b2[(a_, b)], ax.b4[(a_, b)]);
                let (d_ab, d_ba) = (ax.d[(a_, b)], ax.d[(b, a_)]);
                for j in 0..n {
                    // Rows i ≥ j of the diagonal block, all of those below it.
                    let from = if al == bl { j } else { 0 };
                    let col = bl * n + j;
                    let rows = &mut a[col * dim + al * n + from..col * dim + al * n + n];
                    // c[(i, j)] down column j of c, c[(j, i)] down column j of cᵀ.
                    let radial = column(&rad.a10, n, j)[from..]
                        .iter()
                        .zip(&column(&rad.a2, n, j)[from..])
                        .zip(&column(&rad.c_t, n, j)[from..])
                        .zip(&column(&rad.c, n, j)[from..])
                        .zip(&column(&rad.a4, n, j)[from..]);
                    for (v, ((((a10, a2), c_ji), c_ij), a4)) in rows.iter_mut().zip(radial) {
                        *v = b1 * a10 + b2 * a2 - d_ba * c_ji - d_ab * c_ij + b4 * a4;
                    }
                }
            }
        }
        // The load in the last row (the wall load on the wall's dof, s = 1, the last).
        for al in 0..layers {
            a[(al * n + n - 1) * dim + size] += ax.wall[al + first];
        }
        if !below.pinned {
            for j in 0..n {
                for i in j..n {
                    a[j * dim + i] += below.dtn[(i, j)];
                }
                a[j * dim + size] += below.load[j];
            }
        }
        // Eliminate every layer but the top one.
        let top = (layers - 1) * n;
        super::schur::eliminate(a, dim, top).map_err(|_| EigenError("a slab's stiffness"))?;
        let at = |i: usize, j: usize| a[j * dim + i];
        let dtn = DMatrix::from_fn(n, n, |i, j| {
            let (i, j) = if i >= j { (i, j) } else { (j, i) };
            at(top + i, top + j)
        });
        let load = DVector::from_fn(n, |i, _| at(size, top + i));
        Ok(Interface {
            dtn,
            load,
            energy: below.energy - at(size, size),
            pinned: false,
        })
    }

    /// The modes and analog of the fill `h` (0 < h < top), at most `modes` of them.
    pub fn solve(&self, h: f64, modes: usize) -> Result<FillModes, EigenError> {
        let mut scratch = Vec::new();
        let (below, slabs) = self.slabs(h);
        let mut state = if below == 0 {
            self.bottom()
        } else {
            self.prefix()?[below - 1].clone()
        };
        for slab in &slabs {
            state = self.condense(&state, slab, &mut scratch)?;
        }
        self.finish(state, slabs.last(), h, modes)
    }

    /// The modes of rising fills (a flight table's, from the solver of [`Solver::for_fills`]):
    /// the liquid below each fill's graded layer is carried up from the one below, so a fill
    /// adds one slab as long as its rise (at an axial degree in proportion) and its graded
    /// layer — about half the work of [`Solver::solve`] for each. A fill lower than the last,
    /// or below the lowest the solver was built for, is solved on its own.
    pub fn solve_rising(
        &self,
        heights: &[f64],
        modes: usize,
    ) -> Result<Vec<FillModes>, EigenError> {
        let depth = self.mesh.surface_depth * self.scale;
        let (mut state, mut z) = match (self.prefix()?.last(), self.fixed.last()) {
            (Some(top), Some((_, at))) => (top.clone(), *at),
            _ => (self.bottom(), 0.0),
        };
        let mut out = Vec::with_capacity(heights.len());
        let mut scratch = Vec::new();
        for &h in heights {
            let graded_from = (h - depth).max(0.0);
            if graded_from < z - 1e-12 * self.scale {
                out.push(self.solve(h, modes)?);
                continue;
            }
            for slab in self.stretch(vec![z, graded_from], z, graded_from) {
                state = self.condense(&state, &slab, &mut scratch)?;
            }
            z = graded_from;
            let surface = self.stretch(self.graded_bounds(graded_from, h), graded_from, h);
            let mut top = state.clone();
            for slab in &surface {
                top = self.condense(&top, slab, &mut scratch)?;
            }
            out.push(self.finish(top, surface.last(), h, modes)?);
        }
        Ok(out)
    }

    /// The modes and analog from the liquid condensed onto the free surface `h` (the top of
    /// `top_slab`).
    fn finish(
        &self,
        state: Interface,
        top_slab: Option<&Slab>,
        h: f64,
        modes: usize,
    ) -> Result<FillModes, EigenError> {
        let rad = &self.radial;
        let n = rad.n;
        let Interface {
            dtn,
            mut load,
            energy,
            ..
        } = state;
        // The free surface's radius.
        let top_slab = top_slab.ok_or(EigenError("the fill (no liquid)"))?;
        let r_f = top_slab.piece.at(top_slab.u1).r;
        // The lid load on the free surface, g = −r: −∫ r² v dr.
        load -= &rad.a_s * r_f.powi(3);
        let omega = dtn
            .clone()
            .cholesky()
            .ok_or(EigenError("the free surface's Dirichlet-to-Neumann matrix"))?
            .solve(&load);
        let lid = energy + omega.dot(&load);
        // S x = λ M x through M = L Lᵀ, with L = r_f L₂ (A₂ = L₂ L₂ᵀ, factorised once).
        let l_inv = rad
            .a2_l_inv
            .as_ref()
            .ok_or(EigenError("the free surface's mass matrix"))?
            / r_f;
        let c = &l_inv * &dtn * l_inv.transpose();
        let c = (&c + c.transpose()) * 0.5;
        let eig = c.symmetric_eigen();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let pi = std::f64::consts::PI;
        let moments = self.wall.moments_below(h);
        let mut out = FillModes {
            height: h,
            surface_radius: r_f,
            volume: moments.volume,
            cg_height: moments.z / moments.volume,
            frozen_inertia: moments.xx + moments.zz,
            lid_inertia: pi * lid,
            lambda: Vec::new(),
            mass: Vec::new(),
            spring_height: Vec::new(),
            wave: Vec::new(),
        };
        for &m in order.iter().take(modes) {
            let lambda = eig.eigenvalues[m];
            let x = l_inv.transpose() * eig.eigenvectors.column(m);
            let p = r_f.powi(3) * rad.a_s.dot(&x);
            let a2x = &rad.a2 * &x;
            let norm = r_f * r_f * x.dot(&a2x);
            out.lambda.push(lambda);
            out.mass.push(pi * lambda * p * p / norm);
            out.spring_height
                .push(omega.dot(&a2x) / (r_f * rad.a_s.dot(&x)));
            // ψ at the wall is the last radial unknown (s = 1).
            out.wave.push((lambda * p / norm * x[n - 1]).abs());
        }
        if out
            .lambda
            .iter()
            .chain(&out.mass)
            .chain(&out.spring_height)
            .any(|v| !v.is_finite())
            || out.lambda.iter().any(|&l| l <= 0.0)
        {
            return Err(EigenError("the modes (not finite)"));
        }
        Ok(out)
    }
}

/// The mesh for `modes` modes: the default, finer across for more than three.
pub fn discretisation_for(modes: usize) -> Discretisation {
    let base = Discretisation::default();
    Discretisation {
        radial_degree: base.radial_degree + 3 * modes.saturating_sub(3),
        ..base
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::tank::Shape;
    use crate::model::tank::cylinder::{cylinder_mode, cylinder_wave};
    use crate::model::tank::geometry::Wall;

    fn solver(shape: Shape) -> Solver {
        Solver::new(Wall::of(&shape), Discretisation::default())
    }

    #[test]
    fn cylinder_matches_the_closed_forms_for_modes_one_to_three() {
        let r = 1.3;
        let s = solver(Shape::Cylinder {
            radius: r,
            height: 6.0,
        });
        let mut worst: f64 = 0.0;
        for h_over_r in [0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0] {
            let h = h_over_r * r;
            let got = s.solve(h, 3).unwrap();
            for n in 0..3 {
                let (lambda, mass, z) = cylinder_mode(r, h, n);
                // ω ∝ √λ; heights relative to themselves (z_n is small for shallow fills).
                let errors = [
                    got.wave[n] / cylinder_wave(r, h, n) - 1.0,
                    (got.lambda[n] / lambda).sqrt() - 1.0,
                    got.mass[n] / mass - 1.0,
                    got.spring_height[n] / z - 1.0,
                    (got.spring_height[n] + 1.0 / got.lambda[n]) / (z + 1.0 / lambda) - 1.0,
                ];
                for e in errors {
                    assert!(e.abs() <= 1e-6, "h/R {h_over_r} mode {}: {errors:?}", n + 1);
                    worst = worst.max(e.abs());
                }
            }
        }
        // The default mesh's margin: what the README states.
        assert!(worst < 1e-9, "worst relative error {worst:e}");
    }
}
