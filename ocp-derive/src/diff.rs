//! Exact symbolic differentiation over the DAG, forward or reverse, whichever emits less code.
//!
//! Both modes use the same local partial derivatives of each node ([`partials`]) and build
//! the derivative as new DAG nodes, so derivative terms share sub-expressions with the value
//! and with each other through hash-consing. [`jacobian`] runs both modes on copies of the
//! graph and keeps the one whose live graph (values plus all Jacobian entries) is smaller.
//!
//! Non-smooth operations get one-sided derivatives: `abs` has `signum(x)` (so `+1` at `+0.0`),
//! `min`/`max` take the derivative of the selected argument and of `self` at ties. Points where
//! a derivative is undefined (`sqrt` at 0, division by zero, `ln` at 0) evaluate to whatever
//! the `f64` formula gives there (infinities or NaN); nothing is special-cased.

use std::collections::HashMap;

use crate::dag::{children, Binary, Dag, Node, NodeId, Unary};

/// Local partial derivatives `(operand, d node / d operand)` of one node.
fn partials(g: &mut Dag, n: NodeId) -> Vec<(NodeId, NodeId)> {
    let one = g.num(1.0);
    let zero = g.num(0.0);
    match g.node(n) {
        Node::Const(_) | Node::Var(_) => Vec::new(),
        Node::Unary(op, a) => {
            let d = match op {
                Unary::Neg => g.num(-1.0),
                Unary::Sin => g.unary(Unary::Cos, a),
                Unary::Cos => {
                    let s = g.unary(Unary::Sin, a);
                    g.neg(s)
                }
                Unary::Tan => {
                    let t2 = g.mul(n, n);
                    g.add(one, t2)
                }
                Unary::Exp => n,
                Unary::Ln => g.div(one, a),
                Unary::Sqrt => {
                    let half = g.num(0.5);
                    g.div(half, n)
                }
                Unary::Tanh => {
                    let t2 = g.mul(n, n);
                    g.sub(one, t2)
                }
                Unary::Abs => g.unary(Unary::Signum, a),
                Unary::Signum => zero,
            };
            vec![(a, d)]
        }
        Node::Powi(a, k) => {
            let kk = g.num(f64::from(k));
            let p = g.powi(a, k - 1);
            vec![(a, g.mul(kk, p))]
        }
        Node::Binary(op, a, b) => match op {
            Binary::Add => vec![(a, one), (b, one)],
            Binary::Sub => vec![(a, one), (b, g.num(-1.0))],
            Binary::Mul => vec![(a, b), (b, a)],
            Binary::Div => {
                let da = g.div(one, b);
                let q = g.div(n, b);
                vec![(a, da), (b, g.neg(q))]
            }
            Binary::Powf => {
                let bm1 = g.sub(b, one);
                let p = g.binary(Binary::Powf, a, bm1);
                let da = g.mul(b, p);
                let la = g.unary(Unary::Ln, a);
                let db = g.mul(la, n);
                vec![(a, da), (b, db)]
            }
            Binary::Atan2 => {
                // n = atan2(a, b) = atan2(y, x): d/dy = x / r2, d/dx = -y / r2.
                let aa = g.mul(a, a);
                let bb = g.mul(b, b);
                let r2 = g.add(aa, bb);
                let dy = g.div(b, r2);
                let q = g.div(a, r2);
                vec![(a, dy), (b, g.neg(q))]
            }
            Binary::Min => {
                // a.min(b) selects b when b < a, else a (a at ties).
                let da = g.if_lt(b, a, zero, one);
                let db = g.if_lt(b, a, one, zero);
                vec![(a, da), (b, db)]
            }
            Binary::Max => {
                // a.max(b) selects b when a < b, else a (a at ties).
                let da = g.if_lt(a, b, zero, one);
                let db = g.if_lt(a, b, one, zero);
                vec![(a, da), (b, db)]
            }
        },
        Node::IfLt(a, b, t, e) => {
            let dt = g.if_lt(a, b, one, zero);
            let de = g.if_lt(a, b, zero, one);
            vec![(t, dt), (e, de)]
        }
    }
}

