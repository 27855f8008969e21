//! A tank's flight table: its modes and analog against the fill height, solved at a few fills
//! when the run is built and read back by not-a-knot cubic splines
//! ([`super::spline::Splines`]).
//!
//! # Where the nodes go
//!
//! The table's variable is the fill **height**, not the volume. Where a dome closes on the axis
//! the volume goes as the square of the depth (`V ≈ π R h²` at a sphere's bottom), so every
//! parameter that is smooth in the height has a square-root singularity in the volume: a spline
//! in volume missed a sphere's spring height by 5e-4 at 3 % full, and one in height holds it to
//! 1e-8. A run reads the table at a volume through the exact height of that volume
//! ([`super::geometry::VolumeCurve`]).
//!
//! Three things set the nodes, each measured against the tank solver between the nodes, on the
//! solver's own mesh (so only the interpolation is measured):
//!
//! - **Joints.** Where the wall changes curve (a capsule's dome meets its cylinder, a profile's
//!   corners: [`super::geometry::Wall::joints_between`]) the parameters' derivatives against the
//!   fill jump. A spline across a capsule's joint missed the frequency by 1.4e-4, and halving
//!   its spacing gained only 6×. The table is split there: one spline per piece, meeting at a
//!   node on the joint. The run's time table breaks at the instants a fill crosses a joint
//!   (`System::tank_breakpoints`).
//! - **A dome's apex above.** As the free surface shrinks towards the top of a dome its
//!   frequency grows without bound (`λ ~ 1/r_f`), and a sphere at 95 % full missed by 5e-4 with
//!   the spacing that holds it half full. Within `TABLE_SPACING / APEX_GRADING` radii of the
//!   apex the spacing is `APEX_GRADING` times the distance to it (plus `APEX_OFFSET`, which
//!   bounds the count for a fill at the very top): 4e-7 at 95 % full. The bottom apex needs
//!   none — in the height the parameters are smooth there.
//! - **End intervals.** A not-a-knot spline's error constant is about eight times larger in its
//!   first and last intervals than inside, so those two are [`END_INTERVAL`] of the others.
//!
//! With [`TABLE_SPACING`] = 0.03 R elsewhere, on a sphere from 2 % to 90 % full, a capsule across
//! either joint, and the three-tank benchmark's tanks, the splines hold the frequencies to 6e-7
//! and the slosh masses to 5e-7 at worst (the worst: just above a capsule's joint).

use super::geometry::Wall;
use super::spline::Splines;

/// Longest spacing of a table's nodes in height, as a fraction of the tank's largest radius.
pub const TABLE_SPACING: f64 = 0.04;

/// Near a dome's apex above the fill, the spacing is at most this fraction of the distance to
/// the apex (plus [`APEX_OFFSET`]).
pub(crate) const APEX_GRADING: f64 = 0.04;

/// Added to the distance to an apex, as a fraction of the largest radius: a fill at the very top
/// takes a few hundred nodes at most.
pub(crate) const APEX_OFFSET: f64 = 1e-3;

/// The first and last interval of each spline, as a fraction of the others'.
pub const END_INTERVAL: f64 = 0.6;

/// The nodes of the table from `lo` to `hi` (fill heights, `lo ≤ hi`) of a tank with `wall`,
/// one list per spline: pieces split at the wall's joints, each from one joint (or end) to the
/// next, neighbours sharing the node on their joint. `lo == hi` gives the single node.
pub fn nodes(wall: &Wall, lo: f64, hi: f64) -> Vec<Vec<f64>> {
    if hi <= lo {
        return vec![vec![lo]];
    }
    let scale = wall.max_radius();
    let density = Density::new(wall, scale);
    let mut bounds = vec![lo];
    bounds.extend(wall.joints_between(lo, hi));
    bounds.push(hi);
    bounds
        .windows(2)
        .map(|w| density.piece(w[0], w[1]))
        .collect()
}

/// How many node intervals a unit of height holds: `1/Δ(h)` with the spacing
/// `Δ(h) = min(S R, κ (H + δ − h))` towards an apex at `H` (`S` [`TABLE_SPACING`], `κ`
/// [`APEX_GRADING`], `δ` [`APEX_OFFSET`] R), and `S R` without one; `φ(h) = ∫ dh/Δ` in closed form.
struct Density {
    /// `S R`.
    spacing: f64,
    /// The apex plus the offset, `H + δ`, and the height `h_c` where the grading starts.
    apex: Option<(f64, f64)>,
}

impl Density {
    fn new(wall: &Wall, scale: f64) -> Self {
        let spacing = TABLE_SPACING * scale;
        let top = wall.top();
        let apex = (wall.radius_at(top) <= 1e-12 * scale).then(|| {
            let end = top + APEX_OFFSET * scale;
            (end, end - spacing / APEX_GRADING)
        });
        Density { spacing, apex }
    }

    /// `φ(h)`.
    fn phi(&self, h: f64) -> f64 {
        match self.apex {
            Some((end, from)) if h > from => {
                from / self.spacing + ((end - from) / (end - h)).ln() / APEX_GRADING
            }
            _ => h / self.spacing,
        }
    }

    /// `φ⁻¹(p)`.
    fn height(&self, p: f64) -> f64 {
        match self.apex {
            Some((end, from)) if p > from / self.spacing => {
                end - (end - from) * (-(p - from / self.spacing) * APEX_GRADING).exp()
            }
            _ => p * self.spacing,
        }
    }

