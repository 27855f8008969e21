//! Error accumulator: every problem found in one macro invocation is reported at once,
//! each as a `compile_error!` at its own span (the pattern of `serde_derive`'s `Ctxt`).

use proc_macro2::TokenStream;
use quote::ToTokens;
use std::cell::RefCell;
use std::fmt::Display;

/// Collects `syn::Error`s while the model is checked and lowered.
#[derive(Default)]
pub struct Ctxt {
    errors: RefCell<Vec<syn::Error>>,
}

impl Ctxt {
    /// Records an error at the span of `tokens`.
    pub fn error_spanned<T: ToTokens, M: Display>(&self, tokens: T, message: M) {
        self.errors
            .borrow_mut()
            .push(syn::Error::new_spanned(tokens, message));
    }

    /// Number of errors reported so far.
    pub fn count(&self) -> usize {
        self.errors.borrow().len()
    }

    /// True when nothing has been reported so far.
    pub fn is_clean(&self) -> bool {
        self.errors.borrow().is_empty()
    }

    /// Consumes the accumulator: `Ok` when clean, else all errors combined into one.
    pub fn check(self) -> Result<(), syn::Error> {
        let mut errors = self.errors.into_inner().into_iter();
        let Some(mut combined) = errors.next() else {
            return Ok(());
        };
        for error in errors {
            combined.combine(error);
        }
        Err(combined)
    }
}

/// Turns a result into tokens: the expansion, or every error as `compile_error!`.
pub fn into_tokens(result: Result<TokenStream, syn::Error>) -> TokenStream {
    result.unwrap_or_else(|error| error.to_compile_error())
}
