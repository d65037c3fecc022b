//! The expression DAG: hash-consed nodes with constant folding and algebraic simplification.
//!
//! Every node is created through [`Dag::add`], which first simplifies (folds constants, drops
//! `x * 1`, `x + 0`, `x * 0`, double negations, ...) and then looks the node up in a hash table,
//! so equal sub-expressions are one node: common-subexpression elimination is a property of
//! the graph, not a separate pass. Node ids are created in topological order (a node only
//! refers to older ids), which the differentiation and emission passes rely on.

use std::collections::HashMap;

/// Index of a node in a [`Dag`].
pub type NodeId = u32;

/// A unary operation on one `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unary {
    Neg,
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Sqrt,
    Tanh,
    Abs,
    Signum,
}

/// A binary operation on two `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Binary {
    Add,
    Sub,
    Mul,
    Div,
    Powf,
    Atan2,
    Min,
    Max,
}

/// One node of the expression graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, stored as its bit pattern so that nodes hash and compare exactly.
    Const(u64),
    /// Input variable number `n` (flat index over x, then u, then p).
    Var(u32),
    Unary(Unary, NodeId),
    Binary(Binary, NodeId, NodeId),
    /// `a.powi(n)`.
    Powi(NodeId, i32),
    /// `if a < b { t } else { e }` (used for the derivatives of `min` and `max`).
    IfLt(NodeId, NodeId, NodeId, NodeId),
}

/// A hash-consed expression graph.
#[derive(Debug, Clone, Default)]
pub struct Dag {
    nodes: Vec<Node>,
    index: HashMap<Node, NodeId>,
}

impl Dag {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The node behind an id.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id as usize]
    }

    /// The value of a constant node, `None` for any other node.
    pub fn constant(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    fn is_const(&self, id: NodeId, v: f64) -> bool {
        self.constant(id) == Some(v)
    }

    /// A constant node. `-0.0` is stored as `0.0` so that zeros are recognised structurally.
    pub fn num(&mut self, v: f64) -> NodeId {
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Const(v.to_bits()))
    }

    /// Input variable number `n`.
    pub fn var(&mut self, n: u32) -> NodeId {
        self.intern(Node::Var(n))
    }

    fn intern(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = NodeId::try_from(self.nodes.len()).expect("expression graph exceeds u32 nodes");
        self.nodes.push(node);
        self.index.insert(node, id);
        id
    }

    /// A unary node, simplified.
    pub fn unary(&mut self, op: Unary, a: NodeId) -> NodeId {
        if let Some(c) = self.constant(a) {
            return self.num(eval_unary(op, c));
        }
        match (op, self.node(a)) {
            (Unary::Neg, Node::Unary(Unary::Neg, inner)) => return inner,
            (Unary::Neg, Node::Binary(Binary::Sub, x, y)) => return self.binary(Binary::Sub, y, x),
            (Unary::Abs, Node::Unary(Unary::Abs | Unary::Sqrt | Unary::Exp, _)) => return a,
            _ => {}
        }
        self.intern(Node::Unary(op, a))
    }

    /// A binary node, simplified.
    pub fn binary(&mut self, op: Binary, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.constant(a), self.constant(b)) {
            return self.num(eval_binary(op, x, y));
        }
        match op {
            Binary::Add => {
                if self.is_const(a, 0.0) {
                    return b;
                }
                if self.is_const(b, 0.0) {
                    return a;
                }
                if let Node::Unary(Unary::Neg, nb) = self.node(b) {
                    return self.binary(Binary::Sub, a, nb);
                }
                if let Node::Unary(Unary::Neg, na) = self.node(a) {
                    return self.binary(Binary::Sub, b, na);
                }
            }
            Binary::Sub => {
                if self.is_const(b, 0.0) {
                    return a;
                }
                if self.is_const(a, 0.0) {
                    return self.unary(Unary::Neg, b);
                }
                if a == b {
                    return self.num(0.0);
                }
                if let Node::Unary(Unary::Neg, nb) = self.node(b) {
                    return self.binary(Binary::Add, a, nb);
                }
            }
            Binary::Mul => {
                if self.is_const(a, 0.0) || self.is_const(b, 0.0) {
                    return self.num(0.0);
                }
                if self.is_const(a, 1.0) {
                    return b;
                }
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(a, -1.0) {
                    return self.unary(Unary::Neg, b);
                }
                if self.is_const(b, -1.0) {
                    return self.unary(Unary::Neg, a);
                }
                if let (Node::Unary(Unary::Neg, na), Node::Unary(Unary::Neg, nb)) =
                    (self.node(a), self.node(b))
                {
                    return self.binary(Binary::Mul, na, nb);
                }
            }
            Binary::Div => {
                if self.is_const(a, 0.0) {
                    return self.num(0.0);
                }
                if self.is_const(b, 1.0) {
                    return a;
                }
                if self.is_const(b, -1.0) {
                    return self.unary(Unary::Neg, a);
                }
                if a == b {
                    return self.num(1.0);
                }
            }
            Binary::Powf => {
                if let Some(e) = self.constant(b) {
                    if e.fract() == 0.0 && e.abs() <= 64.0 {
                        return self.powi(a, e as i32);
                    }
                }
            }
            Binary::Min | Binary::Max => {
                if a == b {
                    return a;
                }
            }
            Binary::Atan2 => {}
        }
        let (a, b) = if matches!(op, Binary::Add | Binary::Mul) && b < a {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node::Binary(op, a, b))
    }

    /// `a.powi(n)`, simplified.
    pub fn powi(&mut self, a: NodeId, n: i32) -> NodeId {
        if let Some(c) = self.constant(a) {
            return self.num(c.powi(n));
        }
        match n {
            0 => self.num(1.0),
            1 => a,
            _ => self.intern(Node::Powi(a, n)),
        }
    }

    /// `if a < b { t } else { e }`, simplified.
    pub fn if_lt(&mut self, a: NodeId, b: NodeId, t: NodeId, e: NodeId) -> NodeId {
        if t == e {
            return t;
        }
        if let (Some(x), Some(y)) = (self.constant(a), self.constant(b)) {
            return if x < y { t } else { e };
        }
        self.intern(Node::IfLt(a, b, t, e))
    }

    /// Shorthands used by the differentiation rules.
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Add, a, b)
    }
    /// `a - b`.
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Sub, a, b)
    }
    /// `a * b`.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Mul, a, b)
    }
    /// `a / b`.
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Div, a, b)
    }
    /// `-a`.
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.unary(Unary::Neg, a)
    }

    /// Marks every node reachable from `roots`; returns one flag per node.
    pub fn live(&self, roots: impl IntoIterator<Item = NodeId>) -> Vec<bool> {
        let mut live = vec![false; self.nodes.len()];
        for r in roots {
            live[r as usize] = true;
        }
        for id in (0..self.nodes.len()).rev() {
            if !live[id] {
                continue;
            }
            for c in children(self.nodes[id]) {
                live[c as usize] = true;
            }
        }
        live
    }
}

