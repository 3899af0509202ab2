//! `tasl check FILE.task [--set name=value]...`: parse, check and summarize a task.

use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::expr::VarKind;
use tasl::lang::{load_task_with_package_path, LoadedTask};
use tasl::task::{ConstraintKind, Priority};

/// Arguments of `tasl check`.
#[derive(Args, Debug, Clone)]
pub struct CheckArgs {
    /// The task file.
    pub file: PathBuf,
    /// Override a parameter: `--set k=4` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, f64)>,
    /// A folder searched for `package://` collision meshes (repeatable): the folder containing
    /// the package NAME; searched before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

/// Parses `name=value` of a `--set` option.
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    super::parse::parse_owned(s).map_err(|e| format!("--set: {e}"))
}

/// Runs `tasl check`: the summary on stdout and exit 0, or diagnostics on stderr and exit 1.
pub fn run(args: &CheckArgs) -> ExitCode {
    match load_task_with_package_path(&args.file, &args.set, &args.package_path) {
        Ok(t) => {
            // Rendered where they are, with their help (e.g. "this looks like degrees").
            if let Some(w) = t.show_warnings(std::io::stderr().is_terminal()) {
                eprint!("{w}");
            }
            print!("{}", summary(&t));
            ExitCode::SUCCESS
        }
        Err(d) => {
            let stderr = std::io::stderr();
            if stderr.is_terminal() {
                eprint!("{}", d.render(true));
            } else {
                eprintln!("{d}");
            }
            ExitCode::FAILURE
        }
    }
}

/// The summary printed by `tasl check`: variables, constraint rows by kind and priority,
/// bounds, monitors, outputs.
pub fn summary(t: &LoadedTask) -> String {
    let task = &t.task;
    let vars = task.graph().variables();
    let nj = vars.iter().filter(|v| v.kind == VarKind::Joint).count();
    let nf = vars.iter().filter(|v| v.kind == VarKind::Feature).count();
    let mut out = format!("{}: ok\n", t.path.display());
    out.push_str(&format!(
        "variables: {} ({nj} joints, {nf} features)\n",
        vars.len()
    ));
    // With several robots, which joint is whose (a one-robot summary is as it always was).
    if t.robots.len() > 1 {
        for r in &t.robots {
            let names: Vec<&str> = r.joints.iter().map(|j| j.0.as_str()).collect();
            out.push_str(&format!(
                "  robot {} ({}): {}\n",
                r.name,
                r.path,
                names.join(", ")
            ));
        }
    }
    if !t.features.is_empty() {
        let names: Vec<&str> = t.features.iter().map(|f| f.0.as_str()).collect();
        out.push_str(&format!("  features: {}\n", names.join(", ")));
    }
    // rows[kind][priority]
    let mut rows = [[0usize; 2]; ConstraintKind::NAMES.len()];
    for c in task.constraints() {
        let k = ConstraintKind::NAMES
            .iter()
            .position(|n| *n == c.kind().name())
            .unwrap_or_default();
        let p = usize::from(c.priority() == Priority::Soft);
        rows[k][p] += task.rows(c);
    }
    let total: usize = rows.iter().flatten().sum();
    out.push_str(&format!(
        "constraints: {} ({total} rows)\n",
        task.constraints().len()
    ));
    for (k, name) in ConstraintKind::NAMES.iter().enumerate() {
        out.push_str(&format!(
            "  {name:<12} {:>3} hard rows, {:>3} soft rows\n",
            rows[k][0], rows[k][1]
        ));
    }
    out.push_str(&format!(
        "velocity bounds: {}\n",
        task.velocity_bounds().len()
    ));
    let l = task.limits();
    let onoff = |b: bool| if b { "on" } else { "off" };
    let acceleration = match (
        l.acceleration,
        l.acceleration_all,
        l.acceleration_per_joint.is_empty(),
    ) {
        (false, _, _) => "off".to_string(),
        (true, None, true) => format!("on (v_max / {} s)", tasl::task::DEFAULT_RAMP_TIME),
        (true, _, _) => "on (given)".to_string(),
    };
    out.push_str(&format!(
        "joint limits: position {} (margin {}, gain {} 1/s), velocity {}, acceleration {acceleration}\n",
        onoff(l.position),
        l.margin,
        l.gain,
        onoff(l.velocity)
    ));
    out.push_str(&joint_limits(t));
    out.push_str(&format!("inputs: {}\n", t.inputs.len()));
    out.push_str(&format!("monitors: {}\n", task.monitors().len()));
    out.push_str(&format!("outputs: {}\n", task.outputs().len()));
    if !t.params.is_empty() {
        let ps: Vec<String> = t.params.iter().map(|(n, v)| format!("{n}={v}")).collect();
        out.push_str(&format!("params: {}\n", ps.join(", ")));
    }
    if let Some(d) = t.duration {
        out.push_str(&format!("duration: {d} s\n"));
    }
    out
}

/// At most this many joints are listed one by one (a generated chain may have thousands).
const LISTED_JOINTS: usize = 64;

/// The limits each joint's rows enforce, one line per joint: the position interval (the URDF's
/// less the margin), the velocity and the acceleration limit (rad or m, per s, per s²), `-`
/// where there is none.
fn joint_limits(t: &LoadedTask) -> String {
    let task = &t.task;
    let l = task.limits();
    let vars = task.graph().variables();
    let mut out = String::new();
    for (name, v) in t.joints.iter().take(LISTED_JOINTS) {
        let info = &vars[v.index()];
        let position = l.position_limits(info).map_or("-".to_string(), |(lo, hi)| {
            format!(
                "[{}, {}]",
                significant(lo + l.margin),
                significant(hi - l.margin)
            )
        });
        let velocity = l.velocity_limit(info).map_or("-".to_string(), significant);
        let acceleration = l
            .acceleration_limit(*v, info)
            .map_or("-".to_string(), significant);
        out.push_str(&format!(
            "  {name}: position {position}, velocity {velocity}, acceleration {acceleration}\n"
        ));
    }
    if t.joints.len() > LISTED_JOINTS {
        out.push_str(&format!(
            "  … and {} more joints\n",
            t.joints.len() - LISTED_JOINTS
        ));
    }
    out
}

/// `x` to five significant digits, without trailing zeros.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let exponent = x.abs().log10().floor() as i32;
    let decimals = (4 - exponent).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
