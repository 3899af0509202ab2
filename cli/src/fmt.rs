//! `tasl fmt FILE.task...`: rewrite task files in the canonical layout (comments kept).

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::lang::format::{format_source, tokens};

/// Arguments of `tasl fmt`.
#[derive(Args, Debug, Clone)]
pub struct FmtArgs {
    /// The task files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Change nothing: list the files that are not formatted, and exit 1 if there are any.
    #[arg(long)]
    pub check: bool,
    /// Print the formatted text on stdout instead of rewriting the file.
    #[arg(long)]
    pub stdout: bool,
}

/// Runs `tasl fmt`. A file that does not parse is left alone, with its diagnostics (exit 1).
pub fn run(args: &FmtArgs) -> ExitCode {
    let mut failed = false;
    for file in &args.files {
        match format_file(file, args) {
            Ok(()) => {}
            Err(message) => {
                eprintln!("{message}");
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn format_file(file: &PathBuf, args: &FmtArgs) -> Result<(), String> {
    let name = file.display();
    let source =
        tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Task, file)
            .map_err(|e| format!("{name}: cannot read task file: {e}"))?;
    // Only a file that parses is formatted: the layout rules assume its statements.
    if let Err(items) = tasl::lang::parser::parse(&source) {
        let d = tasl::lang::Diagnostics::new(file, &source, items);
        return Err(format!("{d}\n{name}: not formatted, it does not parse"));
    }
    let formatted = format_source(&source).map_err(|e| format!("{name}: {e}"))?;
    // The formatter changes whitespace only; anything else would be a defect here.
    if tokens(&formatted) != tokens(&source) {
        return Err(format!(
            "{name}: not formatted: the formatter would change a token (a defect; please report it)"
        ));
    }
    if args.stdout {
        print!("{formatted}");
    } else if args.check {
        if formatted != source {
            return Err(format!("{name}: not formatted (run `tasl fmt {name}`)"));
        }
    } else if formatted != source {
        std::fs::write(file, &formatted).map_err(|e| format!("{name}: cannot write: {e}"))?;
    }
    Ok(())
}