    /// The nodes of one spline from `a` to `b`: at least four, evenly spread in `φ`, the two
    /// end intervals [`END_INTERVAL`] of the others, `a` and `b` exact.
    fn piece(&self, a: f64, b: f64) -> Vec<f64> {
        let (pa, pb) = (self.phi(a), self.phi(b));
        let span = pb - pa;
        // n − 3 whole intervals and two ends: at most a unit apart.
        let n = ((span + 3.0 - 2.0 * END_INTERVAL - 1e-9).ceil().max(0.0) as usize).max(4);
        let units = (n - 3) as f64 + 2.0 * END_INTERVAL;
        (0..n)
            .map(|k| match k {
                0 => a,
                _ if k + 1 == n => b,
                _ => {
                    let at = END_INTERVAL + (k - 1) as f64;
                    self.height(pa + span * at / units)
                }
            })
            .collect()
    }
}

/// Series against the fill height: one spline per piece between the wall's joints.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FillTable {
    /// The top of every piece but the last.
    joints: Vec<f64>,
    pieces: Vec<Splines>,
}

impl FillTable {
    /// The table through `rows[i]` at `heights[i]` (the solved fills, increasing), split as
    /// `pieces` ([`nodes`]) lists them.
    pub fn new(pieces: &[Vec<f64>], heights: &[f64], rows: &[Vec<f64>]) -> Self {
        let row_at = |h: &f64| {
            let i = heights.partition_point(|x| x < h);
            rows[i.min(rows.len() - 1)].clone()
        };
        FillTable {
            joints: pieces[..pieces.len() - 1]
                .iter()
                .map(|p| *p.last().expect("a piece has nodes"))
                .collect(),
            pieces: pieces
                .iter()
                .map(|p| Splines::through(p, &p.iter().map(row_at).collect::<Vec<_>>()))
                .collect(),
        }
    }

    /// The width of the interval holding `h` (`None` on a one-node table).
    pub fn interval_width(&self, h: f64) -> Option<f64> {
        let i = self.joints.partition_point(|&j| j < h);
        self.pieces[i].interval_width(h)
    }

    /// Every series at the fill height `h` (clamped to the table) into `out`.
    #[inline]
    pub fn eval(&self, h: f64, out: &mut [f64]) {
        let i = self.joints.partition_point(|&j| j < h);
        self.pieces[i].eval(h, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::tank::Shape;

    fn wall(json: &str) -> Wall {
        Wall::of(&serde_json::from_str::<Shape>(json).unwrap())
    }

    /// Pieces split at the joints and share their nodes there; inside a piece the spacing is
    /// `S R` (the end intervals `END_INTERVAL` of it), and towards a sphere's top it shrinks in
    /// proportion to the distance from the apex.
    #[test]
    fn nodes_split_at_joints_and_grade_towards_an_apex() {
        let capsule = wall(r#"{"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}"#);
        let pieces = nodes(&capsule, 0.3, 1.5);
        assert_eq!(pieces.len(), 3);
        assert_eq!((pieces[0][0], *pieces[2].last().unwrap()), (0.3, 1.5));
        assert_eq!(*pieces[0].last().unwrap(), pieces[1][0]);
        assert_eq!(pieces[1][0], 0.6);
        assert_eq!(*pieces[1].last().unwrap(), 1.2);
        // The cylinder's piece: evenly spaced inside, at most S R apart.
        let widths: Vec<f64> = pieces[1].windows(2).map(|w| w[1] - w[0]).collect();
        let inner = widths[1];
        assert!(inner <= TABLE_SPACING * 0.6 + 1e-15);
        for w in &widths[1..widths.len() - 1] {
            assert!((w - inner).abs() < 1e-12);
        }
        assert!((widths[0] / inner - END_INTERVAL).abs() < 1e-9);
        // A sphere filled to near its top: the spacing follows the distance to the apex.
        let sphere = wall(r#"{"kind": "sphere", "radius": 1.0}"#);
        let near_full = nodes(&sphere, 1.0, 1.95);
        assert_eq!(near_full.len(), 1);
        let h = &near_full[0];
        for w in h[1..h.len() - 2].windows(2) {
            let distance = 2.0 + APEX_OFFSET - w[0];
            let width = w[1] - w[0];
            assert!(width <= TABLE_SPACING * 1.0001 && width <= APEX_GRADING * distance * 1.0001);
        }
        let last = h[h.len() - 2] - h[h.len() - 3];
        assert!(last < 0.25 * TABLE_SPACING, "{last}");
        // A fill at the very top stays bounded.
        assert!(nodes(&sphere, 0.1, 2.0)[0].len() < 300);
        assert_eq!(nodes(&sphere, 0.5, 0.5), vec![vec![0.5]]);
    }

    /// A table through a function of the height reproduces it on every piece, and the pieces
    /// meet at the joints.
    #[test]
    fn the_table_reads_each_piece_from_its_own_spline() {
        let capsule = wall(r#"{"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}"#);
        let pieces = nodes(&capsule, 0.3, 1.5);
        let mut heights: Vec<f64> = pieces.iter().flatten().copied().collect();
        heights.dedup();
        // A kink at each joint (|h − 0.6| + |h − 1.2|) that no single spline holds.
        let f = |h: f64| vec![(h - 0.6).abs() + (h - 1.2).abs() + h * h * h, h];
        let rows: Vec<Vec<f64>> = heights.iter().map(|&h| f(h)).collect();
        let table = FillTable::new(&pieces, &heights, &rows);
        let mut out = [0.0; 2];
        for k in 0..=240 {
            let h = 0.3 + 1.2 * k as f64 / 240.0;
            table.eval(h, &mut out);
            assert!(
                (out[0] - f(h)[0]).abs() < 1e-12,
                "h {h}: {}",
                out[0] - f(h)[0]
            );
            assert!((out[1] - h).abs() < 1e-13);
        }
    }
}
