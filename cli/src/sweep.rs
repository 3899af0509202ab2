//! `tasl sweep`: one task over a grid of parameter overrides and scene perturbations, several
//! trials per cell, runs in parallel; a JSON and a markdown table of the successes, and the
//! traces of the failed runs kept for inspection.
//!
//! Each run is a `tasl run` child process of this executable: a run that fails, stops or even
//! crashes is one row of the table, never the end of the sweep, and runs share nothing.
use super::parse::parse_owned as parse_assignment;
use super::parse::parse_positive;
use super::progress::progress_bar;
use clap::Args;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `tasl sweep`.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// The task file to run.
    pub file: PathBuf,
    /// A grid axis over a task parameter (repeatable): `--grid k4=2,5,10`. The cells are every
    /// combination of the axes' values.
    #[arg(long = "grid", value_name = "NAME=V1,V2,...", value_parser = parse_param_axis)]
    pub grid: Vec<(String, Vec<f64>)>,
    /// A grid axis over a scene placeholder `${NAME}` (repeatable, with `--robot mujoco
    /// --scene` after `--`): `--scene-grid tilt=-5,0,5`; values are passed as `--scene-set`.
    #[arg(long = "scene-grid", value_name = "NAME=V1,V2,...", value_parser = parse_scene_axis)]
    pub scene_grid: Vec<(String, Vec<String>)>,
    /// A parameter override common to every run (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Trials per cell.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub trials: u32,
    /// Base seed: trial k runs with `--ft-seed SEED + k` (MuJoCo sensor noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Runs at a time [default: the available cores].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// A run succeeds when its stop reason is one of these (repeatable), e.g.
    /// `monitor:opened` [default: any exit monitor, `monitor:*`].
    #[arg(long = "success", value_name = "STOP_REASON")]
    pub success: Vec<String>,
    /// A condition on the run's summary.json that success also needs (repeatable):
    /// `PATH<VALUE`, `PATH>VALUE` (or `<=`, `>=`), PATH a dotted key, e.g.
    /// `scene.workpiece.displacement.max<0.005` with `--record workpiece`.
    #[arg(long = "require", value_name = "PATH<VALUE", value_parser = parse_requirement)]
    pub require: Vec<Requirement>,
    /// Simulated duration of each run, s [default: the task's].
    #[arg(long, value_parser = parse_positive)]
    pub duration: Option<f64>,
    /// Keep the trace of every run, not only those of the failed runs.
    #[arg(long)]
    pub keep_all: bool,
    /// Output folder: sweep.json, sweep.md and runs/.
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
    /// Hide the progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Options for every `tasl run`, after `--`: e.g. `-- --robot mujoco --scene S.xml`.
    #[arg(last = true, value_name = "RUN_OPTIONS")]
    pub run_options: Vec<String>,
}

/// Parse `--scene-grid NAME=V1,V2,...` (any text without commas).
pub fn parse_scene_axis(s: &str) -> Result<(String, Vec<String>), String> {
    match s.split_once('=') {
        Some((n, vs)) if !n.trim().is_empty() && !vs.trim().is_empty() => Ok((
            n.trim().to_string(),
            vs.split(',').map(|v| v.trim().to_string()).collect(),
        )),
        _ => Err(format!("expected NAME=V1,V2,..., got `{s}`")),
    }
}

/// Parse `--grid NAME=V1,V2,...` (finite numbers).
pub fn parse_param_axis(s: &str) -> Result<(String, Vec<f64>), String> {
    let (name, values) = parse_scene_axis(s)?;
    let values = values
        .iter()
        .map(|v| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("--grid {name}: `{v}` is not a finite number"))
        })
        .collect::<Result<_, _>>()?;
    Ok((name, values))
}

/// A condition on a number in summary.json.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirement {
    /// Dotted path into summary.json.
    pub path: String,
    /// `<`, `<=`, `>` or `>=`.
    pub op: &'static str,
    /// The bound.
    pub value: f64,
}

impl Requirement {
    /// `Ok(())` when `summary` meets it, else why not.
    fn check(&self, summary: &serde_json::Value) -> Result<(), String> {
        let mut v = summary;
        for key in self.path.split('.') {
            v = v
                .get(key)
                .ok_or_else(|| format!("{}: no `{key}` in summary.json", self.path))?;
        }
        let x = v
            .as_f64()
            .ok_or_else(|| format!("{}: not a number in summary.json", self.path))?;
        let ok = match self.op {
            "<" => x < self.value,
            "<=" => x <= self.value,
            ">" => x > self.value,
            _ => x >= self.value,
        };
        if ok {
            Ok(())
        } else {
            Err(format!(
                "{} = {x} (needs {} {})",
                self.path, self.op, self.value
            ))
        }
    }
}

