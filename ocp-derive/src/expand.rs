//! The pipeline: parse -> check -> lower (DAG, derivatives) -> emit.

use std::collections::HashMap;

use proc_macro2::TokenStream;
use quote::{quote, ToTokens};
use syn::{Item, ItemMod};

use crate::lower::{lower, Dims};
use crate::parse::{Module, Role};
use crate::{check, emit};

/// Expands `#[ocp]` on `item`. On errors, the module is kept as written and every error is
/// reported as a `compile_error!` at its tokens.
pub fn expand(attr: TokenStream, item: TokenStream) -> TokenStream {
    let mut errors = Vec::new();
    if !attr.is_empty() {
        errors.push(syn::Error::new_spanned(&attr, "#[ocp] takes no arguments"));
    }
    let module: ItemMod = match syn::parse2(item.clone()) {
        Ok(m) => m,
        Err(e) => {
            let e = syn::Error::new(e.span(), "#[ocp] applies to an inline module");
            return with_errors(item, vec![e]);
        }
    };
    match generate(module, &mut errors) {
        Some(expanded) if errors.is_empty() => expanded,
        _ => with_errors(item, errors),
    }
}

fn generate(item: ItemMod, errors: &mut Vec<syn::Error>) -> Option<TokenStream> {
    let module = Module::parse(item, errors)?;
    let structs = check::structs(&module, errors);
    if !errors.is_empty() {
        return None;
    }
    let sigs: Vec<_> = Role::ALL
        .into_iter()
        .filter_map(|r| check::role(&module, &structs, r, errors))
        .collect();
    if !errors.is_empty() {
        return None;
    }
    let dims = Dims::of(&structs);
    let mut lowered = Vec::new();
    for sig in &sigs {
        match lower(&module, &structs, sig, dims) {
            Ok(l) => lowered.push(l),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return None;
    }
    let outputs: HashMap<Role, usize> = sigs.iter().map(|s| (s.role, s.outputs)).collect();
    let generated = emit::items(&structs, &lowered, &outputs);
    let mut item = module.item;
    if let Some((_, items)) = &mut item.content {
        items.push(Item::Verbatim(generated));
    }
    Some(item.into_token_stream())
}

fn with_errors(item: TokenStream, errors: Vec<syn::Error>) -> TokenStream {
    let errors = errors.into_iter().map(|e| e.to_compile_error());
    quote!(#item #(#errors)*)
}
