//! Symbolic elimination of one mode into the vehicle rows.
//!
//! A mode's unknowns `q̈` enter only its own rows and the vehicle's, so the coupled system is
//! solved by eliminating each mode's block (Schur complement) and back-substituting:
//!
//! ```text
//! G = M_qq⁻¹ M_qv,   w = M_qq⁻¹ f_q,
//! S += M_vv − M_vq G,   f += f_v − M_vq w,           q̈ = w − G u̇_v
//! ```
//!
//! For a named variant every block entry is one DAG node, so this is done here, on the graph:
//! `M_qq⁻¹` in closed form (one or two coordinates), every product built with the graph's
//! simplification. Entries that are structurally zero (the MSD's `M_qq` is diagonal, its
//! `M_qv` half empty) never produce an instruction, and the mode's `M_vv` share and its Schur
//! correction become one expression per entry instead of two passes over a dense 6×6.
//!
//! Where the mode is a point mass on a surface of the body, the share is rank one: the mass
//! pushes on the vehicle only along the surface normal. The generator builds that outer product
//! from the blocks as a candidate and keeps it where it equals the general form at every probe
//! point (see [`probe_points`]); otherwise the general form stays.

use crate::graph::{Graph, Id};
use crate::lower::Output;

/// Monomials beyond which an entry is not multiplied out to look for an exact zero.
const EXPANSION_LIMIT: usize = 256;

/// Output blocks that are one scalar rather than a vector (written without an index).
pub const SCALAR_BLOCKS: &[&str] = &["det"];

/// The dense tables of one mode's blocks, one node per entry (zero where nothing is written).
struct Blocks {
    m_vv: Vec<Vec<Id>>,
    f_v: Vec<Id>,
    m_vq: Vec<Vec<Id>>,
    m_qv: Vec<Vec<Id>>,
    m_qq: Vec<Vec<Id>>,
    f_q: Vec<Id>,
}

fn gather(graph: &mut Graph, outputs: &[Output], nv: usize, nq: usize) -> Blocks {
    let zero = graph.zero();
    let mut b = Blocks {
        m_vv: vec![vec![zero; nv]; nv],
        f_v: vec![zero; nv],
        m_vq: vec![vec![zero; nq]; nv],
        m_qv: vec![vec![zero; nv]; nq],
        m_qq: vec![vec![zero; nq]; nq],
        f_q: vec![zero; nq],
    };
    for o in outputs {
        debug_assert_eq!(o.mask, 0, "elimination runs on a fixed term set");
        let slot = match (o.block, o.col) {
            ("m_vv", Some(c)) => &mut b.m_vv[o.row][c],
            ("m_vq", Some(c)) => &mut b.m_vq[o.row][c],
            ("m_qv", Some(c)) => &mut b.m_qv[o.row][c],
            ("m_qq", Some(c)) => &mut b.m_qq[o.row][c],
            ("f_v", None) => &mut b.f_v[o.row],
            ("f_q", None) => &mut b.f_q[o.row],
            (block, _) => unreachable!("unexpected block {block}"),
        };
        *slot = graph.add(*slot, o.node);
    }
    b
}

/// `M_qq⁻¹` and `det M_qq` in closed form, for one or two coordinates.
fn inverse(graph: &mut Graph, m: &[Vec<Id>]) -> (Vec<Vec<Id>>, Id) {
    let one = graph.one();
    match m.len() {
        1 => {
            let det = m[0][0];
            (vec![vec![graph.div(one, det)]], det)
        }
        2 => {
            let ad = graph.mul(m[0][0], m[1][1]);
            let bc = graph.mul(m[0][1], m[1][0]);
            let det = graph.sub(ad, bc);
            let inv_det = graph.div(one, det);
            let scaled = |g: &mut Graph, x: Id, negate: bool| {
                let p = g.mul(x, inv_det);
                if negate { g.neg(p) } else { p }
            };
            let inv = vec![
                vec![scaled(graph, m[1][1], false), scaled(graph, m[0][1], true)],
                vec![scaled(graph, m[1][0], true), scaled(graph, m[0][0], false)],
            ];
            (inv, det)
        }
        n => unreachable!("{n} coordinates are rejected before elimination"),
    }
}

/// `Σₖ a[k] b[k]`, simplified.
fn dot(graph: &mut Graph, a: &[Id], b: &[Id]) -> Id {
    let products: Vec<Id> = a.iter().zip(b).map(|(&x, &y)| graph.mul(x, y)).collect();
    graph.add_all(&products)
}

