//! What is wrong with a document: every problem at once, each named by the JSON pointer of its
//! field (`/slosh/1/length`) with its reason. Checks push into a [`Problems`] accumulator and go
//! on; only a document with none becomes a model.

use serde::{Deserialize, Serialize};
use std::fmt;

/// One problem with a document: where (a JSON pointer) and why.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FieldError {
    /// JSON pointer to the offending field, e.g. `/slosh/1/length` (`""` for the whole document).
    pub pointer: String,
    /// What is wrong with it.
    pub message: String,
}

/// Every problem found in a document.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct InvalidDocument {
    /// The problems, in document order.
    pub errors: Vec<FieldError>,
}

impl fmt::Display for InvalidDocument {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            let at = if e.pointer.is_empty() {
                "(document)"
            } else {
                e.pointer.as_str()
            };
            write!(f, "{at}: {}", e.message)?;
        }
        Ok(())
    }
}

impl InvalidDocument {
    /// A document with one problem.
    pub fn single(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        InvalidDocument {
            errors: vec![FieldError {
                pointer: pointer.into(),
                message: message.into(),
            }],
        }
    }
}

/// Accumulates field errors during validation.
#[derive(Default)]
pub struct Problems(pub Vec<FieldError>);

impl Problems {
    /// Records a problem at `pointer`.
    pub fn push(&mut self, pointer: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldError {
            pointer: pointer.into(),
            message: message.into(),
        });
    }

    /// Every component finite.
    pub fn finite(&mut self, pointer: &str, values: &[f64]) -> bool {
        if values.iter().all(|v| v.is_finite()) {
            true
        } else {
            self.push(pointer, "must be finite");
            false
        }
    }

    /// Finite and > 0.
    pub fn positive(&mut self, pointer: &str, v: f64) -> bool {
        if v.is_finite() && v > 0.0 {
            true
        } else {
            let v = Number(v);
            self.push(pointer, format!("must be a finite number > 0, found {v}"));
            false
        }
    }

    /// Finite and ≥ 0.
    pub fn non_negative(&mut self, pointer: &str, v: f64) -> bool {
        if v.is_finite() && v >= 0.0 {
            true
        } else {
            let v = Number(v);
            self.push(pointer, format!("must be a finite number ≥ 0, found {v}"));
            false
        }
    }

    /// Every component finite and at most `most` in magnitude (`unit`): beyond, a range error —
    /// no lander has such a value, and a run of it would overflow (see [`bounds`]).
    pub fn bounded(&mut self, pointer: &str, values: &[f64], most: f64, unit: &str) -> bool {
        if !self.finite(pointer, values) {
            return false;
        }
        match values.iter().find(|v| v.abs() > most) {
            None => true,
            Some(&v) => {
                let (v, most) = (Number(v), Number(most));
                self.push(
                    pointer,
                    format!("is out of range: at most {most} {unit} in magnitude, found {v}"),
                );
                false
            }
        }
    }

    /// Finite and in `(0, most]`, or `[least, most]` when `least` > 0 (`unit`): beyond, a range
    /// error (see [`bounds`]).
    pub fn positive_within(
        &mut self,
        pointer: &str,
        v: f64,
        least: f64,
        most: f64,
        unit: &str,
    ) -> bool {
        if !self.positive(pointer, v) {
            return false;
        }
        if v < least || v > most {
            let (v, least, most) = (Number(v), Number(least), Number(most));
            self.push(
                pointer,
                format!("is out of range: from {least} to {most} {unit}, found {v}"),
            );
            return false;
        }
        true
    }

    /// Ok when no problem was recorded.
    pub fn into_result(self) -> Result<(), InvalidDocument> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(InvalidDocument { errors: self.0 })
        }
    }
}

/// A number as an error message shows it: plainly in the range people write (`0.5`, `1500`),
/// in exponent form beyond it (`5e-324`, `1.7976931348623157e308`) — Rust's `{}` would spell
/// those out in hundreds of digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// The magnitudes no lander has. A document beyond them is refused at its field with a range
/// error, instead of a run whose numbers overflow (`density: 1e308` gave a tank of infinite
/// stiffness; `initial.position: [1.7e308, 0, 0]` infinite angular momenta) or a misleading
/// "the mass matrix is singular" (a vehicle of 1e-300 kg). Generous by orders of magnitude: a
/// test's "heavy vehicle" of 1e9 kg and 1e12 kg·m² is inside.
pub mod bounds {
    /// Masses: the vehicle, a slosh mass, a tank's liquid (kg).
    pub const MASS: (f64, f64) = (1e-6, 1e10);
    /// Positions in the body frame, pendulum lengths, slosh displacements (m).
    pub const LENGTH: f64 = 1e4;
    /// The vehicle's initial position (m).
    pub const POSITION: f64 = 1e12;
    /// Velocities (m/s).
    pub const SPEED: f64 = 1e6;
    /// Angular rates (rad/s).
    pub const RATE: f64 = 1e3;
    /// Inertia entries (kg·m²).
    pub const INERTIA: f64 = 1e15;
    /// Spring stiffness (N/m).
    pub const STIFFNESS: f64 = 1e13;
    /// Slosh natural frequencies (rad/s).
    pub const FREQUENCY: f64 = 1e5;
    /// Liquid densities (kg/m³).
    pub const DENSITY: f64 = 1e5;
}