struct Partials(HashMap<NodeId, Vec<(NodeId, NodeId)>>);

impl Partials {
    fn get(&mut self, g: &mut Dag, n: NodeId) -> Vec<(NodeId, NodeId)> {
        if let Some(p) = self.0.get(&n) {
            return p.clone();
        }
        let p = partials(g, n);
        self.0.insert(n, p.clone());
        p
    }
}

/// Forward mode: one tangent sweep per differentiated variable.
fn forward(g: &mut Dag, outputs: &[NodeId], wrt: &[NodeId]) -> Vec<Vec<NodeId>> {
    let n0 = g.len();
    let mut cache = Partials(HashMap::new());
    let mut jac = vec![Vec::with_capacity(wrt.len()); outputs.len()];
    let mut tangent: Vec<Option<NodeId>> = vec![None; n0];
    for &seed in wrt {
        tangent.iter_mut().for_each(|t| *t = None);
        tangent[seed as usize] = Some(g.num(1.0));
        for id in (seed as usize + 1)..n0 {
            let node = g.node(id as NodeId);
            if !children(node).any(|c| tangent[c as usize].is_some()) {
                continue;
            }
            let mut acc: Option<NodeId> = None;
            for (c, p) in cache.get(g, id as NodeId) {
                if let Some(tc) = tangent[c as usize] {
                    let term = g.mul(p, tc);
                    acc = Some(match acc {
                        Some(a) => g.add(a, term),
                        None => term,
                    });
                }
            }
            tangent[id] = acc.filter(|&t| g.constant(t) != Some(0.0));
        }
        for (row, &o) in jac.iter_mut().zip(outputs) {
            let t = match tangent.get(o as usize).copied().flatten() {
                Some(t) => t,
                None => g.num(0.0),
            };
            row.push(t);
        }
    }
    jac
}

/// Reverse mode: one adjoint sweep per output.
fn reverse(g: &mut Dag, outputs: &[NodeId], wrt: &[NodeId]) -> Vec<Vec<NodeId>> {
    let n0 = g.len();
    // Whether a node depends on any differentiated variable; adjoints stop elsewhere.
    let mut depends = vec![false; n0];
    for &w in wrt {
        depends[w as usize] = true;
    }
    for id in 0..n0 {
        if !depends[id] {
            depends[id] = children(g.node(id as NodeId)).any(|c| depends[c as usize]);
        }
    }
    let mut cache = Partials(HashMap::new());
    let mut adjoint: Vec<Option<NodeId>> = vec![None; n0];
    let mut jac = Vec::with_capacity(outputs.len());
    for &o in outputs {
        adjoint.iter_mut().for_each(|a| *a = None);
        if depends[o as usize] {
            adjoint[o as usize] = Some(g.num(1.0));
        }
        for id in (0..=o as usize).rev() {
            let Some(a) = adjoint[id] else { continue };
            if matches!(g.node(id as NodeId), Node::Var(_)) {
                continue;
            }
            for (c, p) in cache.get(g, id as NodeId) {
                if !depends[c as usize] {
                    continue;
                }
                let term = g.mul(a, p);
                let new = match adjoint[c as usize] {
                    Some(prev) => g.add(prev, term),
                    None => term,
                };
                adjoint[c as usize] = Some(new);
            }
        }
        let row = wrt
            .iter()
            .map(|&w| match adjoint[w as usize] {
                Some(a) => a,
                None => g.num(0.0),
            })
            .collect();
        jac.push(row);
    }
    jac
}

/// Which mode produced a Jacobian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Forward,
    Reverse,
}

