//! Sets `TASL_ROOT`, the repository's top folder, for the integration suite (tests/suite), whose
//! tasks, URDFs and fixtures are found from there. With the `mujoco` feature, adds the MuJoCo
//! library folder (`MUJOCO_DYNAMIC_LINK_DIR`, set up by scripts/setup-mujoco.sh) as an rpath, so
//! the binary and the tests run without LD_LIBRARY_PATH.
fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    let manifest = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.parent().unwrap_or(&manifest);
    println!("cargo::rustc-env=TASL_ROOT={}", root.display());
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(dir) if !dir.is_empty() => {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
        // mujoco-rs's own build script then stops with its message; ours says what to run.
        _ => println!(
            "cargo::warning=the `mujoco` feature needs MUJOCO_DYNAMIC_LINK_DIR: run `bash scripts/setup-mujoco.sh` and export what it prints"
        ),
    }
}
