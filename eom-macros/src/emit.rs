//! Emitting the model module: the model's own items (its terms, variants, inputs and the
//! functions of its equations), over the model-independent runtime in `eom_core::runtime`.
//!
//! The module reads, in order: the terms and the term set; the named variants; the sizes, the
//! input structs and the runtime's types at the model's sizes; the vehicle's functions; each
//! analogy's functions with their dispatch by analogy; and the named variants' closed-form
//! copies, which the general functions call whenever the run's term set is a variant's.

use crate::ast::{Model, ShapeKw};
use crate::codegen::{body, body_assigning, camel};
use crate::graph::Graph;
use crate::lower::{Output, Tables};
use crate::lowered::{AnalogyExpansion, Lowered, Specialised};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::{BTreeMap, BTreeSet};
use syn::Ident;

/// What one expansion emits from.
pub(crate) struct Emit<'a> {
    pub model: &'a Model,
    pub graph: &'a Graph,
    pub tables: &'a Tables,
    pub term_names: &'a [String],
    pub lowered: &'a Lowered,
    pub specialised: &'a [Specialised],
    /// The vehicle's unknowns.
    pub nv: usize,
    /// One mode's coordinates.
    pub nq: usize,
}

/// The named variants' closed-form functions, and the dispatch lines that call them: the
/// vehicle's, and per analogy (by name) the blocks', the elimination's and the factored one's.
#[derive(Default)]
struct Special {
    fns: Vec<TokenStream>,
    vehicle: Vec<TokenStream>,
    forcing: Vec<TokenStream>,
    mode: BTreeMap<String, Vec<TokenStream>>,
    eliminate: BTreeMap<String, Vec<TokenStream>>,
    factored: BTreeMap<String, Vec<TokenStream>>,
}

/// The names of one analogy's closed-form functions in one variant.
struct SpecialNames {
    mode: Ident,
    eliminate: Ident,
    /// The elimination that also leaves the share's factors, where the share is rank one.
    factored: Option<Ident>,
}

fn na() -> TokenStream {
    quote!(::eom_core::__private::nalgebra)
}

fn private() -> TokenStream {
    quote!(::eom_core::__private)
}

/// Where a mode's blocks are written in a function returning its `ModeCoupling` as `out`.
fn mode_target(block: &str) -> TokenStream {
    match block {
        "m_vv" => quote!(m_vv),
        "f_v" => quote!(f_v),
        "m_vq" => quote!(out.m_vq),
        "m_qv" => quote!(out.m_qv),
        "m_qq" => quote!(out.m_qq),
        _ => quote!(out.f_q),
    }
}

/// Where the vehicle's blocks are written.
fn vehicle_target(block: &str) -> TokenStream {
    match block {
        "m_vv" => quote!(m_vv),
        _ => quote!(f_v),
    }
}

/// The forcing rows alone of a block's outputs.
fn forcing(outputs: &[Output]) -> Vec<Output> {
    outputs
        .iter()
        .filter(|o| o.block == "f_v")
        .cloned()
        .collect()
}

