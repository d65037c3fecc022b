//! The pipeline: parse -> check -> lower (DAG, derivatives) -> emit.

use std::collections::HashMap;

use proc_macro2::TokenStream;
use quote::{quote, ToTokens};
use syn::{Item, ItemMod};

use crate::lower::{lower, Dims};
use crate::parse::{Module, Role};
use crate::{check, emit};

/// Expands `#[ocp]` on `item`. On errors, every error is reported as a `compile_error!` at
/// its tokens, and the module is emitted as a stand-in (see [`stand_in`]).
pub fn expand(attr: TokenStream, item: TokenStream) -> TokenStream {
    let mut errors = Vec::new();
    let options = match Options::parse(attr) {
        Ok(o) => o,
        Err(e) => {
            errors.push(e);
            Options::default()
        }
    };
    let runtime = options.runtime.clone();
    let module: ItemMod = match syn::parse2(item.clone()) {
        Ok(m) => m,
        Err(e) => {
            let e = syn::Error::new(e.span(), "#[ocp] applies to an inline module");
            return with_errors(item, vec![e]);
        }
    };
    let kept = module.clone();
    match generate(module, &options, &mut errors) {
        Some(expanded) if errors.is_empty() => expanded,
        _ => with_errors(stand_in(kept, &runtime), errors),
    }
}

/// The stand-in `Model`: an `OcpModel` of no states whose methods are `unimplemented!()`.
fn model_stand_in() -> TokenStream {
    quote! {
        /// Stand-in of a model whose `#[ocp]` expansion failed.
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        pub struct Model;
        #[allow(unused_variables)]
        impl __ocp_runtime::OcpModel for Model {
            const NX: usize = 0;
            const NU: usize = 0;
            const NP: usize = 0;
            const NY: usize = 0;
            const NYN: usize = 0;
            const NH: usize = 0;
            const DYNAMICS_JAC_X: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const DYNAMICS_JAC_U: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const STAGE_RESIDUAL_JAC_X: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const STAGE_RESIDUAL_JAC_U: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const TERMINAL_RESIDUAL_JAC_X: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const CONSTRAINTS_JAC_X: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            const CONSTRAINTS_JAC_U: __ocp_runtime::Sparsity = __ocp_runtime::Sparsity::new(0, 0, &[]);
            fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn dynamics_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn stage_residual(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn stage_residual_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn terminal_residual(&self, x: &[f64], p: &[f64], y: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn constraints(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64]) {
                ::core::unimplemented!()
            }
            fn constraints_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64], jac_x: &mut [f64], jac_u: &mut [f64]) {
                ::core::unimplemented!()
            }
        }
    }
}

/// The module of a failed expansion: its structs and constants as written, every function
/// with its signature and an `unimplemented!()` body, and the generated items' names with
/// stand-in values (`NX`, ... = 0, a `Model` implementing `OcpModel` whose methods are
/// `unimplemented!()`). So rustc reports the macro's errors once, not again for the
/// bodies, and uses of `Model`, `NX`, ... elsewhere in the crate add no errors of their
/// own (as thiserror emits stand-in impls on error).
fn stand_in(mut module: ItemMod, runtime: &syn::Path) -> TokenStream {
    if let Some((_, items)) = &mut module.content {
        for item in items.iter_mut() {
            if let Item::Fn(f) = item {
                *f.block = syn::parse_quote!({ ::core::unimplemented!() });
                f.attrs
                    .push(syn::parse_quote!(#[allow(unused_variables, dead_code)]));
            }
        }
        // Stand-ins only for names the module does not define itself (a user item named
        // like a generated one is an error the macro reports already).
        let defined: Vec<String> = items
            .iter()
            .filter_map(|item| match item {
                Item::Const(c) => Some(c.ident.to_string()),
                Item::Struct(st) => Some(st.ident.to_string()),
                Item::Fn(f) => Some(f.sig.ident.to_string()),
                Item::Static(st) => Some(st.ident.to_string()),
                Item::Type(t) => Some(t.ident.to_string()),
                Item::Enum(e) => Some(e.ident.to_string()),
                _ => None,
            })
            .collect();
        let free = |name: &str| !defined.iter().any(|d| d == name);
        let mut stand_ins = quote! {
            #[doc(hidden)]
            #[allow(unused_imports)]
            use #runtime as __ocp_runtime;
        };
        for name in ["NX", "NU", "NP", "NY", "NYN", "NH", "NHN"] {
            if free(name) {
                let ident = syn::Ident::new(name, proc_macro2::Span::call_site());
                stand_ins.extend(quote! {
                    #[allow(dead_code)]
                    pub const #ident: usize = 0;
                });
            }
        }
        if free("Model") {
            stand_ins.extend(model_stand_in());
        }
        items.push(Item::Verbatim(stand_ins));
    }
    module.into_token_stream()
}

/// The attribute's arguments: `crate = path` for a renamed or re-exported runtime (as
/// serde's `crate = "..."`; default `::ocp_runtime`) and `hessians` for the weighted
/// Hessians of every role, comma-separated in any order.
#[derive(Clone)]
struct Options {
    runtime: syn::Path,
    hessians: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            runtime: syn::parse_quote!(::ocp_runtime),
            hessians: false,
        }
    }
}

