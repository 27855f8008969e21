//! The tank's wall as pieces of a meridian curve, and what the geometry alone gives: the liquid's
//! volume, centre of mass and frozen moment of inertia below a fill height, and the fill height of a
//! given volume.
//!
//! Heights `z` run along the tank axis from the lowest point (docs/tanks.md's datum), radii `r` from the
//! axis. Every shape is a chain of [`Piece`]s over increasing `z`: straight segments (a cylinder's
//! wall, a profile's) and circular arcs centred on the axis (a sphere, a capsule's domes). An arc is
//! kept as an arc, not a polygon, so a sphere is a sphere to the last bit — the hinge at the centre
//! depends on it (the wall pressure acts through the centre only on a true sphere).

use crate::document::tank::Shape;
use std::f64::consts::{FRAC_PI_2, PI};

/// One piece of the wall's meridian, with `z` increasing along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// A straight segment from `(r0, z0)` to `(r1, z1)`, `z1 > z0`.
    Segment {
        /// Radius at the lower end (m).
        r0: f64,
        /// Height of the lower end (m).
        z0: f64,
        /// Radius at the upper end (m).
        r1: f64,
        /// Height of the upper end (m).
        z1: f64,
    },
    /// An arc of the circle of radius `radius` centred on the axis at height `zc`, at the points
    /// `(R sin γ, zc − R cos γ)` for the polar angle `γ` (from the downward axis) in `[g0, g1]`.
    Arc {
        /// Height of the centre (m).
        zc: f64,
        /// Radius of the circle (m).
        radius: f64,
        /// Polar angle at the lower end (rad, 0 = the bottom pole).
        g0: f64,
        /// Polar angle at the upper end (rad, ≤ π).
        g1: f64,
    },
}

/// A point of a piece and its derivatives along the piece's own parameter `u ∈ [0, 1]`.
#[derive(Clone, Copy, Debug)]
pub struct WallPoint {
    /// Radius (m).
    pub r: f64,
    /// Height (m).
    pub z: f64,
    /// dr/du (m).
    pub dr: f64,
    /// dz/du (m).
    pub dz: f64,
}

impl Piece {
    /// Heights of the two ends.
    pub fn z_range(&self) -> (f64, f64) {
        match *self {
            Piece::Segment { z0, z1, .. } => (z0, z1),
            Piece::Arc { zc, radius, g0, g1 } => (zc - radius * g0.cos(), zc - radius * g1.cos()),
        }
    }

    /// The point at parameter `u` (0 at the lower end, 1 at the upper), with derivatives.
    pub fn at(&self, u: f64) -> WallPoint {
        match *self {
            Piece::Segment { r0, z0, r1, z1 } => WallPoint {
                r: r0 + (r1 - r0) * u,
                z: z0 + (z1 - z0) * u,
                dr: r1 - r0,
                dz: z1 - z0,
            },
            Piece::Arc { zc, radius, g0, g1 } => {
                let g = g0 + (g1 - g0) * u;
                let (sin, cos) = g.sin_cos();
                WallPoint {
                    r: radius * sin,
                    z: zc - radius * cos,
                    dr: radius * cos * (g1 - g0),
                    dz: radius * sin * (g1 - g0),
                }
            }
        }
    }

    /// The parameter at height `z` (clamped to the piece).
    pub fn u_at(&self, z: f64) -> f64 {
        let u = match *self {
            Piece::Segment { z0, z1, .. } => (z - z0) / (z1 - z0),
            Piece::Arc { zc, radius, g0, g1 } => {
                let g = ((zc - z) / radius).clamp(-1.0, 1.0).acos();
                (g - g0) / (g1 - g0)
            }
        };
        u.clamp(0.0, 1.0)
    }

    /// Radius at height `z` (within the piece).
    pub fn radius_at(&self, z: f64) -> f64 {
        match *self {
            Piece::Segment { r0, z0, r1, z1 } => r0 + (r1 - r0) * (z - z0) / (z1 - z0),
            Piece::Arc { zc, radius, .. } => (radius * radius - (z - zc).powi(2)).max(0.0).sqrt(),
        }
    }

    /// Length of the piece (m).
    pub fn length(&self) -> f64 {
        match *self {
            Piece::Segment { r0, z0, r1, z1 } => (r1 - r0).hypot(z1 - z0),
            Piece::Arc { radius, g0, g1, .. } => radius * (g1 - g0),
        }
    }
}

