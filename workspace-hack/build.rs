//! Empty: the build script exists so that the host-side `[build-dependencies]` are resolved with
//! the proc-macros' dependencies (see Cargo.toml).
fn main() {}
