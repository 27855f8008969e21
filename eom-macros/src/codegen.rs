//! Code generation: turns extracted outputs into Rust generic over `T: RealField + Copy`.
//!
//! Every DAG node a function needs becomes one `let`, in id order (children are always older than
//! their parents). Outputs are grouped by term mask; each group runs under
//! `if bits & MASK == MASK`, and the `let`s that only that group uses live inside its block. With a
//! [`Static`] term source the mask is a constant, so disabled groups vanish from the machine code;
//! with a run-time `TermSet` the very same code runs with a real branch — hence the two give
//! bit-identical numbers.

use crate::graph::{Graph, Id, Node, remove_all};
use crate::lower::{InputScalar, Output, Owner};
use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Where a node is used: by one mask group only, or by several.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Use {
    Group(u64),
    Shared,
}

/// Local variable name of an input scalar.
pub fn input_local(input: &InputScalar) -> Ident {
    let prefix = match input.owner {
        Owner::Vehicle => "v",
        Owner::Mode => "md",
    };
    match input.shape {
        crate::ast::ShapeKw::Scalar => format_ident!("{}_{}", prefix, input.field),
        crate::ast::ShapeKw::Vec3 => format_ident!("{}_{}_{}", prefix, input.field, input.row),
        crate::ast::ShapeKw::Mat3 => {
            format_ident!("{}_{}_{}{}", prefix, input.field, input.row, input.col)
        }
    }
}

