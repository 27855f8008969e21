//! Lowering: DSL expressions become tagged, shaped values on the scalar [`Graph`], and equations
//! become mass-matrix blocks and forcing.
//!
//! A value is a matrix shape plus a set of *pieces*, each tagged with the mask of the terms it
//! came from. Sums merge pieces; products (`*`, `cross`, `dot`) distribute over them and union
//! their masks. So `ρ × a_j`, with `a_j = a_O + euler(ω̇×ρ) + coriolis(2ω×ρ̇) + …`, splits into one
//! piece per term, and switching `euler` off drops its piece from every equation it reached: the
//! mode equation and the reaction on the vehicle alike.
//!
//! Each equation is a residual `R(u̇) = 0` that must be linear in the unknown accelerations `u̇`.
//! Its mass-matrix entries are `∂R/∂u̇ᵢ` and its forcing is `f = −R(0)`, so that `M u̇ = f`.

use crate::ast::{Block, ModeBlock, ShapeKw, Stmt, SymbolDecl};
use crate::ctxt::Ctxt;
use crate::graph::{Func, Graph, Id};
use quote::ToTokens;
use std::collections::{BTreeMap, HashMap};
use syn::{BinOp, Expr, Ident, Lit, UnOp};

/// A shaped, term-tagged value: `rows × cols` scalars (row-major) per term mask.
#[derive(Clone, Debug)]
pub struct Value {
    pub rows: usize,
    pub cols: usize,
    pub pieces: BTreeMap<u64, Vec<Id>>,
}

impl Value {
    fn shape_name(&self) -> String {
        shape_name(self.rows, self.cols)
    }
}

fn shape_name(rows: usize, cols: usize) -> String {
    match (rows, cols) {
        (1, 1) => "a scalar".into(),
        (r, 1) => format!("a {r}-vector"),
        (r, c) => format!("a {r}×{c} matrix"),
    }
}

/// Who owns an input scalar: the vehicle or the mode.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Owner {
    Vehicle,
    Mode,
}

/// One known scalar the generated code reads.
#[derive(Clone, Debug)]
pub struct InputScalar {
    pub owner: Owner,
    pub field: String,
    pub shape: ShapeKw,
    pub row: usize,
    pub col: usize,
}

/// A block's equation: its name, row count, the tagged residual and where it was written.
pub struct Equation {
    pub name: String,
    pub value: Value,
    /// The equation's expression, for errors spanning all of it.
    pub tokens: proc_macro2::TokenStream,
}

/// The shared symbol tables of one model.
pub struct Tables {
    pub inputs: Vec<InputScalar>,
    /// Names of the unknown scalars, vehicle first, then the mode's coordinate accelerations.
    pub unknown_ids: Vec<Id>,
    pub vehicle_unknowns: usize,
    pub coordinates: Vec<Ident>,
    pub coordinate_ids: Vec<Id>,
    pub rate_ids: Vec<Id>,
    pub terms: Vec<String>,
    /// Where each term (by bit) gates its pieces; empty: every term everywhere.
    pub scopes: Vec<TermScope>,
}

/// Where one term gates the pieces it tags (see `ast::TermDecl`).
#[derive(Clone, Debug, Default)]
pub struct TermScope {
    /// `None`: every equation the pieces reach; `Some`: only these.
    pub only: Option<Vec<String>>,
    /// For a second switch: the bit of the term whose pieces it gates (in `only`).
    pub base: Option<usize>,
}

impl Tables {
    /// Whether a term's wrapper must tag its pieces even when the mask is fixed: it is gated in
    /// some equations only, or another term gates its pieces elsewhere. Its pieces are then
    /// resolved per equation, by [`Tables::gate`].
    fn gated_per_equation(&self, bit: usize) -> bool {
        self.scopes.get(bit).is_some_and(|s| s.only.is_some())
            || self.scopes.iter().any(|s| s.base == Some(bit))
    }

    /// A piece's mask as it lands in `equation`: a scoped term's bit is cleared outside its
    /// equations, and each second switch's bit is set where it gates its base's pieces.
    fn gate(&self, mask: u64, equation: &str) -> u64 {
        let mut out = mask;
        for (bit, scope) in self.scopes.iter().enumerate() {
            let here = scope
                .only
                .as_ref()
                .is_none_or(|eqs| eqs.iter().any(|e| e == equation));
            match scope.base {
                None if mask & (1u64 << bit) != 0 && !here => out &= !(1u64 << bit),
                Some(base) if mask & (1u64 << base) != 0 && here => out |= 1u64 << bit,
                _ => {}
            }
        }
        out
    }
}

