//! Reads the user's module into a typed model that keeps the original syn nodes for spans.
//!
//! Only the shape of the module is read here (which structs and functions exist, duplicate
//! names); field types, signatures and bodies are checked by `check` and `interp`.

use std::collections::HashMap;

use syn::{Ident, Item, ItemConst, ItemFn, ItemMod, ItemStruct};

/// The role a top-level function plays in the optimal-control problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    Dynamics,
    StageResidual,
    TerminalResidual,
    Constraints,
    TerminalConstraints,
    StageCost,
    TerminalCost,
}

impl Role {
    pub const ALL: [Role; 7] = [
        Role::Dynamics,
        Role::StageResidual,
        Role::TerminalResidual,
        Role::Constraints,
        Role::TerminalConstraints,
        Role::StageCost,
        Role::TerminalCost,
    ];

    /// Whether the role's function reads the input (the terminal ones do not).
    pub fn has_input(self) -> bool {
        !matches!(
            self,
            Role::TerminalResidual | Role::TerminalConstraints | Role::TerminalCost
        )
    }

    /// Whether the role is a scalar cost (`-> f64`, with gradient and Hessian).
    pub fn is_cost(self) -> bool {
        matches!(self, Role::StageCost | Role::TerminalCost)
    }

    /// The function name that declares this role.
    pub fn name(self) -> &'static str {
        match self {
            Role::Dynamics => "dynamics",
            Role::StageResidual => "stage_residual",
            Role::TerminalResidual => "terminal_residual",
            Role::Constraints => "constraints",
            Role::TerminalConstraints => "terminal_constraints",
            Role::StageCost => "stage_cost",
            Role::TerminalCost => "terminal_cost",
        }
    }
}

/// The three argument structs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Arg {
    State,
    Input,
    Params,
}

impl Arg {
    pub const ALL: [Arg; 3] = [Arg::State, Arg::Input, Arg::Params];

    /// The struct name.
    pub fn name(self) -> &'static str {
        match self {
            Arg::State => "State",
            Arg::Input => "Input",
            Arg::Params => "Params",
        }
    }

    pub fn from_name(name: &str) -> Option<Arg> {
        Arg::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// The module as read: its items by kind, in declaration order.
pub struct Module {
    pub item: ItemMod,
    pub structs: HashMap<Arg, ItemStruct>,
    pub fns: HashMap<String, ItemFn>,
    pub consts: HashMap<String, ItemConst>,
}

/// Names the macro itself defines inside the module.
const GENERATED: [&str; 19] = [
    "NX",
    "NU",
    "NP",
    "NY",
    "NYN",
    "NH",
    "Model",
    "DYNAMICS_JAC_X",
    "DYNAMICS_JAC_U",
    "STAGE_RESIDUAL_JAC_X",
    "STAGE_RESIDUAL_JAC_U",
    "TERMINAL_RESIDUAL_JAC_X",
    "CONSTRAINTS_JAC_X",
    "CONSTRAINTS_JAC_U",
    "dynamics_jacobian",
    "stage_residual_jacobian",
    "terminal_residual_jacobian",
    "constraints_jacobian",
    "__ocp",
];

impl Module {
    /// Collects the module's items; reports duplicates, reserved names and a missing
    /// `State` or `dynamics`.
    pub fn parse(item: ItemMod, errors: &mut Vec<syn::Error>) -> Option<Module> {
        let Some((_, items)) = &item.content else {
            errors.push(syn::Error::new_spanned(
                &item,
                "expected an inline module: `mod name { ... }`",
            ));
            return None;
        };
        let mut structs = HashMap::new();
        let mut fns = HashMap::new();
        let mut consts = HashMap::new();
        let mut seen: HashMap<String, Ident> = HashMap::new();
        let mut name = |ident: &Ident, errors: &mut Vec<syn::Error>| {
            let s = ident.to_string();
            if GENERATED.contains(&s.as_str()) || s.starts_with("__ocp") {
                errors.push(syn::Error::new_spanned(
                    ident,
                    format!("`{s}` is a name that #[ocp] generates; rename this item"),
                ));
                return false;
            }
            if seen.contains_key(&s) {
                errors.push(syn::Error::new_spanned(
                    ident,
                    format!("duplicate name `{s}` in the module"),
                ));
                return false;
            }
            seen.insert(s, ident.clone());
            true
        };
        for it in items {
            match it {
                Item::Struct(s) => {
                    if !name(&s.ident, errors) {
                        continue;
                    }
                    if let Some(arg) = Arg::from_name(&s.ident.to_string()) {
                        structs.insert(arg, s.clone());
                    }
                }
                Item::Fn(f) if name(&f.sig.ident, errors) => {
                    fns.insert(f.sig.ident.to_string(), f.clone());
                }
                Item::Const(c) if name(&c.ident, errors) => {
                    consts.insert(c.ident.to_string(), c.clone());
                }
                Item::Enum(e) => {
                    name(&e.ident, errors);
                }
                Item::Type(t) => {
                    name(&t.ident, errors);
                }
                Item::Static(s) => {
                    name(&s.ident, errors);
                }
                _ => {}
            }
        }
        let declared = |n: &str| seen.contains_key(n);
        let (has_state, has_dynamics) = (declared("State"), declared("dynamics"));
        let span = item.ident.span();
        if !has_state {
            errors.push(syn::Error::new(
                span,
                "missing `struct State { .. }`: an #[ocp] module declares its state",
            ));
        }
        if !has_dynamics {
            errors.push(syn::Error::new(
                span,
                "missing `fn dynamics(x: &State, u: &Input, p: &Params) -> State`",
            ));
        }
        Some(Module {
            item,
            structs,
            fns,
            consts,
        })
    }
}
