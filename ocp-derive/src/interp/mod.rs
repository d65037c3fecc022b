//! Symbolic evaluation of function bodies into the DAG.
//!
//! The body is executed at expansion time on symbolic values: `let` bindings, assignments,
//! `for` loops over constant ranges (unrolled), calls to module functions (inlined), array
//! indexing with constant indices, `if` / `else` (on f64 conditions both branches, selected
//! node by node). Integers (indices, loop counters, `usize` consts) are
//! evaluated eagerly; every `f64` operation becomes a DAG node. Anything the macro cannot
//! read is a `syn::Error` that points at the offending tokens.
//!
//! This file holds the values, the evaluator's state, statements and calls; `expr` the
//! expressions, `branch` `if` / `else`, `assign` assignment targets.

mod assign;
mod branch;
mod expr;

use std::collections::HashMap;

use syn::{Block, Expr, FnArg, Pat, ReturnType, Stmt, Type};

use crate::dag::{Dag, NodeId};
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
}

fn unsupported_type() -> &'static str {
    "unsupported type: expected `f64`, `[f64; N]`, `[[f64; C]; R]`, `State`, `Input`, `Params` or `usize`"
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