#[derive(Clone)]
enum Binding {
    Value(Value),
    /// A name whose definition failed: using it reports nothing more.
    Poisoned,
}

/// Lowering context of one block.
pub struct Lowerer<'a> {
    pub graph: &'a mut Graph,
    pub cx: &'a Ctxt,
    pub tables: &'a Tables,
    scope: HashMap<String, Binding>,
    in_mode: bool,
    /// A fixed term mask: wrappers resolve to their expression (term on) or zero (off).
    fixed: Option<u64>,
}

fn declare(
    graph: &mut Graph,
    inputs: &mut Vec<InputScalar>,
    owner: Owner,
    decl: &SymbolDecl,
) -> Value {
    let (rows, cols) = match decl.shape {
        ShapeKw::Scalar => (1, 1),
        ShapeKw::Vec3 => (3, 1),
        ShapeKw::Mat3 => (3, 3),
    };
    let mut ids = Vec::new();
    for row in 0..rows {
        for col in 0..cols {
            let index = inputs.len();
            inputs.push(InputScalar {
                owner,
                field: decl.name.to_string(),
                shape: decl.shape,
                row,
                col,
            });
            ids.push(graph.input(index));
        }
    }
    untagged(rows, cols, ids)
}

fn untagged(rows: usize, cols: usize, ids: Vec<Id>) -> Value {
    let mut pieces = BTreeMap::new();
    pieces.insert(0, ids);
    Value { rows, cols, pieces }
}

/// Initial bindings of a block: name → value.
pub type Scope = Vec<(String, Value)>;

/// Declares every symbol of both blocks; returns the tables and the two initial scopes.
pub fn build_tables(
    graph: &mut Graph,
    cx: &Ctxt,
    vehicle: &Block,
    mode: &ModeBlock,
    terms: Vec<String>,
) -> (Tables, Scope, Scope) {
    let mut inputs = Vec::new();
    let mut vehicle_scope = Vec::new();
    let mut mode_scope = Vec::new();
    let mut seen: HashMap<String, ()> = HashMap::new();
    let mut check_new = |name: &Ident, cx: &Ctxt| {
        let key = name.to_string();
        if seen.insert(key.clone(), ()).is_some() {
            cx.error_spanned(name, format!("`{key}` is declared twice"));
        }
    };
    for decl in &vehicle.known {
        check_new(&decl.name, cx);
        let v = declare(graph, &mut inputs, Owner::Vehicle, decl);
        vehicle_scope.push((decl.name.to_string(), v));
    }
    for decl in &mode.known {
        check_new(&decl.name, cx);
        let v = declare(graph, &mut inputs, Owner::Mode, decl);
        mode_scope.push((decl.name.to_string(), v));
    }
    let mut coordinate_ids = Vec::new();
    let mut rate_ids = Vec::new();
    for (list, suffix) in [(&mut coordinate_ids, ""), (&mut rate_ids, "_dot")] {
        for c in &mode.coordinates {
            if suffix.is_empty() {
                check_new(c, cx);
            }
            let index = inputs.len();
            inputs.push(InputScalar {
                owner: Owner::Mode,
                field: format!("{c}{suffix}"),
                shape: ShapeKw::Scalar,
                row: 0,
                col: 0,
            });
            list.push(graph.input(index));
        }
    }
    for (c, &id) in mode.coordinates.iter().zip(&coordinate_ids) {
        mode_scope.push((c.to_string(), untagged(1, 1, vec![id])));
    }
    let mut unknown_ids = Vec::new();
    for decl in &vehicle.unknown {
        check_new(&decl.name, cx);
        let (rows, cols) = match decl.shape {
            ShapeKw::Scalar => (1, 1),
            ShapeKw::Vec3 => (3, 1),
            ShapeKw::Mat3 => {
                cx.error_spanned(&decl.name, "an unknown must be a scalar or a vec3");
                (3, 1)
            }
        };
        let ids: Vec<Id> = (0..rows * cols)
            .map(|_| {
                let id = graph.unknown(unknown_ids.len());
                unknown_ids.push(id);
                id
            })
            .collect();
        vehicle_scope.push((decl.name.to_string(), untagged(rows, cols, ids)));
    }
    let vehicle_unknowns = unknown_ids.len();
    for _ in &mode.coordinates {
        let id = graph.unknown(unknown_ids.len());
        unknown_ids.push(id);
    }
    let tables = Tables {
        inputs,
        unknown_ids,
        vehicle_unknowns,
        coordinates: mode.coordinates.clone(),
        coordinate_ids,
        rate_ids,
        terms,
        scopes: Vec::new(),
    };
    (tables, vehicle_scope, mode_scope)
}

