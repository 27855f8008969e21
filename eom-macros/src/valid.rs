//! The checks of a model that need no lowering: unique term and variant names, at most 64 terms
//! (one bit each), variants that name known terms, and one or two coordinates a mode. Each
//! problem is reported at its span through the [`Ctxt`], all of them at once.

use crate::ast::Model;
use crate::ctxt::Ctxt;

/// The model's term names, in order, every naming problem of its terms and variants reported.
pub(crate) fn names(model: &Model, cx: &Ctxt) -> Vec<String> {
    // Terms: unique names, at most 64 (one bit each).
    let mut term_names: Vec<String> = Vec::new();
    for term in &model.terms {
        let name = term.name.to_string();
        if term_names.contains(&name) {
            cx.error_spanned(&term.name, format!("duplicate term name `{name}`"));
        }
        term_names.push(name);
    }
    if term_names.len() > 64 {
        cx.error_spanned(&model.name, "a model can have at most 64 terms");
    }
    // Variants: unique names, known terms.
    let mut variant_names = Vec::new();
    for variant in &model.variants {
        let name = variant.name.to_string();
        if variant_names.contains(&name) {
            cx.error_spanned(&variant.name, format!("duplicate variant name `{name}`"));
        }
        variant_names.push(name);
        for t in &variant.without {
            if !term_names.contains(&t.to_string()) {
                cx.error_spanned(
                    t,
                    format!(
                        "unknown term `{t}` in variant `{}`; the terms are: {}",
                        variant.name,
                        term_names.join(", ")
                    ),
                );
            }
        }
    }
    term_names
}

/// A mode's coordinates: one or two (its block is inverted in closed form).
pub(crate) fn coordinates(coordinates: &[syn::Ident], cx: &Ctxt) {
    if let Some(extra) = coordinates.get(2) {
        cx.error_spanned(
            extra,
            "a mode has one or two coordinates: its block is inverted in closed form when it is eliminated",
        );
    }
}
