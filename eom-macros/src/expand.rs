//! The whole expansion: check the declarations, lower both blocks (once per analogy for the
//! mode), extract mass-matrix blocks and forcing, and emit the model module.

use crate::ast::{Model, ShapeKw};
use crate::codegen::{body, body_assigning, camel};
use crate::ctxt::Ctxt;
use crate::graph::Graph;
use crate::lower::{
    Equation, Lowerer, Output, Scope, Tables, Target, TermScope, build_tables, extract,
};
use proc_macro2::{Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::{BTreeMap, BTreeSet};
use syn::Ident;

/// The expansion of the mode block for one analogy.
struct AnalogyExpansion {
    name: Ident,
    doc: String,
    outputs: Vec<Output>,
    position: Vec<crate::graph::Id>,
    velocity: Vec<crate::graph::Id>,
    jacobian: Vec<crate::graph::Id>,
    /// The mode eliminated into the vehicle rows (named variants only; see `eliminate`).
    elimination: Vec<Output>,
    /// Whether `elimination` includes the share's factors (see `eliminate::Elimination`).
    factored: bool,
}

/// Expands one `eom!` invocation.
pub fn expand(input: TokenStream) -> syn::Result<TokenStream> {
    let model: Model = syn::parse2(input)?;
    let cx = Ctxt::default();

    let term_names = crate::valid::names(&model, &cx);

    let mut graph = Graph::default();
    let (mut tables, vehicle_scope, mode_scope) = build_tables(
        &mut graph,
        &cx,
        &model.vehicle,
        &model.mode,
        term_names.clone(),
    );

    tables.scopes = term_scopes(&model, &term_names, &cx);
    crate::valid::coordinates(&tables.coordinates, &cx);
    let lowered = lower_model(
        &model,
        &mut graph,
        &cx,
        &tables,
        &vehicle_scope,
        &mode_scope,
        None,
    );
    cx.check()?;
    // Each named variant again with its mask fixed: code with nothing split by term; and, when
    // the mode declares usual values (`chart: mat3 = identity`), once more with them folded in.
    let usual = usual_values(&model, &mut graph, &mode_scope);
    let bits = variant_bits(&model, &term_names);
    let mut specialised: Vec<Specialised> = Vec::new();
    for (variant, &mask) in model.variants.iter().zip(&bits) {
        let quiet = Ctxt::default();
        let lower = |graph: &mut Graph, scope: &Scope| {
            lower_model(
                &model,
                graph,
                &quiet,
                &tables,
                &vehicle_scope,
                scope,
                Some(mask),
            )
        };
        let l = lower(&mut graph, &mode_scope);
        let u = usual
            .as_ref()
            .map(|(check, scope)| (check.clone(), lower(&mut graph, scope)));
        // Removing terms cannot create an error the tagged pass did not report.
        quiet.check()?;
        specialised.push((variant.name.clone(), mask, l, u));
    }
    let nv = tables.vehicle_unknowns;
    let nq = tables.coordinates.len();
    let mut small = vec![false; tables.inputs.len()];
    for &id in tables.coordinate_ids.iter().chain(&tables.rate_ids) {
        if let crate::graph::Node::Input(i) = *graph.node(id) {
            small[i] = true;
        }
    }
    let probes = crate::eliminate::probe_points(&small);
    for (_, _, l, u) in &mut specialised {
        let usual = u.as_mut().map(|(_, l)| l);
        for l in std::iter::once(l).chain(usual) {
            for a in &mut l.analogies {
                let e = crate::eliminate::eliminate(&mut graph, &a.outputs, nv, nq, &probes);
                a.elimination = e.outputs;
                a.factored = e.factored;
            }
        }
    }
    Ok(emit(
        &model,
        &graph,
        &tables,
        &term_names,
        &lowered,
        &specialised,
        nv,
        nq,
    ))
}

/// The mode scope with every known input that declares a usual value bound to that value, and
/// the run-time check that the inputs have it; `None` if none declares one.
fn usual_values(
    model: &Model,
    graph: &mut Graph,
    mode_scope: &Scope,
) -> Option<(TokenStream, Scope)> {
    let na = quote!(::eom_core::__private::nalgebra);
    let usual: Vec<&crate::ast::SymbolDecl> = model
        .mode
        .known
        .iter()
        .filter(|d| d.usual.is_some())
        .collect();
    if usual.is_empty() {
        return None;
    }
    let mut scope = mode_scope.clone();
    let mut checks = Vec::new();
    for decl in usual {
        let name = decl.name.to_string();
        let (one, zero) = (graph.constant(1.0), graph.zero());
        let ids = (0..9)
            .map(|k| if k % 4 == 0 { one } else { zero })
            .collect();
        let value = crate::lower::Value {
            rows: 3,
            cols: 3,
            pieces: [(0u64, ids)].into_iter().collect(),
        };
        for entry in scope.iter_mut().filter(|(n, _)| *n == name) {
            entry.1 = value.clone();
        }
        let field = &decl.name;
        checks.push(quote!(md.#field == #na::Matrix3::<T>::identity()));
    }
    Some((quote!(#(#checks)&&*), scope))
}

/// Where each term gates its pieces, from its `in [...]` and `= base`; errors at their spans for
/// an unknown equation or base, a second switch of a second switch, one without `in`, and two
/// switches of the same pieces in the same equation.
fn term_scopes(model: &Model, term_names: &[String], cx: &Ctxt) -> Vec<TermScope> {
    let equations: Vec<String> = model
        .vehicle
        .stmts
        .iter()
        .chain(&model.mode.stmts)
        .filter_map(|s| match s {
            crate::ast::Stmt::Equation {
                name,
                accumulate: false,
                ..
            } => Some(name.to_string()),
            _ => None,
        })
        .collect();
    let mut scopes = Vec::new();
    for term in &model.terms {
        let only = term.scope.as_ref().map(|list| {
            for eq in list {
                if !equations.contains(&eq.to_string()) {
                    cx.error_spanned(
                        eq,
                        format!(
                            "unknown equation `{eq}`; the equations are: {}",
                            equations.join(", ")
                        ),
                    );
                }
            }
            list.iter().map(ToString::to_string).collect::<Vec<_>>()
        });
        let base = term.base.as_ref().and_then(|b| {
            let found = term_names.iter().position(|n| b == n);
            match found {
                None => cx.error_spanned(b, format!("unknown term `{b}`")),
                Some(i) if model.terms[i].base.is_some() => cx.error_spanned(
                    b,
                    format!("`{b}` is itself a second switch; name the term it switches"),
                ),
                Some(_) if only.is_none() => cx.error_spanned(
                    &term.name,
                    "a second switch of a term needs the equations it gates: `in [...]`",
                ),
                Some(_) => {}
            }
            found
        });
        scopes.push(TermScope { only, base });
    }
    // No two switches may gate the same pieces in the same equation.
    let claimed = |t: &TermScope| t.only.clone().unwrap_or_else(|| equations.clone());
    for (base, b) in scopes.iter().enumerate() {
        let mut owner: BTreeMap<String, usize> =
            claimed(b).into_iter().map(|eq| (eq, base)).collect();
        for (i, s) in scopes
            .iter()
            .enumerate()
            .filter(|(_, s)| s.base == Some(base))
        {
            for eq in claimed(s) {
                if let Some(&j) = owner.get(&eq) {
                    cx.error_spanned(
                        &model.terms[i].name,
                        format!(
                            "`{}` and `{}` both switch the pieces of `{}` in equation `{eq}`",
                            model.terms[i].name, model.terms[j].name, model.terms[base].name
                        ),
                    );
                }
                owner.insert(eq, i);
            }
        }
    }
    scopes
}

/// The term mask of every declared variant.
fn variant_bits(model: &Model, term_names: &[String]) -> Vec<u64> {
    let all = if term_names.len() == 64 {
        u64::MAX
    } else {
        (1u64 << term_names.len()) - 1
    };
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

fn note_enters(
    pieces: &BTreeMap<u64, Vec<crate::graph::Id>>,
    equation: &str,
    enters: &mut BTreeMap<usize, BTreeSet<String>>,
) {
    for mask in pieces.keys() {
        for bit in 0..64 {
            if mask & (1u64 << bit) != 0 {
                enters.entry(bit).or_default().insert(equation.to_string());
            }
        }
    }
}

/// A named variant's closed-form code: its name, mask, lowering, and the lowering with the mode's
/// usual inputs at their usual values together with the check that they are (`None` when the
/// model declares no usual value).
type Specialised = (Ident, u64, Lowered, Option<(TokenStream, Lowered)>);

/// The names of one analogy's closed-form functions in one variant.
struct SpecialNames {
    mode: Ident,
    eliminate: Ident,
    /// The elimination that also leaves the share's factors, where the share is rank one.
    factored: Option<Ident>,
}

/// Emits one analogy's closed-form functions for variant `vname` (blocks, elimination, and the
/// factored elimination where the share is rank one) into `out`; returns their names.
fn emit_special_analogy(
    graph: &Graph,
    tables: &Tables,
    a: &AnalogyExpansion,
    vname: &str,
    nv: usize,
    out: &mut Vec<TokenStream>,
) -> SpecialNames {
    let na = quote!(::eom_core::__private::nalgebra);
    let fname = format_ident!("mode_{}_{}", a.name, vname);
    let mbody = body(graph, &tables.inputs, &a.outputs, &|block| match block {
        "m_vv" => quote!(m_vv),
        "f_v" => quote!(f_v),
        "m_vq" => quote!(out.m_vq),
        "m_qv" => quote!(out.m_qv),
        "m_qq" => quote!(out.m_qq),
        _ => quote!(out.f_q),
    });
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
        let xbody = body_assigning(graph, &tables.inputs, &a.elimination, &target, &assigned);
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
    let ebody = body_assigning(graph, &tables.inputs, &plain, &target, &assigned);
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

#[allow(clippy::too_many_arguments)]
fn emit(
    model: &Model,
    graph: &Graph,
    tables: &crate::lower::Tables,
    term_names: &[String],
    lowered: &Lowered,
    specialised: &[Specialised],
    nv: usize,
    nq: usize,
) -> TokenStream {
    let enters = &lowered.enters;
    let vehicle_outputs = &lowered.vehicle_outputs;
    let analogies = &lowered.analogies;
    let na = quote!(::eom_core::__private::nalgebra);
    let meta = quote!(::eom_core::__private);
    let attrs = &model.attrs;
    let vis = &model.vis;
    let name = &model.name;

    // Terms.
    let all_bits: u64 = if term_names.len() == 64 {
        u64::MAX
    } else {
        (1u64 << term_names.len()) - 1
    };
    let term_idents: Vec<Ident> = term_names
        .iter()
        .map(|n| format_ident!("{}", camel(n)))
        .collect();
    let term_docs: Vec<String> = model.terms.iter().map(|t| t.doc.clone()).collect();
    let term_eqs: Vec<String> = model.terms.iter().map(|t| t.equation.value()).collect();
    let term_part_of: Vec<TokenStream> = model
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
    let term_bits: Vec<u64> = (0..term_names.len()).map(|b| 1u64 << b).collect();
    let term_enters: Vec<TokenStream> = (0..term_names.len())
        .map(|b| {
            let list: Vec<String> = enters
                .get(&b)
                .map(|s| s.iter().cloned().collect())
                .unwrap_or_default();
            quote!(&[#(#list),*])
        })
        .collect();
    let term_analogies: Vec<TokenStream> = (0..term_names.len())
        .map(|b| {
            let list: Vec<String> = lowered
                .analogies_of
                .get(&b)
                .map(|s| s.iter().cloned().collect())
                .unwrap_or_default();
            quote!(&[#(#list),*])
        })
        .collect();
    let term_count = term_names.len();
    let term_indices: Vec<usize> = (0..term_count).collect();

    // Variants.
    let variant_types: Vec<Ident> = model
        .variants
        .iter()
        .map(|v| format_ident!("{}", camel(&v.name.to_string())))
        .collect();
    let variant_json: Vec<String> = model
        .variants
        .iter()
        .map(|v| v.name.to_string().replace('_', "-"))
        .collect();
    let variant_docs: Vec<String> = model.variants.iter().map(|v| v.doc.clone()).collect();
    let variant_bits = variant_bits(model, term_names);
    let variant_disabled: Vec<TokenStream> = model
        .variants
        .iter()
        .map(|v| {
            let names: Vec<String> = v.without.iter().map(|t| t.to_string()).collect();
            quote!(&[#(#names),*])
        })
        .collect();
    let variant_count = model.variants.len();

    // Input structs.
    let fields = |owner: crate::lower::Owner| -> Vec<TokenStream> {
        let mut seen = BTreeSet::new();
        let mut out = Vec::new();
        for input in &tables.inputs {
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
    };
    let vehicle_fields = fields(crate::lower::Owner::Vehicle);
    let mode_fields = fields(crate::lower::Owner::Mode);

    // The named variants' own code, and the dispatch that picks it whenever the set matches.
    // The right-hand side's functions are `#[inline(always)]`: the dynamics calls them from two
    // places (the right-hand side and the loads), and with two callers LLVM keeps them out of
    // line, so the 6×6 blocks travel through memory and every `+=` is a load and a store (what
    // inlining them gained is in the CHANGELOG's performance history).
    let mut special_fns = Vec::new();
    let mut vehicle_dispatch = Vec::new();
    let mut forcing_dispatch = Vec::new();
    let mut mode_dispatch: BTreeMap<String, Vec<TokenStream>> = BTreeMap::new();
    let mut eliminate_dispatch: BTreeMap<String, Vec<TokenStream>> = BTreeMap::new();
    let mut factored_dispatch: BTreeMap<String, Vec<TokenStream>> = BTreeMap::new();
    for (vname, mask, l, usual) in specialised {
        let vfn = format_ident!("vehicle_{}", vname);
        let vbody = body(
            graph,
            &tables.inputs,
            &l.vehicle_outputs,
            &|block| match block {
                "m_vv" => quote!(m_vv),
                _ => quote!(f_v),
            },
        );
        let doc = format!(
            "The vehicle's blocks in variant `{vname}`, with its disabled terms compiled out."
        );
        special_fns.push(quote! {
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
        vehicle_dispatch.push(quote!(if selected == #mask { return #vfn(v, m_vv, f_v); }));
        let ffn = format_ident!("vehicle_forcing_{}", vname);
        let forcing: Vec<Output> = l
            .vehicle_outputs
            .iter()
            .filter(|o| o.block == "f_v")
            .cloned()
            .collect();
        let fbody = body(graph, &tables.inputs, &forcing, &|_| quote!(f_v));
        let doc = format!(
            "The vehicle's forcing alone in variant `{vname}`, with its disabled terms compiled out."
        );
        special_fns.push(quote! {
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
        forcing_dispatch.push(quote!(if selected == #mask { return #ffn(v, f_v); }));
        for (index, a) in l.analogies.iter().enumerate() {
            let general =
                emit_special_analogy(graph, tables, a, &vname.to_string(), nv, &mut special_fns);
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
            let key = a.name.to_string();
            let (m, e) = (&general.mode, &general.eliminate);
            let general_factored = match &general.factored {
                Some(x) => quote!(#x(v, md, s, f, e, fac); return true;),
                None => quote!(return false;),
            };
            let (mode_call, elim_call, factored_call) = match usual_copy {
                None => (
                    quote!(if selected == #mask { return #m(v, md, m_vv, f_v); }),
                    quote!(if selected == #mask { return #e(v, md, s, f, e); }),
                    general
                        .factored
                        .as_ref()
                        .map(|_| quote!(if selected == #mask { #general_factored })),
                ),
                Some((check, ua)) => {
                    let special = emit_special_analogy(
                        graph,
                        tables,
                        ua,
                        &format!("{vname}_usual"),
                        nv,
                        &mut special_fns,
                    );
                    let (um, ue) = (&special.mode, &special.eliminate);
                    let usual_factored = match &special.factored {
                        Some(x) => quote!(#x(v, md, s, f, e, fac); return true;),
                        None => quote!(return false;),
                    };
                    (
                        quote!(if selected == #mask { if #check { return #um(v, md, m_vv, f_v); } return #m(v, md, m_vv, f_v); }),
                        quote!(if selected == #mask { if #check { return #ue(v, md, s, f, e); } return #e(v, md, s, f, e); }),
                        Some(
                            quote!(if selected == #mask { if #check { #usual_factored } #general_factored }),
                        ),
                    )
                }
            };
            mode_dispatch
                .entry(key.clone())
                .or_default()
                .push(mode_call);
            eliminate_dispatch
                .entry(key.clone())
                .or_default()
                .push(elim_call);
            if let Some(call) = factored_call {
                factored_dispatch.entry(key).or_default().push(call);
            }
        }
    }

    let vehicle_body = body(
        graph,
        &tables.inputs,
        vehicle_outputs,
        &|block| match block {
            "m_vv" => quote!(m_vv),
            _ => quote!(f_v),
        },
    );
    let vehicle_forcing: Vec<Output> = vehicle_outputs
        .iter()
        .filter(|o| o.block == "f_v")
        .cloned()
        .collect();
    let forcing_body = body(graph, &tables.inputs, &vehicle_forcing, &|_| quote!(f_v));
    // The inputs the vehicle's own mass block reads, in any term set: the dynamics assembles
    // that block once per run, which is right only while these stay constant over a run.
    let mut mass_reads = BTreeSet::new();
    let mut stack: Vec<crate::graph::Id> = vehicle_outputs
        .iter()
        .chain(
            specialised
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
        if let crate::graph::Node::Input(i) = graph.node(id) {
            mass_reads.insert(tables.inputs[*i].field.clone());
        }
        stack.extend(graph.children(id));
    }
    let mass_reads: Vec<String> = mass_reads.into_iter().collect();

    let mut analogy_fns = Vec::new();
    let mut analogy_idents = Vec::new();
    let mut analogy_strs = Vec::new();
    let mut analogy_fn_names = Vec::new();
    let mut elim_fn_names = Vec::new();
    let mut x_fn_names = Vec::new();
    let mut kin_fn_names = Vec::new();
    let mut analogy_docs = Vec::new();
    for AnalogyExpansion {
        name: ident,
        doc,
        outputs,
        position: rho,
        velocity: rho_dot,
        jacobian: jac,
        ..
    } in analogies
    {
        let fn_name = format_ident!("mode_{}", ident);
        let kin_name = format_ident!("kinematics_{}", ident);
        let mode_body = body(graph, &tables.inputs, outputs, &|block| match block {
            "m_vv" => quote!(m_vv),
            "f_v" => quote!(f_v),
            "m_vq" => quote!(out.m_vq),
            "m_qv" => quote!(out.m_qv),
            "m_qq" => quote!(out.m_qq),
            _ => quote!(out.f_q),
        });
        let mut kin_outputs = Vec::new();
        for (r, &id) in rho.iter().enumerate() {
            kin_outputs.push(Output {
                block: "position",
                row: r,
                col: None,
                mask: 0,
                node: id,
            });
        }
        for (r, &id) in rho_dot.iter().enumerate() {
            kin_outputs.push(Output {
                block: "velocity",
                row: r,
                col: None,
                mask: 0,
                node: id,
            });
        }
        for (k, &id) in jac.iter().enumerate() {
            kin_outputs.push(Output {
                block: "jacobian",
                row: k / nq,
                col: Some(k % nq),
                mask: 0,
                node: id,
            });
        }
        let kin_body = body(graph, &tables.inputs, &kin_outputs, &|block| match block {
            "position" => quote!(out.position),
            "velocity" => quote!(out.velocity),
            _ => quote!(out.jacobian),
        });
        let dispatch = mode_dispatch
            .get(&ident.to_string())
            .cloned()
            .unwrap_or_default();
        let elim_dispatch = eliminate_dispatch
            .get(&ident.to_string())
            .cloned()
            .unwrap_or_default();
        let elim_name = format_ident!("eliminate_{}", ident);
        let elim_doc = format!(
            "One `{ident}` mode eliminated into the vehicle rows: adds `M_vv − M_vq M_qq⁻¹ M_qv` to `s` and `f_v − M_vq M_qq⁻¹ f_q` to `f`, and leaves in `e` what back-substitution needs. A named variant runs its closed-form copy; any other set assembles the blocks and eliminates them numerically."
        );
        analogy_fns.push(quote! {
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
        });
        let x_dispatch = factored_dispatch
            .get(&ident.to_string())
            .cloned()
            .unwrap_or_default();
        let x_name = format_ident!("eliminate_factored_{}", ident);
        let x_doc = format!(
            "As `{elim_name}`, also leaving the mode's share of the condensed system in `fac` as factors, `S_j = left rightᵀ` and `F_j = f`, when the term set is a named variant whose share is rank one (or zero); returns whether it did. Otherwise it does nothing and returns false."
        );
        analogy_fns.push(quote! {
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
        });
        x_fn_names.push(x_name);
        let fn_doc = format!(
            "Mass-matrix blocks and forcing of one `{ident}` mode: adds its share of the vehicle rows to `m_vv`/`f_v` and returns its coupling blocks. {doc}"
        );
        let kin_doc = format!(
            "Kinematics of one `{ident}` mode: position ρ(q), velocity ρ̇ relative to B and ∂ρ/∂q."
        );
        let generic_name = format_ident!("{}_generic", fn_name);
        let generic_doc = format!(
            "As `{fn_name}`, always on the run-time path (every term behind its mask test, no named variant's copy): what a test compares the specialised copies with."
        );
        analogy_fns.push(quote! {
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
                #(#dispatch)*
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
                let mut out = ModeKinematics::<T> {
                    position: #na::Vector3::zeros(),
                    velocity: #na::Vector3::zeros(),
                    jacobian: #na::SMatrix::zeros(),
                };
                #kin_body
                out
            }
        });
        analogy_idents.push(format_ident!("{}", camel(&ident.to_string())));
        analogy_strs.push(ident.to_string());
        analogy_fn_names.push(fn_name);
        elim_fn_names.push(elim_name);
        kin_fn_names.push(kin_name);
        analogy_docs.push(if doc.is_empty() {
            format!("The `{ident}` analogy.")
        } else {
            doc.clone()
        });
    }

    let inverse = if nq == 1 {
        quote! {
            let det = c.m_qq[(0, 0)];
            let inv = #na::SMatrix::<T, 1, 1>::new(T::one() / det);
        }
    } else {
        quote! {
            let m = &c.m_qq;
            let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
            let inv_det = T::one() / det;
            let inv = #na::SMatrix::<T, 2, 2>::new(
                m[(1, 1)] * inv_det, -(m[(0, 1)] * inv_det),
                -(m[(1, 0)] * inv_det), m[(0, 0)] * inv_det,
            );
        }
    };
    let coordinate_names: Vec<String> = tables.coordinates.iter().map(|c| c.to_string()).collect();
    let span = Span::call_site();
    let _ = span;
    let model_name = name.to_string();
    let term_list_doc = format!(
        "The toggleable terms of this model, in bit order: {}.",
        term_names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    quote! {
        #(#attrs)*
        #[allow(clippy::all)]
        #vis mod #name {
            #[doc = #term_list_doc]
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
            pub enum Term {
                #( #[doc = #term_docs] #term_idents, )*
            }

            impl Term {
                /// Every term, in bit order.
                pub const ALL: [Term; #term_count] = [#(Term::#term_idents),*];

                /// The term's bit in a [`TermSet`].
                #[inline]
                pub const fn bit(self) -> u64 {
                    match self { #(Term::#term_idents => #term_bits,)* }
                }

                /// The term's name as used in scenario documents.
                pub const fn name(self) -> &'static str {
                    match self { #(Term::#term_idents => #term_names,)* }
                }

                /// Looks a term up by its name.
                pub fn from_name(name: &str) -> Option<Term> {
                    match name { #(#term_names => Some(Term::#term_idents),)* _ => None }
                }

                /// The term's metadata.
                pub const fn info(self) -> &'static #meta::TermInfo {
                    match self { #(Term::#term_idents => &TERMS[#term_indices],)* }
                }
            }

            /// Metadata of every term: name, equation, the equations it enters, description.
            pub const TERMS: [#meta::TermInfo; #term_count] = [
                #( #meta::TermInfo { name: #term_names, equation: #term_eqs, enters: #term_enters, analogies: #term_analogies, part_of: #term_part_of, description: #term_docs }, )*
            ];

            /// A run-time set of enabled terms (one bit per [`Term`]).
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub struct TermSet(u64);

            impl TermSet {
                /// Every term on: the full model.
                pub const ALL: TermSet = TermSet(#all_bits);
                /// Every term off.
                pub const NONE: TermSet = TermSet(0);

                /// The set with exactly these bits (bits beyond the last term are dropped).
                pub const fn from_bits(bits: u64) -> TermSet { TermSet(bits & #all_bits) }
                /// The set's bits.
                pub const fn bits(self) -> u64 { self.0 }
                /// True when `term` is on.
                pub const fn contains(self, term: Term) -> bool { self.0 & term.bit() != 0 }
                /// This set with `term` on.
                pub const fn with(self, term: Term) -> TermSet { TermSet(self.0 | term.bit()) }
                /// This set with `term` off.
                pub const fn without(self, term: Term) -> TermSet { TermSet(self.0 & !term.bit()) }
                /// The enabled terms, in bit order.
                pub fn iter(self) -> impl Iterator<Item = Term> { Term::ALL.into_iter().filter(move |t| self.contains(*t)) }
            }

            /// Where the generated functions read the enabled terms from.
            ///
            /// [`Static`] makes the set a compile-time constant (a model variant whose disabled terms
            /// leave no code); [`TermSet`] is a run-time set. Both run the same code.
            pub trait TermSource: Copy {
                /// The enabled terms' bits.
                fn bits(self) -> u64;
            }

            impl TermSource for TermSet {
                #[inline(always)]
                fn bits(self) -> u64 { self.0 }
            }

            /// A compile-time term set: the model variant with exactly the bits of `MASK`.
            #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
            pub struct Static<const MASK: u64>;

            impl<const MASK: u64> TermSource for Static<MASK> {
                #[inline(always)]
                fn bits(self) -> u64 { MASK }
            }

            #( #[doc = #variant_docs] pub type #variant_types = Static<#variant_bits>; )*

            /// The named compile-time variants.
            pub const VARIANTS: [#meta::VariantInfo; #variant_count] = [
                #( #meta::VariantInfo { name: #variant_json, description: #variant_docs, disabled: #variant_disabled, bits: #variant_bits }, )*
            ];

            /// Name of the model as written in the macro.
            pub const MODEL_NAME: &str = #model_name;
            /// Number of vehicle unknowns (and vehicle equation rows).
            pub const VEHICLE_UNKNOWNS: usize = #nv;
            /// Number of generalized coordinates of one mode.
            pub const MODE_COORDINATES: usize = #nq;
            /// Names of a mode's generalized coordinates.
            pub const COORDINATE_NAMES: [&str; #nq] = [#(#coordinate_names),*];

            /// Known vehicle quantities the dynamics read.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct VehicleInputs<T: #na::Scalar> { #(#vehicle_fields)* }

            /// Known quantities of one mode: parameters, coordinates and their rates.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ModeInputs<T: #na::Scalar> { #(#mode_fields)* }

            /// A mode's coupling blocks: `M_vq` (vehicle rows × mode unknowns), `M_qv`, `M_qq` and `f_q`.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ModeCoupling<T: #na::Scalar> {
                /// Vehicle rows, mode-acceleration columns.
                pub m_vq: #na::SMatrix<T, #nv, #nq>,
                /// Mode rows, vehicle-acceleration columns.
                pub m_qv: #na::SMatrix<T, #nq, #nv>,
                /// Mode rows, mode-acceleration columns.
                pub m_qq: #na::SMatrix<T, #nq, #nq>,
                /// Mode forcing.
                pub f_q: #na::SVector<T, #nq>,
            }

            impl<T: #na::RealField + Copy> ModeCoupling<T> {
                /// All blocks zero.
                pub fn zeros() -> Self {
                    ModeCoupling { m_vq: #na::SMatrix::zeros(), m_qv: #na::SMatrix::zeros(), m_qq: #na::SMatrix::zeros(), f_q: #na::SVector::zeros() }
                }
            }

            /// One mode eliminated into the vehicle rows: what back-substitution needs,
            /// `q̈ = free − gain · u̇_v`.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ModeElimination<T: #na::Scalar> {
                /// `M_qq⁻¹ M_qv`: mode rows, vehicle-acceleration columns.
                pub gain: #na::SMatrix<T, #nq, #nv>,
                /// `M_qq⁻¹ f_q`.
                pub free: #na::SVector<T, #nq>,
                /// `det M_qq`: the elimination means nothing when it vanishes.
                pub det: T,
            }

            impl<T: #na::RealField + Copy> ModeElimination<T> {
                /// All zero.
                pub fn zeros() -> Self {
                    ModeElimination { gain: #na::SMatrix::zeros(), free: #na::SVector::zeros(), det: T::zero() }
                }

                /// The mode's accelerations once the vehicle's `u̇_v` is known.
                #[inline(always)]
                pub fn accelerations(&self, u: &#na::SVector<T, #nv>) -> #na::SVector<T, #nq> {
                    self.free - self.gain * u
                }
            }

            /// Eliminates assembled blocks numerically: `s −= M_vq M_qq⁻¹ M_qv`, `f −= M_vq M_qq⁻¹ f_q`
            /// (the mode's `M_vv` and `f_v` shares are already in `s` and `f`).
            #[inline]
            pub fn eliminate_blocks<T: #na::RealField + Copy>(
                c: &ModeCoupling<T>,
                s: &mut #na::SMatrix<T, #nv, #nv>,
                f: &mut #na::SVector<T, #nv>,
                e: &mut ModeElimination<T>,
            ) {
                #inverse
                e.det = det;
                e.gain = inv * c.m_qv;
                e.free = inv * c.f_q;
                *s -= c.m_vq * e.gain;
                *f -= c.m_vq * e.free;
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
                match analogy { #(Analogy::#analogy_idents => #elim_fn_names(terms, v, md, s, f, e),)* }
            }

            /// A mode's share of the condensed vehicle system as factors:
            /// `S_j = left rightᵀ`, `F_j = f` (see [`eliminate_factored`]).
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ShareFactors<T: #na::Scalar> {
                /// Left factor of `S_j`.
                pub left: #na::SVector<T, #nv>,
                /// Right factor of `S_j`.
                pub right: #na::SVector<T, #nv>,
                /// `F_j = f_v − M_vq M_qq⁻¹ f_q`.
                pub f: #na::SVector<T, #nv>,
            }

            impl<T: #na::RealField + Copy> ShareFactors<T> {
                /// All zero.
                pub fn zeros() -> Self {
                    ShareFactors { left: #na::SVector::zeros(), right: #na::SVector::zeros(), f: #na::SVector::zeros() }
                }

                /// What the mode does to the vehicle once `u̇_v` is known: `F_j − S_j u̇_v`.
                #[inline(always)]
                pub fn load(&self, u: &#na::SVector<T, #nv>) -> #na::SVector<T, #nv> {
                    self.f - self.left * self.right.dot(u)
                }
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
                match analogy { #(Analogy::#analogy_idents => #x_fn_names(terms, v, md, s, f, e, fac),)* }
            }

            /// A mode's kinematics in B.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct ModeKinematics<T: #na::Scalar> {
                /// Mass position ρ(q).
                pub position: #na::Vector3<T>,
                /// Mass velocity relative to B, ρ̇ = J q̇.
                pub velocity: #na::Vector3<T>,
                /// J = ∂ρ/∂q.
                pub jacobian: #na::SMatrix<T, 3, #nq>,
            }

            /// The analogies a mode can use.
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub enum Analogy { #( #[doc = #analogy_docs] #analogy_idents, )* }

            impl Analogy {
                /// The analogy's name as written in the model.
                pub const fn name(self) -> &'static str {
                    match self { #(Analogy::#analogy_idents => #analogy_strs,)* }
                }
            }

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
                match analogy { #(Analogy::#analogy_idents => #analogy_fn_names(terms, v, md, m_vv, f_v),)* }
            }

            /// One mode's kinematics, for the given analogy.
            #[inline]
            pub fn kinematics<T: #na::RealField + Copy>(analogy: Analogy, md: &ModeInputs<T>) -> ModeKinematics<T> {
                match analogy { #(Analogy::#analogy_idents => #kin_fn_names(md),)* }
            }

            #(#analogy_fns)*

            #(#special_fns)*
        }
    }
}

/// What lowering one model produced: the vehicle's outputs, each analogy's, and which equations
/// every term entered.
struct Lowered {
    vehicle_outputs: Vec<Output>,
    analogies: Vec<AnalogyExpansion>,
    enters: BTreeMap<usize, BTreeSet<String>>,
    /// Per term (by bit), the analogies whose mode contributions carry it.
    analogies_of: BTreeMap<usize, BTreeSet<String>>,
}

/// Lowers both blocks. With `fixed` set, term wrappers are resolved on the spot (an enabled term is
/// its expression, a disabled one zero), so nothing is split by term: the code of a named variant.
#[allow(clippy::too_many_lines)]
fn lower_model(
    model: &Model,
    graph: &mut Graph,
    cx: &Ctxt,
    tables: &Tables,
    vehicle_scope: &Scope,
    mode_scope: &Scope,
    fixed: Option<u64>,
) -> Lowered {
    let nv = tables.vehicle_unknowns;
    let nq = tables.coordinates.len();
    // Vehicle block.
    let mut vehicle_rows: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut vehicle_outputs = Vec::new();
    let mut enters: BTreeMap<usize, BTreeSet<String>> = BTreeMap::new();
    let mut analogies_of: BTreeMap<usize, BTreeSet<String>> = BTreeMap::new();
    {
        let mut lowerer = Lowerer::new(graph, cx, tables, &[vehicle_scope], false, fixed);
        let equations = lowerer.run(&model.vehicle.stmts);
        let mut offset = 0;
        let mut kept: Vec<Equation> = Vec::new();
        for (eq, accumulate, name) in equations {
            if accumulate {
                cx.error_spanned(&name, "`+=` adds a mode's contribution to a vehicle equation; use `=` in the vehicle block");
            }
            if vehicle_rows.contains_key(&eq.name) {
                cx.error_spanned(&name, format!("equation `{}` is defined twice", eq.name));
                continue;
            }
            vehicle_rows.insert(eq.name.clone(), (offset, eq.value.rows));
            offset += eq.value.rows;
            kept.push(eq);
        }
        if offset != nv && cx.is_clean() {
            cx.error_spanned(
                &model.name,
                format!(
                    "the vehicle has {nv} unknown scalars but its equations have {offset} rows"
                ),
            );
        }
        for eq in &kept {
            let (row_offset, _) = vehicle_rows[&eq.name];
            note_enters(&eq.value.pieces, &eq.name, &mut enters);
            extract(
                graph,
                cx,
                tables,
                eq,
                &Target {
                    row_offset,
                    mass_blocks: &|u| (u < nv).then_some(("m_vv", u)),
                    force_block: "f_v",
                },
                &mut vehicle_outputs,
            );
        }
    }

    // Mode block, once per analogy.
    let mut analogy_outputs: Vec<AnalogyExpansion> = Vec::new();
    let first_names: Vec<String> = model.mode.analogies[0]
        .lets
        .iter()
        .map(|(n, _)| n.to_string())
        .collect();
    for (index, analogy) in model.mode.analogies.iter().enumerate() {
        // The first analogy is always lowered, so that errors in the shared mode statements are
        // reported with everything else; later ones only if it went through cleanly (otherwise
        // they would repeat the same errors).
        if index > 0 && !cx.is_clean() {
            break;
        }
        let errors_before = cx.count();
        let names: Vec<String> = analogy.lets.iter().map(|(n, _)| n.to_string()).collect();
        for n in &first_names {
            if !names.contains(n) {
                cx.error_spanned(
                    &analogy.name,
                    format!(
                        "analogy `{}` does not define `{n}`, which `{}` defines",
                        analogy.name, model.mode.analogies[0].name
                    ),
                );
            }
        }
        for (n, ident) in names.iter().zip(analogy.lets.iter().map(|(i, _)| i)) {
            if !first_names.contains(n) {
                cx.error_spanned(ident, format!("`{n}` is not defined by analogy `{}`; every analogy must define the same names", model.mode.analogies[0].name));
            }
        }
        if !names.iter().any(|n| n == "position") {
            cx.error_spanned(
                &analogy.name,
                "every analogy must define `position`, the mass location ρ(q) in B",
            );
        }
        if cx.count() > errors_before {
            break;
        }
        let mut lowerer =
            Lowerer::new(graph, cx, tables, &[vehicle_scope, mode_scope], true, fixed);
        for (name, expr) in &analogy.lets {
            lowerer.bind(name, expr);
        }
        let position = lowerer.lookup("position");
        let equations = lowerer.run(&model.mode.stmts);
        drop(lowerer);
        if cx.count() > errors_before {
            break;
        }
        let Some(position) = position else { break };
        if (position.rows, position.cols) != (3, 1) {
            cx.error_spanned(&analogy.name, "`position` must be a 3-vector");
            break;
        }
        // Kinematics: the true position, whatever terms are on.
        let zero = graph.zero();
        let mut rho = vec![zero; 3];
        for ids in position.pieces.values() {
            for (r, &i) in rho.iter_mut().zip(ids) {
                *r = graph.add(*r, i);
            }
        }
        let mut rho_dot = Vec::new();
        let mut jac = Vec::new();
        for &e in &rho {
            let mut terms = Vec::new();
            for (&q, &qd) in tables.coordinate_ids.iter().zip(&tables.rate_ids) {
                let d = graph.derivative(e, q);
                jac.push(d);
                terms.push(graph.mul(d, qd));
            }
            rho_dot.push(graph.add_all(&terms));
        }
        let mut outputs = Vec::new();
        let mut own = 0;
        for (eq, accumulate, name) in &equations {
            if *accumulate {
                let Some(&(row_offset, rows)) = vehicle_rows.get(&eq.name) else {
                    cx.error_spanned(
                        name,
                        format!(
                            "`+=` needs a vehicle equation; the vehicle has: {}",
                            vehicle_rows.keys().cloned().collect::<Vec<_>>().join(", ")
                        ),
                    );
                    continue;
                };
                if rows != eq.value.rows {
                    cx.error_spanned(
                        name,
                        format!(
                            "vehicle equation `{}` has {rows} rows, this contribution has {}",
                            eq.name, eq.value.rows
                        ),
                    );
                    continue;
                }
                note_enters(&eq.value.pieces, &eq.name, &mut enters);
                note_enters(
                    &eq.value.pieces,
                    &analogy.name.to_string(),
                    &mut analogies_of,
                );
                extract(
                    graph,
                    cx,
                    tables,
                    eq,
                    &Target {
                        row_offset,
                        mass_blocks: &|u| {
                            Some(if u < nv {
                                ("m_vv", u)
                            } else {
                                ("m_vq", u - nv)
                            })
                        },
                        force_block: "f_v",
                    },
                    &mut outputs,
                );
            } else {
                own += 1;
                if own > 1 {
                    cx.error_spanned(
                        name,
                        "a mode has exactly one equation of its own (`equation NAME = ...`)",
                    );
                    continue;
                }
                if eq.value.rows != nq {
                    cx.error_spanned(name, format!("the mode's own equation must have one row per coordinate ({nq}), found {}", eq.value.rows));
                    continue;
                }
                note_enters(&eq.value.pieces, &eq.name, &mut enters);
                note_enters(
                    &eq.value.pieces,
                    &analogy.name.to_string(),
                    &mut analogies_of,
                );
                extract(
                    graph,
                    cx,
                    tables,
                    eq,
                    &Target {
                        row_offset: 0,
                        mass_blocks: &|u| {
                            Some(if u < nv {
                                ("m_qv", u)
                            } else {
                                ("m_qq", u - nv)
                            })
                        },
                        force_block: "f_q",
                    },
                    &mut outputs,
                );
            }
        }
        if own == 0 {
            cx.error_spanned(
                &analogy.name,
                "the mode block needs its own equation (`equation NAME = ...;`)",
            );
        }
        analogy_outputs.push(AnalogyExpansion {
            name: analogy.name.clone(),
            doc: analogy.doc.clone(),
            outputs,
            position: rho,
            velocity: rho_dot,
            jacobian: jac,
            elimination: Vec::new(),
            factored: false,
        });
    }
    Lowered {
        vehicle_outputs,
        analogies: analogy_outputs,
        enters,
        analogies_of,
    }
}
