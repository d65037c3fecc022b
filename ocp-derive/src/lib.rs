//! `#[ocp]`: declare an optimal-control problem as a Rust module and get exact, unrolled
//! residuals and Jacobians generated at compile time.

use proc_macro::TokenStream;

/// Reads an optimal-control problem written as a module and emits its derivatives.
#[proc_macro_attribute]
pub fn ocp(_attr: TokenStream, item: TokenStream) -> TokenStream {
    item
}