/// Points at which the generator evaluates its graph to check an identity numerically: every
/// input drawn from a fixed pseudo-random sequence, in `[1, 2]` for the knowns (masses, lengths,
/// positions: positive and of order one) and in `[−0.2, 0.2]` for the coordinates and their rates
/// (`small`), so that a pendulum's `sqrt(L² − y² − z²)` is real. Deterministic: the same model
/// always expands to the same code.
pub fn probe_points(small: &[bool]) -> Vec<Vec<f64>> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        // xorshift64*, mapped to [0, 1).
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..PROBES)
        .map(|_| {
            small
                .iter()
                .map(|&s| {
                    let u = next();
                    if s { 0.4 * u - 0.2 } else { 1.0 + u }
                })
                .collect()
        })
        .collect()
}

/// How many points a numeric identity check evaluates.
const PROBES: usize = 6;

/// Relative agreement a numeric identity check demands at every probe point.
const PROBE_TOLERANCE: f64 = 1e-10;

/// The Schur share as a rank-one outer product, when the mode is a point mass on a two-dimensional
/// surface of the body (every analogy here with the reaction on the vehicle switched on).
///
/// If the mode's rows are a point mass `m` whose acceleration is `Y u̇_v + J q̈ + …`, seen by the
/// vehicle's equations through `Xᵀ` (moments about O), its blocks are `M_vv = m XᵀY`,
/// `M_vq = m XᵀJ`, `M_qv = m JᵀY`, `M_qq = m JᵀJ`, and the Schur share is
///
/// ```text
/// M_vv − M_vq M_qq⁻¹ M_qv = m Xᵀ (I − J (JᵀJ)⁻¹ Jᵀ) Y = m (Xᵀν)(Yᵀν)ᵀ / (ν·ν),   ν = J₁ × J₂:
/// ```
///
/// the mass pushes on the vehicle only along the normal of its surface (the rod of a pendulum,
/// the axis of an MSD tank), since across it the mass moves freely. Read off the blocks with the
/// first three vehicle unknowns the acceleration of O (so that `Y` and `Xᵀ` start with `I`):
/// `ν̃ = P₀ × P₁` from the rows of `M_qv[:, 0..3] = m Jᵀ`, `a = M_vv[:, 0..3] ν̃`,
/// `b = M_vv[0..3, :]ᵀ ν̃`, `σ = ν̃ᵀ M_vv[0..3, 0..3] ν̃`, and the share is `a bᵀ / σ`: 36
/// products instead of two passes through `M_qq⁻¹`. The construction is only a candidate;
/// [`eliminate`] keeps it only where it equals the general Schur complement at every probe point.
fn rank_one_candidate(graph: &mut Graph, b: &Blocks, nv: usize, nq: usize) -> Option<RankOne> {
    if nq != 2 || nv < 3 {
        return None;
    }
    let p = |k: usize| [b.m_qv[k][0], b.m_qv[k][1], b.m_qv[k][2]];
    let (p0, p1) = (p(0), p(1));
    let nu: Vec<Id> = (0..3)
        .map(|i| {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let x = graph.mul(p0[j], p1[k]);
            let y = graph.mul(p0[k], p1[j]);
            graph.sub(x, y)
        })
        .collect();
    let a: Vec<Id> = (0..nv).map(|r| dot(graph, &b.m_vv[r][..3], &nu)).collect();
    let bv: Vec<Id> = (0..nv)
        .map(|c| {
            let column: Vec<Id> = (0..3).map(|k| b.m_vv[k][c]).collect();
            dot(graph, &column, &nu)
        })
        .collect();
    let sigma = dot(graph, &bv[..3], &nu);
    if graph.is_zero(sigma) {
        return None;
    }
    let one = graph.one();
    let inv = graph.div(one, sigma);
    let share = (0..nv)
        .map(|r| {
            (0..nv)
                .map(|c| {
                    let ab = graph.mul(a[r], bv[c]);
                    graph.mul(ab, inv)
                })
                .collect()
        })
        .collect();
    let left = a.iter().map(|&x| graph.mul(x, inv)).collect();
    Some(RankOne {
        share,
        left,
        right: bv,
    })
}

/// A rank-one share `S = left rightᵀ`, entry by entry and as its two factors.
struct RankOne {
    share: Vec<Vec<Id>>,
    left: Vec<Id>,
    right: Vec<Id>,
}

