//! The scalar expression graph: the symbolic engine behind the DSL.
//!
//! Every vector and matrix in the DSL is lowered to scalar nodes of one hash-consed DAG. Building a
//! node simplifies it on the spot — constants fold, `0·x = 0`, `1·x = x`, sums and products are
//! flattened and put in a canonical order, and like terms are collected (`x·y − y·x = 0`, hence
//! `a×a = 0`). Hash-consing makes every common subexpression a single node, so the generated code
//! computes it once. Node ids are handed out in creation order, which is deterministic, so the same
//! model always expands to the same code.

use std::collections::{BTreeMap, HashMap};

/// Index of a node in the [`Graph`].
pub type Id = usize;

/// Scalar functions the DSL provides.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, PartialOrd, Ord)]
pub enum Func {
    Sqrt,
    Sin,
    Cos,
}

impl Func {
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
        }
    }
}

/// One scalar node.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// A constant, stored by its bit pattern so that nodes can be hashed.
    Const(u64),
    /// A known input scalar (index into the model's input table).
    Input(usize),
    /// An unknown acceleration scalar (index into the model's unknown table).
    Unknown(usize),
    /// Sum of at least two nodes, sorted by id.
    Add(Vec<Id>),
    /// Product of at least two nodes, sorted by id; a constant factor, if any, comes first.
    Mul(Vec<Id>),
    /// Quotient.
    Div(Id, Id),
    /// A scalar function of one argument.
    Call(Func, Id),
}

/// The hash-consed DAG.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
    derivative_memo: HashMap<(Id, Id), Id>,
    zeroed_memo: HashMap<Id, Id>,
    unknown_memo: HashMap<Id, bool>,
}

