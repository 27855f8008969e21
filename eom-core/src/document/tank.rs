//! The tank documents of docs/tanks.md: a tank's shape and damping, a scenario's `tanks` entry,
//! and the tank document (`slosh tank`, `POST /v1/tank`) that asks for the analog at a list of
//! fills. Plain data with the checks that need no geometry; the wall a shape makes is
//! [`crate::model::tank::geometry::Wall::of`], the analog [`crate::model::tank`].

use crate::document::problems::Problems;
use serde::{Deserialize, Serialize};

/// Most points a `profile` may have (each becomes at least one slab of the solver).
pub(crate) const MAX_PROFILE_POINTS: usize = 200;

/// Least rise of a profile segment over its length (a 0.06° slope): flatter walls make the
/// solver's slabs degenerate, and a flat bottom is the first point's radius anyway.
pub(crate) const MIN_RISE: f64 = 1e-3;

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
        use crate::document::read::{ReadError, nested, read_nested};
        use serde::de::Error;
        let mut map = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let kind = match map.remove("kind") {
            Some(serde_json::Value::String(kind)) => kind,
            Some(other) => {
                return Err(nested(
                    "/kind",
                    ReadError::Custom(format!(
                        "must be \"cylinder\", \"sphere\", \"capsule\" or \"profile\", found {other}"
                    )),
                ));
            }
            None => return Err(D::Error::missing_field("kind")),
        };
        let fields = serde_json::Value::Object(map);
        Ok(match kind.as_str() {
            "cylinder" => {
                let e: entry::Cylinder = read_nested(&fields)?;
                Shape::Cylinder {
                    radius: e.radius,
                    height: e.height,
                }
            }
            "sphere" => {
                let e: entry::Sphere = read_nested(&fields)?;
                Shape::Sphere { radius: e.radius }
            }
            "capsule" => {
                let e: entry::Capsule = read_nested(&fields)?;
                Shape::Capsule {
                    radius: e.radius,
                    cylinder_height: e.cylinder_height,
                }
            }
            "profile" => {
                let e: entry::Profile = read_nested(&fields)?;
                Shape::Profile { points: e.points }
            }
            other => {
                return Err(nested(
                    "/kind",
                    ReadError::UnknownVariant {
                        variant: other.to_string(),
                        expected: vec![
                            "cylinder".into(),
                            "sphere".into(),
                            "capsule".into(),
                            "profile".into(),
                        ],
                    },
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

/// A smooth-wall correlation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Correlation {
    /// Mikishev & Dorozhkin (cylinder), Mikishev (sphere).
    Mikishev,
    /// Stephens, Leonard & Perry (cylinder).
    Stephens,
}

/// How a tank's slosh is damped: an explicit ratio, or a correlation with the viscosity (the
/// smooth wall's `ζ₀`), and optionally its growth with the amplitude — a law `ζ₀ + α A`
/// (`slope` and `law`, as a slosh entry's) or ring baffles (Miles' `ζ ∝ (η/R)^{1/2}`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Damping {
    /// Damping ratio ζ of every mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub ratio: Option<f64>,
    /// A smooth-wall correlation (cylinder or sphere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation: Option<Correlation>,
    /// Kinematic viscosity ν (m²/s), with `correlation`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub viscosity: Option<f64>,
    /// `α` (1/m) of the law `ζ = ζ₀ + α A`, with `law`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub slope: Option<f64>,
    /// What the law's amplitude `A` is, with `slope`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<crate::document::damping::LawKind>,
    /// Ring baffles (at most [`MAX_BAFFLES`]): Miles' damping, summed over the rings, on top of
    /// the smooth wall's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baffles: Option<Vec<Baffle>>,
    /// Coogan's factor `x` on the exponent, `e^{−4.6 x d/R}` (1 to 3; Coogan & Green suggest
    /// 1.55): Miles' law is not conservative for deep rings. Default 1, Miles'.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1.0, maximum = 3.0))]
    pub coogan_factor: Option<f64>,
}

/// Most ring baffles in a tank.
pub const MAX_BAFFLES: usize = 16;

/// A ring baffle: a flat annulus of radial `width` on the wall, placed by its `depth` below the
/// free surface or its `height` above the datum (one of the two).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Baffle {
    /// Depth below the free surface (m, ≥ 0): in a scenario, below the surface at t = 0 (the
    /// ring stays in the tank as it drains; above the surface it adds nothing); in a tank
    /// document, below each fill's surface.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub depth: Option<f64>,
    /// Height of the ring above the tank's datum (m, ≥ 0): fixed in the tank.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub height: Option<f64>,
    /// Radial width `w` (m), at most the tank's radius.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub width: f64,
}

impl Damping {
    /// Records every problem at `pointer` for a tank of `shape`; true when there is none.
    pub fn check(&self, p: &mut Problems, pointer: &str, shape: &Shape) -> bool {
        let before = p.0.len();
        match (self.ratio, self.correlation, self.viscosity) {
            (Some(r), None, None) => {
                if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
                    p.push(
                        format!("{pointer}/ratio"),
                        format!("must be in [0, 1], found {r}"),
                    );
                }
            }
            (None, Some(c), Some(nu)) => {
                p.positive(&format!("{pointer}/viscosity"), nu);
                let fits = matches!(
                    (c, shape),
                    (_, Shape::Cylinder { .. }) | (Correlation::Mikishev, Shape::Sphere { .. })
                );
                if !fits {
                    p.push(
                        format!("{pointer}/correlation"),
                        format!(
                            "{c:?} has no smooth-wall law for a {} tank: give damping.ratio",
                            shape_name(shape)
                        ),
                    );
                }
            }
            (None, Some(_), None) => p.push(
                format!("{pointer}/viscosity"),
                "is required with correlation (kinematic viscosity, m²/s)",
            ),
            (None, None, Some(_)) => p.push(
                format!("{pointer}/correlation"),
                "is required with viscosity (\"mikishev\" or \"stephens\")",
            ),
            (None, None, None) if self.baffles.is_some() => {}
            (None, None, None) => p.push(pointer, "give ratio, or correlation and viscosity"),
            (Some(_), _, _) => p.push(
                format!("{pointer}/ratio"),
                "give either ratio or correlation and viscosity, not both",
            ),
        }
        self.check_growth(p, pointer, shape);
        p.0.len() == before
    }

    /// The growth's problems: a law needs both `slope` and `law`; baffles and a law are not
    /// given together; every ring is placed once and no wider than the tank.
    fn check_growth(&self, p: &mut Problems, pointer: &str, shape: &Shape) {
        match (self.slope, self.law) {
            (Some(a), Some(_)) => {
                p.non_negative(&format!("{pointer}/slope"), a);
            }
            (Some(_), None) => p.push(
                format!("{pointer}/law"),
                "is required with slope (\"amplitude\" or \"instantaneous\")",
            ),
            (None, Some(_)) => p.push(format!("{pointer}/slope"), "is required with law (1/m)"),
            (None, None) => {}
        }
        if let Some(x) = self.coogan_factor {
            if self.baffles.is_none() {
                p.push(
                    format!("{pointer}/coogan_factor"),
                    "applies to baffles only",
                );
            } else if !(x.is_finite() && (1.0..=3.0).contains(&x)) {
                p.push(
                    format!("{pointer}/coogan_factor"),
                    format!("must be in [1, 3], found {x}"),
                );
            }
        }
        let Some(rings) = &self.baffles else {
            return;
        };
        let at = format!("{pointer}/baffles");
        if self.slope.is_some() || self.law.is_some() {
            p.push(&at, "give a law (slope and law) or baffles, not both");
        }
        if rings.is_empty() || rings.len() > MAX_BAFFLES {
            p.push(
                &at,
                format!("must hold 1 to {MAX_BAFFLES} rings, found {}", rings.len()),
            );
        }
        let radius = shape.max_radius();
        for (i, ring) in rings.iter().enumerate().take(MAX_BAFFLES) {
            let at = format!("{at}/{i}");
            match (ring.depth, ring.height) {
                (Some(d), None) => {
                    p.non_negative(&format!("{at}/depth"), d);
                }
                (None, Some(z)) => {
                    p.non_negative(&format!("{at}/height"), z);
                }
                (Some(_), Some(_)) => p.push(
                    format!("{at}/height"),
                    "give depth (below the free surface) or height (above the datum), not both",
                ),
                (None, None) => p.push(
                    format!("{at}/depth"),
                    "is required (m below the free surface; or give height above the datum)",
                ),
            }
            let w = ring.width;
            if !(w.is_finite() && w > 0.0 && w <= radius) {
                p.push(
                    format!("{at}/width"),
                    format!("must be in (0, {radius}] m (the tank's radius), found {w}"),
                );
            }
        }
    }
}

fn shape_name(shape: &Shape) -> &'static str {
    match shape {
        Shape::Cylinder { .. } => "cylinder",
        Shape::Sphere { .. } => "sphere",
        Shape::Capsule { .. } => "capsule",
        Shape::Profile { .. } => "profile",
    }
}