impl<'a> Lowerer<'a> {
    pub fn new(
        graph: &'a mut Graph,
        cx: &'a Ctxt,
        tables: &'a Tables,
        scopes: &[&[(String, Value)]],
        in_mode: bool,
        fixed: Option<u64>,
    ) -> Self {
        let mut scope = HashMap::new();
        for s in scopes {
            for (name, value) in s.iter() {
                scope.insert(name.clone(), Binding::Value(value.clone()));
            }
        }
        Lowerer {
            graph,
            cx,
            tables,
            scope,
            in_mode,
            fixed,
        }
    }

    /// Binds `name` to the value of `expr` (or poisons it if lowering failed).
    pub fn bind(&mut self, name: &Ident, expr: &Expr) -> Option<Value> {
        let key = name.to_string();
        if self.tables.terms.contains(&key) || BUILTINS.contains(&key.as_str()) {
            self.cx.error_spanned(
                name,
                format!("`{key}` is a term or built-in function name and cannot be redefined"),
            );
        }
        let value = self.lower(expr);
        self.scope.insert(
            key,
            value
                .clone()
                .map(Binding::Value)
                .unwrap_or(Binding::Poisoned),
        );
        value
    }

    /// Looks up an already bound name.
    pub fn lookup(&self, name: &str) -> Option<Value> {
        match self.scope.get(name) {
            Some(Binding::Value(v)) => Some(v.clone()),
            _ => None,
        }
    }

    /// The value as it lands in `equation`: every piece's mask gated for that equation
    /// ([`Tables::gate`]); with a fixed mask, the pieces it disables dropped and the rest untagged.
    fn gated(&mut self, value: Value, equation: &str) -> Value {
        let mut pieces = BTreeMap::new();
        for (mask, ids) in &value.pieces {
            let mask = self.tables.gate(*mask, equation);
            match self.fixed {
                None => add_piece(self.graph, &mut pieces, mask, ids),
                Some(fixed) if mask & !fixed == 0 => add_piece(self.graph, &mut pieces, 0, ids),
                Some(_) => {}
            }
        }
        Value { pieces, ..value }
    }

    /// Runs the block's statements, returning its equations in order.
    pub fn run(&mut self, stmts: &[Stmt]) -> Vec<(Equation, bool, Ident)> {
        let mut equations = Vec::new();
        for stmt in stmts {
            match stmt {
                Stmt::Let { name, expr } => {
                    self.bind(name, expr);
                }
                Stmt::Equation {
                    name,
                    accumulate,
                    expr,
                } => {
                    if let Some(value) = self.lower(expr) {
                        let value = self.gated(value, &name.to_string());
                        if value.cols != 1 {
                            self.cx.error_spanned(
                                expr,
                                format!(
                                    "an equation must be a vector, found {}",
                                    value.shape_name()
                                ),
                            );
                            continue;
                        }
                        equations.push((
                            Equation {
                                name: name.to_string(),
                                value,
                                tokens: expr.to_token_stream(),
                            },
                            *accumulate,
                            name.clone(),
                        ));
                    }
                }
            }
        }
        equations
    }

    fn lower(&mut self, expr: &Expr) -> Option<Value> {
        match expr {
            Expr::Lit(lit) => self.lower_literal(lit),
            Expr::Path(path) => self.lower_path(path),
            Expr::Paren(p) => self.lower(&p.expr),
            Expr::Group(g) => self.lower(&g.expr),
            Expr::Unary(u) => match u.op {
                UnOp::Neg(_) => {
                    let v = self.lower(&u.expr)?;
                    Some(self.negated(&v))
                }
                _ => {
                    self.cx.error_spanned(u, "only unary minus is supported");
                    None
                }
            },
            Expr::Binary(b) => self.lower_binary(b),
            Expr::MethodCall(call) => self.lower_method(call),
            Expr::Call(call) => self.lower_call(call),
            other => {
                self.cx
                    .error_spanned(other, "unsupported expression in an EOM term");
                None
            }
        }
    }