/// Parse `--require PATH<VALUE` (also `<=`, `>`, `>=`).
pub fn parse_requirement(s: &str) -> Result<Requirement, String> {
    let at = s
        .find(['<', '>'])
        .ok_or_else(|| format!("expected PATH<VALUE or PATH>VALUE, got `{s}`"))?;
    let (path, rest) = s.split_at(at);
    let (op, value) = if let Some(v) = rest.strip_prefix("<=") {
        ("<=", v)
    } else if let Some(v) = rest.strip_prefix(">=") {
        (">=", v)
    } else if let Some(v) = rest.strip_prefix('<') {
        ("<", v)
    } else {
        (">", &rest[1..])
    };
    let value = value
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("--require {s}: `{}` is not a finite number", value.trim()))?;
    let path = path.trim();
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(format!(
            "--require {s}: expected a dotted summary.json path before `{op}`"
        ));
    }
    Ok(Requirement {
        path: path.to_string(),
        op,
        value,
    })
}

/// One cell of the grid: a value per axis.
#[derive(Clone, Debug, Serialize)]
struct Cell {
    params: Vec<(String, f64)>,
    scene: Vec<(String, String)>,
}

/// One run of one cell.
#[derive(Clone, Debug, Serialize)]
struct RunRecord {
    trial: u32,
    success: bool,
    /// The `--require` conditions the run did not meet.
    unmet: Vec<String>,
    stop_reason: String,
    /// The run's folder (removed after a success unless `--keep-all`).
    run_dir: Option<String>,
    wall_seconds: f64,
}

#[derive(Serialize)]
struct CellReport {
    params: serde_json::Map<String, serde_json::Value>,
    scene: serde_json::Map<String, serde_json::Value>,
    successes: u32,
    runs: Vec<RunRecord>,
}

#[derive(Serialize)]
struct SweepReport {
    task: String,
    trials: u32,
    seed: u64,
    success_when: Vec<String>,
    require: Vec<String>,
    run_options: Vec<String>,
    cells: Vec<CellReport>,
    successes: u32,
    runs: u32,
    wall_seconds: f64,
}

/// The cartesian product of the axes, the last axis varying fastest.
fn cells(args: &SweepArgs) -> Vec<Cell> {
    let mut cells = vec![Cell {
        params: vec![],
        scene: vec![],
    }];
    for (name, values) in &args.grid {
        cells = times(cells, values, |c, v| c.params.push((name.clone(), *v)));
    }
    for (name, values) in &args.scene_grid {
        cells = times(cells, values, |c, v| {
            c.scene.push((name.clone(), v.clone()))
        });
    }
    cells
}

/// Every cell once per value of one more axis, `set` adding the value to the cell.
fn times<T>(cells: Vec<Cell>, values: &[T], set: impl Fn(&mut Cell, &T)) -> Vec<Cell> {
    cells
        .iter()
        .flat_map(|c| {
            values.iter().map(|v| {
                let mut c = c.clone();
                set(&mut c, v);
                c
            })
        })
        .collect()
}

/// The value following `--name` (or in `--name=value`) among the run options.
fn run_option<'a>(opts: &'a [String], name: &str) -> Option<&'a str> {
    let eq = format!("{name}=");
    opts.iter().enumerate().find_map(|(i, o)| {
        if o == name {
            opts.get(i + 1).map(String::as_str)
        } else {
            o.strip_prefix(&eq)
        }
    })
}

