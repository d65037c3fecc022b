//! Assignment targets: a local and a path of fields and constant indices into it.

use proc_macro2::Span;
use syn::{Expr, Member, UnOp};

use super::{err, Interp, Result, Value};

/// A place that an assignment writes: a local and a path of fields and indices into it.
enum Proj {
    Field(String, Span),
    Index(usize),
}

impl Interp<'_> {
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

    pub(super) fn assign(&mut self, target: &Expr, v: Value) -> Result<()> {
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
