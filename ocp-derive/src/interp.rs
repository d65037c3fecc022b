//! Symbolic evaluation of function bodies into the DAG.
//!
//! The body is executed at expansion time on symbolic values: `let` bindings, assignments,
//! `for` loops over constant ranges (unrolled), calls to module functions (inlined), array
//! indexing with constant indices. Integers (indices, loop counters, `usize` consts) are
//! evaluated eagerly; every `f64` operation becomes a DAG node. Anything the macro cannot
//! read is a `syn::Error` that points at the offending tokens.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::{BinOp, Block, Expr, ExprLit, FnArg, Lit, Member, Pat, ReturnType, Stmt, Type, UnOp};

use crate::dag::{Binary, Dag, NodeId, Unary};
use crate::parse::{Arg, Module};
use crate::shape::{Kind, Shape, StructInfo};

/// A symbolic value.
#[derive(Debug, Clone)]
pub enum Value {
    Num(NodeId),
    Int(i64),
    Array(Vec<Value>),
    /// A `State`, `Input` or `Params` value, fields in declaration order.
    Struct(Arg, Vec<Value>),
    Unit,
}

impl Value {
    fn describe(&self) -> String {
        match self {
            Value::Num(_) => "f64".into(),
            Value::Int(_) => "an integer".into(),
            Value::Array(v) => match v.first() {
                Some(first) => format!("[{}; {}]", first.describe(), v.len()),
                None => "[f64; 0]".into(),
            },
            Value::Struct(a, _) => a.name().into(),
            Value::Unit => "()".into(),
        }
    }

    /// Appends the scalars of this value in flat (declaration, row-major) order.
    pub fn flatten(&self, out: &mut Vec<NodeId>) {
        match self {
            Value::Num(n) => out.push(*n),
            Value::Array(v) | Value::Struct(_, v) => v.iter().for_each(|x| x.flatten(out)),
            Value::Int(_) | Value::Unit => {}
        }
    }

    fn conforms(&self, kind: &Kind) -> bool {
        match (self, kind) {
            (Value::Int(_), Kind::Int) => true,
            (Value::Struct(a, _), Kind::Struct(b)) => a == b,
            (v, Kind::Shape(s)) => v.has_shape(s),
            _ => false,
        }
    }

    fn has_shape(&self, s: &Shape) -> bool {
        match (self, s) {
            (Value::Num(_), Shape::Scalar) => true,
            (Value::Array(v), Shape::Array(n, inner)) => {
                v.len() == *n && v.iter().all(|x| x.has_shape(inner))
            }
            _ => false,
        }
    }
}

type Result<T> = std::result::Result<T, syn::Error>;

fn err<T>(tokens: impl quote::ToTokens, msg: impl std::fmt::Display) -> Result<T> {
    Err(syn::Error::new_spanned(tokens, msg))
}

/// Supported `f64` methods, as listed in error messages.
pub const METHODS: &str = "sin, cos, tan, exp, ln, sqrt, powi, powf, abs, tanh, atan2, min, max";

/// Loops unroll at most this many iterations in total per function, so that a typo in a
/// bound cannot make expansion hang.
const MAX_ITERATIONS: usize = 1 << 20;

/// A place that an assignment writes: a local and a path of fields and indices into it.
enum Proj {
    Field(String, Span),
    Index(usize),
}

/// The evaluator: one per generated function (it owns that function's DAG).
pub struct Interp<'m> {
    module: &'m Module,
    structs: &'m HashMap<Arg, StructInfo>,
    pub dag: Dag,
    scopes: Vec<HashMap<String, Value>>,
    consts: HashMap<String, Value>,
    const_stack: Vec<String>,
    call_stack: Vec<String>,
    iterations: usize,
}

impl<'m> Interp<'m> {
    pub fn new(module: &'m Module, structs: &'m HashMap<Arg, StructInfo>) -> Self {
        Interp {
            module,
            structs,
            dag: Dag::default(),
            scopes: vec![HashMap::new()],
            consts: HashMap::new(),
            const_stack: Vec::new(),
            call_stack: Vec::new(),
            iterations: 0,
        }
    }

    /// A struct argument whose scalars are the DAG variables `first, first + 1, ...`.
    pub fn struct_of_vars(&mut self, arg: Arg, first: u32) -> Value {
        let info = &self.structs[&arg];
        let mut next = first;
        let fields = info
            .fields
            .iter()
            .map(|f| vars_of_shape(&mut self.dag, &f.shape, &mut next))
            .collect();
        Value::Struct(arg, fields)
    }