impl Emit<'_> {
    /// The whole model module.
    pub(crate) fn module(&self) -> TokenStream {
        let (attrs, vis, name) = (&self.model.attrs, &self.model.vis, &self.model.name);
        let special = self.special();
        let terms = self.terms();
        let variants = self.variants();
        let types = self.types();
        let vehicle = self.vehicle(&special);
        let analogies = self.analogies(&special);
        let special_fns = &special.fns;
        quote! {
            #(#attrs)*
            #[allow(clippy::all)]
            #vis mod #name {
                #terms
                #variants
                #types
                #vehicle
                #analogies
                #(#special_fns)*
            }
        }
    }

    /// The `Term` enum, its metadata, and the term set and sources over it.
    fn terms(&self) -> TokenStream {
        let (meta, names) = (private(), self.term_names);
        let count = names.len();
        let all_bits = crate::lowered::all_bits(count);
        let idents: Vec<Ident> = names
            .iter()
            .map(|n| format_ident!("{}", camel(n)))
            .collect();
        let docs: Vec<String> = self.model.terms.iter().map(|t| t.doc.clone()).collect();
        let equations: Vec<String> = self
            .model
            .terms
            .iter()
            .map(|t| t.equation.value())
            .collect();
        let part_of: Vec<TokenStream> = self
            .model
            .terms
            .iter()
            .map(|t| match &t.base {
                Some(b) => {
                    let b = b.to_string();
                    quote!(Some(#b))
                }
                None => quote!(None),
            })
            .collect();
        let bits: Vec<u64> = (0..count).map(|b| 1u64 << b).collect();
        let listed = |map: &BTreeMap<usize, BTreeSet<String>>| -> Vec<TokenStream> {
            (0..count)
                .map(|b| {
                    let list: Vec<&String> = map.get(&b).into_iter().flatten().collect();
                    quote!(&[#(#list),*])
                })
                .collect()
        };
        let enters = listed(&self.lowered.enters);
        let analogies = listed(&self.lowered.analogies_of);
        let indices: Vec<usize> = (0..count).collect();
        let list_doc = format!(
            "The toggleable terms of this model, in bit order: {}.",
            names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        quote! {
            #[doc = #list_doc]
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
            pub enum Term {
                #( #[doc = #docs] #idents, )*
            }

            impl Term {
                /// Every term, in bit order.
                pub const ALL: [Term; #count] = [#(Term::#idents),*];

                /// The term's bit in a [`TermSet`].
                #[inline]
                pub const fn bit(self) -> u64 {
                    match self { #(Term::#idents => #bits,)* }
                }

                /// The term's name as used in scenario documents.
                pub const fn name(self) -> &'static str {
                    match self { #(Term::#idents => #names,)* }
                }

                /// Looks a term up by its name.
                pub fn from_name(name: &str) -> Option<Term> {
                    match name { #(#names => Some(Term::#idents),)* _ => None }
                }

                /// The term's metadata.
                pub const fn info(self) -> &'static #meta::TermInfo {
                    match self { #(Term::#idents => &TERMS[#indices],)* }
                }
            }

            impl #meta::runtime::ModelTerm for Term {
                const ALL: &'static [Term] = &Term::ALL;
                const ALL_BITS: u64 = #all_bits;
                #[inline(always)]
                fn bit(self) -> u64 { Term::bit(self) }
            }

            /// Metadata of every term: name, equation, the equations it enters, description.
            pub const TERMS: [#meta::TermInfo; #count] = [
                #( #meta::TermInfo { name: #names, equation: #equations, enters: #enters, analogies: #analogies, part_of: #part_of, description: #docs }, )*
            ];

            /// A run-time set of enabled terms (one bit per [`Term`]).
            pub type TermSet = #meta::runtime::TermSet<Term>;

            pub use #meta::runtime::{Static, TermSource};
        }
    }

    /// The named compile-time variants: a `Static` alias each, and their metadata.
    fn variants(&self) -> TokenStream {
        let meta = private();
        let variants = &self.model.variants;
        let types: Vec<Ident> = variants
            .iter()
            .map(|v| format_ident!("{}", camel(&v.name.to_string())))
            .collect();
        let json: Vec<String> = variants
            .iter()
            .map(|v| v.name.to_string().replace('_', "-"))
            .collect();
        let docs: Vec<String> = variants.iter().map(|v| v.doc.clone()).collect();
        let bits = crate::lowered::variant_bits(self.model, self.term_names);
        let disabled: Vec<TokenStream> = variants
            .iter()
            .map(|v| {
                let names: Vec<String> = v.without.iter().map(|t| t.to_string()).collect();
                quote!(&[#(#names),*])
            })
            .collect();
        let count = variants.len();
        quote! {
            #( #[doc = #docs] pub type #types = Static<#bits>; )*

            /// The named compile-time variants.
            pub const VARIANTS: [#meta::VariantInfo; #count] = [
                #( #meta::VariantInfo { name: #json, description: #docs, disabled: #disabled, bits: #bits }, )*
            ];
        }
    }

    /// The input structs the model declares.
    fn input_struct(&self, owner: crate::lower::Owner) -> Vec<TokenStream> {
        let na = na();
        let mut seen = BTreeSet::new();
        let mut out = Vec::new();
        for input in &self.tables.inputs {
            if input.owner != owner || !seen.insert(input.field.clone()) {
                continue;
            }
            let field = format_ident!("{}", input.field);
            let (ty, what) = match input.shape {
                ShapeKw::Scalar => (quote!(T), "scalar"),
                ShapeKw::Vec3 => (quote!(#na::Vector3<T>), "3-vector"),
                ShapeKw::Mat3 => (quote!(#na::Matrix3<T>), "3×3 matrix"),
            };
            let doc = format!(
                "Known `{}` ({what}), as declared in the model.",
                input.field
            );
            out.push(quote!(#[doc = #doc] pub #field: #ty,));
        }
        out
    }

    /// The model's sizes, its input structs, and the runtime's types at its sizes.
    fn types(&self) -> TokenStream {
        let (na, rt) = (na(), quote!(::eom_core::__private::runtime));
        let (nv, nq, name) = (self.nv, self.nq, self.model.name.to_string());
        let coordinates: Vec<String> = self
            .tables
            .coordinates
            .iter()
            .map(|c| c.to_string())
            .collect();
        let vehicle_fields = self.input_struct(crate::lower::Owner::Vehicle);
        let mode_fields = self.input_struct(crate::lower::Owner::Mode);
        quote! {
            /// Name of the model as written in the macro.
            pub const MODEL_NAME: &str = #name;
            /// Number of vehicle unknowns (and vehicle equation rows).
            pub const VEHICLE_UNKNOWNS: usize = #nv;
            /// Number of generalized coordinates of one mode.
            pub const MODE_COORDINATES: usize = #nq;
            /// Names of a mode's generalized coordinates.
            pub const COORDINATE_NAMES: [&str; #nq] = [#(#coordinates),*];

            /// Known vehicle quantities the dynamics read.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct VehicleInputs<T: #na::Scalar> { #(#vehicle_fields)* }

            /// Known quantities of one mode: parameters, coordinates and their rates.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ModeInputs<T: #na::Scalar> { #(#mode_fields)* }

            /// A mode's coupling blocks at this model's sizes (see the runtime's `ModeCoupling`).
            pub type ModeCoupling<T> = #rt::ModeCoupling<T, #nv, #nq>;
            /// One mode eliminated into the vehicle rows, at this model's sizes.
            pub type ModeElimination<T> = #rt::ModeElimination<T, #nv, #nq>;
            /// A mode's share of the condensed vehicle system as factors, at this model's sizes.
            pub type ShareFactors<T> = #rt::ShareFactors<T, #nv>;
            /// A mode's kinematics in B, at this model's sizes.
            pub type ModeKinematics<T> = #rt::ModeKinematics<T, #nq>;

            pub use #rt::eliminate_blocks;
        }
    }

    /// Every named variant's closed-form functions and the dispatch that calls them.
    fn special(&self) -> Special {
        let mut out = Special::default();
        for (vname, mask, l, usual) in self.specialised {
            self.special_vehicle(&vname.to_string(), *mask, l, &mut out);
            for (index, a) in l.analogies.iter().enumerate() {
                // The copy with the usual inputs at their usual values, where it differs.
                let usual_copy = usual
                    .as_ref()
                    .map(|(check, u)| (check, &u.analogies[index]))
                    .filter(|(_, ua)| {
                        ua.outputs
                            .iter()
                            .map(|o| o.node)
                            .ne(a.outputs.iter().map(|o| o.node))
                    });
                self.special_analogy(&vname.to_string(), *mask, a, usual_copy, &mut out);
            }
        }
        out
    }

    /// One variant's vehicle functions (blocks, and forcing alone) and their dispatch lines.
    ///
    /// The right-hand side's functions are `#[inline(always)]`: the dynamics calls them from two
    /// places (the right-hand side and the loads), and with two callers LLVM keeps them out of
    /// line, so the 6×6 blocks travel through memory and every `+=` is a load and a store (what
    /// inlining them gained is in the CHANGELOG's performance history).
    fn special_vehicle(&self, vname: &str, mask: u64, l: &Lowered, out: &mut Special) {
        let (na, nv) = (na(), self.nv);
        let (graph, inputs) = (self.graph, &self.tables.inputs);
        let vfn = format_ident!("vehicle_{}", vname);
        let vbody = body(graph, inputs, &l.vehicle_outputs, &vehicle_target);
        let doc = format!(
            "The vehicle's blocks in variant `{vname}`, with its disabled terms compiled out."
        );
        out.fns.push(quote! {
            #[doc = #doc]
            #[doc(hidden)]
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #vfn<T: #na::RealField + Copy>(
                v: &VehicleInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) {
                let terms = TermSet::ALL;
                #vbody
            }
        });
        out.vehicle
            .push(quote!(if selected == #mask { return #vfn(v, m_vv, f_v); }));
        let ffn = format_ident!("vehicle_forcing_{}", vname);
        let fbody = body(graph, inputs, &forcing(&l.vehicle_outputs), &|_| {
            quote!(f_v)
        });
        let doc = format!(
            "The vehicle's forcing alone in variant `{vname}`, with its disabled terms compiled out."
        );
        out.fns.push(quote! {
            #[doc = #doc]
            #[doc(hidden)]
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #ffn<T: #na::RealField + Copy>(
                v: &VehicleInputs<T>,
                f_v: &mut #na::SVector<T, #nv>,
            ) {
                let terms = TermSet::ALL;
                #fbody
            }
        });
        out.forcing
            .push(quote!(if selected == #mask { return #ffn(v, f_v); }));
    }

    /// One variant's functions for one analogy, and the dispatch lines that pick them: the copy
    /// with the usual inputs folded in when the run's inputs have them (`usual`), else the
    /// variant's general copy.
    fn special_analogy(
        &self,
        vname: &str,
        mask: u64,
        a: &AnalogyExpansion,
        usual: Option<(&TokenStream, &AnalogyExpansion)>,
        out: &mut Special,
    ) {
        let general = self.special_functions(a, vname, &mut out.fns);
        let factored_call = |names: &SpecialNames| match &names.factored {
            Some(x) => quote!(#x(v, md, s, f, e, fac); return true;),
            None => quote!(return false;),
        };
        let (m, e) = (&general.mode, &general.eliminate);
        let general_factored = factored_call(&general);
        let (mode_call, elim_call, factored) = match usual {
            None => (
                quote!(if selected == #mask { return #m(v, md, m_vv, f_v); }),
                quote!(if selected == #mask { return #e(v, md, s, f, e); }),
                general
                    .factored
                    .as_ref()
                    .map(|_| quote!(if selected == #mask { #general_factored })),
            ),
            Some((check, ua)) => {
                let special = self.special_functions(ua, &format!("{vname}_usual"), &mut out.fns);
                let (um, ue) = (&special.mode, &special.eliminate);
                let usual_factored = factored_call(&special);
                (
                    quote!(if selected == #mask { if #check { return #um(v, md, m_vv, f_v); } return #m(v, md, m_vv, f_v); }),
                    quote!(if selected == #mask { if #check { return #ue(v, md, s, f, e); } return #e(v, md, s, f, e); }),
                    Some(
                        quote!(if selected == #mask { if #check { #usual_factored } #general_factored }),
                    ),
                )
            }
        };
        let key = a.name.to_string();
        out.mode.entry(key.clone()).or_default().push(mode_call);
        out.eliminate
            .entry(key.clone())
            .or_default()
            .push(elim_call);
        if let Some(call) = factored {
            out.factored.entry(key).or_default().push(call);
        }
    }

    /// Emits one analogy's closed-form functions for variant `vname` (blocks, elimination, and
    /// the factored elimination where the share is rank one) into `out`; returns their names.
    fn special_functions(
        &self,
        a: &AnalogyExpansion,
        vname: &str,
        out: &mut Vec<TokenStream>,
    ) -> SpecialNames {
        let (na, nv) = (na(), self.nv);
        let (graph, inputs) = (self.graph, &self.tables.inputs);
        let fname = format_ident!("mode_{}_{}", a.name, vname);
        let mbody = body(graph, inputs, &a.outputs, &mode_target);
        let doc = format!(
            "One `{}` mode's blocks in variant `{vname}`, with its disabled terms compiled out.",
            a.name
        );
        out.push(quote! {
            #[doc = #doc]
            #[doc(hidden)]
            #[inline]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #fname<T: #na::RealField + Copy>(
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) -> ModeCoupling<T> {
                let terms = TermSet::ALL;
                let mut out = ModeCoupling::<T>::zeros();
                #mbody
                out
            }
        });
        let ename = format_ident!("eliminate_{}_{}", a.name, vname);
        let plain: Vec<Output> = a
            .elimination
            .iter()
            .filter(|o| !crate::eliminate::FACTOR_BLOCKS.contains(&o.block))
            .cloned()
            .collect();
        // Where each elimination block goes, for both copies (the plain one has no factors).
        let target = |block: &str| match block {
            "s" => quote!(s),
            "f" => quote!(f),
            "gain" => quote!(e.gain),
            "free" => quote!(e.free),
            "share_left" => quote!(fac.left),
            "share_right" => quote!(fac.right),
            "share_f" => quote!(fac.f),
            _ => quote!(e.det),
        };
        let assigned = [
            "gain",
            "free",
            "det",
            "share_left",
            "share_right",
            "share_f",
        ];
        let mut factored = None;
        if a.factored {
            let xname = format_ident!("eliminate_factored_{}_{}", a.name, vname);
            let xbody = body_assigning(graph, inputs, &a.elimination, &target, &assigned);
            let doc = format!("As `{ename}`, also leaving the mode's share in `fac` as factors.");
            out.push(quote! {
                #[doc = #doc]
                #[doc(hidden)]
                #[inline(always)]
                #[allow(unused_variables, unused_mut, clippy::all)]
                pub fn #xname<T: #na::RealField + Copy>(
                    v: &VehicleInputs<T>,
                    md: &ModeInputs<T>,
                    s: &mut #na::SMatrix<T, #nv, #nv>,
                    f: &mut #na::SVector<T, #nv>,
                    e: &mut ModeElimination<T>,
                    fac: &mut ShareFactors<T>,
                ) {
                    let terms = TermSet::ALL;
                    *fac = ShareFactors::zeros();
                    #xbody
                }
            });
            factored = Some(xname);
        }
        let ebody = body_assigning(graph, inputs, &plain, &target, &assigned);
        let doc = format!(
            "One `{}` mode eliminated into the vehicle rows in variant `{vname}`, in closed form: its structural zeros cost nothing.",
            a.name
        );
        out.push(quote! {
            #[doc = #doc]
            #[doc(hidden)]
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #ename<T: #na::RealField + Copy>(
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
            ) {
                let terms = TermSet::ALL;
                #ebody
            }
        });
        SpecialNames {
            mode: fname,
            eliminate: ename,
            factored,
        }
    }

    /// The inputs the vehicle's own mass block reads, in any term set: the dynamics assembles
    /// that block once per run, which is right only while these stay constant over a run.
    fn mass_reads(&self) -> Vec<String> {
        let mut reads = BTreeSet::new();
        let mut stack: Vec<crate::graph::Id> = self
            .lowered
            .vehicle_outputs
            .iter()
            .chain(
                self.specialised
                    .iter()
                    .flat_map(|(_, _, l, _)| &l.vehicle_outputs),
            )
            .filter(|o| o.block == "m_vv")
            .map(|o| o.node)
            .collect();
        let mut seen = std::collections::HashSet::new();
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            if let crate::graph::Node::Input(i) = self.graph.node(id) {
                reads.insert(self.tables.inputs[*i].field.clone());
            }
            stack.extend(self.graph.children(id));
        }
        reads.into_iter().collect()
    }

    /// The vehicle's general functions: its blocks, its forcing alone, and what its mass block
    /// reads.
    fn vehicle(&self, special: &Special) -> TokenStream {
        let (na, nv) = (na(), self.nv);
        let (graph, inputs) = (self.graph, &self.tables.inputs);
        let outputs = &self.lowered.vehicle_outputs;
        let vehicle_body = body(graph, inputs, outputs, &vehicle_target);
        let forcing_body = body(graph, inputs, &forcing(outputs), &|_| quote!(f_v));
        let (vehicle_dispatch, forcing_dispatch) = (&special.vehicle, &special.forcing);
        let mass_reads = self.mass_reads();
        quote! {
            /// Mass-matrix block and forcing of the vehicle alone, added to `m_vv` and `f_v`.
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn vehicle<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) {
                let selected = terms.bits();
                #(#vehicle_dispatch)*
                #vehicle_body
            }

            /// The vehicle's forcing alone, added to `f_v`: what [`vehicle`] adds to `f_v`, for a
            /// caller that keeps the vehicle's mass block (see [`VEHICLE_MASS_READS`]).
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn vehicle_forcing<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                f_v: &mut #na::SVector<T, #nv>,
            ) {
                let selected = terms.bits();
                #(#forcing_dispatch)*
                #forcing_body
            }

            /// The vehicle inputs that the vehicle's own mass block reads, in any term set. A
            /// caller may assemble that block once for as long as these do not change.
            pub const VEHICLE_MASS_READS: &[&str] = &[#(#mass_reads),*];
        }
    }

    /// Every analogy's general functions, the `Analogy` enum, and the dispatch by analogy.
    fn analogies(&self, special: &Special) -> TokenStream {
        let (na, nv) = (na(), self.nv);
        let mut fns = Vec::new();
        let (mut idents, mut names, mut docs) = (Vec::new(), Vec::new(), Vec::new());
        for a in &self.lowered.analogies {
            fns.push(self.analogy(a, special));
            idents.push(format_ident!("{}", camel(&a.name.to_string())));
            names.push(a.name.to_string());
            docs.push(if a.doc.is_empty() {
                format!("The `{}` analogy.", a.name)
            } else {
                a.doc.clone()
            });
        }
        let suffixed = |prefix: &str| -> Vec<Ident> {
            names.iter().map(|n| format_ident!("{prefix}{n}")).collect()
        };
        let (mode_fns, elim_fns) = (suffixed("mode_"), suffixed("eliminate_"));
        let (factored_fns, kin_fns) = (suffixed("eliminate_factored_"), suffixed("kinematics_"));
        quote! {
            /// The analogies a mode can use.
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub enum Analogy { #( #[doc = #docs] #idents, )* }

            impl Analogy {
                /// The analogy's name as written in the model.
                pub const fn name(self) -> &'static str {
                    match self { #(Analogy::#idents => #names,)* }
                }
            }

            /// One mode's blocks, for the given analogy.
            #[inline]
            pub fn mode<T: #na::RealField + Copy, S: TermSource>(
                analogy: Analogy,
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) -> ModeCoupling<T> {
                match analogy { #(Analogy::#idents => #mode_fns(terms, v, md, m_vv, f_v),)* }
            }

            /// One mode eliminated into the vehicle rows, for the given analogy (see the
            /// analogy's `eliminate_*`).
            #[inline(always)]
            pub fn eliminate<T: #na::RealField + Copy, S: TermSource>(
                analogy: Analogy,
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
            ) {
                match analogy { #(Analogy::#idents => #elim_fns(terms, v, md, s, f, e),)* }
            }

            /// As [`eliminate`], also leaving the mode's share in `fac` as factors when the term
            /// set is a named variant whose share is rank one or zero; returns whether it did
            /// (otherwise nothing is written).
            #[inline(always)]
            pub fn eliminate_factored<T: #na::RealField + Copy, S: TermSource>(
                analogy: Analogy,
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
                fac: &mut ShareFactors<T>,
            ) -> bool {
                match analogy { #(Analogy::#idents => #factored_fns(terms, v, md, s, f, e, fac),)* }
            }

            /// One mode's kinematics, for the given analogy.
            #[inline]
            pub fn kinematics<T: #na::RealField + Copy>(analogy: Analogy, md: &ModeInputs<T>) -> ModeKinematics<T> {
                match analogy { #(Analogy::#idents => #kin_fns(md),)* }
            }

            #(#fns)*
        }
    }

    /// One analogy's general functions: its blocks (dispatching to a variant's copy, else the
    /// run-time path), its elimination, the factored elimination, and its kinematics.
    fn analogy(&self, a: &AnalogyExpansion, special: &Special) -> TokenStream {
        let (na, nv) = (na(), self.nv);
        let (graph, inputs) = (self.graph, &self.tables.inputs);
        let (ident, doc) = (&a.name, &a.doc);
        let key = ident.to_string();
        let dispatch =
            |map: &BTreeMap<String, Vec<TokenStream>>| map.get(&key).cloned().unwrap_or_default();
        let (mode_dispatch, elim_dispatch, x_dispatch) = (
            dispatch(&special.mode),
            dispatch(&special.eliminate),
            dispatch(&special.factored),
        );
        let mode_body = body(graph, inputs, &a.outputs, &mode_target);
        let kin_body = body(
            graph,
            inputs,
            &self.kinematics_outputs(a),
            &|block| match block {
                "position" => quote!(out.position),
                "velocity" => quote!(out.velocity),
                _ => quote!(out.jacobian),
            },
        );
        let fn_name = format_ident!("mode_{}", ident);
        let generic_name = format_ident!("{}_generic", fn_name);
        let elim_name = format_ident!("eliminate_{}", ident);
        let x_name = format_ident!("eliminate_factored_{}", ident);
        let kin_name = format_ident!("kinematics_{}", ident);
        let elim_doc = format!(
            "One `{ident}` mode eliminated into the vehicle rows: adds `M_vv − M_vq M_qq⁻¹ M_qv` to `s` and `f_v − M_vq M_qq⁻¹ f_q` to `f`, and leaves in `e` what back-substitution needs. A named variant runs its closed-form copy; any other set assembles the blocks and eliminates them numerically."
        );
        let x_doc = format!(
            "As `{elim_name}`, also leaving the mode's share of the condensed system in `fac` as factors, `S_j = left rightᵀ` and `F_j = f`, when the term set is a named variant whose share is rank one (or zero); returns whether it did. Otherwise it does nothing and returns false."
        );
        let fn_doc = format!(
            "Mass-matrix blocks and forcing of one `{ident}` mode: adds its share of the vehicle rows to `m_vv`/`f_v` and returns its coupling blocks. {doc}"
        );
        let generic_doc = format!(
            "As `{fn_name}`, always on the run-time path (every term behind its mask test, no named variant's copy): what a test compares the specialised copies with."
        );
        let kin_doc = format!(
            "Kinematics of one `{ident}` mode: position ρ(q), velocity ρ̇ relative to B and ∂ρ/∂q."
        );
        quote! {
            #[doc = #elim_doc]
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #elim_name<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
            ) {
                let selected = terms.bits();
                #(#elim_dispatch)*
                let coupling = #fn_name(terms, v, md, s, f);
                eliminate_blocks(&coupling, s, f, e);
            }

            #[doc = #x_doc]
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #x_name<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
                fac: &mut ShareFactors<T>,
            ) -> bool {
                let selected = terms.bits();
                #(#x_dispatch)*
                false
            }

            #[doc = #fn_doc]
            #[inline]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #fn_name<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) -> ModeCoupling<T> {
                let selected = terms.bits();
                #(#mode_dispatch)*
                #generic_name(terms, v, md, m_vv, f_v)
            }

            #[doc = #generic_doc]
            #[doc(hidden)]
            #[inline]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #generic_name<T: #na::RealField + Copy, S: TermSource>(
                terms: S,
                v: &VehicleInputs<T>,
                md: &ModeInputs<T>,
                m_vv: &mut #na::SMatrix<T, #nv, #nv>,
                f_v: &mut #na::SVector<T, #nv>,
            ) -> ModeCoupling<T> {
                let selected = terms.bits();
                let mut out = ModeCoupling::<T>::zeros();
                #mode_body
                out
            }

            #[doc = #kin_doc]
            #[inline]
            #[allow(unused_variables, unused_mut, clippy::all)]
            pub fn #kin_name<T: #na::RealField + Copy>(md: &ModeInputs<T>) -> ModeKinematics<T> {
                let terms = TermSet::ALL;
                let mut out = ModeKinematics::<T>::zeros();
                #kin_body
                out
            }
        }
    }

    /// A mode's kinematics as outputs: ρ's rows, ρ̇'s rows, and ∂ρ/∂q by row and column.
    fn kinematics_outputs(&self, a: &AnalogyExpansion) -> Vec<Output> {
        let output = |block, row, col, node| Output {
            block,
            row,
            col,
            mask: 0,
            node,
        };
        let mut out = Vec::new();
        for (r, &id) in a.position.iter().enumerate() {
            out.push(output("position", r, None, id));
        }
        for (r, &id) in a.velocity.iter().enumerate() {
            out.push(output("velocity", r, None, id));
        }
        for (k, &id) in a.jacobian.iter().enumerate() {
            out.push(output("jacobian", k / self.nq, Some(k % self.nq), id));
        }
        out
    }
}