    /// A numeric literal: a constant.
    fn lower_literal(&mut self, lit: &syn::ExprLit) -> Option<Value> {
        let value = match &lit.lit {
            Lit::Int(i) => i.base10_parse::<f64>().ok(),
            Lit::Float(f) => f.base10_parse::<f64>().ok(),
            _ => None,
        };
        match value {
            Some(v) => {
                let id = self.graph.constant(v);
                Some(untagged(1, 1, vec![id]))
            }
            None => {
                self.cx
                    .error_spanned(lit, "only numeric literals are allowed");
                None
            }
        }
    }

    /// A symbol: its binding in scope.
    fn lower_path(&mut self, path: &syn::ExprPath) -> Option<Value> {
        let Some(ident) = path.path.get_ident() else {
            self.cx.error_spanned(path, "expected a symbol name");
            return None;
        };
        let key = ident.to_string();
        match self.scope.get(&key) {
            Some(Binding::Value(v)) => Some(v.clone()),
            Some(Binding::Poisoned) => None,
            None => {
                let hint = if self.tables.terms.contains(&key) {
                    format!("; `{key}` is a term: apply it to an expression, `{key}(...)`")
                } else {
                    String::new()
                };
                self.cx
                    .error_spanned(ident, format!("unknown symbol `{key}`{hint}"));
                None
            }
        }
    }

    /// `−v`, piece by piece.
    fn negated(&mut self, v: &Value) -> Value {
        self.map(v, v.rows, v.cols, |g, x| {
            x.iter().map(|&a| g.neg(a)).collect()
        })
    }

    /// `a + b`, `a − b`, `a * b`, `a / s`.
    fn lower_binary(&mut self, b: &syn::ExprBinary) -> Option<Value> {
        let lhs = self.lower(&b.left);
        let rhs = self.lower(&b.right);
        let (lhs, rhs) = (lhs?, rhs?);
        match b.op {
            BinOp::Add(_) | BinOp::Sub(_) => {
                if (lhs.rows, lhs.cols) != (rhs.rows, rhs.cols) {
                    self.cx.error_spanned(
                        b,
                        format!(
                            "shape mismatch: cannot add {} and {}",
                            lhs.shape_name(),
                            rhs.shape_name()
                        ),
                    );
                    return None;
                }
                let rhs = if matches!(b.op, BinOp::Sub(_)) {
                    self.negated(&rhs)
                } else {
                    rhs
                };
                Some(self.sum(&lhs, &rhs))
            }
            BinOp::Mul(_) => self.multiply(&lhs, &rhs, b),
            BinOp::Div(_) => {
                if (rhs.rows, rhs.cols) != (1, 1) {
                    self.cx.error_spanned(
                        &b.right,
                        format!("can only divide by a scalar, found {}", rhs.shape_name()),
                    );
                    return None;
                }
                let denominator = self.single_piece(&rhs, &b.right, "a divisor")?;
                let d = denominator[0];
                Some(self.map(&lhs, lhs.rows, lhs.cols, |g, x| {
                    x.iter().map(|&a| g.div(a, d)).collect()
                }))
            }
            _ => {
                self.cx
                    .error_spanned(b, "only `+`, `-`, `*` and `/` are supported");
                None
            }
        }
    }

