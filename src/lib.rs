//! Examples and cross-crate tests of the ocp-derive / ocp-runtime / tray-transport toolkit.
//! This package holds no code of its own; see `examples/` and `tests/`.