/// The Jacobian `jac[i][j] = d outputs[i] / d wrt[j]` as DAG nodes, built in the mode whose
/// live graph is smaller; the graph `g` is replaced by the one that holds the result.
pub fn jacobian(g: &mut Dag, outputs: &[NodeId], wrt: &[NodeId]) -> (Vec<Vec<NodeId>>, Mode) {
    let mut gf = g.clone();
    let jf = forward(&mut gf, outputs, wrt);
    let mut gr = g.clone();
    let jr = reverse(&mut gr, outputs, wrt);
    let count = |g: &Dag, j: &[Vec<NodeId>]| {
        let roots = outputs.iter().copied().chain(j.iter().flatten().copied());
        g.live(roots).into_iter().filter(|&l| l).count()
    };
    if count(&gf, &jf) <= count(&gr, &jr) {
        *g = gf;
        (jf, Mode::Forward)
    } else {
        *g = gr;
        (jr, Mode::Reverse)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dag::{eval_binary, eval_unary};

    fn eval(g: &Dag, id: NodeId, vars: &[f64]) -> f64 {
        let mut v = vec![0.0; g.len()];
        for i in 0..=id as usize {
            v[i] = match g.node(i as NodeId) {
                Node::Const(b) => f64::from_bits(b),
                Node::Var(k) => vars[k as usize],
                Node::Unary(op, a) => eval_unary(op, v[a as usize]),
                Node::Binary(op, a, b) => eval_binary(op, v[a as usize], v[b as usize]),
                Node::Powi(a, k) => v[a as usize].powi(k),
                Node::IfLt(a, b, t, e) => {
                    if v[a as usize] < v[b as usize] {
                        v[t as usize]
                    } else {
                        v[e as usize]
                    }
                }
            };
        }
        v[id as usize]
    }

    /// f = [sin(x0 * x1) / x0, atan2(x1, x0) + exp(x0).powi(3), x0.max(x1) * x1.sqrt()].
    fn sample(g: &mut Dag) -> (Vec<NodeId>, Vec<NodeId>) {
        let x0 = g.var(0);
        let x1 = g.var(1);
        let m = g.mul(x0, x1);
        let s = g.unary(Unary::Sin, m);
        let f0 = g.div(s, x0);
        let at = g.binary(Binary::Atan2, x1, x0);
        let e = g.unary(Unary::Exp, x0);
        let e3 = g.powi(e, 3);
        let f1 = g.add(at, e3);
        let mx = g.binary(Binary::Max, x0, x1);
        let sq = g.unary(Unary::Sqrt, x1);
        let f2 = g.mul(mx, sq);
        (vec![f0, f1, f2], vec![x0, x1])
    }

    #[test]
    fn forward_and_reverse_agree_with_hand_derivatives() {
        let (x0, x1) = (0.7_f64, 1.3_f64);
        let exact = [
            [
                ((x0 * x1).cos() * x1 * x0 - (x0 * x1).sin()) / (x0 * x0),
                (x0 * x1).cos(),
            ],
            [
                -x1 / (x0 * x0 + x1 * x1) + 3.0 * (3.0 * x0).exp(),
                x0 / (x0 * x0 + x1 * x1),
            ],
            [0.0, x1.sqrt() + x1 * 0.5 / x1.sqrt()],
        ];
        for mode in [Mode::Forward, Mode::Reverse] {
            let mut g = Dag::default();
            let (out, wrt) = sample(&mut g);
            let jac = match mode {
                Mode::Forward => forward(&mut g, &out, &wrt),
                Mode::Reverse => reverse(&mut g, &out, &wrt),
            };
            for i in 0..3 {
                for j in 0..2 {
                    let v = eval(&g, jac[i][j], &[x0, x1]);
                    assert!(
                        (v - exact[i][j]).abs() < 1e-12,
                        "{mode:?} entry ({i}, {j}): {v} vs {}",
                        exact[i][j]
                    );
                }
            }
            // d f2 / d x0 is zero only numerically (max selects x1), not structurally.
            assert!(g.constant(jac[2][0]).is_none());
        }
    }

    #[test]
    fn independent_entries_are_structural_zeros() {
        let mut g = Dag::default();
        let x0 = g.var(0);
        let x1 = g.var(1);
        let p = g.var(2);
        let f0 = g.mul(x0, p);
        let f1 = g.unary(Unary::Cos, x1);
        let (jac, _) = jacobian(&mut g, &[f0, f1], &[x0, x1]);
        assert_eq!(jac[0][0], p);
        assert_eq!(g.constant(jac[0][1]), Some(0.0));
        assert_eq!(g.constant(jac[1][0]), Some(0.0));
        assert!(g.constant(jac[1][1]).is_none());
    }
}
