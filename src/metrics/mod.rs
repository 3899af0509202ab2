//! Force-imitation metrics between demonstrations and executions (seed 001, section 5.1.3).
//!
//! Every recording (a demonstration, or one execution's trace) is an *episode*: a sequence
//! of samples of one scalar signal, by default the force norm. Episodes differ in length, so
//! pooling their samples would favour the long ones; instead every episode gets the same total
//! mass, spread evenly over its samples (eq. 5.1: `w_mk = 1 / (M n_m)`). On that weighted
//! sample:
//!
//! - [`WeightedSample::summary`]: weighted mean, standard deviation, median, and the minimum;
//! - [`wasserstein1`]: the exact Wasserstein-1 distance between two weighted samples, from
//!   their sorted cumulative distribution functions;
//! - [`bootstrap_wasserstein1`]: a percentile bootstrap confidence interval of it, resampling
//!   whole episodes (seeded);
//! - [`ecdf`] and [`histogram`]: the curves `tasl eval --plot` draws.
//!
//! [`table`] reads a numeric CSV (a trace or a demonstration) by column name, and [`signal`]
//! takes the signal of an episode out of it.

pub mod bootstrap;
pub mod ecdf;
pub mod error;
pub mod signal;
pub mod table;
pub(crate) mod wasserstein;
pub mod weights;

pub use bootstrap::{bootstrap_wasserstein1, Bootstrap, BootstrapSettings};
pub use ecdf::{ecdf, histogram, Histogram};
pub use error::MetricsError;
pub use signal::{episode_signal, Episode, SignalChoice};
pub use table::Table;
pub use wasserstein::wasserstein1;
pub use weights::{Summary, WeightedSample};
