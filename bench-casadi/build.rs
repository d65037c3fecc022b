//! Compiles CasADi's generated C (`casadi/tray_casadi.c`, from `tools/casadi_jacobians.py`)
//! with `-O3`, and `-march=native` too when the Rust code is built with
//! `-C target-cpu=native`, so that both sides of the comparison get the same CPU flags.

fn main() {
    let rustflags = std::env::var("CARGO_ENCODED_RUSTFLAGS").unwrap_or_default();
    let native = rustflags
        .split('\x1f')
        .any(|f| f.contains("target-cpu=native"));
    let mut build = cc::Build::new();
    build
        .file("casadi/tray_casadi.c")
        .opt_level(3)
        .warnings(false);
    if native {
        build.flag("-march=native");
    }
    build.compile("tray_casadi");
    println!("cargo:rerun-if-changed=casadi/tray_casadi.c");
    println!("cargo:rerun-if-env-changed=CARGO_ENCODED_RUSTFLAGS");
    println!(
        "cargo:rustc-env=CASADI_C_FLAGS={}",
        if native { "-O3 -march=native" } else { "-O3" }
    );
}
