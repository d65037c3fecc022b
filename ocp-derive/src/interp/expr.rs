//! Evaluation of expressions: literals, paths, operators, methods, calls, struct literals,
//! loops (`if` in `branch`).

use syn::{BinOp, Expr, ExprLit, Lit, Member, Pat, UnOp};

use super::{err, Interp, Result, Value, MAX_ITERATIONS, METHODS};
use crate::dag::{Binary, Unary};
use crate::parse::Arg;
use crate::shape::{Kind, Shape};
use std::collections::HashMap;

impl Interp<'_> {
    /// Evaluates one expression.
    pub fn eval(&mut self, e: &Expr) -> Result<Value> {
        match e {
            Expr::Lit(ExprLit { lit, .. }) => self.literal(lit),
            Expr::Paren(p) => self.eval(&p.expr),
            Expr::Group(g) => self.eval(&g.expr),
            Expr::Reference(r) => self.eval(&r.expr),
            Expr::Path(p) => self.path(p),
            Expr::Unary(u) => {
                let v = self.eval(&u.expr)?;
                match (&u.op, v) {
                    (UnOp::Deref(_), v) => Ok(v),
                    (UnOp::Neg(_), Value::Num(n)) => Ok(Value::Num(self.dag.neg(n))),
                    (UnOp::Neg(_), Value::Int(i)) => Ok(Value::Int(-i)),
                    (UnOp::Neg(_), v) => err(u, format!("cannot negate {}", v.describe())),
                    (op, _) => err(op, "unsupported operator: only `-`, `+`, `*`, `/` on f64"),
                }
            }
            Expr::Binary(b) => self.binary(b),
            Expr::Assign(a) => {
                let v = self.eval(&a.right)?;
                self.assign(&a.left, v)?;
                Ok(Value::Unit)
            }
            Expr::MethodCall(m) => self.method(m),
            Expr::Call(c) => self.call_expr(c),
            Expr::Field(f) => {
                let base = self.eval(&f.base)?;
                self.field(base, &f.member)
            }
            Expr::Index(ix) => {
                let base = self.eval(&ix.expr)?;
                let i = self.eval(&ix.index)?;
                let i = self.index(i, &ix.index)?;
                element(base, i, &ix.index)
            }
            Expr::Array(a) => Ok(Value::Array(
                a.elems
                    .iter()
                    .map(|x| self.eval(x))
                    .collect::<Result<_>>()?,
            )),
            Expr::Repeat(r) => {
                let v = self.eval(&r.expr)?;
                let n = self.eval_usize(&r.len)?;
                Ok(Value::Array(vec![v; n]))
            }
            Expr::Struct(s) => self.struct_lit(s),
            Expr::Block(b) if b.label.is_none() => self.block(&b.block),
            Expr::Cast(c) => {
                let v = self.eval(&c.expr)?;
                match (self.kind_of(&c.ty), v) {
                    (Ok(Kind::Shape(Shape::Scalar)), Value::Int(i)) => Ok(self.num(i as f64)),
                    (Ok(Kind::Shape(Shape::Scalar)), v @ Value::Num(_)) => Ok(v),
                    (Ok(Kind::Int), v @ Value::Int(_)) => Ok(v),
                    (_, v) => err(c, format!("unsupported cast of {}", v.describe())),
                }
            }
            Expr::ForLoop(f) => self.for_loop(f),
            Expr::If(i) => self.if_expr(i),
            Expr::Closure(c) => err(c, "closures are not supported"),
            Expr::Macro(m) => err(&m.mac.path, "macros are not supported in #[ocp] functions"),
            Expr::Range(r) => err(r, "a range is only supported as the bound of a `for` loop"),
            Expr::Return(r) => err(r, "`return` is only supported as the last statement"),
            Expr::While(w) => err(
                w.while_token,
                "`while` loops are not supported; use `for i in 0..N`",
            ),
            Expr::Loop(l) => err(l.loop_token, "`loop` is not supported; use `for i in 0..N`"),
            Expr::Tuple(t) => err(t, "tuples are not supported"),
            Expr::Match(m) => err(m.match_token, "`match` is not supported; use `if` / `else`"),
            other => err(other, "unsupported expression in an #[ocp] function"),
        }
    }

    pub(super) fn literal(&mut self, lit: &Lit) -> Result<Value> {
        match lit {
            Lit::Float(f) => match f.suffix() {
                "" | "f64" => Ok(self.num(f.base10_parse::<f64>()?)),
                _ => err(f, "only `f64` floating-point literals are supported"),
            },
            Lit::Int(i) => match i.suffix() {
                "f64" => Ok(self.num(i.base10_parse::<f64>()?)),
                "" | "usize" | "isize" | "i32" | "i64" | "u32" | "u64" => {
                    Ok(Value::Int(i.base10_parse::<i64>()?))
                }
                _ => err(i, "unsupported integer literal type"),
            },
            other => err(other, "unsupported literal: only numbers"),
        }
    }

    pub(super) fn path(&mut self, p: &syn::ExprPath) -> Result<Value> {
        if let Some(id) = p.path.get_ident() {
            let name = id.to_string();
            if let Some(v) = self.lookup(&name) {
                return Ok(v.clone());
            }
            if let Some(v) = self.constant(&name, id)? {
                return Ok(v);
            }
            return err(id, format!("unknown identifier `{name}`"));
        }
        let segs: Vec<String> = p
            .path
            .segments
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        let tail: Vec<&str> = segs.iter().map(String::as_str).collect();
        let consts = match tail.as_slice() {
            ["std" | "core", "f64", "consts", c] | ["f64", "consts", c] => Some(*c),
            _ => None,
        };
        if let Some(c) = consts {
            use std::f64::consts as k;
            let v = match c {
                "PI" => k::PI,
                "TAU" => k::TAU,
                "E" => k::E,
                "FRAC_PI_2" => k::FRAC_PI_2,
                "FRAC_PI_3" => k::FRAC_PI_3,
                "FRAC_PI_4" => k::FRAC_PI_4,
                "FRAC_PI_6" => k::FRAC_PI_6,
                "FRAC_PI_8" => k::FRAC_PI_8,
                "FRAC_1_PI" => k::FRAC_1_PI,
                "FRAC_2_PI" => k::FRAC_2_PI,
                "SQRT_2" => k::SQRT_2,
                "FRAC_1_SQRT_2" => k::FRAC_1_SQRT_2,
                "LN_2" => k::LN_2,
                "LN_10" => k::LN_10,
                _ => return err(p, format!("unknown constant `{}`", tail.join("::"))),
            };
            return Ok(self.num(v));
        }
        err(p, format!("unknown identifier `{}`", tail.join("::")))
    }

    pub(super) fn binary(&mut self, b: &syn::ExprBinary) -> Result<Value> {
        let compound = match b.op {
            BinOp::AddAssign(_) => Some(Binary::Add),
            BinOp::SubAssign(_) => Some(Binary::Sub),
            BinOp::MulAssign(_) => Some(Binary::Mul),
            BinOp::DivAssign(_) => Some(Binary::Div),
            _ => None,
        };
        if let Some(op) = compound {
            let old = self.eval(&b.left)?;
            let rhs = self.eval(&b.right)?;
            let new = self.arith(op, old, rhs, b)?;
            self.assign(&b.left, new)?;
            return Ok(Value::Unit);
        }
        let op = match b.op {
            BinOp::Add(_) => Binary::Add,
            BinOp::Sub(_) => Binary::Sub,
            BinOp::Mul(_) => Binary::Mul,
            BinOp::Div(_) => Binary::Div,
            BinOp::Rem(_) => {
                let l = self.eval(&b.left)?;
                let r = self.eval(&b.right)?;
                return match (l, r) {
                    (Value::Int(x), Value::Int(y)) if y != 0 => Ok(Value::Int(x % y)),
                    _ => err(b, "`%` is only supported on compile-time integers"),
                };
            }
            other => {
                return err(
                    other,
                    "unsupported operator: the macro reads `+ - * /` on f64 and integers",
                )
            }
        };
        let l = self.eval(&b.left)?;
        let r = self.eval(&b.right)?;
        self.arith(op, l, r, b)
    }

    pub(super) fn arith(
        &mut self,
        op: Binary,
        l: Value,
        r: Value,
        at: &syn::ExprBinary,
    ) -> Result<Value> {
        match (l, r) {
            (Value::Num(a), Value::Num(b)) => Ok(Value::Num(self.dag.binary(op, a, b))),
            (Value::Int(a), Value::Int(b)) => {
                let v = match op {
                    Binary::Add => a.checked_add(b),
                    Binary::Sub => a.checked_sub(b),
                    Binary::Mul => a.checked_mul(b),
                    _ => a.checked_div(b),
                };
                match v {
                    Some(v) => Ok(Value::Int(v)),
                    None => err(at, "integer overflow or division by zero"),
                }
            }
            (l, r) => err(
                at,
                format!(
                    "cannot combine {} and {} with `{}`",
                    l.describe(),
                    r.describe(),
                    {
                        let op = &at.op;
                        quote::quote!(#op)
                    }
                ),
            ),
        }
    }

    pub(super) fn method(&mut self, m: &syn::ExprMethodCall) -> Result<Value> {
        let name = m.method.to_string();
        if m.turbofish.is_some() {
            return err(
                &m.method,
                format!("unsupported method `{name}`; supported: {METHODS}"),
            );
        }
        let recv = self.eval(&m.receiver)?;
        let args: Vec<Value> = m.args.iter().map(|a| self.eval(a)).collect::<Result<_>>()?;
        self.apply_method(&name, recv, args, &m.method, m)
    }

    pub(super) fn apply_method(
        &mut self,
        name: &str,
        recv: Value,
        args: Vec<Value>,
        ident: &dyn quote::ToTokens,
        at: &dyn quote::ToTokens,
    ) -> Result<Value> {
        let unary = match name {
            "sin" => Some(Unary::Sin),
            "cos" => Some(Unary::Cos),
            "tan" => Some(Unary::Tan),
            "exp" => Some(Unary::Exp),
            "ln" => Some(Unary::Ln),
            "sqrt" => Some(Unary::Sqrt),
            "abs" => Some(Unary::Abs),
            "tanh" => Some(Unary::Tanh),
            _ => None,
        };
        let binary = match name {
            "powf" => Some(Binary::Powf),
            "atan2" => Some(Binary::Atan2),
            "min" => Some(Binary::Min),
            "max" => Some(Binary::Max),
            _ => None,
        };
        if unary.is_none() && binary.is_none() && name != "powi" {
            return err(
                ident,
                format!("unsupported method `{name}`; supported: {METHODS}"),
            );
        }
        let want = if unary.is_some() { 0 } else { 1 };
        if args.len() != want {
            return err(
                at,
                format!("`{name}` takes {want} argument(s), {} given", args.len()),
            );
        }
        let a = self.scalar(recv, at)?;
        if let Some(op) = unary {
            return Ok(Value::Num(self.dag.unary(op, a)));
        }
        let mut args = args.into_iter();
        let arg = args.next().expect("checked length");
        if name == "powi" {
            let Value::Int(n) = arg else {
                return err(at, "`powi` takes a compile-time integer exponent");
            };
            let Ok(n) = i32::try_from(n) else {
                return err(at, "`powi` exponent does not fit in i32");
            };
            return Ok(Value::Num(self.dag.powi(a, n)));
        }
        let b = self.scalar(arg, at)?;
        Ok(Value::Num(self.dag.binary(binary.expect("checked"), a, b)))
    }

    pub(super) fn call_expr(&mut self, c: &syn::ExprCall) -> Result<Value> {
        let Expr::Path(p) = &*c.func else {
            return err(
                &c.func,
                "only calls of functions of this module are supported",
            );
        };
        let args: Vec<Value> = c.args.iter().map(|a| self.eval(a)).collect::<Result<_>>()?;
        if let Some(id) = p.path.get_ident() {
            return self.call(&id.to_string(), args, c);
        }
        let segs: Vec<String> = p
            .path
            .segments
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        if segs.len() == 2 && segs[0] == "f64" {
            let mut args = args.into_iter();
            let Some(recv) = args.next() else {
                return err(c, format!("`f64::{}` needs an argument", segs[1]));
            };
            let last = &p.path.segments[1].ident;
            return self.apply_method(&segs[1], recv, args.collect(), last, c);
        }
        err(&c.func, format!("unknown function `{}`", segs.join("::")))
    }

    pub(super) fn field(&self, base: Value, member: &Member) -> Result<Value> {
        let Member::Named(id) = member else {
            return err(member, "tuple fields are not supported");
        };
        match base {
            Value::Struct(arg, fields) => match self.structs[&arg].field(&id.to_string()) {
                Some((i, _)) => Ok(fields[i].clone()),
                None => err(id, format!("no field `{id}` in `{}`", arg.name())),
            },
            other => err(id, format!("no field `{id}` on {}", other.describe())),
        }
    }

    pub(super) fn struct_lit(&mut self, s: &syn::ExprStruct) -> Result<Value> {
        let name = s
            .path
            .get_ident()
            .map(|i| i.to_string())
            .unwrap_or_default();
        let Some(arg) = Arg::from_name(&name).filter(|a| self.structs.contains_key(a)) else {
            return err(
                &s.path,
                "only `State`, `Input` and `Params` values can be constructed",
            );
        };
        if let Some(rest) = &s.rest {
            return err(rest, "struct update syntax `..` is not supported");
        }
        let info = self.structs[&arg].clone();
        let mut values: Vec<Option<Value>> = vec![None; info.fields.len()];
        for fv in &s.fields {
            let Member::Named(id) = &fv.member else {
                return err(&fv.member, "tuple fields are not supported");
            };
            let Some((i, f)) = info.field(&id.to_string()) else {
                return err(id, format!("no field `{id}` in `{name}`"));
            };
            let v = self.eval(&fv.expr)?;
            if !v.has_shape(&f.shape) {
                return err(
                    &fv.expr,
                    format!(
                        "field `{id}` is {}, found {}",
                        f.shape.describe(),
                        v.describe()
                    ),
                );
            }
            values[i] = Some(v);
        }
        let mut out = Vec::with_capacity(values.len());
        for (v, f) in values.into_iter().zip(&info.fields) {
            match v {
                Some(v) => out.push(v),
                None => return err(s, format!("missing field `{}` in `{name}`", f.ident)),
            }
        }
        Ok(Value::Struct(arg, out))
    }

    pub(super) fn for_loop(&mut self, f: &syn::ExprForLoop) -> Result<Value> {
        let Expr::Range(r) = &*f.expr else {
            return err(
                &f.expr,
                "only `for i in a..b` loops with constant bounds are supported",
            );
        };
        let bound = |me: &mut Self, e: &Option<Box<Expr>>| -> Result<i64> {
            let Some(e) = e else {
                return err(r, "loop bound is missing");
            };
            match me.eval(e) {
                Ok(Value::Int(i)) => Ok(i),
                _ => err(e, "loop bound is not a compile-time constant"),
            }
        };
        let lo = bound(self, &r.start)?;
        let mut hi = bound(self, &r.end)?;
        if matches!(r.limits, syn::RangeLimits::Closed(_)) {
            hi += 1;
        }
        let name = match &*f.pat {
            Pat::Ident(p) if p.subpat.is_none() => Some(p.ident.to_string()),
            Pat::Wild(_) => None,
            other => return err(other, "loop variable must be an identifier"),
        };
        for i in lo..hi {
            self.iterations += 1;
            if self.iterations > MAX_ITERATIONS {
                return err(
                    r,
                    format!("loops unroll to more than {MAX_ITERATIONS} iterations"),
                );
            }
            let mut scope = HashMap::new();
            if let Some(n) = &name {
                scope.insert(n.clone(), Value::Int(i));
            }
            self.scopes.push(scope);
            let v = self.block(&f.body);
            self.scopes.pop();
            v?;
        }
        Ok(Value::Unit)
    }
}

fn element(base: Value, i: usize, at: &Expr) -> Result<Value> {
    match base {
        Value::Array(items) => {
            let n = items.len();
            match items.into_iter().nth(i) {
                Some(v) => Ok(v),
                None => err(at, format!("index {i} out of range for length {n}")),
            }
        }
        other => err(at, format!("cannot index into {}", other.describe())),
    }
}