    /// `a.cross(b)`, `a.dot(b)`, `a.transpose()`.
    fn lower_method(&mut self, call: &syn::ExprMethodCall) -> Option<Value> {
        let method = call.method.to_string();
        let receiver = self.lower(&call.receiver);
        let args: Vec<Option<Value>> = call.args.iter().map(|a| self.lower(a)).collect();
        let receiver = receiver?;
        let args: Option<Vec<Value>> = args.into_iter().collect();
        let args = args?;
        match (method.as_str(), args.as_slice()) {
            ("cross", [other]) => {
                if !(receiver.rows == 3 && receiver.cols == 1 && other.rows == 3 && other.cols == 1)
                {
                    self.cx.error_spanned(
                        call,
                        format!(
                            "shape mismatch: `cross` needs two 3-vectors, found {} and {}",
                            receiver.shape_name(),
                            other.shape_name()
                        ),
                    );
                    return None;
                }
                Some(self.bilinear(&receiver, other, 3, 1, cross))
            }
            ("dot", [other]) => {
                if !(receiver.cols == 1 && other.cols == 1 && receiver.rows == other.rows) {
                    self.cx.error_spanned(
                        call,
                        format!(
                            "shape mismatch: `dot` needs two vectors of one length, found {} and {}",
                            receiver.shape_name(),
                            other.shape_name()
                        ),
                    );
                    return None;
                }
                Some(self.bilinear(&receiver, other, 1, 1, |g, a, b| {
                    let products: Vec<Id> = a.iter().zip(b).map(|(&x, &y)| g.mul(x, y)).collect();
                    vec![g.add_all(&products)]
                }))
            }
            ("transpose", []) => {
                let (r, c) = (receiver.rows, receiver.cols);
                Some(self.map(&receiver, c, r, |_, x| {
                    let mut out = Vec::with_capacity(r * c);
                    for j in 0..c {
                        for i in 0..r {
                            out.push(x[i * c + j]);
                        }
                    }
                    out
                }))
            }
            ("cross" | "dot" | "transpose", _) => {
                self.cx
                    .error_spanned(call, format!("wrong number of arguments to `{method}`"));
                None
            }
            _ => {
                self.cx.error_spanned(
                    &call.method,
                    format!("unknown method `{method}`: expected `cross`, `dot` or `transpose`"),
                );
                None
            }
        }
    }

    /// `f(args…)`: a term applied to an expression, or one of the built-in functions.
    fn lower_call(&mut self, call: &syn::ExprCall) -> Option<Value> {
        let Expr::Path(path) = &*call.func else {
            self.cx
                .error_spanned(&call.func, "expected a function name");
            return None;
        };
        let Some(ident) = path.path.get_ident() else {
            self.cx.error_spanned(path, "expected a function name");
            return None;
        };
        let name = ident.to_string();
        let args: Vec<Option<Value>> = call.args.iter().map(|a| self.lower(a)).collect();
        let args: Vec<Value> = args.into_iter().collect::<Option<Vec<_>>>()?;
        if let Some(bit) = self.tables.terms.iter().position(|t| *t == name) {
            return self.apply_term(bit, &args, call);
        }
        match name.as_str() {
            "vec3" => self.call_vec3(&args, call),
            "skew" => self.call_skew(&args, call),
            "sqrt" | "sin" | "cos" => self.call_scalar(&name, &args, call),
            "dt" | "jacobian" => self.call_derivative(ident, &name, &args, call),
            _ => {
                self.cx.error_spanned(
                    ident,
                    format!(
                        "unknown function `{name}`: expected a term name or one of {}",
                        BUILTINS.join(", ")
                    ),
                );
                None
            }
        }
    }

    /// Whether a call has its function's `n` arguments (an error at the call if not).
    fn arity(&self, call: &syn::ExprCall, n: usize, found: usize) -> bool {
        if found != n {
            let name = call.func.to_token_stream().to_string();
            self.cx.error_spanned(
                call,
                format!("`{name}` takes {n} argument(s), found {found}"),
            );
            false
        } else {
            true
        }
    }

    /// `term(expr)`: the expression's pieces tagged with the term's bit (or, in a named
    /// variant's pass, the expression itself or nothing).
    fn apply_term(&mut self, bit: usize, args: &[Value], call: &syn::ExprCall) -> Option<Value> {
        if !self.arity(call, 1, args.len()) {
            return None;
        }
        let name = &self.tables.terms[bit];
        if let Some(base) = self.tables.scopes.get(bit).and_then(|s| s.base) {
            self.cx.error_spanned(
                call,
                format!(
                    "`{name}` switches the pieces of `{}` in some equations; it has no wrapper of its own: write `{}(…)`",
                    self.tables.terms[base], self.tables.terms[base]
                ),
            );
            return None;
        }
        let arg = &args[0];
        if let Some(mask) = self.fixed.filter(|_| !self.tables.gated_per_equation(bit)) {
            return Some(if mask & (1u64 << bit) != 0 {
                arg.clone()
            } else {
                Value {
                    rows: arg.rows,
                    cols: arg.cols,
                    pieces: BTreeMap::new(),
                }
            });
        }
        let mut pieces = BTreeMap::new();
        for (mask, ids) in &arg.pieces {
            add_piece(self.graph, &mut pieces, mask | (1u64 << bit), ids);
        }
        Some(Value {
            rows: arg.rows,
            cols: arg.cols,
            pieces,
        })
    }

