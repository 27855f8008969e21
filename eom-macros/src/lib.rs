//! # eom-macros: slosh equations of motion, written once, generated fast
//!
//! `eom!` takes a model written in a small vector-algebra DSL — the equations of motion of a rigid
//! vehicle and of one slosh mode, as residuals `R(u̇) = 0`, with every physically distinct term
//! wrapped in a named *term* — and, at compile time:
//!
//! 1. parses it (`syn`) and checks it: unknown symbols, shape mismatches (the cross product of a
//!    scalar), duplicate term names, unknown terms in a variant, equations that are not linear in
//!    the unknown accelerations — every error at its own span, all reported at once;
//! 2. lowers every vector and matrix to scalar nodes of one hash-consed DAG (see `graph`), which
//!    folds constants and the MSD's zeros and ones, shares common subexpressions and cancels `a×a`;
//! 3. expands products of sums *by term*: each value is a set of pieces tagged with the terms they
//!    came from, so switching a term off removes it from every equation it reaches;
//! 4. differentiates: `dt(x)` is the time derivative along the mode's coordinates
//!    (`Σ ∂x/∂qₖ q̇ₖ + ∂x/∂q̇ₖ q̈ₖ`), `jacobian(x)` is `∂x/∂q`;
//! 5. sorts every equation into mass-matrix blocks (`∂R/∂u̇`) and forcing (`−R(0)`);
//! 6. emits Rust generic over `T: nalgebra::RealField + Copy` (so `f64` and dual numbers both run
//!    it), with no heap allocation, each term group behind `if bits & MASK == MASK`;
//! 7. for every named variant, also eliminates one mode into the vehicle rows symbolically
//!    (`eliminate`: `M_qq⁻¹` in closed form, the mode's share of the condensed matrix as one
//!    rank-one outer product where a numeric check at probe points shows that exact), and emits
//!    the vehicle's forcing alone (`vehicle_forcing`) for a caller that assembles the vehicle's
//!    mass block once (`VEHICLE_MASS_READS` lists what that block reads).
//!
//! ## Grammar
//!
//! ```text
//! model      := doc* vis "mod" NAME ";" terms variants vehicle mode
//! terms      := "terms" "{" (doc* TERM ("=" TERM)? "equation text" ("in" "[" EQ,+ "]")?,)* "}"
//! variants   := "variants" "{" (doc* NAME "=" "all" ("-" "[" TERM,* "]")? ";")* "}"
//! vehicle    := "vehicle" "{" decl* stmt* "}"
//! mode       := "mode" "{" decl* "coordinates" NAME,+ ";" analogy+ stmt* "}"
//! decl       := ("known" | "unknown") (NAME ":" ("scalar" | "vec3" | "mat3") ("=" "identity")?),+ ";"
//! analogy    := doc* "analogy" NAME "{" ("let" NAME "=" expr ";")* "}"
//! stmt       := "let" NAME "=" expr ";" | "equation" NAME ("=" | "+=") expr ";"
//! expr       := number | NAME | expr ("+" | "-" | "*" | "/") expr | "-" expr | "(" expr ")"
//!             | expr ".cross(" expr ")" | expr ".dot(" expr ")" | expr ".transpose()"
//!             | ("vec3" | "skew" | "sqrt" | "sin" | "cos" | "dt" | "jacobian" | TERM) "(" expr,* ")"
//! ```
//!
//! **Where a term acts.** `name "text" in [eq, …]` makes the term's wrapper gate its pieces only in
//! the listed equations (elsewhere they are always on); `name2 = name "text" in [eq, …]` is a
//! second switch for the same pieces in other equations. One wrapper in the physics can so be
//! switched per equation — the rotating-frame terms of a slosh mass in its own equations, and
//! separately their reaction in the vehicle's — without writing the physics twice. Overlapping
//! switches, unknown equations and a second switch used as a wrapper are errors at their spans.
//!
//! **Usual values.** `known chart: mat3 = identity` declares the value an input usually has: every
//! named variant then also gets a copy of its mode code with the input folded to that value (its
//! zeros and ones simplify away), run whenever the input equals it exactly. The pendulum's chart is
//! the identity until the rod swings past 44°, so most of its calls run the simpler copy.
//!
//! `*` is scalar multiplication when either side is a scalar, matrix multiplication otherwise.
//! A vehicle equation `=` declares residual rows (one per vehicle unknown scalar, in order); in the
//! mode block, `equation NAME += …` adds the mode's share to vehicle equation `NAME`, and the one
//! `equation NAME = …` is the mode's own (one row per coordinate). Every analogy defines the same
//! names, `position` (ρ(q) in B) among them; the shared mode statements see them.
//!
//! ## Example
//!
//! A point mass on a lateral spring inside a free body, with one toggleable term:
//!
//! ```
//! eom_macros::eom! {
//!     /// A toy model.
//!     pub mod toy;
//!     terms {
//!         /// Coriolis acceleration of the mass.
//!         coriolis "2 ω × ρ̇",
//!     }
//!     variants {
//!         /// Everything on.
//!         full = all;
//!         /// No Coriolis.
//!         no_coriolis = all - [coriolis];
//!     }
//!     vehicle {
//!         known omega: vec3, m0: scalar, j0: mat3;
//!         unknown a_o: vec3, omega_dot: vec3;
//!         equation translation = m0 * a_o;
//!         equation rotation = j0 * omega_dot + omega.cross(j0 * omega);
//!     }
//!     mode {
//!         known m: scalar, k: scalar, r: vec3;
//!         coordinates y, z;
//!         analogy msd { let position = r + vec3(0, y, z); }
//!         let rho_dot = dt(position);
//!         let a = a_o + omega_dot.cross(position) + coriolis(2 * omega.cross(rho_dot)) + dt(rho_dot);
//!         equation translation += m * a;
//!         equation rotation += m * position.cross(a);
//!         equation generalized = jacobian(position).transpose() * (m * a + k * (position - r));
//!     }
//! }
//!
//! use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
//! let v = toy::VehicleInputs { omega: Vector3::new(0.0, 0.0, 1.0), m0: 10.0, j0: Matrix3::identity() };
//! let md = toy::ModeInputs { m: 2.0, k: 8.0, r: Vector3::new(1.0, 0.0, 0.0), y: 0.1, z: 0.0, y_dot: 0.5, z_dot: 0.0 };
//! let (mut m_vv, mut f_v) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
//! let full = toy::mode_msd(toy::Full::default(), &v, &md, &mut m_vv, &mut f_v);
//! // The mode's own mass block is m·JᵀJ = m·I for the lateral MSD.
//! assert_eq!(full.m_qq, SMatrix::<f64, 2, 2>::identity() * 2.0);
//! // Coriolis 2ω×ρ̇ = 2·(0,0,1)×(0,0.5,0) = (−1,0,0) has no lateral part, so f_q = −k·(y, z) here…
//! assert!((full.f_q[0] + 0.8).abs() < 1e-15);
//! // …and the compile-time variant gives bit-identical numbers to the run-time set.
//! let (mut m2, mut f2) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
//! let runtime = toy::mode_msd(toy::TermSet::ALL.without(toy::Term::Coriolis), &v, &md, &mut m2, &mut f2);
//! let (mut m3, mut f3) = (SMatrix::<f64, 6, 6>::zeros(), SVector::<f64, 6>::zeros());
//! let stat = toy::mode_msd(toy::NoCoriolis::default(), &v, &md, &mut m3, &mut f3);
//! assert_eq!(runtime, stat);
//! assert_eq!(f2, f3);
//! assert_ne!(f2, f_v, "Coriolis reaches the vehicle rows");
//! assert_eq!(toy::TERMS[0].enters, &["generalized", "rotation", "translation"]);
//! ```
//!
//! The generated code names nalgebra through `::eom_core::__private`, so a crate using `eom!`
//! depends on `eom-core` (which re-exports what the expansion needs).

mod ast;
mod codegen;
mod ctxt;
mod eliminate;
mod emit;
mod expand;
mod graph;
mod lower;
mod lowered;

use proc_macro::TokenStream;

/// Generates a term-toggleable equations-of-motion module from the DSL described in the crate
/// documentation.
#[proc_macro]
pub fn eom(input: TokenStream) -> TokenStream {
    ctxt::into_tokens(expand::expand(input.into())).into()
}

#[cfg(test)]
mod snapshot;
mod valid;