/// Refuses a sweep that cannot run before any run starts: a task that does not load with a
/// cell's overrides, a scene axis without `--robot mujoco --scene`, a placeholder the scene
/// lacks.
fn preflight(args: &SweepArgs, cells: &[Cell]) -> Result<(), String> {
    for (name, _) in args.grid.iter() {
        if args.set.iter().any(|(n, _)| n == name) {
            return Err(format!(
                "--set {name} and --grid {name}: give the parameter once"
            ));
        }
    }
    for cell in cells.iter().take(1) {
        let mut overrides = args.set.clone();
        overrides.extend(cell.params.iter().cloned());
        tasl::lang::load_task(&args.file, &overrides).map_err(|d| d.render(false))?;
    }
    let mujoco = run_option(&args.run_options, "--robot") == Some("mujoco");
    if !args.scene_grid.is_empty() {
        let scene = run_option(&args.run_options, "--scene").filter(|_| mujoco);
        let Some(scene) = scene else {
            return Err("--scene-grid needs `-- --robot mujoco --scene SCENE.xml`".into());
        };
        let text =
            tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Xml, scene)
                .map_err(|e| format!("{scene}: {e}"))?;
        let values: Vec<(String, String)> = cells[0].scene.clone();
        tasl::backends::scene_template::instantiate(&text, scene, &values)
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn succeeded(stop_reason: &str, success: &[String]) -> bool {
    if success.is_empty() {
        stop_reason.starts_with("monitor:")
    } else {
        success.iter().any(|s| s == stop_reason)
    }
}

/// One `tasl run` of `cell`, trial `trial`, into `dir`.
fn run_one(args: &SweepArgs, cell: &Cell, trial: u32, dir: &Path) -> RunRecord {
    let start = Instant::now();
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("tasl"));
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&args.file)
        .arg("--out")
        .arg(dir)
        .arg("--quiet");
    for (n, v) in args.set.iter().chain(&cell.params) {
        cmd.arg("--set").arg(format!("{n}={v}"));
    }
    for (n, v) in &cell.scene {
        cmd.arg("--scene-set").arg(format!("{n}={v}"));
    }
    if let Some(d) = args.duration {
        cmd.arg("--duration").arg(d.to_string());
    }
    if run_option(&args.run_options, "--robot") == Some("mujoco") {
        cmd.arg("--ft-seed")
            .arg(args.seed.wrapping_add(u64::from(trial)).to_string());
    }
    cmd.args(&args.run_options);
    let mut unmet = Vec::new();
    let stop_reason = match cmd.output() {
        Err(e) => format!("not started: {e}"),
        Ok(out) => {
            let _ = std::fs::write(dir.join("stderr.txt"), &out.stderr);
            let summary = std::fs::read_to_string(dir.join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            match summary.as_ref() {
                Some(s) if s["stop_reason"].is_string() => {
                    unmet = args
                        .require
                        .iter()
                        .filter_map(|r| r.check(s).err())
                        .collect();
                    s["stop_reason"].as_str().unwrap_or_default().to_string()
                }
                _ => {
                    let err = String::from_utf8_lossy(&out.stderr);
                    let last = err.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("");
                    format!("no summary (exit {:?}): {last}", out.status.code())
                }
            }
        }
    };
    let success = succeeded(&stop_reason, &args.success) && unmet.is_empty();
    RunRecord {
        trial,
        success,
        unmet,
        stop_reason,
        run_dir: Some(dir.display().to_string()),
        wall_seconds: start.elapsed().as_secs_f64(),
    }
}

