//! Metadata the generator emits for every term and compile-time variant.

use serde::Serialize;

/// One toggleable term of a generated model.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct TermInfo {
    /// Name used in scenario documents (`"model": {"terms": {NAME: false}}`).
    pub name: &'static str,
    /// The term as an equation, in the paper's notation.
    pub equation: &'static str,
    /// The equations it enters (`translation`, `rotation`, `generalized`): the ones switching
    /// it off changes.
    pub enters: &'static [&'static str],
    /// The analogies whose modes carry the term (`msd`, `pendulum`); empty for a term of the
    /// vehicle's own (`gyroscopic`). Switching the term off leaves modes of any other analogy
    /// untouched: `offset_moment` is the MSD's, a pendulum carries the k3 effect in its rod.
    pub analogies: &'static [&'static str],
    /// For a second switch of a term: that term. `euler_reaction` is part of `euler`, switching
    /// it in the vehicle equations; both off remove the term from every equation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub part_of: Option<&'static str>,
    /// One-line description.
    pub description: &'static str,
}

/// One named compile-time model variant.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct VariantInfo {
    /// Name used in scenario documents (`"model": {"variant": NAME}`).
    pub name: &'static str,
    /// What the variant is.
    pub description: &'static str,
    /// The terms it switches off.
    pub disabled: &'static [&'static str],
    /// Its term set's bits.
    #[serde(skip)]
    pub bits: u64,
}