/// Integrals over the liquid below a height, per unit density: volume, first moment in `z`, and
/// the second moments that make the frozen liquid's pitch inertia.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    /// `∫ dV` (m³).
    pub volume: f64,
    /// `∫ z dV` (m⁴).
    pub z: f64,
    /// `∫ z² dV` (m⁵).
    pub zz: f64,
    /// `∫ x² dV` (m⁵), `x` lateral (half of `∫ r² dV`).
    pub xx: f64,
}

/// The wall as a chain of pieces, lowest first, with the radius of its flat bottom (0 when the
/// wall starts on the axis).
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    /// The pieces, lowest first, each starting where the previous ends.
    pub pieces: Vec<Piece>,
}

impl Wall {
    /// Height of the top of the tank.
    pub fn top(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.z_range().1)
    }

    /// Radius of the flat bottom at z = 0 (0 for a wall that starts on the axis).
    pub fn bottom_radius(&self) -> f64 {
        self.pieces.first().map_or(0.0, |p| p.at(0.0).r)
    }

    /// The piece that holds height `z` (the lower one at a joint), with its index.
    pub fn piece_at(&self, z: f64) -> (usize, &Piece) {
        let i = self
            .pieces
            .iter()
            .position(|p| z <= p.z_range().1)
            .unwrap_or(self.pieces.len() - 1);
        (i, &self.pieces[i])
    }

    /// Radius of the wall at height `z`.
    pub fn radius_at(&self, z: f64) -> f64 {
        self.piece_at(z).1.radius_at(z)
    }

    /// The largest radius of the wall (the scale of the tank).
    pub fn max_radius(&self) -> f64 {
        let mut r: f64 = 0.0;
        for p in &self.pieces {
            for k in 0..=64 {
                r = r.max(p.at(k as f64 / 64.0).r);
            }
        }
        r
    }

    /// The integrals of [`Moments`] over the liquid below `h`. Exact: on every piece `r²` is a
    /// quadratic in `z`, so three Gauss points per piece integrate `r⁴` and `z² r²` exactly.
    pub fn moments_below(&self, h: f64) -> Moments {
        const X: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
        const W: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
        let pi = std::f64::consts::PI;
        let mut m = Moments::default();
        for p in &self.pieces {
            let (z0, z1) = p.z_range();
            let z1 = z1.min(h);
            if z1 <= z0 {
                break;
            }
            let half = 0.5 * (z1 - z0);
            for (x, w) in X.iter().zip(W) {
                let z = z0 + half * (1.0 + x);
                let r2 = p.radius_at(z).powi(2);
                let dz = half * w * pi;
                m.volume += dz * r2;
                m.z += dz * r2 * z;
                m.zz += dz * r2 * z * z;
                m.xx += dz * r2 * r2 / 4.0;
            }
        }
        m
    }

    /// The fill height that holds `volume` (m³) ([`VolumeCurve::height`]).
    pub fn height_of_volume(&self, volume: f64) -> f64 {
        self.volume_curve().height(volume)
    }

    /// The liquid volume against the fill height, piece by piece ([`VolumeCurve`]).
    pub fn volume_curve(&self) -> VolumeCurve {
        let pi = std::f64::consts::PI;
        let mut v0 = 0.0;
        let pieces = self
            .pieces
            .iter()
            .map(|p| {
                let (z0, z1) = p.z_range();
                let length = z1 - z0;
                // r² = a + b s + c s² (s = z − z0) through its values at both ends and the middle.
                let r2 = |s: f64| p.radius_at(z0 + s).powi(2);
                let (a, m, e) = (r2(0.0), r2(0.5 * length), r2(length));
                let c = 2.0 * (a + e - 2.0 * m) / (length * length);
                let b = (e - a - c * length * length) / length;
                let cubic = [pi * a, pi * b / 2.0, pi * c / 3.0];
                let piece = VolumePiece {
                    z0,
                    length,
                    v0,
                    cubic,
                };
                v0 += piece.volume(length);
                piece
            })
            .collect();
        VolumeCurve { pieces }
    }

    /// The heights strictly between `lo` and `hi` where one piece of the wall gives way to a
    /// different curve (a capsule's dome meeting its cylinder, a profile's vertices): there the
    /// wall's curvature or slope jumps, and so do derivatives of the liquid's modes against the
    /// fill. Two arcs of one circle (a sphere's two halves) or two collinear segments are one
    /// curve.
    pub fn joints_between(&self, lo: f64, hi: f64) -> Vec<f64> {
        self.pieces
            .windows(2)
            .filter(|w| !same_curve(&w[0], &w[1]))
            .map(|w| w[1].z_range().0)
            .filter(|&z| z > lo && z < hi)
            .collect()
    }
}

