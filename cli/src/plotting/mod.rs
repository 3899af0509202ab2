//! Plots of traces and of force distributions, as SVG or PNG (by the file's extension).
//!
//! - [`panels`] picks a trace's columns into panels like seed 002's Figs. 5 and 6: position,
//!   orientation, force, moment, ξ and χ against time, with the monitor events (the trace's
//!   `event` column) and phase changes (a `phase` column) as markers;
//! - [`render`] draws them, and the ECDF and histogram figure of `tasl eval`.
//!
//! Text is drawn with DejaVu Sans embedded in the binary, so no system font is needed.

pub mod panels;
pub mod render;

pub use panels::{default_panels, markers, panels_from_patterns, time_column, Marker};
pub use render::{render_distributions, render_trace, Distribution, Format, TracePanel};

use std::path::PathBuf;
use tasl::metrics::MetricsError;
use thiserror::Error;

/// Why a plot could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The input could not be read, or a column is not in it.
    #[error(transparent)]
    Input(#[from] MetricsError),
    /// The file has no time column.
    #[error("{}: no time column (`time` or `t`)", file.display())]
    NoTimeColumn {
        /// The file.
        file: PathBuf,
    },
    /// Nothing numeric to plot besides time.
    #[error("{}: no numeric column to plot besides time", file.display())]
    NothingToPlot {
        /// The file.
        file: PathBuf,
    },
    /// The output's extension is neither `.svg` nor `.png`.
    #[error("{}: the output must end in .svg or .png", file.display())]
    Format {
        /// The output file.
        file: PathBuf,
    },
    /// Drawing or writing the output failed.
    #[error("{}: {message}", file.display())]
    Draw {
        /// The output file.
        file: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
}