impl Options {
    fn parse(attr: TokenStream) -> syn::Result<Options> {
        let mut options = Options::default();
        if attr.is_empty() {
            return Ok(options);
        }
        let parser = |input: syn::parse::ParseStream| {
            let (mut runtime, mut hessians) = (None, false);
            loop {
                if input.peek(syn::Token![crate]) {
                    input.parse::<syn::Token![crate]>()?;
                    input.parse::<syn::Token![=]>()?;
                    if runtime.replace(input.parse::<syn::Path>()?).is_some() {
                        return Err(input.error("`crate = path` given twice"));
                    }
                } else {
                    let id: syn::Ident = input.parse()?;
                    if id != "hessians" {
                        return Err(syn::Error::new(
                            id.span(),
                            format!("unknown argument `{id}`"),
                        ));
                    }
                    if hessians {
                        return Err(syn::Error::new(id.span(), "`hessians` given twice"));
                    }
                    hessians = true;
                }
                if input.is_empty() {
                    return Ok((runtime, hessians));
                }
                input.parse::<syn::Token![,]>()?;
                if input.is_empty() {
                    return Ok((runtime, hessians));
                }
            }
        };
        let (runtime, hessians) = syn::parse::Parser::parse2(parser, attr).map_err(|e| {
            syn::Error::new(
                e.span(),
                format!(
                    "{e}: #[ocp] takes no arguments, or a comma-separated list of \
                         `crate = path` (the ocp_runtime crate, for example \
                         `#[ocp(crate = my_runtime)]` where Cargo.toml renames it) and \
                         `hessians` (generate the weighted Hessians)"
                ),
            )
        })?;
        if let Some(r) = runtime {
            options.runtime = r;
        }
        options.hessians = hessians;
        Ok(options)
    }
}