/// Whether two adjacent pieces are one curve.
fn same_curve(a: &Piece, b: &Piece) -> bool {
    match (*a, *b) {
        (
            Piece::Arc {
                zc: za, radius: ra, ..
            },
            Piece::Arc {
                zc: zb, radius: rb, ..
            },
        ) => za == zb && ra == rb,
        (
            Piece::Segment { r0, z0, r1, z1 },
            Piece::Segment {
                r0: r2,
                z0: z2,
                r1: r3,
                z1: z3,
            },
        ) => {
            // The second segment's direction against the first's (their cross product, relative
            // to both lengths).
            let (u, v) = ((r1 - r0, z1 - z0), (r3 - r2, z3 - z2));
            let cross = u.0 * v.1 - u.1 * v.0;
            cross.abs() <= 1e-12 * u.0.hypot(u.1) * v.0.hypot(v.1)
        }
        _ => false,
    }
}

/// One piece of a [`VolumeCurve`]: the volume above its bottom `z0` as a cubic in `s = z − z0`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct VolumePiece {
    z0: f64,
    length: f64,
    /// Volume below `z0`.
    v0: f64,
    /// `V(z0 + s) − v0 = c0 s + c1 s² + c2 s³`.
    cubic: [f64; 3],
}

impl VolumePiece {
    fn volume(&self, s: f64) -> f64 {
        let [c0, c1, c2] = self.cubic;
        s * (c0 + s * (c1 + s * c2))
    }

    fn area(&self, s: f64) -> f64 {
        let [c0, c1, c2] = self.cubic;
        c0 + s * (2.0 * c1 + s * 3.0 * c2)
    }
}

/// The liquid volume below a fill height, exactly: on every piece `r²` is a quadratic in `z`
/// (a cone's or a cylinder's wall, an arc centred on the axis), so `V(h) = π ∫ r² dz` is a cubic,
/// and the height of a volume is the root of one cubic — Newton from the secant guess,
/// safeguarded by bisection, a few tens of nanoseconds (it runs at every recorded sample).
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeCurve {
    pieces: Vec<VolumePiece>,
}

impl VolumeCurve {
    /// The area of the free surface at the fill height `h` (m²): `dV/dh`.
    pub fn area(&self, h: f64) -> f64 {
        let i = self
            .pieces
            .partition_point(|p| p.z0 + p.length < h)
            .min(self.pieces.len().saturating_sub(1));
        self.pieces
            .get(i)
            .map_or(0.0, |p| p.area((h - p.z0).clamp(0.0, p.length)))
    }

    /// The fill height holding `volume` (m³), clamped to the tank.
    pub fn height(&self, volume: f64) -> f64 {
        self.height_near(volume, None)
    }

    /// [`VolumeCurve::height`], starting Newton from `guess` when the volume lies on the piece
    /// that holds it (a drain recorded sample by sample: one or two steps instead of five).
    pub fn height_near(&self, volume: f64, guess: Option<f64>) -> f64 {
        let Some(last) = self.pieces.last() else {
            return 0.0;
        };
        let on = |p: &VolumePiece| volume >= p.v0 && volume - p.v0 < p.volume(p.length);
        let i = match guess.and_then(|g| self.pieces.iter().position(|p| g <= p.z0 + p.length)) {
            Some(i) if on(&self.pieces[i]) => i,
            _ => self
                .pieces
                .partition_point(|p| p.v0 <= volume)
                .saturating_sub(1),
        };
        let p = &self.pieces[i];
        let target = volume - p.v0;
        let full = p.volume(p.length);
        if target >= full {
            return if i + 1 == self.pieces.len() {
                last.z0 + last.length
            } else {
                p.z0 + p.length
            };
        }
        if target <= 0.0 {
            return p.z0;
        }
        let start = match guess {
            Some(g) if (p.z0..=p.z0 + p.length).contains(&g) => g - p.z0,
            _ => p.length * target / full,
        };
        let (mut lo, mut hi) = (0.0, p.length);
        let mut s = start;
        for _ in 0..100 {
            let f = p.volume(s) - target;
            if f < 0.0 {
                lo = s;
            } else {
                hi = s;
            }
            let slope = p.area(s);
            let newton = s - f / slope;
            // Inclusive: at the root (f = 0) Newton stays put, and that ends the loop.
            let next = if slope > 0.0 && newton >= lo && newton <= hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - s).abs() <= 1e-15 * p.length {
                s = next;
                break;
            }
            s = next;
        }
        p.z0 + s
    }
}