/// Output blocks of the factored share, written only by the loads' copy of the elimination:
/// `S_j = share_left share_rightᵀ` and `F_j = share_f` (see [`eliminate`]).
pub const FACTOR_BLOCKS: &[&str] = &["share_left", "share_right", "share_f"];

/// True when `candidate` equals `general` entry by entry at every probe point, to
/// [`PROBE_TOLERANCE`] of the mode's block scale, with every value finite.
fn agrees(
    graph: &Graph,
    b: &Blocks,
    candidate: &[Vec<Id>],
    general: &[Vec<Id>],
    probes: &[Vec<f64>],
) -> bool {
    probes.iter().all(|point| {
        let values = graph.eval_all(point);
        let scale = b
            .m_vv
            .iter()
            .chain(&b.m_vq)
            .flatten()
            .map(|&id| values[id].abs())
            .fold(1.0, f64::max);
        candidate
            .iter()
            .flatten()
            .zip(general.iter().flatten())
            .all(|(&c, &g)| {
                let (c, g) = (values[c], values[g]);
                c.is_finite() && g.is_finite() && (c - g).abs() <= PROBE_TOLERANCE * scale
            })
    })
}

/// The eliminated mode as outputs: `s` (nv×nv) and `f` (nv) to add to the condensed vehicle
/// system, `gain` (nq×nv), `free` (nq) and `det` (a scalar) to assign for back-substitution.
/// The share `s` is the rank-one outer product of [`rank_one_candidate`] where that is exact.
pub fn eliminate(
    graph: &mut Graph,
    outputs: &[Output],
    nv: usize,
    nq: usize,
    probes: &[Vec<f64>],
) -> Elimination {
    let b = gather(graph, outputs, nv, nq);
    let (inv, det) = inverse(graph, &b.m_qq);
    let gain: Vec<Vec<Id>> = (0..nq)
        .map(|i| {
            (0..nv)
                .map(|c| {
                    let column: Vec<Id> = (0..nq).map(|k| b.m_qv[k][c]).collect();
                    dot(graph, &inv[i], &column)
                })
                .collect()
        })
        .collect();
    let free: Vec<Id> = (0..nq).map(|i| dot(graph, &inv[i], &b.f_q)).collect();
    let mut out = Vec::new();
    let mut push = |block: &'static str, row: usize, col: Option<usize>, node: Id| {
        out.push(Output {
            block,
            row,
            col,
            mask: 0,
            node,
        });
    };
    let gain_columns: Vec<Vec<Id>> = (0..nv)
        .map(|c| gain.iter().map(|row| row[c]).collect())
        .collect();
    let general: Vec<Vec<Id>> = (0..nv)
        .map(|r| {
            gain_columns
                .iter()
                .enumerate()
                .map(|(c, column)| {
                    let correction = dot(graph, &b.m_vq[r], column);
                    graph.sub(b.m_vv[r][c], correction)
                })
                .collect()
        })
        .collect();
    let (share, factors) = match rank_one_candidate(graph, &b, nv, nq) {
        Some(candidate) if agrees(graph, &b, &candidate.share, &general, probes) => {
            (candidate.share, Some((candidate.left, candidate.right)))
        }
        _ => (general, None),
    };
    let mut share_entries = 0;
    let mut f_entries = Vec::new();
    for (r, row) in share.iter().enumerate() {
        for (c, &entry) in row.iter().enumerate() {
            if !graph.is_zero(entry) && !graph.expands_to_zero(entry, EXPANSION_LIMIT) {
                push("s", r, Some(c), entry);
                share_entries += 1;
            }
        }
        let correction = dot(graph, &b.m_vq[r], &free);
        let entry = graph.sub(b.f_v[r], correction);
        if !graph.expands_to_zero(entry, EXPANSION_LIMIT) {
            push("f", r, None, entry);
            f_entries.push((r, entry));
        }
    }
    // The share's factors, for a caller that wants each mode's `F_j − S_j u̇` (the loads):
    // rank one as found above, or zero when no entry of the share survived.
    let factored = factors.is_some() || share_entries == 0;
    if factored {
        for (r, node) in f_entries {
            push("share_f", r, None, node);
        }
        if let Some((left, right)) = factors {
            for (r, &x) in left.iter().enumerate() {
                push("share_left", r, None, x);
            }
            for (c, &x) in right.iter().enumerate() {
                push("share_right", c, None, x);
            }
        }
    }
    for (i, row) in gain.iter().enumerate() {
        for (c, &g) in row.iter().enumerate() {
            push("gain", i, Some(c), g);
        }
    }
    for (i, &w) in free.iter().enumerate() {
        push("free", i, None, w);
    }
    push("det", 0, None, det);
    Elimination {
        outputs: out,
        factored,
    }
}

