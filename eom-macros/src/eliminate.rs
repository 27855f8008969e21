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

/// The eliminated mode as outputs: `s` (nv×nv) and `f` (nv) to add to the condensed vehicle
/// system, `gain` (nq×nv), `free` (nq) and `det` (a scalar) to assign for back-substitution.
pub fn eliminate(graph: &mut Graph, outputs: &[Output], nv: usize, nq: usize) -> Vec<Output> {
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
    for r in 0..nv {
        for (c, column) in gain_columns.iter().enumerate() {
            let correction = dot(graph, &b.m_vq[r], column);
            let entry = graph.sub(b.m_vv[r][c], correction);
            if !graph.expands_to_zero(entry, EXPANSION_LIMIT) {
                push("s", r, Some(c), entry);
            }
        }
        let correction = dot(graph, &b.m_vq[r], &free);
        let entry = graph.sub(b.f_v[r], correction);
        if !graph.expands_to_zero(entry, EXPANSION_LIMIT) {
            push("f", r, None, entry);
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let e = eliminate(&mut g, &outputs, 1, 1);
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
        let e = eliminate(&mut g, &outputs, 2, 2);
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
}
