//! Time profiles: a value held constant, or piecewise linear between knots and held outside them.

use serde::{Deserialize, Serialize};

/// A scalar or 3-vector input over time (thrust magnitude, torque).
///
/// JSON: a number (or `[x, y, z]`) held constant, or `{"t": [t0, t1, …], "value": [v0, v1, …]}`,
/// linear between strictly increasing knots and held at the end values outside them.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Profile<V> {
    /// A constant value.
    Constant(V),
    /// Piecewise-linear knots.
    Table(Table<V>),
}

/// What a profile expects, in a reading error's words (and what a reader going on past a
/// wrong profile recognises it by).
pub(crate) const PROFILE_EXPECTED: &str =
    "a number (or 3-vector) held constant, or {\"t\": [...], \"value\": [...]}";

/// An object is a table, read with its inner path kept (a table's misspelt member is named
/// there), anything else a constant ([`crate::document::read::object_or`]).
impl<'de, V: serde::de::DeserializeOwned> Deserialize<'de> for Profile<V> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(
            match crate::document::read::object_or(d, PROFILE_EXPECTED)? {
                Ok(table) => Profile::Table(table),
                Err(constant) => Profile::Constant(constant),
            },
        )
    }
}

/// The knots of a piecewise-linear profile.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table<V> {
    /// Knot times, strictly increasing (s).
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub t: Vec<f64>,
    /// Values at the knots, one per time.
    pub value: Vec<V>,
}

/// Values a profile can interpolate.
pub trait Lerp: Copy {
    /// `a + s (b − a)`.
    fn lerp(a: Self, b: Self, s: f64) -> Self;
}

impl Lerp for f64 {
    fn lerp(a: f64, b: f64, s: f64) -> f64 {
        a + s * (b - a)
    }
}

impl Lerp for [f64; 3] {
    fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
        [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i]))
    }
}

impl<V: Lerp> Profile<V> {
    /// The value at time `t`.
    ///
    /// ```
    /// use eom_core::document::profile::{Profile, Table};
    /// let p = Profile::Table(Table { t: vec![0.0, 2.0], value: vec![10.0, 20.0] });
    /// assert_eq!(p.at(1.0), 15.0);
    /// assert_eq!(p.at(-1.0), 10.0); // held before the first knot
    /// assert_eq!(p.at(5.0), 20.0);  // and after the last
    /// ```
    #[inline]
    pub fn at(&self, t: f64) -> V {
        match self {
            Profile::Constant(v) => *v,
            Profile::Table(table) => {
                let (ts, vs) = (&table.t, &table.value);
                if t <= ts[0] {
                    return vs[0];
                }
                let last = ts.len() - 1;
                if t >= ts[last] {
                    return vs[last];
                }
                // Index of the segment [ts[i], ts[i+1]] holding t.
                let i = ts.partition_point(|&k| k <= t) - 1;
                let s = (t - ts[i]) / (ts[i + 1] - ts[i]);
                V::lerp(vs[i], vs[i + 1], s)
            }
        }
    }

    /// The knot times (empty for a constant): integration breakpoints.
    pub fn knots(&self) -> &[f64] {
        match self {
            Profile::Constant(_) => &[],
            Profile::Table(table) => &table.t,
        }
    }
}

impl<V: Lerp> Profile<V> {
    /// The profile with `f` applied to each value (knots kept).
    pub fn map(&self, f: impl Fn(V) -> V) -> Self {
        match self {
            Profile::Constant(v) => Profile::Constant(f(*v)),
            Profile::Table(t) => Profile::Table(Table {
                t: t.t.clone(),
                value: t.value.iter().map(|v| f(*v)).collect(),
            }),
        }
    }
}

impl Profile<[f64; 3]> {
    /// The profile plus a constant vector.
    pub fn offset(&self, d: [f64; 3]) -> Self {
        self.map(|v| [v[0] + d[0], v[1] + d[1], v[2] + d[2]])
    }
}

impl Profile<f64> {
    /// The profile plus a constant.
    pub fn offset(&self, d: f64) -> Self {
        self.map(|v| v + d)
    }

    /// `∫₀ᵗ p(s) ds` for `t ≥ 0`, exact (the profile is piecewise linear and held outside its
    /// knots).
    ///
    /// ```
    /// use eom_core::document::profile::{Profile, Table};
    /// let p = Profile::Table(Table { t: vec![1.0, 3.0], value: vec![2.0, 4.0] });
    /// assert_eq!(p.integral(4.0), 2.0 + 6.0 + 4.0); // held 2 on [0, 1], ramp, held 4
    /// ```
    pub fn integral(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(v) => v * t,
            Profile::Table(table) => {
                let (ts, vs) = (&table.t, &table.value);
                // Held values extend the table to 0 and to t.
                let mut total = 0.0;
                let mut from = 0.0;
                let mut value = self.at(0.0);
                for (k, &knot) in ts.iter().enumerate() {
                    if knot <= from {
                        continue;
                    }
                    let to = knot.min(t);
                    let end = if to == knot { vs[k] } else { self.at(to) };
                    total += 0.5 * (value + end) * (to - from);
                    from = to;
                    value = end;
                    if to >= t {
                        return total;
                    }
                }
                total + value * (t - from).max(0.0)
            }
        }
    }
}

/// The OpenAPI schema of a 3-vector profile (`Profile<[f64; 3]>`), spelled out because the
/// schema derive cannot see through an array type argument.
#[cfg(feature = "openapi")]
#[derive(Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum VectorProfile {
    /// A constant vector.
    Constant([f64; 3]),
    /// Piecewise-linear knots.
    Table(VectorTable),
}

/// The knots of a 3-vector profile (OpenAPI schema).
#[cfg(feature = "openapi")]
#[derive(Serialize, utoipa::ToSchema)]
pub struct VectorTable {
    /// Knot times, strictly increasing (s).
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub t: Vec<f64>,
    /// Values at the knots, one per time.
    pub value: Vec<[f64; 3]>,
}

/// The OpenAPI shape of a quaternion profile (`Profile<[f64; 4]>`): a constant `[w, x, y, z]`,
/// or knots and values.
#[cfg(feature = "openapi")]
#[derive(Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum QuaternionProfile {
    /// Held constant.
    Constant([f64; 4]),
    /// Piecewise between knots (shortest arc for attitudes).
    Table(QuaternionTable),
}

/// Knots and quaternion values of a profile.
#[cfg(feature = "openapi")]
#[derive(Serialize, utoipa::ToSchema)]
pub struct QuaternionTable {
    /// Strictly increasing times (s).
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub t: Vec<f64>,
    /// One quaternion `[w, x, y, z]` per knot.
    pub value: Vec<[f64; 4]>,
}

impl Lerp for [f64; 4] {
    /// Shortest-arc interpolation of two attitude quaternions (slerp), `s` from 0 to 1.
    fn lerp(a: [f64; 4], b: [f64; 4], s: f64) -> [f64; 4] {
        let qa = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            a[0], a[1], a[2], a[3],
        ));
        let mut qb = nalgebra::Quaternion::new(b[0], b[1], b[2], b[3]);
        if qa.coords.dot(&qb.coords) < 0.0 {
            qb = -qb;
        }
        let qb = nalgebra::UnitQuaternion::from_quaternion(qb);
        let q = qa.try_slerp(&qb, s, 1e-12).unwrap_or(qa);
        [q.w, q.i, q.j, q.k]
    }
}