impl Wall {
    /// The wall of `shape` as pieces (the shape must be valid: [`Shape::check`]).
    pub fn of(shape: &Shape) -> Wall {
        let dome = |zc: f64, radius: f64, g0: f64, g1: f64| Piece::Arc { zc, radius, g0, g1 };
        let pieces = match *shape {
            Shape::Cylinder { radius, height } => vec![Piece::Segment {
                r0: radius,
                z0: 0.0,
                r1: radius,
                z1: height,
            }],
            Shape::Sphere { radius } => vec![
                dome(radius, radius, 0.0, FRAC_PI_2),
                dome(radius, radius, FRAC_PI_2, PI),
            ],
            Shape::Capsule {
                radius,
                cylinder_height,
            } => {
                let mut p = vec![dome(radius, radius, 0.0, FRAC_PI_2)];
                if cylinder_height > 0.0 {
                    p.push(Piece::Segment {
                        r0: radius,
                        z0: radius,
                        r1: radius,
                        z1: radius + cylinder_height,
                    });
                }
                p.push(dome(radius + cylinder_height, radius, FRAC_PI_2, PI));
                p
            }
            Shape::Profile { ref points } => points
                .windows(2)
                .map(|w| Piece::Segment {
                    r0: w[0][1],
                    z0: w[0][0],
                    r1: w[1][1],
                    z1: w[1][0],
                })
                .collect(),
        };
        Wall { pieces }
    }
}

#[cfg(test)]
mod tests {
    use super::Wall;
    use crate::document::tank::Shape;

    fn shapes() -> Vec<Shape> {
        [
            r#"{"kind": "cylinder", "radius": 0.8, "height": 2.0}"#,
            r#"{"kind": "sphere", "radius": 0.7}"#,
            r#"{"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}"#,
            r#"{"kind": "profile", "points": [[0, 0], [0.3, 0.5], [0.6, 0.5], [0.9, 0.5], [1.4, 0.2], [1.5, 0.0]]}"#,
        ]
        .iter()
        .map(|s| serde_json::from_str(s).unwrap())
        .collect()
    }

    /// The cubic volume curve inverts the liquid's volume (by quadrature) to the height it came
    /// from, on every piece of every shape (to the volume at a dome's apex, where the height is
    /// ill-conditioned), and agrees with the sphere's cap volume.
    #[test]
    fn the_volume_curve_gives_back_the_height_of_a_volume() {
        for shape in shapes() {
            let wall = Wall::of(&shape);
            let curve = wall.volume_curve();
            let top = wall.top();
            for k in 0..=400 {
                let h = top * k as f64 / 400.0;
                let v = wall.moments_below(h).volume;
                let back = curve.height(v);
                // At a dome's apex V(h) is flat, and only the volume is well defined.
                let residual = wall.moments_below(back).volume - v;
                assert!(residual.abs() <= 1e-14, "{shape:?}: h {h} gave {back}");
                if wall.radius_at(h) > 0.05 {
                    assert!(
                        (back - h).abs() <= 1e-13 * top,
                        "{shape:?}: h {h} gave {back}"
                    );
                    // From a guess near it, on another piece, or off the tank: the same.
                    for guess in [h + 1e-4, h - 0.3, top + 1.0, -1.0] {
                        let near = curve.height_near(v, Some(guess));
                        assert!((near - h).abs() <= 1e-13 * top, "{shape:?}: h {h}, {guess}");
                    }
                }
            }
            assert_eq!(curve.height(-1.0), 0.0);
            assert_eq!(curve.height(1e9), top);
        }
        let r: f64 = 0.7;
        let curve = Wall::of(&Shape::Sphere { radius: r }).volume_curve();
        for h in [1e-4, 0.1, 0.7, 1.2, 1.39] {
            let cap = std::f64::consts::PI * h * h * (r - h / 3.0);
            assert!((curve.height(cap) - h).abs() < 1e-13, "h {h}");
        }
    }

    /// Joints are where the wall changes curve: none on a sphere (one circle in two arcs) or a
    /// cylinder, a capsule's two dome edges, a profile's corners but not its collinear points.
    #[test]
    fn joints_are_where_the_wall_changes_curve() {
        let all = |s: &Shape| Wall::of(s).joints_between(0.0, f64::INFINITY);
        let shapes = shapes();
        assert!(all(&shapes[0]).is_empty());
        assert!(all(&shapes[1]).is_empty());
        assert_eq!(all(&shapes[2]), vec![0.6, 1.2]);
        assert_eq!(all(&shapes[3]), vec![0.3, 0.9, 1.4]);
        assert_eq!(Wall::of(&shapes[2]).joints_between(0.6, 1.3), vec![1.2]);
    }
}
