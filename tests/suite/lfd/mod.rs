//! traPPCA learning from demonstration: splines, PPCA, the pipeline, generators, `tasl learn`/`generate`.

mod cli;
mod generator;
mod pipeline;
mod ppca;
mod recovery;
mod spline;
mod validation;