    /// Evaluates a compile-time integer (array length, loop bound, const).
    pub fn eval_usize(&mut self, e: &Expr) -> Result<usize> {
        match self.eval(e)? {
            Value::Int(i) if i >= 0 => Ok(i as usize),
            Value::Int(i) => err(e, format!("expected a non-negative length, found {i}")),
            _ => err(e, "expected a compile-time integer constant"),
        }
    }

    /// The kind of a type written in a signature or a field (`&` is looked through).
    pub fn kind_of(&mut self, ty: &Type) -> Result<Kind> {
        match ty {
            Type::Reference(r) => self.kind_of(&r.elem),
            Type::Paren(p) => self.kind_of(&p.elem),
            Type::Group(g) => self.kind_of(&g.elem),
            Type::Path(p) if p.qself.is_none() => {
                let Some(id) = p.path.get_ident() else {
                    return err(ty, unsupported_type());
                };
                let s = id.to_string();
                if s == "f64" {
                    return Ok(Kind::Shape(Shape::Scalar));
                }
                if matches!(
                    s.as_str(),
                    "usize" | "isize" | "i32" | "i64" | "u32" | "u64"
                ) {
                    return Ok(Kind::Int);
                }
                match Arg::from_name(&s) {
                    Some(a) if self.structs.contains_key(&a) => Ok(Kind::Struct(a)),
                    _ => err(ty, unsupported_type()),
                }
            }
            Type::Array(a) => {
                let n = self.eval_usize(&a.len)?;
                match self.kind_of(&a.elem)? {
                    Kind::Shape(s) => Ok(Kind::Shape(Shape::Array(n, Box::new(s)))),
                    _ => err(&a.elem, unsupported_type()),
                }
            }
            _ => err(ty, unsupported_type()),
        }
    }

    /// The shape of an array-of-`f64` type.
    pub fn shape_of(&mut self, ty: &Type) -> Result<Shape> {
        match self.kind_of(ty)? {
            Kind::Shape(s) => Ok(s),
            _ => err(ty, "expected `f64`, `[f64; N]` or `[[f64; C]; R]`"),
        }
    }

