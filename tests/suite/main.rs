//! The integration tests of tasl, in one binary (one link of clarabel, faer and nalgebra
//! instead of one per test file): a module per stage of the pipeline.
//!
//! `common` and `run_common` are shared helpers; `alloc_count` is the counting allocator
//! the allocation tests read (counting is per thread).

mod alloc_count;
mod common;
mod run_common;

mod bridges;
mod contact;
mod control;
mod expr;
mod hardening;
mod lang;
mod lfd;
mod metrics;
#[cfg(feature = "mujoco")]
mod mujoco;
#[cfg(feature = "mujoco")]
mod mujoco_bottle;
#[cfg(feature = "mujoco")]
mod mujoco_contour;
#[cfg(feature = "mujoco")]
mod mujoco_robot;
#[cfg(feature = "mujoco")]
mod mujoco_tasks;
#[cfg(feature = "mujoco")]
mod mujoco_teacher;
mod proximity;
mod robot;
mod run;
mod stream;

/// The suite's paths (`tasks/…`, `urdf/…`, `tests/data/…`) and the messages it expects are
/// relative to the repository root, where `cargo test` is run; cargo starts a test binary in its
/// package's folder (cli/), so the suite moves to the root before any test runs.
#[ctor::ctor]
fn run_from_the_repository_root() {
    if let Err(e) = std::env::set_current_dir(env!("TASL_ROOT")) {
        eprintln!(
            "cannot enter the repository root {}: {e}",
            env!("TASL_ROOT")
        );
        std::process::exit(1);
    }
}

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;
