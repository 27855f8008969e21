//! The tank's wall as pieces of a meridian curve, and what the geometry alone gives: the liquid's
//! volume, centre of mass and frozen moment of inertia below a fill height, and the fill height of a
//! given volume.
//!
//! Heights `z` run along the tank axis from the lowest point (TANKS.md's datum), radii `r` from the
//! axis. Every shape is a chain of [`Piece`]s over increasing `z`: straight segments (a cylinder's
//! wall, a profile's) and circular arcs centred on the axis (a sphere, a capsule's domes). An arc is
//! kept as an arc, not a polygon, so a sphere is a sphere to the last bit — the hinge at the centre
//! depends on it (the wall pressure acts through the centre only on a true sphere).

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

    /// The fill height that holds `volume` (m³), by Newton on `V(h)` safeguarded by bisection.
    pub fn height_of_volume(&self, volume: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.top());
        let mut h = 0.5 * (lo + hi);
        for _ in 0..200 {
            let v = self.moments_below(h).volume;
            if v < volume {
                lo = h;
            } else {
                hi = h;
            }
            let slope = std::f64::consts::PI * self.radius_at(h).powi(2);
            let newton = h - (v - volume) / slope;
            let next = if slope > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - h).abs() <= 1e-15 * self.top() {
                return next;
            }
            h = next;
        }
        h
    }
}