/// One mode eliminated: its outputs, and whether they include the share's factors
/// ([`FACTOR_BLOCKS`]; a zero share has no factor outputs but is factored all the same).
pub struct Elimination {
    pub outputs: Vec<Output>,
    pub factored: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Node;
    use crate::graph::tests::eval;

    fn output(block: &'static str, row: usize, col: Option<usize>, node: Id) -> Output {
        Output {
            block,
            row,
            col,
            mask: 0,
            node,
        }
    }

    /// One vehicle unknown, one coordinate: `[[M, a], [a, m]] (u, q̈) = (F, f)` eliminated by hand
    /// is `(M − a²/m) u = F − a f/m`.
    #[test]
    fn one_by_one_schur_complement_matches_the_hand_result() {
        let mut g = Graph::default();
        let (big, a, m, force, f) = (g.input(0), g.input(1), g.input(2), g.input(3), g.input(4));
        let outputs = [
            output("m_vv", 0, Some(0), big),
            output("m_vq", 0, Some(0), a),
            output("m_qv", 0, Some(0), a),
            output("m_qq", 0, Some(0), m),
            output("f_v", 0, None, force),
            output("f_q", 0, None, f),
        ];
        let e = eliminate(&mut g, &outputs, 1, 1, &probe_points(&[false; 5])).outputs;
        let values = [10.0, 2.0, 4.0, 3.0, 5.0];
        let get = |block: &str| {
            let o = e.iter().find(|o| o.block == block).expect(block);
            eval(&g, o.node, &values)
        };
        assert!((get("s") - (10.0 - 4.0 / 4.0)).abs() < 1e-15);
        assert!((get("f") - (3.0 - 2.0 * 5.0 / 4.0)).abs() < 1e-15);
        assert!((get("gain") - 0.5).abs() < 1e-15);
        assert!((get("free") - 1.25).abs() < 1e-15);
        assert!((get("det") - 4.0).abs() < 1e-15);
    }

    /// A diagonal `M_qq` and a half-empty `M_qv`: the structural zeros leave no output in `s`.
    #[test]
    fn structural_zeros_leave_no_entry() {
        let mut g = Graph::default();
        let (m, a) = (g.input(0), g.input(1));
        // Two vehicle unknowns, two coordinates; coordinate k couples only to vehicle unknown k.
        let outputs = [
            output("m_qq", 0, Some(0), m),
            output("m_qq", 1, Some(1), m),
            output("m_qv", 0, Some(0), a),
            output("m_vq", 0, Some(0), a),
        ];
        let e = eliminate(&mut g, &outputs, 2, 2, &probe_points(&[false; 2])).outputs;
        let s: Vec<(usize, Option<usize>)> = e
            .iter()
            .filter(|o| o.block == "s")
            .map(|o| (o.row, o.col))
            .collect();
        assert_eq!(s, vec![(0, Some(0))], "only the coupled entry is corrected");
        let zero_gains = e
            .iter()
            .filter(|o| o.block == "gain" && g.is_zero(o.node))
            .count();
        assert_eq!(zero_gains, 3);
    }

