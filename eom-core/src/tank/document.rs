//! The tank document (`slosh tank FILE`, `POST /v1/tank`) and its answer: the analog at each of a
//! list of fills.

use super::analog::Analog;
use super::damping::Damping;
use super::shape::Shape;
use super::solver::{Discretisation, Solver};
use crate::parse::Number;
use crate::scenario::{FieldError, InvalidDocument, Problems};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a tank document gave no answer.
#[derive(Debug, thiserror::Error)]
pub enum TankError {
    /// The document has problems (each named).
    #[error(transparent)]
    Invalid(#[from] InvalidDocument),
    /// The cancellation flag was raised.
    #[error("cancelled")]
    Cancelled,
    /// The solver failed on a valid document, at a fill (m).
    #[error("at fill height {height} m: {error}")]
    Solve {
        /// The fill height.
        height: f64,
        /// What failed.
        error: super::solver::SolveError,
    },
}

/// Parses, checks and runs a tank document.
pub fn tank_json(json: &str, cancel: Option<&AtomicBool>) -> Result<TankAnswer, TankError> {
    TankDocument::from_json(json)?.run(cancel)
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
    #[serde(default = "one", deserialize_with = "crate::parse::whole")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 6))]
    pub modes: usize,
    /// The fills.
    pub fills: Fills,
    /// Damping of the modes (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<Damping>,
}

fn one() -> usize {
    1
}

/// The answer: the analog at every fill, in the document's order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TankAnswer {
    /// Total volume of the tank (m³).
    pub tank_volume: f64,
    /// One entry per fill.
    pub fills: Vec<Analog>,
    /// What applies to the answer (modes with no slosh mass, whose heights are `null`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl crate::parse::Checked for TankDocument {
    fn problems(&self) -> Vec<FieldError> {
        self.heights().err().map(|e| e.errors).unwrap_or_default()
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

impl TankDocument {
    /// Parses and checks a tank document (every problem named by its JSON pointer).
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        let doc: Self = crate::parse::parse_document(json)?;
        doc.heights()?;
        Ok(doc)
    }

    /// Every problem of the document, or the fill heights it asks for.
    pub fn heights(&self) -> Result<Vec<f64>, InvalidDocument> {
        let mut p = Problems::default();
        let shape_ok = self.shape.check(&mut p, "/shape");
        let density_ok = p.positive("/density", self.density);
        if p.positive("/acceleration", self.acceleration) && self.acceleration > 1e4 {
            p.push("/acceleration", "must be at most 1e4 m/s²");
        }
        if !(1..=MAX_MODES).contains(&self.modes) {
            p.push(
                "/modes",
                format!("must be 1 to {MAX_MODES}, found {}", self.modes),
            );
        }
        if let (Some(d), true) = (&self.damping, shape_ok) {
            d.check(&mut p, "/damping", &self.shape);
        }
        let f = &self.fills;
        let lists = [
            ("height", &f.height),
            ("volume_fraction", &f.volume_fraction),
            ("liquid_mass", &f.liquid_mass),
        ];
        let given: Vec<_> = lists.iter().filter(|(_, l)| l.is_some()).collect();
        let mut heights = Vec::new();
        match given.as_slice() {
            [(name, Some(values))] => {
                let at = format!("/fills/{name}");
                if values.is_empty() || values.len() > MAX_FILLS {
                    p.push(
                        &at,
                        format!("must hold 1 to {MAX_FILLS} fills, found {}", values.len()),
                    );
                } else if shape_ok && (density_ok || *name != "liquid_mass") {
                    heights = fill_heights(&mut p, &at, name, values, &self.shape, self.density);
                }
            }
            [] => p.push(
                "/fills",
                "give one of height, volume_fraction or liquid_mass",
            ),
            _ => p.push(
                "/fills",
                "give only one of height, volume_fraction or liquid_mass",
            ),
        }
        p.into_result().map(|()| heights)
    }

    /// The analog at every fill, in parallel (rayon); `cancel`, when raised, stops the work
    /// between fills.
    pub fn run(&self, cancel: Option<&AtomicBool>) -> Result<TankAnswer, TankError> {
        let heights = self.heights()?;
        let wall = self.shape.wall();
        let tank_volume = wall.moments_below(wall.top()).volume;
        let top = heights.iter().copied().fold(0.0, f64::max);
        let solver = Solver::below(wall, discretisation_for(self.modes), top);
        let fills: Result<Vec<Analog>, TankError> = heights
            .par_iter()
            .map(|&h| {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return Err(TankError::Cancelled);
                }
                let modes = solver
                    .solve(h, self.modes)
                    .map_err(|error| TankError::Solve { height: h, error })?;
                let mut a = Analog::new(&modes, self.density, self.acceleration, tank_volume);
                if let Some(d) = &self.damping {
                    let zeta = d.ratio(&self.shape, h, self.acceleration);
                    for m in &mut a.modes {
                        m.damping_ratio = Some(zeta);
                    }
                }
                Ok(a)
            })
            .collect();
        let fills: Vec<Analog> = fills?;
        let notes = fills.iter().flat_map(Analog::notes).collect();
        Ok(TankAnswer {
            tank_volume,
            fills,
            notes,
        })
    }
}

/// The fill heights of a list of heights, volume fractions or liquid masses, each checked to lie
/// strictly inside the tank (a free surface must exist).
fn fill_heights(
    p: &mut Problems,
    at: &str,
    kind: &str,
    values: &[f64],
    shape: &Shape,
    density: f64,
) -> Vec<f64> {
    let wall = shape.wall();
    let top = wall.top();
    let volume = wall.moments_below(top).volume;
    let mut out = Vec::with_capacity(values.len());
    for (i, &v) in values.iter().enumerate() {
        let at = format!("{at}/{i}");
        let (h, range) = match kind {
            "height" => (
                v,
                format!("0 < height < {} m (the tank's height)", Number(top)),
            ),
            "volume_fraction" => (
                wall.height_of_volume(v * volume),
                "0 < volume_fraction < 1".to_string(),
            ),
            _ => (
                wall.height_of_volume(v / density),
                format!(
                    "0 < liquid_mass < {} kg (the tank full)",
                    Number(density * volume)
                ),
            ),
        };
        let inside = match kind {
            "height" => v > 0.0 && v < top,
            "volume_fraction" => v > 0.0 && v < 1.0,
            _ => v > 0.0 && v < density * volume,
        };
        if !v.is_finite() || !inside {
            p.push(at, format!("must be {range}, found {}", Number(v)));
        } else if wall.radius_at(h) <= 1e-9 * shape.max_radius() {
            p.push(at, "leaves no free surface (the tank is closed there)");
        } else {
            out.push(h);
        }
    }
    out
}
