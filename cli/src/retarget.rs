//! `tasl retarget`: a tool trajectory seen by a camera, through the frame chain of seed 000
//! (eqs. 4–7), into a robot joint trajectory solved by tasl's own tracking task.
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tasl::lfd::retarget::{parse_frame, pose, solve, FrameChain, IkSettings};
use tasl::robot::RobotModel;
use tasl::support::csv::Csv;

/// Arguments of `tasl retarget`.
#[derive(Debug, Clone, Args)]
pub struct RetargetArgs {
    /// The tool trajectory in the camera frame: CSV with `t` (or `time`) and `px, py, pz, qx,
    /// qy, qz, qw` (the demonstration format's pose columns; other columns are ignored).
    pub trajectory: PathBuf,
    /// The robot's URDF.
    pub urdf: PathBuf,
    /// T_cam^task, the camera in the task frame: `x,y,z,qx,qy,qz,qw` or a file holding that.
    #[arg(long, value_name = "FRAME")]
    pub camera_in_task: String,
    /// T_task^base, the task frame in the robot's base.
    #[arg(long, value_name = "FRAME")]
    pub task_in_base: String,
    /// T_tool^ee, the tool in the end-effector frame.
    #[arg(long, value_name = "FRAME")]
    pub tool_in_ee: String,
    /// The end-effector link [default: `tool0` if the URDF has it, else its last link].
    #[arg(long, value_name = "LINK")]
    pub ee: Option<String>,
    /// Initial joint positions `name=value,...` for the first sample's solution (others 0,
    /// within their limits).
    #[arg(long, allow_hyphen_values = true)]
    pub q0: Option<String>,
    /// Output joint trajectory (CSV: `time`, `q.J` per joint).
    #[arg(long, short)]
    pub output: PathBuf,
}

/// Runs `tasl retarget`.
pub fn run(args: &RetargetArgs) -> ExitCode {
    match execute(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A frame from `x,y,z,qx,qy,qz,qw` or from a file holding that text (`#` comments allowed).
fn frame(option: &str, value: &str) -> Result<nalgebra::Isometry3<f64>, String> {
    let text = if Path::new(value).is_file() {
        let raw =
            tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Csv, value)
                .map_err(|e| format!("--{option} {value}: {e}"))?;
        raw.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join(",")
    } else {
        value.to_string()
    };
    parse_frame(&text).map_err(|e| format!("--{option}: {e}"))
}

fn read_trajectory(path: &Path) -> Result<Vec<(f64, nalgebra::Isometry3<f64>)>, String> {
    let file = path.display().to_string();
    let text = tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Csv, path)
        .map_err(|e| format!("{file}: cannot read: {e}"))?;
    let mut csv = Csv::new(&text).ok_or_else(|| format!("{file}: empty"))?;
    let header: Vec<String> = csv
        .header()
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let col = |names: &[&str]| -> Result<usize, String> {
        names
            .iter()
            .find_map(|n| header.iter().position(|h| h == n))
            .ok_or_else(|| {
                format!(
                    "{file}: no column `{}` (a tool trajectory has t, px, py, pz, qx, qy, qz, qw)",
                    names[0]
                )
            })
    };
    let t = col(&["t", "time"])?;
    let cols: Vec<usize> = ["px", "py", "pz", "qx", "qy", "qz", "qw"]
        .iter()
        .map(|n| col(&[n]))
        .collect::<Result<_, _>>()?;
    let mut out: Vec<(f64, nalgebra::Isometry3<f64>)> = Vec::new();
    let mut fields = Vec::new();
    while let Some(at) = csv.next_row(&mut fields) {
        let at = at.map_err(|e| format!("{file}: {e}"))?;
        let num = |c: usize| -> Result<f64, String> {
            fields[c]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{file}: row {} (line {}), column `{}`: `{}` is not a finite number",
                        at.row, at.line, header[c], fields[c]
                    )
                })
        };
        let time = num(t)?;
        if out.last().is_some_and(|(p, _)| time <= *p) {
            return Err(format!(
                "{file}: row {} (line {}): time {time} s does not increase",
                at.row, at.line
            ));
        }
        let v: Vec<f64> = cols.iter().map(|&c| num(c)).collect::<Result<_, _>>()?;
        let p = pose(v[0], v[1], v[2], v[3], v[4], v[5], v[6])
            .map_err(|e| format!("{file}: row {} (line {}): {e}", at.row, at.line))?;
        out.push((time, p));
    }
    if out.is_empty() {
        return Err(format!("{file}: no samples"));
    }
    Ok(out)
}

fn execute(args: &RetargetArgs) -> Result<(), String> {
    let model = RobotModel::from_file(&args.urdf).map_err(|e| e.to_string())?;
    let chain = FrameChain {
        camera_in_task: frame("camera-in-task", &args.camera_in_task)?,
        task_in_base: frame("task-in-base", &args.task_in_base)?,
        tool_in_ee: frame("tool-in-ee", &args.tool_in_ee)?,
    };
    let tool = read_trajectory(&args.trajectory)?;
    let targets: Vec<_> = tool
        .iter()
        .map(|(t, p)| (*t, chain.end_effector(p)))
        .collect();
    let ee = match &args.ee {
        Some(e) => e.clone(),
        None if model.link_index("tool0").is_some() => "tool0".into(),
        None => model
            .links()
            .last()
            .map(|l| l.name.clone())
            .unwrap_or_default(),
    };
    let mut q0 = super::urdf::parse_q(&model, args.q0.as_deref().unwrap_or(""))
        .map_err(|e| e.replace("--q", "--q0"))?;
    for (c, &j) in model.independent_joints().iter().enumerate() {
        let l = &model.joints()[j].limits;
        q0[c] = q0[c].clamp(
            l.lower.unwrap_or(f64::NEG_INFINITY),
            l.upper.unwrap_or(f64::INFINITY),
        );
    }
    let urdf = args
        .urdf
        .canonicalize()
        .unwrap_or_else(|_| args.urdf.clone());
    let trajectory = solve(&urdf, &model, &ee, &targets, &q0, &IkSettings::default())
        .map_err(|e| e.to_string())?;
    std::fs::write(&args.output, trajectory.to_csv())
        .map_err(|e| format!("{}: cannot write: {e}", args.output.display()))?;
    for p in &trajectory.problems {
        eprintln!("warning: {p}");
    }
    eprintln!(
        "{}: {} samples of {} joints, {} not followed as asked",
        args.output.display(),
        trajectory.t.len(),
        trajectory.joints.len(),
        trajectory.problems.len()
    );
    Ok(())
}
