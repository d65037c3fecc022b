//! `if` / `else` expressions: conditions on compile-time integers pick a branch at expansion
//! time; conditions on `f64` values evaluate both branches and select between them node by
//! node (`IfLt` in the DAG), so the generated code stays straight-line and each derivative
//! is that of the branch taken (one-sided at the switching point).

use syn::{BinOp, Expr, ExprIf, Lit, UnOp};

use super::{err, Interp, Result, Value};
use crate::dag::NodeId;

/// A condition as the DAG can select on it.
enum Cond {
    /// Known at expansion time.
    Static(bool),
    /// `a < b` on `f64` values.
    Lt(NodeId, NodeId),
    Not(Box<Cond>),
    And(Box<Cond>, Box<Cond>),
    Or(Box<Cond>, Box<Cond>),
}

impl Interp<'_> {
    /// Evaluates `if cond { .. } else { .. }` (with `else if` chains).
    pub(super) fn if_expr(&mut self, i: &ExprIf) -> Result<Value> {
        let cond = self.cond(&i.cond)?;
        if let Cond::Static(taken) = cond {
            // Only the taken branch is read: the other may index past an array's end.
            return match (taken, &i.else_branch) {
                (true, _) => self.block(&i.then_branch),
                (false, Some((_, e))) => self.eval(e),
                (false, None) => Ok(Value::Unit),
            };
        }
        // Both branches run from the same variables; afterwards every variable they left
        // different, and the branches' values, are selected by the condition.
        let before = self.scopes.clone();
        let then_value = self.block(&i.then_branch)?;
        let then_scopes = std::mem::replace(&mut self.scopes, before);
        let else_value = match &i.else_branch {
            Some((_, e)) => self.eval(e)?,
            None => Value::Unit,
        };
        let else_scopes = std::mem::take(&mut self.scopes);
        let mut merged = Vec::with_capacity(then_scopes.len());
        for (t, mut e) in then_scopes.into_iter().zip(else_scopes) {
            let mut scope = std::collections::HashMap::with_capacity(t.len());
            for (name, tv) in t {
                let ev = e
                    .remove(&name)
                    .expect("both branches leave the same variables");
                let v = self.select(&cond, tv, ev, i, &format!("`{name}`"))?;
                scope.insert(name, v);
            }
            merged.push(scope);
        }
        self.scopes = merged;
        if i.else_branch.is_none() && !matches!(then_value, Value::Unit) {
            return err(
                &i.then_branch,
                "an `if` without `else` must not have a value",
            );
        }
        self.select(&cond, then_value, else_value, i, "the value of this `if`")
    }

    fn cond(&mut self, e: &Expr) -> Result<Cond> {
        match e {
            Expr::Paren(p) => self.cond(&p.expr),
            Expr::Group(g) => self.cond(&g.expr),
            Expr::Lit(l) => match &l.lit {
                Lit::Bool(b) => Ok(Cond::Static(b.value)),
                other => err(other, "a condition must be a comparison or a `bool`"),
            },
            Expr::Unary(u) if matches!(u.op, UnOp::Not(_)) => Ok(match self.cond(&u.expr)? {
                Cond::Static(b) => Cond::Static(!b),
                c => Cond::Not(Box::new(c)),
            }),
            Expr::Binary(b) => match b.op {
                BinOp::And(_) | BinOp::Or(_) => {
                    let and = matches!(b.op, BinOp::And(_));
                    let l = self.cond(&b.left)?;
                    // `&&` and `||` short-circuit on a static left side, as in Rust.
                    match (l, and) {
                        (Cond::Static(false), true) => Ok(Cond::Static(false)),
                        (Cond::Static(true), false) => Ok(Cond::Static(true)),
                        (Cond::Static(_), _) => self.cond(&b.right),
                        (l, _) => {
                            let r = self.cond(&b.right)?;
                            Ok(match (r, and) {
                                (Cond::Static(true), true) | (Cond::Static(false), false) => l,
                                (Cond::Static(v), _) => Cond::Static(v),
                                (r, true) => Cond::And(Box::new(l), Box::new(r)),
                                (r, false) => Cond::Or(Box::new(l), Box::new(r)),
                            })
                        }
                    }
                }
                BinOp::Lt(_) | BinOp::Gt(_) | BinOp::Le(_) | BinOp::Ge(_) => {
                    let l = self.eval(&b.left)?;
                    let r = self.eval(&b.right)?;
                    self.compare(b, l, r)
                }
                BinOp::Eq(_) | BinOp::Ne(_) => {
                    let l = self.eval(&b.left)?;
                    let r = self.eval(&b.right)?;
                    match (l, r) {
                        (Value::Int(x), Value::Int(y)) => {
                            Ok(Cond::Static((x == y) == matches!(b.op, BinOp::Eq(_))))
                        }
                        _ => err(
                            b.op,
                            "`==` and `!=` are only supported on compile-time integers; \
                             compare f64 values with `<`, `<=`, `>` or `>=`",
                        ),
                    }
                }
                _ => err(b.op, "a condition must be a comparison, `!`, `&&` or `||`"),
            },
            other => err(other, "a condition must be a comparison, `!`, `&&` or `||`"),
        }
    }

    /// `l op r` for `<`, `>`, `<=`, `>=`. On f64, `a <= b` is `!(b < a)`: the same as Rust's
    /// except where an operand is NaN.
    fn compare(&mut self, b: &syn::ExprBinary, l: Value, r: Value) -> Result<Cond> {
        match (l, r) {
            (Value::Int(x), Value::Int(y)) => Ok(Cond::Static(match b.op {
                BinOp::Lt(_) => x < y,
                BinOp::Gt(_) => x > y,
                BinOp::Le(_) => x <= y,
                _ => x >= y,
            })),
            (Value::Num(x), Value::Num(y)) => {
                let (a, c, negate) = match b.op {
                    BinOp::Lt(_) => (x, y, false),
                    BinOp::Gt(_) => (y, x, false),
                    BinOp::Le(_) => (y, x, true),
                    _ => (x, y, true),
                };
                let lt = match (self.dag.constant(a), self.dag.constant(c)) {
                    (Some(p), Some(q)) => Cond::Static(p < q),
                    _ => Cond::Lt(a, c),
                };
                Ok(match (lt, negate) {
                    (Cond::Static(v), n) => Cond::Static(v != n),
                    (lt, false) => lt,
                    (lt, true) => Cond::Not(Box::new(lt)),
                })
            }
            (l, r) => err(
                b,
                format!(
                    "cannot compare {} with {}: both sides must be f64 or both integers",
                    l.describe(),
                    r.describe()
                ),
            ),
        }
    }

    /// `if cond { t } else { e }` on values of the same shape, leaf by leaf.
    fn select(
        &mut self,
        cond: &Cond,
        t: Value,
        e: Value,
        at: &ExprIf,
        what: &str,
    ) -> Result<Value> {
        match cond {
            Cond::Static(true) => Ok(t),
            Cond::Static(false) => Ok(e),
            Cond::Not(c) => self.select(c, e, t, at, what),
            Cond::And(a, b) => {
                let inner = self.select(b, t, e.clone(), at, what)?;
                self.select(a, inner, e, at, what)
            }
            Cond::Or(a, b) => {
                let inner = self.select(b, t.clone(), e, at, what)?;
                self.select(a, t, inner, at, what)
            }
            &Cond::Lt(a, b) => self.select_lt(a, b, t, e, at, what),
        }
    }

    fn select_lt(
        &mut self,
        a: NodeId,
        b: NodeId,
        t: Value,
        e: Value,
        at: &ExprIf,
        what: &str,
    ) -> Result<Value> {
        match (t, e) {
            (Value::Num(x), Value::Num(y)) => Ok(Value::Num(self.dag.if_lt(a, b, x, y))),
            (Value::Int(x), Value::Int(y)) if x == y => Ok(Value::Int(x)),
            (Value::Unit, Value::Unit) => Ok(Value::Unit),
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => Ok(Value::Array(
                x.into_iter()
                    .zip(y)
                    .map(|(x, y)| self.select_lt(a, b, x, y, at, what))
                    .collect::<Result<_>>()?,
            )),
            (Value::Struct(s, x), Value::Struct(r, y)) if s == r => Ok(Value::Struct(
                s,
                x.into_iter()
                    .zip(y)
                    .map(|(x, y)| self.select_lt(a, b, x, y, at, what))
                    .collect::<Result<_>>()?,
            )),
            (Value::Int(_), Value::Int(_)) => err(
                &at.cond,
                format!(
                    "{what} is an integer that depends on an f64 condition; \
                     integers must be known at expansion time"
                ),
            ),
            (t, e) => err(
                &at.cond,
                format!(
                    "the branches of this `if` leave {what} as {} in one and {} in the other",
                    t.describe(),
                    e.describe()
                ),
            ),
        }
    }
}
