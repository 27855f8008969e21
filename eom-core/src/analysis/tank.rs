//! The tank document (`slosh tank FILE`, `POST /v1/tank`) and its answer: the analog at each of a
//! list of fills.

use crate::document::problems::{FieldError, InvalidDocument, Number, Problems};
use crate::document::tank::{MAX_FILLS, MAX_MODES, Shape, TankDocument};
use crate::model::tank::analog::Analog;
use crate::model::tank::damping;
use crate::model::tank::geometry::Wall;
use crate::model::tank::solver::{Solver, discretisation_for};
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
    /// A number of the answer is not finite.
    #[error(transparent)]
    NonFinite(#[from] crate::document::finite::NonFinite),
    /// The solver failed on a valid document, at a fill (m).
    #[error("at fill height {height} m: {error}")]
    Solve {
        /// The fill height.
        height: f64,
        /// What failed.
        error: crate::model::tank::solver::EigenError,
    },
}

/// Parses, checks and runs a tank document.
pub fn tank_json(json: &str, cancel: Option<&AtomicBool>) -> Result<TankAnswer, TankError> {
    TankDocument::from_json(json)?.run(cancel)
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

impl crate::document::parse::Checked for TankDocument {
    fn problems(&self) -> Vec<FieldError> {
        self.heights().err().map(|e| e.errors).unwrap_or_default()
    }
}

impl TankDocument {
    /// Parses and checks a tank document (every problem named by its JSON pointer).
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        let doc: Self = crate::document::parse::parse_document(json)?;
        doc.heights()?;
        Ok(doc)
    }

    /// Every problem of the document, or the fill heights it asks for.
    pub fn heights(&self) -> Result<Vec<f64>, InvalidDocument> {
        let mut p = Problems::default();
        let shape_ok = self.shape.check(&mut p, "/shape");
        let density_ok = p.positive_within(
            "/density",
            self.density,
            0.0,
            crate::document::problems::bounds::DENSITY,
            "kg/m³",
        );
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
        let wall = Wall::of(&self.shape);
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
                    let zeta = damping::ratio(d, &self.shape, h, self.acceleration);
                    // Each fill's rings: `depth` below its surface, or `height` above the datum.
                    let baffles = d.baffles.as_ref().map(|rings| {
                        let rings = rings.iter().map(|r| {
                            (
                                r.depth.unwrap_or_else(|| h - r.height.unwrap_or(h)),
                                r.width,
                            )
                        });
                        damping::miles(rings, modes.surface_radius, d.coogan_factor.unwrap_or(1.0))
                    });
                    for m in &mut a.modes {
                        m.damping_ratio = Some(zeta);
                        m.baffle_damping = baffles;
                    }
                }
                Ok(a)
            })
            .collect();
        let fills: Vec<Analog> = fills?;
        let notes = fills.iter().flat_map(Analog::notes).collect();
        Ok(crate::document::finite::checked(TankAnswer {
            tank_volume,
            fills,
            notes,
        })?)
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
    let wall = Wall::of(shape);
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