impl Graph {
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id]
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    pub fn constant(&mut self, value: f64) -> Id {
        // Normalise -0.0 so that 0 has one node.
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Node::Const(value.to_bits()))
    }

    pub fn zero(&mut self) -> Id {
        self.constant(0.0)
    }

    pub fn one(&mut self) -> Id {
        self.constant(1.0)
    }

    pub fn input(&mut self, index: usize) -> Id {
        self.intern(Node::Input(index))
    }

    pub fn unknown(&mut self, index: usize) -> Id {
        self.intern(Node::Unknown(index))
    }

    /// The constant value of a node, if it is one.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.nodes[id] {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    pub fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    /// Splits a node into (constant coefficient, the rest) for collecting like terms.
    fn split_coefficient(&mut self, id: Id) -> (f64, Option<Id>) {
        match self.nodes[id].clone() {
            Node::Const(bits) => (f64::from_bits(bits), None),
            Node::Mul(factors) => match self.as_const(factors[0]) {
                Some(c) => {
                    let rest: Vec<Id> = factors[1..].to_vec();
                    let core = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.intern(Node::Mul(rest))
                    };
                    (c, Some(core))
                }
                None => (1.0, Some(id)),
            },
            _ => (1.0, Some(id)),
        }
    }

    /// Sum of any number of nodes, simplified.
    pub fn add_all(&mut self, terms: &[Id]) -> Id {
        let mut flat = Vec::new();
        for &t in terms {
            match &self.nodes[t] {
                Node::Add(inner) => flat.extend(inner.iter().copied()),
                _ => flat.push(t),
            }
        }
        let mut constant = 0.0;
        let mut collected: BTreeMap<Id, f64> = BTreeMap::new();
        for t in flat {
            let (c, core) = self.split_coefficient(t);
            match core {
                None => constant += c,
                Some(core) => *collected.entry(core).or_insert(0.0) += c,
            }
        }
        let mut out = Vec::new();
        for (core, c) in collected {
            if c == 0.0 {
                continue;
            }
            out.push(self.scale(c, core));
        }
        if constant != 0.0 {
            out.push(self.constant(constant));
        }
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => {
                if let Some(factored) = self.factor_common(&out) {
                    return factored;
                }
                out.sort_unstable();
                self.intern(Node::Add(out))
            }
        }
    }

    /// The non-constant factors of a term, as a sorted list (the term itself if not a product).
    fn factors_of(&self, id: Id) -> Vec<Id> {
        match &self.nodes[id] {
            Node::Mul(fs) => fs
                .iter()
                .copied()
                .filter(|&f| self.as_const(f).is_none())
                .collect(),
            _ => vec![id],
        }
    }

    /// `m·a + m·b + m = m·(a + b + 1)`: a factor common to every term of a sum is taken out, so
    /// that it can cancel against a reciprocal (a mass in `M_qq` against the same mass in
    /// `M_qv`) and is multiplied once.
    fn factor_common(&mut self, terms: &[Id]) -> Option<Id> {
        let mut common = self.factors_of(terms[0]);
        for &t in &terms[1..] {
            if common.is_empty() {
                return None;
            }
            let mut fs = self.factors_of(t);
            common.retain(|c| match fs.iter().position(|f| f == c) {
                Some(k) => {
                    fs.swap_remove(k);
                    true
                }
                None => false,
            });
        }
        if common.is_empty() {
            return None;
        }
        let rest: Vec<Id> = terms
            .iter()
            .map(|&t| {
                let (c, _) = self.split_coefficient(t);
                let mut fs = remove_all(&self.factors_of(t), &common)
                    .expect("the common factors are in every term");
                fs.push(self.constant(c));
                self.mul_all(&fs)
            })
            .collect();
        let inner = self.add_all(&rest);
        common.push(inner);
        Some(self.mul_all(&common))
    }

    /// `c · x` for a constant `c`.
    pub fn scale(&mut self, c: f64, x: Id) -> Id {
        let k = self.constant(c);
        self.mul_all(&[k, x])
    }

    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.add_all(&[a, b])
    }

    pub fn neg(&mut self, a: Id) -> Id {
        self.scale(-1.0, a)
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add_all(&[a, nb])
    }

    /// Product of any number of nodes, simplified.
    pub fn mul_all(&mut self, factors: &[Id]) -> Id {
        let mut flat = Vec::new();
        for &f in factors {
            match &self.nodes[f] {
                Node::Mul(inner) => flat.extend(inner.iter().copied()),
                _ => flat.push(f),
            }
        }
        let mut coefficient = 1.0;
        let mut rest = Vec::new();
        for f in flat {
            match self.as_const(f) {
                Some(c) => coefficient *= c,
                None => rest.push(f),
            }
        }
        if coefficient == 0.0 {
            return self.zero();
        }
        self.cancel_reciprocals(&mut rest);
        rest.sort_unstable();
        if rest.is_empty() {
            return self.constant(coefficient);
        }
        if coefficient == 1.0 && rest.len() == 1 {
            return rest[0];
        }
        // A constant times a sum is kept as a product: distributing it would duplicate work.
        let mut out = Vec::with_capacity(rest.len() + 1);
        if coefficient != 1.0 {
            out.push(self.constant(coefficient));
        }
        out.extend(rest);
        self.intern(Node::Mul(out))
    }

    /// Cancels the factors of a product against its reciprocal factors: `m·m·x·(1/(m·m)) = x`.
    /// Only exact factor matches cancel (a nonzero denominator is the caller's premise, as it is
    /// for every quotient the model writes).
    fn cancel_reciprocals(&mut self, factors: &mut Vec<Id>) {
        let mut i = 0;
        while i < factors.len() {
            let Node::Div(numerator, denominator) = self.nodes[factors[i]].clone() else {
                i += 1;
                continue;
            };
            if self.as_const(numerator) != Some(1.0) {
                i += 1;
                continue;
            }
            let mut remaining = match &self.nodes[denominator] {
                Node::Mul(fs) if self.as_const(fs[0]).is_none() => fs.clone(),
                _ => vec![denominator],
            };
            let mut others: Vec<Id> = factors
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != i)
                .map(|(_, &f)| f)
                .collect();
            let before = remaining.len();
            remaining.retain(|d| match others.iter().position(|o| o == d) {
                Some(k) => {
                    others.swap_remove(k);
                    false
                }
                None => true,
            });
            if remaining.len() == before {
                i += 1;
                continue;
            }
            if !remaining.is_empty() {
                let one = self.one();
                let d = self.mul_all(&remaining);
                others.push(self.div(one, d));
            }
            *factors = others;
            i = 0;
        }
    }

    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.mul_all(&[a, b])
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.is_zero(a) {
            return self.zero();
        }
        // (c₁ a′) / (c₂ b′) = (c₁/c₂) · (a′ / b′): constant factors never stay in a quotient.
        let (ca, ra) = self.split_coefficient(a);
        let (cb, rb) = self.split_coefficient(b);
        if let (Some(ra), Some(rb)) = (ra, rb)
            && (ca != 1.0 || cb != 1.0)
            && cb != 0.0
        {
            let q = self.div(ra, rb);
            return self.scale(ca / cb, q);
        }
        if let (None, Some(rb)) = (ra, rb)
            && cb != 1.0
            && cb != 0.0
        {
            let one = self.one();
            let q = self.div(one, rb);
            return self.scale(ca / cb, q);
        }
        match (self.as_const(a), self.as_const(b)) {
            (_, Some(1.0)) => a,
            (_, Some(-1.0)) => self.neg(a),
            (Some(x), Some(y)) if y != 0.0 => self.constant(x / y),
            // a / b = a · (1/b): every quotient by the same denominator shares one division, and
            // the reciprocal can cancel against factors of `a` (see `cancel_reciprocals`).
            (Some(1.0), _) => self.intern(Node::Div(a, b)),
            _ => {
                let one = self.one();
                let reciprocal = self.intern(Node::Div(one, b));
                self.mul(a, reciprocal)
            }
        }
    }

    pub fn call(&mut self, func: Func, a: Id) -> Id {
        if let Some(x) = self.as_const(a) {
            let value = match func {
                Func::Sqrt => x.sqrt(),
                Func::Sin => x.sin(),
                Func::Cos => x.cos(),
            };
            if value.is_finite() {
                return self.constant(value);
            }
        }
        self.intern(Node::Call(func, a))
    }

    /// `∂ node / ∂ var`, where `var` is an `Input` or `Unknown` node.
    pub fn derivative(&mut self, id: Id, var: Id) -> Id {
        if id == var {
            return self.one();
        }
        if let Some(&d) = self.derivative_memo.get(&(id, var)) {
            return d;
        }
        let d = match self.nodes[id].clone() {
            Node::Const(_) | Node::Input(_) | Node::Unknown(_) => self.zero(),
            Node::Add(terms) => {
                let ds: Vec<Id> = terms.iter().map(|&t| self.derivative(t, var)).collect();
                self.add_all(&ds)
            }
            Node::Mul(factors) => {
                let mut sum = Vec::new();
                for i in 0..factors.len() {
                    let di = self.derivative(factors[i], var);
                    if self.is_zero(di) {
                        continue;
                    }
                    let mut product = vec![di];
                    product.extend(
                        factors
                            .iter()
                            .enumerate()
                            .filter(|&(j, _)| j != i)
                            .map(|(_, &f)| f),
                    );
                    sum.push(self.mul_all(&product));
                }
                self.add_all(&sum)
            }
            Node::Div(a, b) => {
                let da = self.derivative(a, var);
                let db = self.derivative(b, var);
                let first = self.div(da, b);
                if self.is_zero(db) {
                    first
                } else {
                    // d(a/b) = da/b − (a/b)·db/b
                    let q = self.div(a, b);
                    let qdb = self.mul(q, db);
                    let second = self.div(qdb, b);
                    self.sub(first, second)
                }
            }
            Node::Call(func, a) => {
                let da = self.derivative(a, var);
                if self.is_zero(da) {
                    self.zero()
                } else {
                    match func {
                        // d√a = da / (2√a)
                        Func::Sqrt => {
                            let two_root = self.scale(2.0, id);
                            self.div(da, two_root)
                        }
                        Func::Sin => {
                            let c = self.call(Func::Cos, a);
                            self.mul(c, da)
                        }
                        Func::Cos => {
                            let s = self.call(Func::Sin, a);
                            let ms = self.neg(s);
                            self.mul(ms, da)
                        }
                    }
                }
            }
        };
        self.derivative_memo.insert((id, var), d);
        d
    }

    /// The node with every unknown set to zero.
    pub fn zero_unknowns(&mut self, id: Id) -> Id {
        if let Some(&z) = self.zeroed_memo.get(&id) {
            return z;
        }
        let z = match self.nodes[id].clone() {
            Node::Const(_) | Node::Input(_) => id,
            Node::Unknown(_) => self.zero(),
            Node::Add(terms) => {
                let zs: Vec<Id> = terms.iter().map(|&t| self.zero_unknowns(t)).collect();
                self.add_all(&zs)
            }
            Node::Mul(factors) => {
                let zs: Vec<Id> = factors.iter().map(|&t| self.zero_unknowns(t)).collect();
                self.mul_all(&zs)
            }
            Node::Div(a, b) => {
                let (za, zb) = (self.zero_unknowns(a), self.zero_unknowns(b));
                self.div(za, zb)
            }
            Node::Call(func, a) => {
                let za = self.zero_unknowns(a);
                self.call(func, za)
            }
        };
        self.zeroed_memo.insert(id, z);
        z
    }

    /// True when the node depends on any unknown.
    pub fn has_unknown(&mut self, id: Id) -> bool {
        if let Some(&b) = self.unknown_memo.get(&id) {
            return b;
        }
        let b = match self.nodes[id].clone() {
            Node::Const(_) | Node::Input(_) => false,
            Node::Unknown(_) => true,
            Node::Add(children) | Node::Mul(children) => {
                children.iter().any(|&c| self.has_unknown(c))
            }
            Node::Div(a, b) => self.has_unknown(a) || self.has_unknown(b),
            Node::Call(_, a) => self.has_unknown(a),
        };
        self.unknown_memo.insert(id, b);
        b
    }

    /// True when the node is identically zero once every product of sums is multiplied out:
    /// `m(a+y)² − m(a² + 2ay + y²)` is, though the graph keeps it factored. Gives up (false)
    /// past `limit` monomials.
    pub fn expands_to_zero(&self, id: Id, limit: usize) -> bool {
        self.expand(id, limit).is_some_and(|p| p.is_empty())
    }

    /// The node as a sum of monomials (sorted factor lists of non-sum, non-product nodes) with
    /// their coefficients; `None` past `limit` monomials.
    fn expand(&self, id: Id, limit: usize) -> Option<BTreeMap<Vec<Id>, f64>> {
        let mut out = BTreeMap::new();
        match &self.nodes[id] {
            Node::Const(bits) => {
                let c = f64::from_bits(*bits);
                if c != 0.0 {
                    out.insert(Vec::new(), c);
                }
            }
            Node::Add(terms) => {
                for &t in terms {
                    for (m, c) in self.expand(t, limit)? {
                        *out.entry(m).or_insert(0.0) += c;
                    }
                    out.retain(|_, c| *c != 0.0);
                    if out.len() > limit {
                        return None;
                    }
                }
            }
            Node::Mul(factors) => {
                out.insert(Vec::new(), 1.0);
                for &f in factors {
                    let e = self.expand(f, limit)?;
                    let mut next = BTreeMap::new();
                    for (ma, ca) in &out {
                        for (mb, cb) in &e {
                            let mut m: Vec<Id> = ma.iter().chain(mb).copied().collect();
                            m.sort_unstable();
                            self.cancel_in_monomial(&mut m);
                            *next.entry(m).or_insert(0.0) += ca * cb;
                        }
                    }
                    next.retain(|_, c: &mut f64| *c != 0.0);
                    if next.len() > limit {
                        return None;
                    }
                    out = next;
                }
            }
            _ => {
                out.insert(vec![id], 1.0);
            }
        }
        Some(out)
    }

    /// Cancels `x · (1/x)` (and `x·y · 1/(x·y)`) inside one sorted monomial.
    fn cancel_in_monomial(&self, m: &mut Vec<Id>) {
        let mut i = 0;
        while i < m.len() {
            if let Node::Div(n, d) = &self.nodes[m[i]]
                && self.as_const(*n) == Some(1.0)
            {
                let ds = match &self.nodes[*d] {
                    Node::Mul(fs) if self.as_const(fs[0]).is_none() => fs.clone(),
                    _ => vec![*d],
                };
                let div = m.remove(i);
                match remove_all(m, &ds) {
                    Some(rest) => {
                        *m = rest;
                        i = 0;
                        continue;
                    }
                    None => m.insert(i, div),
                }
            }
            i += 1;
        }
    }

    /// The value of every node at one point (`inputs` by input index, unknowns at zero), in one
    /// pass in id order: children are always older than their parents.
    pub fn eval_all(&self, inputs: &[f64]) -> Vec<f64> {
        let mut values: Vec<f64> = Vec::with_capacity(self.nodes.len());
        for node in &self.nodes {
            let value = match node {
                Node::Const(bits) => f64::from_bits(*bits),
                Node::Input(i) => inputs[*i],
                Node::Unknown(_) => 0.0,
                Node::Add(c) => c.iter().map(|&x| values[x]).sum(),
                Node::Mul(c) => c.iter().map(|&x| values[x]).product(),
                Node::Div(a, b) => values[*a] / values[*b],
                Node::Call(f, a) => match f {
                    Func::Sqrt => values[*a].sqrt(),
                    Func::Sin => values[*a].sin(),
                    Func::Cos => values[*a].cos(),
                },
            };
            values.push(value);
        }
        values
    }

    /// The direct children of a node.
    pub fn children(&self, id: Id) -> Vec<Id> {
        match &self.nodes[id] {
            Node::Const(_) | Node::Input(_) | Node::Unknown(_) => Vec::new(),
            Node::Add(c) | Node::Mul(c) => c.clone(),
            Node::Div(a, b) => vec![*a, *b],
            Node::Call(_, a) => vec![*a],
        }
    }
}

