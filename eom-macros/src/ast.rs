//! The DSL's syntax tree and its parser.
//!
//! ```text
//! model      := attr* vis "mod" ident ";" terms variants vehicle mode
//! terms      := "terms" "{" (doc* ident ("=" ident)? string ("in" "[" ident,+ "]")? ",")* "}"
//! variants   := "variants" "{" (doc* ident "=" "all" ("-" "[" ident,* "]")? ";")* "}"
//! vehicle    := "vehicle" "{" decl* stmt* "}"
//! mode       := "mode" "{" decl* "coordinates" ident,+ ";" analogy+ stmt* "}"
//! decl       := ("known" | "unknown") (ident ":" shape ("=" "identity")?),+ ";"
//! shape      := "scalar" | "vec3" | "mat3"
//! analogy    := doc* "analogy" ident "{" ("let" ident "=" expr ";")* "}"
//! stmt       := "let" ident "=" expr ";"
//!             | "equation" ident ("=" | "+=") expr ";"
//! ```
//!
//! Expressions are Rust expressions (parsed by `syn`) restricted to the operators and functions
//! that `lower` understands; anything else is reported at its span.

use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Ident, LitStr, Token, Visibility, braced, bracketed};

mod kw {
    syn::custom_keyword!(terms);
    syn::custom_keyword!(variants);
    syn::custom_keyword!(vehicle);
    syn::custom_keyword!(mode);
    syn::custom_keyword!(known);
    syn::custom_keyword!(unknown);
    syn::custom_keyword!(coordinates);
    syn::custom_keyword!(analogy);
    syn::custom_keyword!(equation);
    syn::custom_keyword!(all);
}

/// A whole `eom!` invocation.
pub struct Model {
    pub attrs: Vec<Attribute>,
    pub vis: Visibility,
    pub name: Ident,
    pub terms: Vec<TermDecl>,
    pub variants: Vec<VariantDecl>,
    pub vehicle: Block,
    pub mode: ModeBlock,
}

/// One named, toggleable term.
///
/// `name "text" in [eq, …]` gates the term's pieces only in the listed equations (elsewhere they
/// are always on); `name = base "text" in [eq, …]` is a second switch for the pieces of `base` in
/// the listed equations. Together they let one wrapper in the physics be switched per equation.
pub struct TermDecl {
    pub doc: String,
    pub name: Ident,
    /// For a second switch: the term whose pieces it gates.
    pub base: Option<Ident>,
    pub equation: LitStr,
    /// The equations the term gates; `None`: every one it reaches.
    pub scope: Option<Vec<Ident>>,
}

/// A compile-time model variant: every term but the listed ones.
pub struct VariantDecl {
    pub doc: String,
    pub name: Ident,
    pub without: Vec<Ident>,
}

/// Shape of a declared symbol.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ShapeKw {
    Scalar,
    Vec3,
    Mat3,
}

/// `known` or `unknown` symbol declaration.
pub struct SymbolDecl {
    pub name: Ident,
    pub shape: ShapeKw,
    /// `= identity` on a known `mat3`: the value it usually has, for which the generator emits
    /// a copy of the named variants' code with it folded in.
    pub usual: Option<Ident>,
}

/// A statement inside a block.
pub enum Stmt {
    Let {
        name: Ident,
        expr: Expr,
    },
    Equation {
        name: Ident,
        accumulate: bool,
        expr: Expr,
    },
}

/// The vehicle block (and the shared part of the mode block).
pub struct Block {
    pub known: Vec<SymbolDecl>,
    pub unknown: Vec<SymbolDecl>,
    pub stmts: Vec<Stmt>,
}

/// One analogy's kinematic definitions.
pub struct Analogy {
    pub doc: String,
    pub name: Ident,
    pub lets: Vec<(Ident, Expr)>,
}

/// The per-mode block.
pub struct ModeBlock {
    pub known: Vec<SymbolDecl>,
    pub coordinates: Vec<Ident>,
    pub analogies: Vec<Analogy>,
    pub stmts: Vec<Stmt>,
}

fn doc_of(attrs: &[Attribute]) -> syn::Result<String> {
    let mut lines = Vec::new();
    for attr in attrs {
        if !attr.path().is_ident("doc") {
            return Err(syn::Error::new_spanned(
                attr,
                "only doc comments are allowed here",
            ));
        }
        if let syn::Meta::NameValue(nv) = &attr.meta
            && let Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s),
                ..
            }) = &nv.value
        {
            lines.push(s.value().trim().to_string());
        }
    }
    Ok(lines.join(" ").trim().to_string())
}

impl Parse for Model {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input.parse::<Token![mod]>()?;
        let name: Ident = input.parse()?;
        input.parse::<Token![;]>()?;

        input.parse::<kw::terms>()?;
        let content;
        braced!(content in input);
        let mut terms = Vec::new();
        while !content.is_empty() {
            let doc = doc_of(&content.call(Attribute::parse_outer)?)?;
            let name: Ident = content.parse()?;
            let base = if content.peek(Token![=]) {
                content.parse::<Token![=]>()?;
                Some(content.parse::<Ident>()?)
            } else {
                None
            };
            let equation: LitStr = content.parse()?;
            let scope = if content.peek(Token![in]) {
                content.parse::<Token![in]>()?;
                let list;
                bracketed!(list in content);
                Some(
                    Punctuated::<Ident, Token![,]>::parse_terminated(&list)?
                        .into_iter()
                        .collect(),
                )
            } else {
                None
            };
            terms.push(TermDecl {
                doc,
                name,
                base,
                equation,
                scope,
            });
            if content.is_empty() {
                break;
            }
            content.parse::<Token![,]>()?;
        }