    /// Evaluates a module function with the given argument values (inlined).
    pub fn call(
        &mut self,
        name: &str,
        args: Vec<Value>,
        at: &dyn quote::ToTokens,
    ) -> Result<Value> {
        let Some(f) = self.module.fns.get(name) else {
            return err(at, format!("unknown function `{name}`"));
        };
        let sig = &f.sig;
        if !sig.generics.params.is_empty() {
            return err(
                &sig.generics,
                format!("generic function `{name}` cannot be inlined"),
            );
        }
        if self.call_stack.iter().any(|n| n == name) {
            return err(at, format!("recursive call to `{name}` cannot be unrolled"));
        }
        if sig.inputs.len() != args.len() {
            return err(
                at,
                format!(
                    "function `{name}` takes {} arguments but {} were given",
                    sig.inputs.len(),
                    args.len()
                ),
            );
        }
        let mut scope = HashMap::new();
        for (input, value) in sig.inputs.iter().zip(args) {
            let FnArg::Typed(pt) = input else {
                return err(input, "`self` arguments are not supported");
            };
            let kind = self.kind_of(&pt.ty)?;
            if !value.conforms(&kind) {
                return err(
                    at,
                    format!(
                        "argument `{}` of `{name}` expects {}, found {}",
                        quote::quote!(#pt)
                            .to_string()
                            .split(':')
                            .next()
                            .unwrap_or("")
                            .trim(),
                        kind.describe(),
                        value.describe()
                    ),
                );
            }
            bind(&pt.pat, value, &mut scope)?;
        }
        let ret = match &sig.output {
            ReturnType::Default => None,
            ReturnType::Type(_, ty) => Some(self.kind_of(ty)?),
        };
        let saved = std::mem::replace(&mut self.scopes, vec![scope]);
        self.call_stack.push(name.to_string());
        let result = self.block(&f.block);
        self.call_stack.pop();
        self.scopes = saved;
        let value = result?;
        match (&ret, &value) {
            (None, Value::Unit) => Ok(value),
            (Some(k), v) if v.conforms(k) => Ok(value),
            (Some(k), v) => err(
                &sig.output,
                format!(
                    "`{name}` declares return type {} but its body evaluates to {}",
                    k.describe(),
                    v.describe()
                ),
            ),
            (None, v) => err(
                &f.block,
                format!(
                    "`{name}` declares no return type but evaluates to {}",
                    v.describe()
                ),
            ),
        }
    }

    fn block(&mut self, b: &Block) -> Result<Value> {
        self.scopes.push(HashMap::new());
        let r = self.stmts(&b.stmts);
        self.scopes.pop();
        r
    }

    fn stmts(&mut self, stmts: &[Stmt]) -> Result<Value> {
        let mut last = Value::Unit;
        for (i, s) in stmts.iter().enumerate() {
            last = Value::Unit;
            match s {
                Stmt::Local(l) => {
                    let Some(init) = &l.init else {
                        return err(l, "`let` without an initial value is not supported");
                    };
                    if let Some((_, diverge)) = &init.diverge {
                        return err(diverge, "`let ... else` is not supported");
                    }
                    let v = self.eval(&init.expr)?;
                    let (pat, ty) = match &l.pat {
                        Pat::Type(pt) => (&*pt.pat, Some(&*pt.ty)),
                        p => (p, None),
                    };
                    if let Some(ty) = ty {
                        let k = self.kind_of(ty)?;
                        if !v.conforms(&k) {
                            return err(
                                &init.expr,
                                format!("expected {}, found {}", k.describe(), v.describe()),
                            );
                        }
                    }
                    let scope = self.scopes.last_mut().expect("a scope is always open");
                    bind(pat, v, scope)?;
                }
                Stmt::Expr(e, semi) => {
                    if let Expr::Return(r) = e {
                        if i + 1 != stmts.len() || !self.scopes_is_function_body() {
                            return err(r, "`return` is only supported as the last statement");
                        }
                        return match &r.expr {
                            Some(e) => self.eval(e),
                            None => Ok(Value::Unit),
                        };
                    }
                    let v = self.eval(e)?;
                    if semi.is_none() {
                        last = v;
                    }
                }
                Stmt::Item(it) => return err(it, "items inside function bodies are not supported"),
                Stmt::Macro(m) => {
                    return err(&m.mac.path, "macros are not supported in #[ocp] functions")
                }
            }
        }
        Ok(last)
    }

    fn scopes_is_function_body(&self) -> bool {
        self.scopes.len() == 2
    }

    fn lookup(&self, name: &str) -> Option<&Value> {
        self.scopes.iter().rev().find_map(|s| s.get(name))
    }

    fn constant(&mut self, name: &str, at: &dyn quote::ToTokens) -> Result<Option<Value>> {
        if let Some(v) = self.consts.get(name) {
            return Ok(Some(v.clone()));
        }
        let Some(c) = self.module.consts.get(name) else {
            return Ok(None);
        };
        if self.const_stack.iter().any(|n| n == name) {
            return err(at, format!("const `{name}` refers to itself"));
        }
        self.const_stack.push(name.to_string());
        let saved = std::mem::replace(&mut self.scopes, vec![HashMap::new()]);
        let v = self.eval(&c.expr);
        self.scopes = saved;
        self.const_stack.pop();
        let v = v?;
        let kind = self.kind_of(&c.ty)?;
        if !v.conforms(&kind) {
            return err(
                &c.expr,
                format!(
                    "const `{name}` is {} but evaluates to {}",
                    kind.describe(),
                    v.describe()
                ),
            );
        }
        self.consts.insert(name.to_string(), v.clone());
        Ok(Some(v))
    }

    fn num(&mut self, v: f64) -> Value {
        Value::Num(self.dag.num(v))
    }

    fn scalar(&self, v: Value, at: &dyn quote::ToTokens) -> Result<NodeId> {
        match v {
            Value::Num(n) => Ok(n),
            other => err(at, format!("expected f64, found {}", other.describe())),
        }
    }

    fn index(&self, v: Value, at: &Expr) -> Result<usize> {
        match v {
            Value::Int(i) if i >= 0 => Ok(i as usize),
            Value::Int(i) => err(at, format!("negative index {i}")),
            _ => err(at, "index is not a compile-time constant integer"),
        }
    }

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
                a.elems.iter().map(|x| self.eval(x)).collect::<Result<_>>()?,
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
            Expr::If(i) => err(i.if_token, "`if` is not supported: the macro emits branch-free code; use `min`, `max` or `abs`"),
            Expr::Closure(c) => err(c, "closures are not supported"),
            Expr::Macro(m) => err(&m.mac.path, "macros are not supported in #[ocp] functions"),
            Expr::Range(r) => err(r, "a range is only supported as the bound of a `for` loop"),
            Expr::Return(r) => err(r, "`return` is only supported as the last statement"),
            Expr::While(w) => err(w.while_token, "`while` loops are not supported; use `for i in 0..N`"),
            Expr::Loop(l) => err(l.loop_token, "`loop` is not supported; use `for i in 0..N`"),
            Expr::Tuple(t) => err(t, "tuples are not supported"),
            Expr::Match(m) => err(m.match_token, "`match` is not supported"),
            other => err(other, "unsupported expression in an #[ocp] function"),
        }
    }

    fn literal(&mut self, lit: &Lit) -> Result<Value> {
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

    fn path(&mut self, p: &syn::ExprPath) -> Result<Value> {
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

    fn binary(&mut self, b: &syn::ExprBinary) -> Result<Value> {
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

    fn arith(&mut self, op: Binary, l: Value, r: Value, at: &syn::ExprBinary) -> Result<Value> {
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

    fn method(&mut self, m: &syn::ExprMethodCall) -> Result<Value> {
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

    fn apply_method(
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

    fn call_expr(&mut self, c: &syn::ExprCall) -> Result<Value> {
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

    fn field(&self, base: Value, member: &Member) -> Result<Value> {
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

    fn struct_lit(&mut self, s: &syn::ExprStruct) -> Result<Value> {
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

    fn for_loop(&mut self, f: &syn::ExprForLoop) -> Result<Value> {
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

    fn place(&mut self, e: &Expr, projs: &mut Vec<Proj>) -> Result<String> {
        match e {
            Expr::Path(p) => match p.path.get_ident() {
                Some(id) => Ok(id.to_string()),
                None => err(p, "cannot assign to this path"),
            },
            Expr::Paren(p) => self.place(&p.expr, projs),
            Expr::Unary(u) if matches!(u.op, UnOp::Deref(_)) => self.place(&u.expr, projs),
            Expr::Field(f) => {
                let root = self.place(&f.base, projs)?;
                match &f.member {
                    Member::Named(id) => projs.push(Proj::Field(id.to_string(), id.span())),
                    m => return err(m, "tuple fields are not supported"),
                }
                Ok(root)
            }
            Expr::Index(ix) => {
                let root = self.place(&ix.expr, projs)?;
                let i = self.eval(&ix.index)?;
                projs.push(Proj::Index(self.index(i, &ix.index)?));
                Ok(root)
            }
            other => err(other, "unsupported assignment target"),
        }
    }

    fn assign(&mut self, target: &Expr, v: Value) -> Result<()> {
        let mut projs = Vec::new();
        let root = self.place(target, &mut projs)?;
        let structs = self.structs;
        let Some(slot) = self.scopes.iter_mut().rev().find_map(|s| s.get_mut(&root)) else {
            return err(target, format!("unknown local variable `{root}`"));
        };
        let mut slot = slot;
        for p in &projs {
            slot = match (p, slot) {
                (Proj::Index(i), Value::Array(items)) => {
                    let n = items.len();
                    match items.get_mut(*i) {
                        Some(s) => s,
                        None => {
                            return err(target, format!("index {i} out of range for length {n}"))
                        }
                    }
                }
                (Proj::Field(name, span), Value::Struct(arg, fields)) => {
                    match structs[arg].field(name) {
                        Some((i, _)) => &mut fields[i],
                        None => {
                            return Err(syn::Error::new(
                                *span,
                                format!("no field `{name}` in `{}`", arg.name()),
                            ))
                        }
                    }
                }
                _ => return err(target, "cannot assign into this value"),
            };
        }
        if std::mem::discriminant(slot) != std::mem::discriminant(&v) {
            return err(
                target,
                format!("cannot assign {} to {}", v.describe(), slot.describe()),
            );
        }
        *slot = v;
        Ok(())
    }
}

fn unsupported_type() -> &'static str {
    "unsupported type: expected `f64`, `[f64; N]`, `[[f64; C]; R]`, `State`, `Input`, `Params` or `usize`"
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

fn bind(pat: &Pat, v: Value, scope: &mut HashMap<String, Value>) -> Result<()> {
    match pat {
        Pat::Ident(p) if p.subpat.is_none() && p.by_ref.is_none() => {
            scope.insert(p.ident.to_string(), v);
            Ok(())
        }
        Pat::Wild(_) => Ok(()),
        Pat::Type(pt) => bind(&pt.pat, v, scope),
        other => err(other, "only identifier patterns are supported"),
    }
}

fn vars_of_shape(g: &mut Dag, s: &Shape, next: &mut u32) -> Value {
    match s {
        Shape::Scalar => {
            let v = g.var(*next);
            *next += 1;
            Value::Num(v)
        }
        Shape::Array(n, inner) => {
            Value::Array((0..*n).map(|_| vars_of_shape(g, inner, next)).collect())
        }
    }
}
