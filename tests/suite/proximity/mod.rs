//! Proximity: collision bodies, signed distances against closed forms, the distance node's
//! Jacobian against finite differences, self-collision pairs, the language's obstacles and
//! distance constraints, and closed-loop avoidance runs.

mod cli;
mod distance;
mod geometry;
mod language;
mod panda;
mod randomized;
mod replay;
mod runs;
mod self_collision;
mod sensors;

use std::path::PathBuf;

/// A file of tests/data/proximity.
pub(crate) fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
        .join("tests/data/proximity")
        .join(name)
}
