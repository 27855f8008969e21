//! The shapes of docs/tanks.md: read with their paths, checked, and turned into walls.

use super::geometry::{Piece, Wall};
use crate::scenario::Problems;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// Most points a `profile` may have (each becomes at least one slab of the solver).
pub const MAX_PROFILE_POINTS: usize = 200;

/// Least rise of a profile segment over its length (a 0.06° slope): flatter walls make the
/// solver's slabs degenerate, and a flat bottom is the first point's radius anyway.
pub const MIN_RISE: f64 = 1e-3;

/// Largest radius or height accepted (m): a bound on nonsense, not on tanks.
pub const MAX_SIZE: f64 = 1000.0;

/// A tank's shape (docs/tanks.md): heights from the lowest point, along the axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Shape {
    /// Upright circular cylinder, flat bottom and top.
    Cylinder {
        /// Radius (m).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1000.0))]
        radius: f64,
        /// Height (m).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1000.0))]
        height: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1000.0))]
        radius: f64,
    },
    /// A cylinder between two hemispherical domes.
    Capsule {
        /// Radius of the cylinder and the domes (m).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1000.0))]
        radius: f64,
        /// Length of the cylindrical part (m).
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1000.0))]
        cylinder_height: f64,
    },
    /// Any axisymmetric wall: `[z, r]` points, `z` strictly increasing from 0, piecewise linear.
    Profile {
        /// The wall's points `[z, r]` (m).
        #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 200))]
        points: Vec<[f64; 2]>,
    },
}

/// The fields of each kind of shape, read with their paths (see [`Shape`]).
mod entry {
    use serde::Deserialize;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Cylinder {
        pub radius: f64,
        pub height: f64,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Sphere {
        pub radius: f64,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Capsule {
        pub radius: f64,
        pub cylinder_height: f64,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Profile {
        pub points: Vec<[f64; 2]>,
    }
}

impl<'de> Deserialize<'de> for Shape {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use crate::parse::{nested, read_nested};
        use serde::de::Error;
        let mut map = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let kind = match map.remove("kind") {
            Some(serde_json::Value::String(kind)) => kind,
            Some(other) => {
                return Err(nested(
                    "/kind",
                    format!(
                        "must be \"cylinder\", \"sphere\", \"capsule\" or \"profile\", found {other}"
                    ),
                ));
            }
            None => return Err(D::Error::missing_field("kind")),
        };
        let fields = serde_json::Value::Object(map);
        Ok(match kind.as_str() {
            "cylinder" => {
                let e: entry::Cylinder = read_nested(fields)?;
                Shape::Cylinder {
                    radius: e.radius,
                    height: e.height,
                }
            }
            "sphere" => {
                let e: entry::Sphere = read_nested(fields)?;
                Shape::Sphere { radius: e.radius }
            }
            "capsule" => {
                let e: entry::Capsule = read_nested(fields)?;
                Shape::Capsule {
                    radius: e.radius,
                    cylinder_height: e.cylinder_height,
                }
            }
            "profile" => {
                let e: entry::Profile = read_nested(fields)?;
                Shape::Profile { points: e.points }
            }
            other => {
                return Err(nested(
                    "/kind",
                    format!(
                        "unknown variant `{other}`, expected one of `cylinder`, `sphere`, `capsule`, `profile`"
                    ),
                ));
            }
        })
    }
}

impl Shape {
    /// Records every problem of the shape at `pointer`; true when it has none.
    pub fn check(&self, p: &mut Problems, pointer: &str) -> bool {
        let before = p.0.len();
        let size = |p: &mut Problems, field: &str, v: f64, zero_ok: bool| {
            let at = format!("{pointer}/{field}");
            let ok = if zero_ok {
                p.non_negative(&at, v)
            } else {
                p.positive(&at, v)
            };
            if ok && v > MAX_SIZE {
                p.push(at, format!("must be at most {MAX_SIZE} m, found {v}"));
            }
        };
        match self {
            Shape::Cylinder { radius, height } => {
                size(p, "radius", *radius, false);
                size(p, "height", *height, false);
            }
            Shape::Sphere { radius } => size(p, "radius", *radius, false),
            Shape::Capsule {
                radius,
                cylinder_height,
            } => {
                size(p, "radius", *radius, false);
                size(p, "cylinder_height", *cylinder_height, true);
            }
            Shape::Profile { points } => check_points(p, &format!("{pointer}/points"), points),
        }
        p.0.len() == before
    }

    /// The largest radius of the shape (m).
    pub fn max_radius(&self) -> f64 {
        match self {
            Shape::Cylinder { radius, .. }
            | Shape::Sphere { radius }
            | Shape::Capsule { radius, .. } => *radius,
            Shape::Profile { points } => points.iter().map(|p| p[1]).fold(0.0, f64::max),
        }
    }

    /// The wall as pieces (the shape must be valid: [`Shape::check`]).
    pub fn wall(&self) -> Wall {
        let dome = |zc: f64, radius: f64, g0: f64, g1: f64| Piece::Arc { zc, radius, g0, g1 };
        let pieces = match *self {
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

/// A profile's points: at least two, `z` from 0 strictly up, `r ≥ 0`, and `r > 0` except at the
/// two ends (a wall that pinches to the axis inside would cut the tank in two).
fn check_points(p: &mut Problems, pointer: &str, points: &[[f64; 2]]) {
    if points.len() < 2 || points.len() > MAX_PROFILE_POINTS {
        p.push(
            pointer,
            format!(
                "must have 2 to {MAX_PROFILE_POINTS} points [z, r], found {}",
                points.len()
            ),
        );
        return;
    }
    for (i, [z, r]) in points.iter().enumerate() {
        let at = format!("{pointer}/{i}");
        if !(z.is_finite() && r.is_finite()) {
            p.push(at, "must be finite");
            continue;
        }
        if i == 0 && *z != 0.0 {
            p.push(
                format!("{at}/0"),
                format!("the first point must be at z = 0, found {z}"),
            );
        }
        if i > 0 && *z <= points[i - 1][0] {
            p.push(
                format!("{at}/0"),
                format!(
                    "z must increase strictly, found {z} after {}",
                    points[i - 1][0]
                ),
            );
        }
        if i > 0 && *z > points[i - 1][0] {
            let (rise, run) = (z - points[i - 1][0], r - points[i - 1][1]);
            if rise < MIN_RISE * rise.hypot(run) {
                p.push(
                    format!("{at}/0"),
                    format!(
                        "the wall from the previous point rises {rise} m over {} m: it must rise at least {MIN_RISE} of its length (a flat bottom is the first point's radius)",
                        rise.hypot(run)
                    ),
                );
            }
        }
        if *r < 0.0 || *r > MAX_SIZE || *z > MAX_SIZE {
            p.push(
                at.clone(),
                format!("must have 0 ≤ r, z ≤ {MAX_SIZE} m, found [{z}, {r}]"),
            );
        } else if *r == 0.0 && i > 0 && i + 1 < points.len() {
            p.push(
                format!("{at}/1"),
                "r = 0 only at the first or last point: the wall may not pinch to the axis",
            );
        }
    }
}
