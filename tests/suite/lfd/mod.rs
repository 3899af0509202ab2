//! traPPCA learning from demonstration: splines, PPCA, the pipeline, generators, `tasl learn`/`generate`.

mod cli;
mod conditioning;
mod drift;
mod generalization;
mod generator;
mod lasa;
mod noise_group;
mod pipeline;
mod ppca;
mod recovery;
mod segments;
mod spline;
mod validation;