fn generate(item: ItemMod, options: &Options, errors: &mut Vec<syn::Error>) -> Option<TokenStream> {
    let runtime = &options.runtime;
    let module = Module::parse(item, errors)?;
    let structs = check::structs(&module, errors);
    if !errors.is_empty() {
        return None;
    }
    // Roles with a valid signature are lowered even when another role's is not, so that
    // all errors of the module are reported at once.
    let sigs: Vec<_> = Role::ALL
        .into_iter()
        .filter_map(|r| check::role(&module, &structs, r, errors))
        .collect();
    let dims = Dims::of(&structs);
    let mut lowered = Vec::new();
    for sig in &sigs {
        let hessian = options.hessians || sig.role.is_cost();
        match lower(&module, &structs, sig, dims, hessian) {
            Ok(l) => lowered.push(l),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return None;
    }
    let outputs: HashMap<Role, usize> = sigs.iter().map(|s| (s.role, s.outputs)).collect();
    let generated = emit::items(&structs, &lowered, &outputs, options.hessians);
    let mut item = module.item;
    if let Some((_, items)) = &mut item.content {
        // The generated items name the runtime through this alias only.
        items.push(Item::Verbatim(quote! {
            #[doc(hidden)]
            #[allow(unused_imports)]
            use #runtime as __ocp_runtime;
        }));
        items.push(Item::Verbatim(generated));
    }
    Some(item.into_token_stream())
}

fn with_errors(item: TokenStream, errors: Vec<syn::Error>) -> TokenStream {
    let errors = errors.into_iter().map(|e| e.to_compile_error());
    quote!(#item #(#errors)*)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Token text broken into one statement or item per line, for a readable diff.
    fn lines(ts: &TokenStream) -> String {
        let mut out = String::new();
        let (mut in_string, mut brackets) = (false, 0usize);
        for c in ts.to_string().chars() {
            match c {
                '"' => in_string = !in_string,
                '[' if !in_string => brackets += 1,
                ']' if !in_string => brackets = brackets.saturating_sub(1),
                _ => {}
            }
            if c == ' ' && out.ends_with('\n') {
                continue;
            }
            out.push(c);
            if !in_string && (matches!(c, '{' | '}') || (c == ';' && brackets == 0)) {
                out.push('\n');
            }
        }
        out
    }

    /// The whole expansion of a small OCP, against a checked-in snapshot; regenerate with
    /// `OCP_DERIVE_BLESS=1 cargo test -p ocp-derive --lib` and review the diff.
    #[test]
    fn expansion_snapshot() {
        let item = quote! {
            pub mod decay {
                pub struct State { pub x: f64, pub v: [f64; 2] }
                pub struct Input { pub u: f64 }
                pub struct Params { pub k: f64 }
                pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
                    State { x: -p.k * x.x + u.u, v: [x.v[1], x.x.sin() * x.v[0]] }
                }
                pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 2] {
                    [x.x * 1.0 + 0.0, u.u.powi(2)]
                }
                pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 1] {
                    [x.v[0] - x.v[0] + x.x]
                }
            }
        };
        let got = lines(&expand(TokenStream::new(), item));
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/snapshots/decay.expanded"
        );
        if std::env::var_os("OCP_DERIVE_BLESS").is_some() {
            std::fs::write(path, &got).unwrap();
        }
        let want = std::fs::read_to_string(path).unwrap_or_default();
        assert!(got == want, "expansion differs from {path}:\n{got}");
    }

    #[test]
    fn errors_are_collected_from_several_functions() {
        let item = quote! {
            mod m {
                pub struct State { pub x: f64 }
                pub fn dynamics(x: &State) -> State { State { x: x.y } }
                pub fn stage_residual(x: &State) -> [f64; 1] { [x.x.cbrt()] }
            }
        };
        let out = expand(TokenStream::new(), item).to_string();
        assert!(out.contains("no field `y` in `State`"), "{out}");
        assert!(out.contains("unsupported method `cbrt`"), "{out}");
        assert_eq!(out.matches("compile_error").count(), 2, "{out}");
    }

    /// The tray-shaped 37-state model (the root package's `src/models/arm.rs`) expands
    /// without errors; prints the expansion time and size (no timing assertion).
    #[test]
    fn expands_the_tray_shaped_models() {
        let src = include_str!("../../src/models/arm.rs");
        let file: syn::File = syn::parse_str(src).unwrap();
        let mut expanded = 0;
        for item in file.items {
            let Item::Mod(mut m) = item else { continue };
            m.attrs
                .retain(|a| !a.path().segments.iter().any(|s| s.ident == "ocp"));
            let name = m.ident.to_string();
            let start = std::time::Instant::now();
            let out = expand(TokenStream::new(), m.into_token_stream());
            let elapsed = start.elapsed();
            let text = out.to_string();
            assert!(!text.contains("compile_error"), "{name}: {text}");
            assert!(text.contains("fn dynamics_jacobian"), "{name}");
            assert!(
                text.contains("pub fn constraints_jacobian (x") == (name == "arm37"),
                "{name}"
            );
            eprintln!(
                "{name}: expanded in {elapsed:?}, {} bytes of tokens",
                text.len()
            );
            expanded += 1;
        }
        assert_eq!(expanded, 2);
    }
}