    /// `vec3(a, b, c)` of three scalars.
    fn call_vec3(&mut self, args: &[Value], call: &syn::ExprCall) -> Option<Value> {
        if !self.arity(call, 3, args.len()) {
            return None;
        }
        for (arg, expr) in args.iter().zip(&call.args) {
            if (arg.rows, arg.cols) != (1, 1) {
                self.cx.error_spanned(
                    expr,
                    format!(
                        "shape mismatch: `vec3` takes scalars, found {}",
                        arg.shape_name()
                    ),
                );
                return None;
            }
        }
        // vec3(a, b, c) = a·e₁ + b·e₂ + c·e₃, so tags distribute per component.
        let zero = self.graph.zero();
        let mut pieces = BTreeMap::new();
        for (k, arg) in args.iter().enumerate() {
            for (mask, ids) in &arg.pieces {
                let mut v = vec![zero; 3];
                v[k] = ids[0];
                add_piece(self.graph, &mut pieces, *mask, &v);
            }
        }
        Some(Value {
            rows: 3,
            cols: 1,
            pieces,
        })
    }

    /// `skew(v)`: the cross-product matrix of a 3-vector.
    fn call_skew(&mut self, args: &[Value], call: &syn::ExprCall) -> Option<Value> {
        if !self.arity(call, 1, args.len()) {
            return None;
        }
        let a = &args[0];
        if (a.rows, a.cols) != (3, 1) {
            self.cx.error_spanned(
                call,
                format!(
                    "shape mismatch: `skew` takes a 3-vector, found {}",
                    a.shape_name()
                ),
            );
            return None;
        }
        Some(self.map(a, 3, 3, |g, x| {
            let z = g.zero();
            let (nx, ny, nz) = (g.neg(x[0]), g.neg(x[1]), g.neg(x[2]));
            vec![z, nz, x[1], x[2], z, nx, ny, x[0], z]
        }))
    }

    /// `sqrt`, `sin`, `cos` of a scalar with one piece.
    fn call_scalar(&mut self, name: &str, args: &[Value], call: &syn::ExprCall) -> Option<Value> {
        if !self.arity(call, 1, args.len()) {
            return None;
        }
        let a = &args[0];
        if (a.rows, a.cols) != (1, 1) {
            self.cx.error_spanned(
                call,
                format!(
                    "shape mismatch: `{name}` takes a scalar, found {}",
                    a.shape_name()
                ),
            );
            return None;
        }
        let func = match name {
            "sqrt" => Func::Sqrt,
            "sin" => Func::Sin,
            _ => Func::Cos,
        };
        let ids = self.single_piece(a, &call.args[0], &format!("the argument of `{name}`"))?;
        let mask = *a.pieces.keys().next().unwrap_or(&0);
        let id = self.graph.call(func, ids[0]);
        let mut pieces = BTreeMap::new();
        add_piece(self.graph, &mut pieces, mask, &[id]);
        Some(Value {
            rows: 1,
            cols: 1,
            pieces,
        })
    }

    /// `dt(expr)` and `jacobian(v)`: along a mode's coordinates, in the `mode` block only.
    fn call_derivative(
        &mut self,
        ident: &Ident,
        name: &str,
        args: &[Value],
        call: &syn::ExprCall,
    ) -> Option<Value> {
        if !self.in_mode {
            self.cx.error_spanned(ident, format!("`{name}` differentiates along a mode's coordinates and is only available in the `mode` block"));
            return None;
        }
        if !self.arity(call, 1, args.len()) {
            return None;
        }
        let a = &args[0];
        if name == "dt" {
            Some(self.map(a, a.rows, a.cols, |g, x| {
                x.iter()
                    .map(|&e| time_derivative(g, self.tables, e))
                    .collect()
            }))
        } else {
            if a.cols != 1 {
                self.cx.error_spanned(
                    call,
                    format!(
                        "shape mismatch: `jacobian` takes a vector, found {}",
                        a.shape_name()
                    ),
                );
                return None;
            }
            let n = self.tables.coordinate_ids.len();
            Some(self.map(a, a.rows, n, |g, x| {
                let mut out = Vec::new();
                for &e in x {
                    for &q in &self.tables.coordinate_ids {
                        out.push(g.derivative(e, q));
                    }
                }
                out
            }))
        }
    }