/// The operands of a node.
pub fn children(node: Node) -> impl Iterator<Item = NodeId> {
    let (arr, n): ([NodeId; 4], usize) = match node {
        Node::Const(_) | Node::Var(_) => ([0; 4], 0),
        Node::Unary(_, a) | Node::Powi(a, _) => ([a, 0, 0, 0], 1),
        Node::Binary(_, a, b) => ([a, b, 0, 0], 2),
        Node::IfLt(a, b, t, e) => ([a, b, t, e], 4),
    };
    arr.into_iter().take(n)
}

/// Evaluates a unary operation exactly as the emitted `f64` code would.
pub fn eval_unary(op: Unary, a: f64) -> f64 {
    match op {
        Unary::Neg => -a,
        Unary::Sin => a.sin(),
        Unary::Cos => a.cos(),
        Unary::Tan => a.tan(),
        Unary::Exp => a.exp(),
        Unary::Ln => a.ln(),
        Unary::Sqrt => a.sqrt(),
        Unary::Tanh => a.tanh(),
        Unary::Abs => a.abs(),
        Unary::Signum => a.signum(),
    }
}

/// Evaluates a binary operation exactly as the emitted `f64` code would.
pub fn eval_binary(op: Binary, a: f64, b: f64) -> f64 {
    match op {
        Binary::Add => a + b,
        Binary::Sub => a - b,
        Binary::Mul => a * b,
        Binary::Div => a / b,
        Binary::Powf => a.powf(b),
        Binary::Atan2 => a.atan2(b),
        Binary::Min => a.min(b),
        Binary::Max => a.max(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_expressions_are_one_node() {
        let mut g = Dag::default();
        let x = g.var(0);
        let y = g.var(1);
        let a = g.mul(x, y);
        let b = g.mul(y, x);
        assert_eq!(a, b);
        let s1 = g.unary(Unary::Sin, a);
        let s2 = g.unary(Unary::Sin, b);
        assert_eq!(s1, s2);
    }

    #[test]
    fn algebraic_identities_simplify() {
        let mut g = Dag::default();
        let x = g.var(0);
        let zero = g.num(0.0);
        let one = g.num(1.0);
        assert_eq!(g.mul(x, zero), zero);
        assert_eq!(g.mul(one, x), x);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.sub(x, x), zero);
        assert_eq!(g.div(x, one), x);
        let n = g.neg(x);
        assert_eq!(g.neg(n), x);
        let two = g.num(2.0);
        let three = g.num(3.0);
        let six = g.mul(two, three);
        assert_eq!(g.constant(six), Some(6.0));
        let neg_zero = g.num(-0.0);
        assert_eq!(neg_zero, zero);
    }

    #[test]
    fn liveness_follows_operands() {
        let mut g = Dag::default();
        let x = g.var(0);
        let y = g.var(1);
        let s = g.unary(Unary::Sin, x);
        let _dead = g.unary(Unary::Cos, y);
        let live = g.live([s]);
        assert!(live[x as usize] && live[s as usize]);
        assert!(!live[y as usize]);
    }
}
