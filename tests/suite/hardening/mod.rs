//! Hardening (issue: no crash on any input): size limits on input files, a structure-aware
//! generator of hostile tasks, evaluator memory on huge graphs, and a randomized soak.

mod generated;
mod high_weight;
mod input_size;
mod large_chain;
mod soak;