    /// The value's only piece; an error if the value mixes differently tagged terms.
    fn single_piece(&mut self, v: &Value, at: &Expr, what: &str) -> Option<Vec<Id>> {
        match v.pieces.len() {
            0 => Some(vec![self.graph.zero(); v.rows * v.cols]),
            1 => v.pieces.values().next().cloned(),
            _ => {
                self.cx.error_spanned(
                    at,
                    format!("{what} mixes differently tagged terms; a nonlinear function cannot be split by term"),
                );
                None
            }
        }
    }

    fn map(
        &mut self,
        v: &Value,
        rows: usize,
        cols: usize,
        mut f: impl FnMut(&mut Graph, &[Id]) -> Vec<Id>,
    ) -> Value {
        let mut pieces = BTreeMap::new();
        for (mask, ids) in &v.pieces {
            let out = f(self.graph, ids);
            add_piece(self.graph, &mut pieces, *mask, &out);
        }
        Value { rows, cols, pieces }
    }

    fn sum(&mut self, a: &Value, b: &Value) -> Value {
        let mut pieces = a.pieces.clone();
        for (mask, ids) in &b.pieces {
            add_piece(self.graph, &mut pieces, *mask, ids);
        }
        Value {
            rows: a.rows,
            cols: a.cols,
            pieces,
        }
    }

    fn bilinear(
        &mut self,
        a: &Value,
        b: &Value,
        rows: usize,
        cols: usize,
        mut f: impl FnMut(&mut Graph, &[Id], &[Id]) -> Vec<Id>,
    ) -> Value {
        let mut pieces = BTreeMap::new();
        for (ma, va) in &a.pieces {
            for (mb, vb) in &b.pieces {
                let out = f(self.graph, va, vb);
                add_piece(self.graph, &mut pieces, ma | mb, &out);
            }
        }
        Value { rows, cols, pieces }
    }

    fn multiply(&mut self, a: &Value, b: &Value, at: &syn::ExprBinary) -> Option<Value> {
        if (a.rows, a.cols) == (1, 1) || (b.rows, b.cols) == (1, 1) {
            let (s, m, scalar_first) = if (a.rows, a.cols) == (1, 1) {
                (a, b, true)
            } else {
                (b, a, false)
            };
            return Some(self.bilinear(s, m, m.rows, m.cols, |g, sv, mv| {
                let _ = scalar_first;
                mv.iter().map(|&x| g.mul(sv[0], x)).collect()
            }));
        }
        if a.cols != b.rows {
            self.cx.error_spanned(
                at,
                format!(
                    "shape mismatch: cannot multiply {} by {}",
                    a.shape_name(),
                    b.shape_name()
                ),
            );
            return None;
        }
        let (n, k, m) = (a.rows, a.cols, b.cols);
        Some(self.bilinear(a, b, n, m, |g, x, y| {
            let mut out = Vec::with_capacity(n * m);
            for i in 0..n {
                for j in 0..m {
                    let products: Vec<Id> =
                        (0..k).map(|l| g.mul(x[i * k + l], y[l * m + j])).collect();
                    out.push(g.add_all(&products));
                }
            }
            out
        }))
    }
}

/// Built-in function names of the DSL.
pub const BUILTINS: &[&str] = &["vec3", "skew", "sqrt", "sin", "cos", "dt", "jacobian"];

fn add_piece(graph: &mut Graph, pieces: &mut BTreeMap<u64, Vec<Id>>, mask: u64, ids: &[Id]) {
    if ids.iter().all(|&i| graph.is_zero(i)) {
        return;
    }
    match pieces.get_mut(&mask) {
        Some(existing) => {
            for (e, &i) in existing.iter_mut().zip(ids) {
                *e = graph.add(*e, i);
            }
            if existing.iter().all(|&i| graph.is_zero(i)) {
                pieces.remove(&mask);
            }
        }
        None => {
            pieces.insert(mask, ids.to_vec());
        }
    }
}