/// Most tanks in a scenario.
pub(crate) const MAX_TANKS: usize = 16;

/// Which analogy a tank's modes take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum TankAnalogy {
    /// Mass–spring–damper at `z_n` (stiffness `m_n ω_n²(a)`).
    #[default]
    Msd,
    /// Pendulum of length `1/λ_n` hinged at `z_n + 1/λ_n`.
    Pendulum,
}

/// A tank of a scenario (docs/tanks.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TankEntry {
    /// Free-form name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The tank's shape.
    pub shape: Shape,
    /// The tank's datum point (its lowest point) in B (m).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub position: [f64; 3],
    /// Direction of increasing `z`, in B (only the thrust axis `[1, 0, 0]` is built).
    #[serde(default = "x_axis")]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub axis: [f64; 3],
    /// Liquid density (kg/m³).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub density: f64,
    /// Liquid mass at t = 0 (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub liquid_mass: f64,
    /// Lateral modes (1–6).
    #[serde(default = "one", deserialize_with = "crate::document::parse::whole")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 6))]
    pub modes: usize,
    /// MSD or pendulum.
    #[serde(default)]
    pub analogy: TankAnalogy,
    /// Damping of the modes (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<Damping>,
    /// The tank's share of the engine's propellant flow (the shares of all tanks sum to 1).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub outflow: f64,
}

fn x_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

fn one() -> usize {
    1
}

/// Most fills one document may ask for.
pub const MAX_FILLS: usize = 2000;

/// Most modes per fill.
pub const MAX_MODES: usize = 6;

/// The fills to tabulate: exactly one of the three lists.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Fills {
    /// Liquid depths (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<Vec<f64>>,
    /// Liquid volume over tank volume (0–1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume_fraction: Option<Vec<f64>>,
    /// Liquid masses (kg, with the document's density).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub liquid_mass: Option<Vec<f64>>,
}

/// A tank and the fills at which to give its mechanical analog (docs/tanks.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TankDocument {
    /// The tank's shape.
    pub shape: Shape,
    /// Liquid density (kg/m³).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub density: f64,
    /// Axial (proper) acceleration that holds the liquid down (m/s²).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub acceleration: f64,
    /// Lateral modes per fill (1–6).
    #[serde(default = "one", deserialize_with = "crate::document::parse::whole")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 6))]
    pub modes: usize,
    /// The fills.
    pub fills: Fills,
    /// Damping of the modes (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<Damping>,
}
