//! The whole expansion: check the declarations, lower both blocks (once per analogy for the
//! mode), extract mass-matrix blocks and forcing, and emit the model module.

use crate::ast::Model;
use crate::ctxt::Ctxt;
use crate::graph::{Graph, Id};
use crate::lower::{Equation, Lowerer, Scope, Tables, Target, TermScope, build_tables, extract};
use crate::lowered::{AnalogyExpansion, Lowered, Specialised, variant_bits};
use proc_macro2::TokenStream;
use quote::quote;
use std::collections::{BTreeMap, BTreeSet};
use syn::Ident;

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
    Ok(crate::emit::Emit {
        model: &model,
        graph: &graph,
        tables: &tables,
        term_names: &term_names,
        lowered: &lowered,
        specialised: &specialised,
        nv,
        nq,
    }
    .module())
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

/// Lowers both blocks. With `fixed` set, term wrappers are resolved on the spot (an enabled term is
/// its expression, a disabled one zero), so nothing is split by term: the code of a named variant.
fn lower_model(
    model: &Model,
    graph: &mut Graph,
    cx: &Ctxt,
    tables: &Tables,
    vehicle_scope: &Scope,
    mode_scope: &Scope,
    fixed: Option<u64>,
) -> Lowered {
    let mut lowered = Lowered {
        vehicle_outputs: Vec::new(),
        analogies: Vec::new(),
        enters: BTreeMap::new(),
        analogies_of: BTreeMap::new(),
    };
    let pass = Pass {
        model,
        cx,
        tables,
        vehicle_scope,
        mode_scope,
        fixed,
    };
    let vehicle_rows = pass.vehicle(graph, &mut lowered);
    for (index, analogy) in model.mode.analogies.iter().enumerate() {
        // The first analogy is always lowered, so that errors in the shared mode statements are
        // reported with everything else; later ones only if it went through cleanly (otherwise
        // they would repeat the same errors).
        if index > 0 && !cx.is_clean() {
            break;
        }
        match pass.analogy(graph, analogy, &vehicle_rows, &mut lowered) {
            Some(expansion) => lowered.analogies.push(expansion),
            None => break,
        }
    }
    lowered
}

/// Each vehicle equation's first row and row count, by name.
type VehicleRows = BTreeMap<String, (usize, usize)>;

/// One lowering pass over the model (the tagged one, or a named variant's with `fixed`).
struct Pass<'a> {
    model: &'a Model,
    cx: &'a Ctxt,
    tables: &'a Tables,
    vehicle_scope: &'a Scope,
    mode_scope: &'a Scope,
    fixed: Option<u64>,
}

