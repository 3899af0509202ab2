//! `tasl plot TRACE.csv [-o OUT.svg|OUT.png] [--columns PATTERNS]...`: a trace (or a
//! demonstration) against time, in panels like seed 002's Figs. 5 and 6.

use crate::plotting::{self, PlotError, TracePanel};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::metrics::Table;

/// Arguments of `tasl plot`.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// The trace (`trace.csv` of `tasl run`) or a demonstration CSV.
    pub trace: PathBuf,
    /// Output file, `.svg` or `.png` [default: the trace's name with `.svg`].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// One panel per use: comma-separated column names or patterns with `*`, e.g.
    /// `--columns 'tcp_position.*' --columns xi,'chi*'` [default: position, orientation,
    /// force, moment, ξ, χ and other outputs, picked by name].
    #[arg(long, value_name = "PATTERNS")]
    pub columns: Vec<String>,
    /// The figure's title [default: the trace's path].
    #[arg(long)]
    pub title: Option<String>,
}

fn run_inner(args: &PlotArgs) -> Result<(PathBuf, usize, usize), PlotError> {
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| args.trace.with_extension("svg"));
    // Refuse a bad extension before reading a large trace.
    plotting::Format::of(&out)?;
    let table = Table::load(&args.trace)?;
    let panels = if args.columns.is_empty() {
        plotting::default_panels(&table)?
    } else {
        plotting::panels_from_patterns(&table, &args.columns)?
    };
    let mut markers = plotting::markers(&table)?;
    let time = table
        .numbers(plotting::time_column(&table)?)
        .expect("the time column is numeric");
    markers.extend(exit_marker(&args.trace, time));
    let drawn: Vec<TracePanel> = panels
        .iter()
        .map(|p| TracePanel {
            title: &p.title,
            series: p
                .columns
                .iter()
                .map(|c| {
                    (
                        c.as_str(),
                        table.numbers(c).expect("panel columns are numeric"),
                    )
                })
                .collect(),
        })
        .collect();
    let title = args
        .title
        .clone()
        .unwrap_or_else(|| args.trace.display().to_string());
    plotting::render_trace(&out, &title, time, &drawn, &markers)?;
    Ok((out, panels.len(), markers.len()))
}

/// An exit monitor stops the run without writing to the `event` column; the `summary.json`
/// that `tasl run` writes beside the trace names it (`stop_reason: "monitor:NAME"`). Marked at
/// the last time; nothing if there is no such summary.
fn exit_marker(trace: &std::path::Path, time: &[f64]) -> Option<plotting::Marker> {
    let summary = trace.with_file_name("summary.json");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).ok()?).ok()?;
    let name = doc["stop_reason"].as_str()?.strip_prefix("monitor:")?;
    let last = *time.iter().rev().find(|t| t.is_finite())?;
    Some(plotting::Marker {
        time: last,
        label: format!("{name} (exit)"),
        phase: false,
    })
}

/// Runs `tasl plot`: exit 0 after writing the figure, 1 with the error on stderr.
pub fn run(args: &PlotArgs) -> ExitCode {
    match run_inner(args) {
        Ok((out, panels, markers)) => {
            let plural = |n: usize| if n == 1 { "" } else { "s" };
            println!(
                "wrote {} ({panels} panel{}, {markers} event/phase marker{})",
                out.display(),
                plural(panels),
                plural(markers)
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