/// `of − sub` as multisets, when `sub ⊂ of` (the rest in `of`'s order).
pub(crate) fn remove_all(of: &[Id], sub: &[Id]) -> Option<Vec<Id>> {
    let mut rest = of.to_vec();
    for s in sub {
        let k = rest.iter().position(|r| r == s)?;
        rest.remove(k);
    }
    Some(rest)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn like_terms_cancel_and_cross_of_self_vanishes() {
        let mut g = Graph::default();
        let (a, b) = (g.input(0), g.input(1));
        let ab = g.mul(a, b);
        let ba = g.mul(b, a);
        assert_eq!(ab, ba, "products are canonical");
        let difference = g.sub(ab, ba);
        assert!(g.is_zero(difference));
        let two_a = g.add(a, a);
        let two = g.constant(2.0);
        assert_eq!(g.node(two_a), &Node::Mul(vec![two, a]));
    }

    #[test]
    fn reciprocal_factors_cancel() {
        let mut g = Graph::default();
        let (m, x) = (g.input(0), g.input(1));
        let one = g.one();
        let mm = g.mul(m, m);
        let inv = g.div(one, mm);
        let product = g.mul_all(&[m, x, inv, m]);
        assert_eq!(product, x, "m·x·m/(m·m) = x");
        let partial = g.mul_all(&[m, x, inv]);
        let inv_m = g.div(one, m);
        assert_eq!(partial, g.mul(x, inv_m), "m·x/(m·m) = x/m");
        // The Schur complement of a diagonal block vanishes exactly: m − m·m·(1/(m·m))·m = 0.
        let correction = g.mul_all(&[m, m, inv, m]);
        let difference = g.sub(m, correction);
        assert!(g.is_zero(difference));
    }

    #[test]
    fn a_factor_common_to_every_term_is_taken_out_and_cancels() {
        let mut g = Graph::default();
        let (m, a, b) = (g.input(0), g.input(1), g.input(2));
        let (ma, mb) = (g.mul(m, a), g.mul(m, b));
        let three_mb = g.scale(3.0, mb);
        let sum = g.add_all(&[ma, three_mb, m]);
        let one = g.one();
        let inner = {
            let three_b = g.scale(3.0, b);
            g.add_all(&[a, three_b, one])
        };
        assert_eq!(sum, g.mul(m, inner), "m·a + 3m·b + m = m·(a + 3b + 1)");
        // A mass in every entry of a block cancels against the same mass in its determinant.
        let mm = g.mul(m, m);
        let inv = g.div(one, mm);
        let quotient = g.mul_all(&[sum, m, inv]);
        assert_eq!(quotient, inner, "(m·(a + 3b + 1))·m/(m·m): no mass left");
        // Terms without a common factor are left alone.
        let plain = g.add(ma, b);
        assert!(matches!(g.node(plain), Node::Add(_)));
        let values = [2.0, 5.0, 7.0];
        assert!((eval(&g, sum, &values) - (10.0 + 42.0 + 2.0)).abs() < 1e-12);
    }

    #[test]
    fn expansion_finds_zeros_the_factored_form_hides() {
        let mut g = Graph::default();
        let (m, a, y) = (g.input(0), g.input(1), g.input(2));
        let s = g.add(a, y);
        let square = g.mul_all(&[m, s, s]);
        let (aa, ay, yy) = (
            g.mul_all(&[m, a, a]),
            g.mul_all(&[m, a, y]),
            g.mul_all(&[m, y, y]),
        );
        let two_ay = g.scale(2.0, ay);
        let expanded = g.add_all(&[aa, two_ay, yy]);
        let difference = g.sub(square, expanded);
        assert!(!g.is_zero(difference), "the graph keeps products of sums");
        assert!(g.expands_to_zero(difference, 64));
        assert!(!g.expands_to_zero(square, 64));
        assert!(!g.expands_to_zero(difference, 1), "gives up past the limit");
    }

    #[test]
    fn zero_and_one_laws_fold() {
        let mut g = Graph::default();
        let x = g.input(0);
        let zero = g.zero();
        let one = g.one();
        let product = g.mul(x, zero);
        assert!(g.is_zero(product));
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.add(x, zero), x);
        let c = g.constant(3.0);
        let d = g.constant(4.0);
        let cd = g.mul(c, d);
        assert_eq!(g.as_const(cd), Some(12.0));
    }

    #[test]
    fn derivative_of_square_root_matches_the_chain_rule() {
        // s = sqrt(L² − y²); ds/dy = −y/s
        let mut g = Graph::default();
        let (l, y) = (g.input(0), g.input(1));
        let l2 = g.mul(l, l);
        let y2 = g.mul(y, y);
        let inner = g.sub(l2, y2);
        let s = g.call(Func::Sqrt, inner);
        let ds = g.derivative(s, y);
        // Evaluate at L = 2, y = 1.2: −1.2/1.6 = −0.75
        let value = eval(&g, ds, &[2.0, 1.2]);
        assert!((value + 0.75).abs() < 1e-15, "{value}");
    }

    pub(crate) fn eval(g: &Graph, id: Id, inputs: &[f64]) -> f64 {
        g.eval_all(inputs)[id]
    }
}