        input.parse::<kw::variants>()?;
        let content;
        braced!(content in input);
        let mut variants = Vec::new();
        while !content.is_empty() {
            let doc = doc_of(&content.call(Attribute::parse_outer)?)?;
            let name: Ident = content.parse()?;
            content.parse::<Token![=]>()?;
            content.parse::<kw::all>()?;
            let mut without = Vec::new();
            if content.peek(Token![-]) {
                content.parse::<Token![-]>()?;
                let list;
                bracketed!(list in content);
                without = Punctuated::<Ident, Token![,]>::parse_terminated(&list)?
                    .into_iter()
                    .collect();
            }
            content.parse::<Token![;]>()?;
            variants.push(VariantDecl { doc, name, without });
        }

        input.parse::<kw::vehicle>()?;
        let content;
        braced!(content in input);
        let (known, unknown) = parse_decls(&content)?;
        let stmts = parse_stmts(&content)?;
        let vehicle = Block {
            known,
            unknown,
            stmts,
        };

        input.parse::<kw::mode>()?;
        let content;
        braced!(content in input);
        let (known, unknown) = parse_decls(&content)?;
        if let Some(first) = unknown.first() {
            return Err(syn::Error::new_spanned(
                &first.name,
                "a mode declares no unknowns: its unknowns are the accelerations of its `coordinates`",
            ));
        }
        content.parse::<kw::coordinates>()?;
        let coordinates = Punctuated::<Ident, Token![,]>::parse_separated_nonempty(&content)?
            .into_iter()
            .collect();
        content.parse::<Token![;]>()?;
        let mut analogies = Vec::new();
        loop {
            let fork = content.fork();
            let attrs = fork.call(Attribute::parse_outer)?;
            if !fork.peek(kw::analogy) {
                break;
            }
            let _ = content.call(Attribute::parse_outer)?;
            let doc = doc_of(&attrs)?;
            content.parse::<kw::analogy>()?;
            let name: Ident = content.parse()?;
            let body;
            braced!(body in content);
            let mut lets = Vec::new();
            while !body.is_empty() {
                body.parse::<Token![let]>()?;
                let name: Ident = body.parse()?;
                body.parse::<Token![=]>()?;
                let expr: Expr = body.parse()?;
                body.parse::<Token![;]>()?;
                lets.push((name, expr));
            }
            analogies.push(Analogy { doc, name, lets });
        }
        if analogies.is_empty() {
            return Err(content.error("a mode needs at least one `analogy { ... }`"));
        }
        let stmts = parse_stmts(&content)?;
        let mode = ModeBlock {
            known,
            coordinates,
            analogies,
            stmts,
        };

        Ok(Model {
            attrs,
            vis,
            name,
            terms,
            variants,
            vehicle,
            mode,
        })
    }
}

fn parse_decls(input: ParseStream) -> syn::Result<(Vec<SymbolDecl>, Vec<SymbolDecl>)> {
    let mut known = Vec::new();
    let mut unknown = Vec::new();
    loop {
        let target = if input.peek(kw::known) {
            input.parse::<kw::known>()?;
            &mut known
        } else if input.peek(kw::unknown) {
            input.parse::<kw::unknown>()?;
            &mut unknown
        } else {
            break;
        };
        loop {
            let name: Ident = input.parse()?;
            input.parse::<Token![:]>()?;
            let shape_ident: Ident = input.parse()?;
            let shape = match shape_ident.to_string().as_str() {
                "scalar" => ShapeKw::Scalar,
                "vec3" => ShapeKw::Vec3,
                "mat3" => ShapeKw::Mat3,
                _ => {
                    return Err(syn::Error::new_spanned(
                        shape_ident,
                        "unknown shape: expected `scalar`, `vec3` or `mat3`",
                    ));
                }
            };
            let usual = if input.peek(Token![=]) {
                input.parse::<Token![=]>()?;
                let value: Ident = input.parse()?;
                if value != "identity" || shape != ShapeKw::Mat3 {
                    return Err(syn::Error::new_spanned(
                        value,
                        "a usual value is `identity`, for a `mat3`",
                    ));
                }
                Some(value)
            } else {
                None
            };
            target.push(SymbolDecl { name, shape, usual });
            if input.peek(Token![;]) {
                input.parse::<Token![;]>()?;
                break;
            }
            input.parse::<Token![,]>()?;
        }
    }
    Ok((known, unknown))
}

fn parse_stmts(input: ParseStream) -> syn::Result<Vec<Stmt>> {
    let mut stmts = Vec::new();
    while !input.is_empty() {
        if input.peek(Token![let]) {
            input.parse::<Token![let]>()?;
            let name: Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            let expr: Expr = input.parse()?;
            input.parse::<Token![;]>()?;
            stmts.push(Stmt::Let { name, expr });
        } else if input.peek(kw::equation) {
            input.parse::<kw::equation>()?;
            let name: Ident = input.parse()?;
            let accumulate = if input.peek(Token![+=]) {
                input.parse::<Token![+=]>()?;
                true
            } else {
                input.parse::<Token![=]>()?;
                false
            };
            let expr: Expr = input.parse()?;
            input.parse::<Token![;]>()?;
            stmts.push(Stmt::Equation {
                name,
                accumulate,
                expr,
            });
        } else {
            return Err(input.error("expected `let NAME = EXPR;` or `equation NAME = EXPR;`"));
        }
    }
    Ok(stmts)
}