    /// The blocks of a point mass `m` at `ρ` on a surface with tangents `J₁`, `J₂` (all inputs),
    /// seen by six vehicle unknowns `(a_O, ω̇)`: `C = [Y, J]`, `Y = [I, −[ρ]×]`, every block `m CᵀC`;
    /// `extra` is added to `M_vv[4][4]` when given (an inertia of the vehicle rows of its own).
    fn point_mass_blocks(g: &mut Graph, extra: Option<Id>) -> Vec<Output> {
        let m = g.input(0);
        let rho: Vec<Id> = (1..4).map(|i| g.input(i)).collect();
        let jac: Vec<Vec<Id>> = (0..2)
            .map(|k| (0..3).map(|i| g.input(4 + 3 * k + i)).collect())
            .collect();
        let (zero, one) = (g.zero(), g.one());
        // Column c of C (a 3-vector): a_O's columns are the identity, ω̇'s are −[ρ]× eₖ = eₖ × ρ.
        let column = |g: &mut Graph, c: usize| -> Vec<Id> {
            match c {
                0..3 => (0..3).map(|i| if i == c { one } else { zero }).collect(),
                3..6 => {
                    let k = c - 3;
                    (0..3)
                        .map(|i| {
                            let (j, l) = ((i + 1) % 3, (i + 2) % 3);
                            let e = |n: usize| if n == k { one } else { zero };
                            let x = g.mul(e(j), rho[l]);
                            let y = g.mul(e(l), rho[j]);
                            g.sub(x, y)
                        })
                        .collect()
                }
                _ => jac[c - 6].clone(),
            }
        };
        let columns: Vec<Vec<Id>> = (0..8).map(|c| column(g, c)).collect();
        let mut outputs = Vec::new();
        for r in 0..8 {
            for c in 0..8 {
                let d = dot(g, &columns[r], &columns[c]);
                let mut entry = g.mul(m, d);
                if let (Some(x), (4, 4)) = (extra, (r, c)) {
                    entry = g.add(entry, x);
                }
                let (block, row, col) = match (r < 6, c < 6) {
                    (true, true) => ("m_vv", r, c),
                    (true, false) => ("m_vq", r, c - 6),
                    (false, true) => ("m_qv", r - 6, c),
                    (false, false) => ("m_qq", r - 6, c - 6),
                };
                outputs.push(output(block, row, Some(col), entry));
            }
        }
        outputs
    }

    /// The Schur share of `point_mass_blocks` by plain arithmetic at one point.
    fn numeric_share(g: &Graph, outputs: &[Output], values: &[f64]) -> [[f64; 6]; 6] {
        let at = |block: &str, r: usize, c: usize| {
            let o = outputs
                .iter()
                .find(|o| o.block == block && o.row == r && o.col == Some(c))
                .unwrap();
            eval(g, o.node, values)
        };
        let (a, b, c, d) = (
            at("m_qq", 0, 0),
            at("m_qq", 0, 1),
            at("m_qq", 1, 0),
            at("m_qq", 1, 1),
        );
        let det = a * d - b * c;
        let inv = [[d / det, -b / det], [-c / det, a / det]];
        let mut s = [[0.0; 6]; 6];
        for (r, row) in s.iter_mut().enumerate() {
            for (col, e) in row.iter_mut().enumerate() {
                let mut correction = 0.0;
                for (i, inv_row) in inv.iter().enumerate() {
                    for (k, inv_ik) in inv_row.iter().enumerate() {
                        correction += at("m_vq", r, i) * inv_ik * at("m_qv", k, col);
                    }
                }
                *e = at("m_vv", r, col) - correction;
            }
        }
        s
    }

    /// A point mass on a surface pushes on the vehicle along the surface normal only: its share
    /// comes out as the rank-one outer product (every entry one product, no sum), and equals the
    /// Schur complement. With an inertia of the vehicle rows added, the candidate no longer
    /// matches at the probe points and the general form is kept, still exact.
    #[test]
    fn a_point_mass_share_is_rank_one_and_anything_else_keeps_the_general_form() {
        let point = [2.0, 0.3, -0.7, 1.1, 0.4, 1.0, -0.2, 0.5, 0.1, 1.0, 3.0];
        for extra in [false, true] {
            let mut g = Graph::default();
            let x = extra.then(|| g.input(10));
            let outputs = point_mass_blocks(&mut g, x);
            let e = eliminate(&mut g, &outputs, 6, 2, &probe_points(&[false; 11])).outputs;
            let expected = numeric_share(&g, &outputs, &point);
            let mut got = [[0.0; 6]; 6];
            let mut products = 0;
            let mut entries = 0;
            for o in e.iter().filter(|o| o.block == "s") {
                got[o.row][o.col.unwrap()] = eval(&g, o.node, &point);
                products += usize::from(matches!(g.node(o.node), Node::Mul(_)));
                entries += 1;
            }
            for r in 0..6 {
                for c in 0..6 {
                    let err = (got[r][c] - expected[r][c]).abs();
                    assert!(
                        err < 1e-12 * (1.0 + expected[r][c].abs()),
                        "extra {extra}: S[{r}][{c}] {} vs {}",
                        got[r][c],
                        expected[r][c]
                    );
                }
            }
            if extra {
                assert!(products < entries, "an inertia of its own is not rank one");
            } else {
                assert_eq!(
                    products, entries,
                    "every entry of the rank-one share is one product"
                );
            }
        }
    }
}
