//! Validation: struct layouts and the signatures of the role functions.

use std::collections::HashMap;

use syn::{FnArg, ReturnType};

use crate::interp::Interp;
use crate::parse::{Arg, Module, Role};
use crate::shape::{FieldInfo, Kind, Shape, StructInfo};

/// A checked role function: which struct each argument is, and the output length.
#[derive(Debug, Clone)]
pub struct RoleSig {
    pub role: Role,
    pub args: Vec<Arg>,
    pub outputs: usize,
}

/// Layouts of `State`, `Input`, `Params`: named fields of `f64` arrays only.
pub fn structs(module: &Module, errors: &mut Vec<syn::Error>) -> HashMap<Arg, StructInfo> {
    let empty = HashMap::new();
    let mut infos = HashMap::new();
    for arg in Arg::ALL {
        let Some(s) = module.structs.get(&arg) else {
            continue;
        };
        if !s.generics.params.is_empty() {
            errors.push(syn::Error::new_spanned(
                &s.generics,
                format!("`{}` cannot be generic", arg.name()),
            ));
            continue;
        }
        let syn::Fields::Named(named) = &s.fields else {
            if matches!(s.fields, syn::Fields::Unit) {
                infos.insert(
                    arg,
                    StructInfo {
                        ident: s.ident.clone(),
                        fields: Vec::new(),
                        size: 0,
                    },
                );
                continue;
            }
            errors.push(syn::Error::new_spanned(
                &s.fields,
                format!("`{}` must have named fields", arg.name()),
            ));
            continue;
        };
        let mut interp = Interp::new(module, &empty);
        let mut fields = Vec::new();
        let mut offset = 0;
        let mut ok = true;
        for f in &named.named {
            let ident = f.ident.clone().expect("named field");
            match interp.shape_of(&f.ty) {
                Ok(shape) => {
                    let size = shape.size();
                    fields.push(FieldInfo { ident, shape });
                    offset += size;
                }
                Err(_) => {
                    ok = false;
                    errors.push(syn::Error::new_spanned(
                        &f.ty,
                        format!(
                            "unsupported type of field `{ident}` in `{}`: expected `f64`, `[f64; N]` or `[[f64; C]; R]`",
                            arg.name()
                        ),
                    ));
                }
            }
        }
        if ok {
            infos.insert(
                arg,
                StructInfo {
                    ident: s.ident.clone(),
                    fields,
                    size: offset,
                },
            );
        }
    }
    infos
}

/// Checks the signature of one role function (if declared).
pub fn role(
    module: &Module,
    structs: &HashMap<Arg, StructInfo>,
    role: Role,
    errors: &mut Vec<syn::Error>,
) -> Option<RoleSig> {
    let f = module.fns.get(role.name())?;
    let sig = &f.sig;
    let before = errors.len();
    if !sig.generics.params.is_empty() {
        errors.push(syn::Error::new_spanned(
            &sig.generics,
            format!("`{}` cannot be generic", role.name()),
        ));
    }
    let allowed: &[Arg] = match role {
        Role::TerminalResidual | Role::TerminalConstraints | Role::TerminalCost => {
            &[Arg::State, Arg::Params]
        }
        _ => &Arg::ALL,
    };
    let mut interp = Interp::new(module, structs);
    let mut args = Vec::new();
    for input in &sig.inputs {
        let FnArg::Typed(pt) = input else {
            errors.push(syn::Error::new_spanned(
                input,
                "`self` arguments are not supported",
            ));
            continue;
        };
        match interp.kind_of(&pt.ty) {
            Ok(Kind::Struct(a)) if allowed.contains(&a) && !args.contains(&a) => args.push(a),
            Ok(Kind::Struct(a)) if args.contains(&a) => errors.push(syn::Error::new_spanned(
                &pt.ty,
                format!("`{}` takes `{}` twice", role.name(), a.name()),
            )),
            _ => errors.push(syn::Error::new_spanned(
                &pt.ty,
                format!(
                    "arguments of `{}` must be {}",
                    role.name(),
                    allowed
                        .iter()
                        .map(|a| format!("`&{}`", a.name()))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }
    let outputs = match (&sig.output, role) {
        (ReturnType::Type(_, ty), Role::Dynamics) => match interp.kind_of(ty) {
            Ok(Kind::Struct(Arg::State)) => structs.get(&Arg::State).map_or(0, |s| s.size),
            _ => {
                errors.push(syn::Error::new_spanned(
                    ty,
                    "`dynamics` must return `State`",
                ));
                0
            }
        },
        (ReturnType::Type(_, ty), r) if r.is_cost() => match interp.kind_of(ty) {
            Ok(Kind::Shape(Shape::Scalar)) => 1,
            _ => {
                errors.push(syn::Error::new_spanned(
                    ty,
                    format!("`{}` must return `f64`", role.name()),
                ));
                0
            }
        },
        (ReturnType::Type(_, ty), _) => match interp.kind_of(ty) {
            Ok(Kind::Shape(Shape::Array(n, inner))) if *inner == Shape::Scalar => n,
            _ => {
                errors.push(syn::Error::new_spanned(
                    ty,
                    format!("`{}` must return `[f64; N]`", role.name()),
                ));
                0
            }
        },
        (ReturnType::Default, _) => {
            let want = match role {
                Role::Dynamics => "State".to_string(),
                r if r.is_cost() => "f64".to_string(),
                _ => "[f64; N]".to_string(),
            };
            errors.push(syn::Error::new_spanned(
                &sig.ident,
                format!("`{}` must return `{want}`", role.name()),
            ));
            0
        }
    };
    (errors.len() == before).then_some(RoleSig {
        role,
        args,
        outputs,
    })
}