impl Pass<'_> {
    /// The vehicle block: its equations' rows, and their blocks into `lowered`.
    fn vehicle(&self, graph: &mut Graph, lowered: &mut Lowered) -> VehicleRows {
        let (cx, tables) = (self.cx, self.tables);
        let nv = tables.vehicle_unknowns;
        let mut vehicle_rows = VehicleRows::new();
        let mut lowerer = Lowerer::new(graph, cx, tables, &[self.vehicle_scope], false, self.fixed);
        let equations = lowerer.run(&self.model.vehicle.stmts);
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
                &self.model.name,
                format!(
                    "the vehicle has {nv} unknown scalars but its equations have {offset} rows"
                ),
            );
        }
        for eq in &kept {
            let (row_offset, _) = vehicle_rows[&eq.name];
            note_enters(&eq.value.pieces, &eq.name, &mut lowered.enters);
            extract(
                graph,
                cx,
                tables,
                eq,
                &Target {
                    row_offset,
                    vehicle_block: "m_vv",
                    mode_block: None,
                    force_block: "f_v",
                },
                &mut lowered.vehicle_outputs,
            );
        }
        vehicle_rows
    }

    /// Every analogy defines the same names as the first, and `position` among them; false
    /// (with the errors reported) if not.
    fn same_names(&self, analogy: &crate::ast::Analogy) -> bool {
        let (cx, first) = (self.cx, &self.model.mode.analogies[0]);
        let errors_before = cx.count();
        let first_names: Vec<String> = first.lets.iter().map(|(n, _)| n.to_string()).collect();
        let names: Vec<String> = analogy.lets.iter().map(|(n, _)| n.to_string()).collect();
        for n in &first_names {
            if !names.contains(n) {
                cx.error_spanned(
                    &analogy.name,
                    format!(
                        "analogy `{}` does not define `{n}`, which `{}` defines",
                        analogy.name, first.name
                    ),
                );
            }
        }
        for (n, ident) in names.iter().zip(analogy.lets.iter().map(|(i, _)| i)) {
            if !first_names.contains(n) {
                cx.error_spanned(ident, format!("`{n}` is not defined by analogy `{}`; every analogy must define the same names", first.name));
            }
        }
        if !names.iter().any(|n| n == "position") {
            cx.error_spanned(
                &analogy.name,
                "every analogy must define `position`, the mass location ρ(q) in B",
            );
        }
        cx.count() == errors_before
    }

    /// The mode block for one analogy: its blocks and kinematics; `None` (with the errors
    /// reported) where the analogy cannot be lowered.
    fn analogy(
        &self,
        graph: &mut Graph,
        analogy: &crate::ast::Analogy,
        vehicle_rows: &VehicleRows,
        lowered: &mut Lowered,
    ) -> Option<AnalogyExpansion> {
        let cx = self.cx;
        let errors_before = cx.count();
        if !self.same_names(analogy) {
            return None;
        }
        let mut lowerer = Lowerer::new(
            graph,
            cx,
            self.tables,
            &[self.vehicle_scope, self.mode_scope],
            true,
            self.fixed,
        );
        for (name, expr) in &analogy.lets {
            lowerer.bind(name, expr);
        }
        let position = lowerer.lookup("position");
        let equations = lowerer.run(&self.model.mode.stmts);
        drop(lowerer);
        if cx.count() > errors_before {
            return None;
        }
        let position = position?;
        if (position.rows, position.cols) != (3, 1) {
            cx.error_spanned(&analogy.name, "`position` must be a 3-vector");
            return None;
        }
        let [rho, rho_dot, jac] = self.kinematics(graph, &position);
        let mut outputs = Vec::new();
        let mut own = 0;
        for (eq, accumulate, name) in &equations {
            let target = if *accumulate {
                self.contribution(eq, name, vehicle_rows)
            } else {
                own += 1;
                self.own_equation(eq, name, own)
            };
            let Some(target) = target else { continue };
            note_enters(&eq.value.pieces, &eq.name, &mut lowered.enters);
            note_enters(
                &eq.value.pieces,
                &analogy.name.to_string(),
                &mut lowered.analogies_of,
            );
            extract(graph, cx, self.tables, eq, &target, &mut outputs);
        }
        if own == 0 {
            cx.error_spanned(
                &analogy.name,
                "the mode block needs its own equation (`equation NAME = ...;`)",
            );
        }
        Some(AnalogyExpansion {
            name: analogy.name.clone(),
            doc: analogy.doc.clone(),
            outputs,
            position: rho,
            velocity: rho_dot,
            jacobian: jac,
            elimination: Vec::new(),
            factored: false,
        })
    }

    /// The mode's kinematics from its `position`, whatever terms are on: ρ(q) (every piece
    /// summed), ρ̇ = J q̇, and J = ∂ρ/∂q by rows.
    fn kinematics(&self, graph: &mut Graph, position: &crate::lower::Value) -> [Vec<Id>; 3] {
        let zero = graph.zero();
        let mut rho = vec![zero; 3];
        for ids in position.pieces.values() {
            for (r, &i) in rho.iter_mut().zip(ids) {
                *r = graph.add(*r, i);
            }
        }
        let (mut rho_dot, mut jac) = (Vec::new(), Vec::new());
        for &e in &rho {
            let mut terms = Vec::new();
            for (&q, &qd) in self.tables.coordinate_ids.iter().zip(&self.tables.rate_ids) {
                let d = graph.derivative(e, q);
                jac.push(d);
                terms.push(graph.mul(d, qd));
            }
            rho_dot.push(graph.add_all(&terms));
        }
        [rho, rho_dot, jac]
    }

    /// Where a mode's `+=` contribution to a vehicle equation goes: that equation's rows, its
    /// vehicle columns into `m_vv` and its mode columns into `m_vq`.
    fn contribution(
        &self,
        eq: &Equation,
        name: &Ident,
        vehicle_rows: &VehicleRows,
    ) -> Option<Target> {
        let Some(&(row_offset, rows)) = vehicle_rows.get(&eq.name) else {
            self.cx.error_spanned(
                name,
                format!(
                    "`+=` needs a vehicle equation; the vehicle has: {}",
                    vehicle_rows.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            );
            return None;
        };
        if rows != eq.value.rows {
            self.cx.error_spanned(
                name,
                format!(
                    "vehicle equation `{}` has {rows} rows, this contribution has {}",
                    eq.name, eq.value.rows
                ),
            );
            return None;
        }
        Some(Target {
            row_offset,
            vehicle_block: "m_vv",
            mode_block: Some("m_vq"),
            force_block: "f_v",
        })
    }

    /// Where the mode's own equation goes (`own` counts them: a mode has one): its vehicle
    /// columns into `m_qv`, its mode columns into `m_qq`.
    fn own_equation(&self, eq: &Equation, name: &Ident, own: usize) -> Option<Target> {
        let nq = self.tables.coordinates.len();
        if own > 1 {
            self.cx.error_spanned(
                name,
                "a mode has exactly one equation of its own (`equation NAME = ...`)",
            );
            return None;
        }
        if eq.value.rows != nq {
            self.cx.error_spanned(
                name,
                format!(
                    "the mode's own equation must have one row per coordinate ({nq}), found {}",
                    eq.value.rows
                ),
            );
            return None;
        }
        Some(Target {
            row_offset: 0,
            vehicle_block: "m_qv",
            mode_block: Some("m_qq"),
            force_block: "f_q",
        })
    }
}
