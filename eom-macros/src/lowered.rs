//! What lowering a model produces, which the expansion builds and the emitter reads: the
//! vehicle's outputs, each analogy's, and the named variants' closed-form lowerings.

use crate::ast::Model;
use crate::lower::Output;
use proc_macro2::TokenStream;
use std::collections::{BTreeMap, BTreeSet};
use syn::Ident;

/// The expansion of the mode block for one analogy.
pub(crate) struct AnalogyExpansion {
    pub(crate) name: Ident,
    pub(crate) doc: String,
    pub(crate) outputs: Vec<Output>,
    pub(crate) position: Vec<crate::graph::Id>,
    pub(crate) velocity: Vec<crate::graph::Id>,
    pub(crate) jacobian: Vec<crate::graph::Id>,
    /// The mode eliminated into the vehicle rows (named variants only; see `eliminate`).
    pub(crate) elimination: Vec<Output>,
    /// Whether `elimination` includes the share's factors (see `eliminate::Elimination`).
    pub(crate) factored: bool,
}

/// What lowering one model produced: the vehicle's outputs, each analogy's, and which equations
/// every term entered.
pub(crate) struct Lowered {
    pub(crate) vehicle_outputs: Vec<Output>,
    pub(crate) analogies: Vec<AnalogyExpansion>,
    pub(crate) enters: BTreeMap<usize, BTreeSet<String>>,
    /// Per term (by bit), the analogies whose mode contributions carry it.
    pub(crate) analogies_of: BTreeMap<usize, BTreeSet<String>>,
}

/// A named variant's closed-form code: its name, mask, lowering, and the lowering with the mode's
/// usual inputs at their usual values together with the check that they are (`None` when the
/// model declares no usual value).
pub(crate) type Specialised = (Ident, u64, Lowered, Option<(TokenStream, Lowered)>);

/// The bits of a model's `count` terms together (the full model's mask).
pub(crate) fn all_bits(count: usize) -> u64 {
    if count == 64 {
        u64::MAX
    } else {
        (1u64 << count) - 1
    }
}

/// The term mask of every declared variant.
pub(crate) fn variant_bits(model: &Model, term_names: &[String]) -> Vec<u64> {
    let all = all_bits(term_names.len());
    model
        .variants
        .iter()
        .map(|v| {
            let mut bits = all;
            for t in &v.without {
                if let Some(i) = term_names.iter().position(|n| t == n) {
                    bits &= !(1u64 << i);
                }
            }
            bits
        })
        .collect()
}
