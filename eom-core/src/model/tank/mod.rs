//! Tanks: slosh parameters from geometry, fill and acceleration (docs/tanks.md).
//!
//! A tank is an axisymmetric container partly filled with an inviscid liquid held to its bottom by
//! the axial (proper) acceleration `a`. Its lateral sloshing is replaced by the equivalent
//! mechanical analog of linear potential flow: per lateral mode `n` a slosh mass `m_n` with
//! frequency `ω_n` at a height `z_n` (spring–mass), or on a pendulum of length `L_n = a/ω_n²` hinged
//! at `z_n + L_n`, plus a fixed mass `m_0` at `z_0` with its own pitch inertia `I_0`.
//!
//!
//! The documents (shapes, damping, a scenario's tank entries, the tank document) are
//! [`crate::document::tank`]; the tank document's answer is [`crate::analysis::tank`].
//!
//! - [`analog`]: the analog in physical units at a density and an acceleration.
//! - [`cylinder`]: the flat-bottomed cylinder in closed form, what the solver is held to.
//! - [`damping`]: smooth-wall damping correlations.
//! - [`flight`]: tanks in a scenario: draining, parameters that follow fill and acceleration.
//! - [`geometry`]: the wall as segments and arcs; volume, centre of mass, frozen inertia.
//! - `schur`: the Schur complement by a partial Cholesky (the solver's condensation).
//! - [`solver`]: the sloshing eigenproblem by spectral elements and the analog from the modes.
//! - [`spline`]: not-a-knot cubic splines, several series at once, on even or graded nodes.
//! - [`table`]: a tank's flight table against the fill height, and where its nodes go.
//! - [`spectral`]: Gauss–Legendre and Gauss–Lobatto–Legendre rules, the Lagrange basis.

pub mod analog;
pub mod cylinder;
pub mod damping;
pub mod flight;
pub mod geometry;
mod schur;
pub mod solver;
pub mod spectral;
pub mod spline;
pub mod table;

pub use analog::{Analog, AnalogMode};