fn markdown(args: &SweepArgs, cells: &[Cell], report: &SweepReport) -> String {
    let mut names: Vec<String> = args.grid.iter().map(|(n, _)| n.clone()).collect();
    names.extend(args.scene_grid.iter().map(|(n, _)| format!("scene {n}")));
    let mut md = format!(
        "# Sweep of {}\n\n{} runs, {} succeeded ({}), {:.1} s\n\n",
        report.task,
        report.runs,
        report.successes,
        {
            let mut when = if args.success.is_empty() {
                "success: any exit monitor".to_string()
            } else {
                format!("success: {}", args.success.join(" or "))
            };
            for r in &args.require {
                when.push_str(&format!(", {} {} {}", r.path, r.op, r.value));
            }
            when
        },
        report.wall_seconds
    );
    let header: Vec<String> = names
        .iter()
        .cloned()
        .chain(["success".into(), "stop reasons".into()])
        .collect();
    md.push_str(&format!("| {} |\n", header.join(" | ")));
    md.push_str(&format!("|{}\n", " --- |".repeat(header.len())));
    for (cell, c) in cells.iter().zip(&report.cells) {
        let mut row: Vec<String> = cell.params.iter().map(|(_, v)| v.to_string()).collect();
        row.extend(cell.scene.iter().map(|(_, v)| v.clone()));
        let mark = if c.successes as usize == c.runs.len() {
            "✓"
        } else {
            "×"
        };
        row.push(format!("{mark} {}/{}", c.successes, c.runs.len()));
        let mut reasons: Vec<&str> = c
            .runs
            .iter()
            .flat_map(|r| {
                std::iter::once(r.stop_reason.as_str()).chain(r.unmet.iter().map(String::as_str))
            })
            .collect();
        reasons.sort();
        reasons.dedup();
        row.push(reasons.join(", ").replace('|', "/"));
        md.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    md
}

/// Runs `tasl sweep`.
pub fn run(args: &SweepArgs) -> ExitCode {
    let cells = cells(args);
    if let Err(e) = preflight(args, &cells) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    let runs_dir = args.out.join("runs");
    if let Err(e) = std::fs::create_dir_all(&runs_dir) {
        eprintln!("error: {}: cannot create: {e}", runs_dir.display());
        return ExitCode::from(1);
    }
    let jobs = args
        .jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total = cells.len() * args.trials as usize;
    let bar = progress_bar(total as u64, !args.quiet && std::io::stderr().is_terminal());
    let next = AtomicUsize::new(0);
    let records: Mutex<Vec<Option<RunRecord>>> = Mutex::new(vec![None; total]);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs.min(total) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= total {
                    break;
                }
                let (c, trial) = (k / args.trials as usize, (k % args.trials as usize) as u32);
                let dir = runs_dir.join(format!("cell{c:03}-trial{trial:03}"));
                let mut r = run_one(args, &cells[c], trial, &dir);
                if r.success && !args.keep_all {
                    let _ = std::fs::remove_dir_all(&dir);
                    r.run_dir = None;
                }
                if let Ok(mut all) = records.lock() {
                    all[k] = Some(r);
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    let records = records.into_inner().unwrap_or_default();
    let mut report = SweepReport {
        task: args.file.display().to_string(),
        trials: args.trials,
        seed: args.seed,
        success_when: args.success.clone(),
        require: args
            .require
            .iter()
            .map(|r| format!("{}{}{}", r.path, r.op, r.value))
            .collect(),
        run_options: args.run_options.clone(),
        cells: Vec::new(),
        successes: 0,
        runs: total as u32,
        wall_seconds: start.elapsed().as_secs_f64(),
    };
    for (c, cell) in cells.iter().enumerate() {
        let runs: Vec<RunRecord> = (0..args.trials as usize)
            .filter_map(|t| records[c * args.trials as usize + t].clone())
            .collect();
        let successes = runs.iter().filter(|r| r.success).count() as u32;
        report.successes += successes;
        report.cells.push(CellReport {
            params: cell
                .params
                .iter()
                .map(|(n, v)| (n.clone(), serde_json::json!(v)))
                .collect(),
            scene: cell
                .scene
                .iter()
                .map(|(n, v)| (n.clone(), serde_json::json!(v)))
                .collect(),
            successes,
            runs,
        });
    }
    let md = markdown(args, &cells, &report);
    let json = serde_json::to_string_pretty(&report).unwrap_or_default();
    for (name, text) in [("sweep.json", json.as_str()), ("sweep.md", md.as_str())] {
        let path = args.out.join(name);
        if let Err(e) = std::fs::write(&path, text) {
            eprintln!("error: {}: cannot write: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    if !args.quiet {
        eprintln!(
            "{}: {}/{} runs succeeded in {:.1} s; {}",
            args.file.display(),
            report.successes,
            report.runs,
            report.wall_seconds,
            args.out.join("sweep.md").display()
        );
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requirements_parse_and_check() {
        let r = parse_requirement("scene.box.displacement.max<=0.005").unwrap();
        assert_eq!(
            (r.path.as_str(), r.op, r.value),
            ("scene.box.displacement.max", "<=", 0.005)
        );
        let summary = serde_json::json!({"scene": {"box": {"displacement": {"max": 0.004}}}});
        assert!(r.check(&summary).is_ok());
        let r = parse_requirement("scene.box.displacement.max > 0.004").unwrap();
        assert!(r.check(&summary).unwrap_err().contains("needs > 0.004"));
        let r = parse_requirement("scene.cork.position.max>0.5").unwrap();
        assert!(r.check(&summary).unwrap_err().contains("no `cork`"));
        for bad in ["a.b", "a.b<x", "<1", "a..b<1", "a<inf"] {
            assert!(parse_requirement(bad).is_err(), "{bad}");
        }
    }
}
