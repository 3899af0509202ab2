//! With the `mujoco` feature, the extension module finds libmujoco where the PyPI `mujoco`
//! package keeps it: `site-packages/mujoco/`, beside `site-packages/tasl/` (an rpath relative
//! to the module). Building needs MUJOCO_DYNAMIC_LINK_DIR (scripts/setup-mujoco.sh unpacks
//! the same 3.17.0 library from that wheel); at run time `tasl/__init__.py` falls back to
//! loading the library from wherever `mujoco` is installed.
fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
    }
}