fn cross(g: &mut Graph, a: &[Id], b: &[Id]) -> Vec<Id> {
    let component = |g: &mut Graph, i: usize, j: usize| {
        let p = g.mul(a[i], b[j]);
        let q = g.mul(a[j], b[i]);
        g.sub(p, q)
    };
    vec![component(g, 1, 2), component(g, 2, 0), component(g, 0, 1)]
}

/// `d/dt e = Σₖ (∂e/∂qₖ) q̇ₖ + (∂e/∂q̇ₖ) q̈ₖ`, with `q̈ₖ` the mode's unknown accelerations.
fn time_derivative(g: &mut Graph, tables: &Tables, e: Id) -> Id {
    let mut terms = Vec::new();
    for (k, (&q, &qd)) in tables
        .coordinate_ids
        .iter()
        .zip(&tables.rate_ids)
        .enumerate()
    {
        let dq = g.derivative(e, q);
        terms.push(g.mul(dq, qd));
        let dqd = g.derivative(e, qd);
        let qdd = tables.unknown_ids[tables.vehicle_unknowns + k];
        terms.push(g.mul(dqd, qdd));
    }
    g.add_all(&terms)
}

/// One output of a generated function: `target[(row, col)] += node` when the mask's terms are on.
#[derive(Clone, Debug)]
pub struct Output {
    pub block: &'static str,
    pub row: usize,
    pub col: Option<usize>,
    pub mask: u64,
    pub node: Id,
}

/// Where an equation's rows go: their first row in the output blocks, the mass block of the
/// vehicle's unknowns and that of a mode's (`None`: the equation may not involve a mode's, as in
/// the vehicle block), and the forcing block.
#[derive(Clone, Copy)]
pub struct Target {
    pub row_offset: usize,
    pub vehicle_block: &'static str,
    pub mode_block: Option<&'static str>,
    pub force_block: &'static str,
}

impl Target {
    /// The mass block and column of unknown `u`: the vehicle's `nv` unknowns come first.
    fn column(&self, u: usize, nv: usize) -> Option<(&'static str, usize)> {
        if u < nv {
            Some((self.vehicle_block, u))
        } else {
            self.mode_block.map(|block| (block, u - nv))
        }
    }
}

/// Splits equation rows into mass-matrix entries and forcing.
///
/// `rows` maps each residual row to (block of its forcing, row in that block); `columns` maps each
/// unknown index to (mass block, column). Reports a term that is not linear in the unknowns.
pub fn extract(
    graph: &mut Graph,
    cx: &Ctxt,
    tables: &Tables,
    equation: &Equation,
    target: &Target,
    outputs: &mut Vec<Output>,
) {
    let Target {
        row_offset,
        force_block,
        ..
    } = *target;
    let term_names = &tables.terms;
    let mut reported = false;
    for (mask, ids) in &equation.value.pieces {
        for (r, &node) in ids.iter().enumerate() {
            for (u, &unknown) in tables.unknown_ids.iter().enumerate() {
                let coefficient = graph.derivative(node, unknown);
                if graph.is_zero(coefficient) {
                    continue;
                }
                if graph.has_unknown(coefficient) {
                    if !reported {
                        let names: Vec<&str> = (0..64)
                            .filter(|b| mask & (1u64 << b) != 0)
                            .map(|b| term_names[b].as_str())
                            .collect();
                        let from = if names.is_empty() {
                            "its untagged part".to_string()
                        } else {
                            format!("the part from term(s) {}", names.join(", "))
                        };
                        cx.error_spanned(
                            &equation.tokens,
                            format!(
                                "equation `{}` is not linear in the unknown accelerations: {from} multiplies unknowns together",
                                equation.name
                            ),
                        );
                        reported = true;
                    }
                    continue;
                }
                match target.column(u, tables.vehicle_unknowns) {
                    Some((block, col)) => outputs.push(Output {
                        block,
                        row: row_offset + r,
                        col: Some(col),
                        mask: *mask,
                        node: coefficient,
                    }),
                    None => {
                        cx.error_spanned(
                            &equation.tokens,
                            format!(
                                "equation `{}` involves an unknown it cannot reach",
                                equation.name
                            ),
                        );
                    }
                }
            }
            let rest = graph.zero_unknowns(node);
            let forcing = graph.neg(rest);
            if !graph.is_zero(forcing) {
                outputs.push(Output {
                    block: force_block,
                    row: row_offset + r,
                    col: None,
                    mask: *mask,
                    node: forcing,
                });
            }
        }
    }
}