/// The expression that reads an input scalar from the function's arguments.
fn input_source(input: &InputScalar) -> TokenStream {
    let owner = match input.owner {
        Owner::Vehicle => quote!(v),
        Owner::Mode => quote!(md),
    };
    let field = Ident::new(&input.field, Span::call_site());
    let (row, col) = (input.row, input.col);
    match input.shape {
        crate::ast::ShapeKw::Scalar => quote!(#owner.#field),
        crate::ast::ShapeKw::Vec3 => quote!(#owner.#field[#row]),
        crate::ast::ShapeKw::Mat3 => quote!(#owner.#field[(#row, #col)]),
    }
}

struct Emitter<'a> {
    graph: &'a Graph,
    inputs: &'a [InputScalar],
    consts: BTreeSet<Id>,
    used_inputs: BTreeSet<usize>,
    /// Products already emitted (as `let`s), with their factors and scope, in id order.
    products: Vec<(Id, &'a [Id], Use)>,
}

impl Emitter<'_> {
    fn reference(&mut self, id: Id) -> TokenStream {
        match self.graph.node(id) {
            Node::Input(i) => {
                self.used_inputs.insert(*i);
                let name = input_local(&self.inputs[*i]);
                quote!(#name)
            }
            Node::Const(_) => {
                self.consts.insert(id);
                let name = format_ident!("k{}", id);
                quote!(#name)
            }
            Node::Unknown(_) => unreachable!("outputs never depend on unknowns"),
            _ => {
                let name = format_ident!("t{}", id);
                quote!(#name)
            }
        }
    }

    /// A product's factors, with the largest products already computed in scope reused:
    /// `m·y·(1/s)·x` becomes `t_k · x` when `t_k = m·y·(1/s)` exists. Products are flattened in
    /// the graph (for canonical order and cancellation), so without this every product would be
    /// multiplied out again from its leaves.
    fn factor_refs(&mut self, id: Id, factors: &[Id], scope: Use) -> Vec<TokenStream> {
        let mut rest: Vec<Id> = factors.to_vec();
        let mut parts = Vec::new();
        while rest.len() > 2 {
            let best = self
                .products
                .iter()
                .filter(|(p, fs, u)| {
                    *p < id && fs.len() < rest.len() && (*u == Use::Shared || *u == scope)
                })
                .filter_map(|(p, fs, _)| remove_all(&rest, fs).map(|r| (*p, fs.len(), r)))
                .max_by_key(|(p, len, _)| (*len, std::cmp::Reverse(*p)));
            match best {
                Some((p, _, r)) => {
                    parts.push(self.reference(p));
                    rest = r;
                }
                None => break,
            }
        }
        parts.extend(rest.iter().map(|&t| self.reference(t)));
        parts
    }

    fn expression(&mut self, id: Id, scope: Use) -> TokenStream {
        match self.graph.node(id).clone() {
            Node::Add(terms) => {
                let parts: Vec<TokenStream> = terms.iter().map(|&t| self.reference(t)).collect();
                quote!(#(#parts)+*)
            }
            Node::Mul(factors) => {
                if self.graph.as_const(factors[0]) == Some(-1.0) {
                    let parts = self.factor_refs(id, &factors[1..], scope);
                    if parts.len() == 1 {
                        let p = &parts[0];
                        quote!(-#p)
                    } else {
                        let product = join_product(&parts);
                        quote!(-(#product))
                    }
                } else {
                    let parts = self.factor_refs(id, &factors, scope);
                    join_product(&parts)
                }
            }
            Node::Div(a, b) => {
                let (a, b) = (self.reference(a), self.reference(b));
                quote!(#a / #b)
            }
            Node::Call(func, a) => {
                let a = self.reference(a);
                let f = Ident::new(func.name(), Span::call_site());
                quote!(<T as ::eom_core::__private::nalgebra::ComplexField>::#f(#a))
            }
            Node::Const(_) | Node::Input(_) | Node::Unknown(_) => self.reference(id),
        }
    }
}

fn join_product(parts: &[TokenStream]) -> TokenStream {
    let mut iter = parts.iter();
    let first = iter.next().expect("a product has factors");
    let mut out = quote!(#first);
    for p in iter {
        out = quote!(#out * #p);
    }
    out
}

fn is_leaf(node: &Node) -> bool {
    matches!(node, Node::Const(_) | Node::Input(_) | Node::Unknown(_))
}

/// The body of one generated function: `let`s, then the masked accumulation blocks.
///
/// `target(block)` gives the tokens of the place an output block lives (`m_vv`, `out.m_qq`, …).
pub fn body(
    graph: &Graph,
    inputs: &[InputScalar],
    outputs: &[Output],
    target: &dyn Fn(&str) -> TokenStream,
) -> TokenStream {
    body_assigning(graph, inputs, outputs, target, &[])
}

/// As [`body`], with the outputs of the `assigned` blocks written with `=` instead of `+=`.
pub fn body_assigning(
    graph: &Graph,
    inputs: &[InputScalar],
    outputs: &[Output],
    target: &dyn Fn(&str) -> TokenStream,
    assigned: &[&str],
) -> TokenStream {
    let mut groups: BTreeMap<u64, Vec<&Output>> = BTreeMap::new();
    for o in outputs {
        groups.entry(o.mask).or_default().push(o);
    }
    // Mark which group(s) use each node.
    let mut usage: HashMap<Id, Use> = HashMap::new();
    for (&mask, outs) in &groups {
        let mut stack: Vec<Id> = outs.iter().map(|o| o.node).collect();
        let mut seen = BTreeSet::new();
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            let mark = if mask == 0 {
                Use::Shared
            } else {
                Use::Group(mask)
            };
            usage
                .entry(id)
                .and_modify(|u| {
                    if *u != mark {
                        *u = Use::Shared
                    }
                })
                .or_insert(mark);
            stack.extend(graph.children(id));
        }
    }
    let mut emitter = Emitter {
        graph,
        inputs,
        consts: BTreeSet::new(),
        used_inputs: BTreeSet::new(),
        products: Vec::new(),
    };
    let mut ordered: Vec<(&Id, &Use)> = usage.iter().collect();
    ordered.sort_by_key(|(id, _)| **id);
    let mut shared_lets = Vec::new();
    let mut group_lets: BTreeMap<u64, Vec<TokenStream>> = BTreeMap::new();
    for (&id, &u) in ordered {
        if is_leaf(graph.node(id)) {
            continue;
        }
        let name = format_ident!("t{}", id);
        let expr = emitter.expression(id, u);
        if let Node::Mul(factors) = graph.node(id) {
            emitter.products.push((id, factors.as_slice(), u));
        }
        let stmt = quote!(let #name: T = #expr;);
        match u {
            Use::Shared => shared_lets.push(stmt),
            Use::Group(mask) => group_lets.entry(mask).or_default().push(stmt),
        }
    }
    let mut blocks = Vec::new();
    for (&mask, outs) in &groups {
        let assignments: Vec<TokenStream> = outs
            .iter()
            .map(|o| {
                let place = target(o.block);
                let value = emitter.reference(o.node);
                let row = o.row;
                match (o.col, assigned.contains(&o.block)) {
                    (Some(col), false) => quote!(#place[(#row, #col)] += #value;),
                    (None, false) => quote!(#place[#row] += #value;),
                    (Some(col), true) => quote!(#place[(#row, #col)] = #value;),
                    (None, true) if crate::eliminate::SCALAR_BLOCKS.contains(&o.block) => {
                        quote!(#place = #value;)
                    }
                    (None, true) => quote!(#place[#row] = #value;),
                }
            })
            .collect();
        let lets = group_lets.remove(&mask).unwrap_or_default();
        if mask == 0 {
            blocks.push(quote!(#(#lets)* #(#assignments)*));
        } else {
            blocks.push(quote! {
                if bits & #mask == #mask {
                    #(#lets)*
                    #(#assignments)*
                }
            });
        }
    }
    let input_lets: Vec<TokenStream> = emitter
        .used_inputs
        .iter()
        .map(|&i| {
            let name = input_local(&inputs[i]);
            let source = input_source(&inputs[i]);
            quote!(let #name: T = #source;)
        })
        .collect();
    let const_lets: Vec<TokenStream> = emitter
        .consts
        .iter()
        .map(|&id| {
            let name = format_ident!("k{}", id);
            let value = graph.as_const(id).expect("constant node");
            quote!(let #name: T = ::eom_core::__private::nalgebra::convert::<f64, T>(#value);)
        })
        .collect();
    quote! {
        let bits: u64 = terms.bits();
        let _ = bits;
        #(#input_lets)*
        #(#const_lets)*
        #(#shared_lets)*
        #(#blocks)*
    }
}

/// `snake_case` → `CamelCase`.
pub fn camel(name: &str) -> String {
    name.split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            match c.next() {
                Some(first) => first.to_uppercase().collect::<String>() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}
