//! `tasl urdf`: print a URDF's kinematic tree, or the forward kinematics and Jacobian of a link.
use serde_json::{json, Value as Json};
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::robot::{suggest, JointKind, RobotModel};

/// Arguments of `tasl urdf`.
#[derive(clap::Args, Debug)]
pub struct UrdfArgs {
    /// The URDF file.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Compute forward kinematics and the geometric Jacobian of --frame.
    #[arg(long)]
    pub fk: bool,
    /// Link whose pose and Jacobian --fk reports.
    #[arg(long, requires = "fk")]
    pub frame: Option<String>,
    /// Joint values `name=value,...` (rad or m); joints not named are 0.
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Compute the rigid-body dynamics from the URDF's inertials at (--q, --qd, --qdd):
    /// τ = M q̈ + C q̇ + G, the mass matrix M, the gravity torques G and C q̇.
    #[arg(long, conflicts_with = "fk")]
    pub dynamics: bool,
    /// With --dynamics: joint velocities `name=value,...` (rad/s or m/s); others 0.
    #[arg(long, requires = "dynamics", allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// With --dynamics: joint accelerations `name=value,...` (rad/s² or m/s²); others 0.
    #[arg(long, requires = "dynamics", allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// With --dynamics: gravity in the root frame, m/s² [default: 0,0,-9.81].
    #[arg(
        long,
        requires = "dynamics",
        value_name = "GX,GY,GZ",
        allow_hyphen_values = true
    )]
    pub gravity: Option<String>,
    /// List every self-collision pair's signed distance and witness points at --q.
    #[arg(long, conflicts_with_all = ["fk", "dynamics"])]
    pub collision: bool,
    /// With --collision: an SRDF whose `<disable_collisions>` pairs are left out.
    #[arg(long, requires = "collision")]
    pub srdf: Option<PathBuf>,
    /// With --collision: folders searched for `package://` meshes, before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR", requires = "collision")]
    pub package_path: Vec<PathBuf>,
}

/// Runs `tasl urdf`; errors go to stderr as `error: ...` with exit code 1.
pub fn run(args: UrdfArgs) -> ExitCode {
    match execute(&args) {
        Ok(text) => {
            // `println!` panics when the reader has gone (`tasl urdf big.urdf | head`);
            // a closed pipe is not an error of ours.
            use std::io::Write;
            match writeln!(std::io::stdout().lock(), "{text}") {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("error: cannot write the output: {e}");
                    ExitCode::FAILURE
                }
                _ => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Does the work of [`run`] and returns the text to print on stdout.
pub fn execute(args: &UrdfArgs) -> Result<String, String> {
    let model = RobotModel::from_file(&args.file).map_err(|e| e.to_string())?;
    for w in model.warnings() {
        eprintln!("warning: {}: {w}", model.source());
    }
    if args.collision {
        return super::urdf_collision::collision(&model, args);
    }
    if args.q.is_some() && !args.fk && !args.dynamics {
        return Err("--q needs --fk, --dynamics or --collision".into());
    }
    if args.dynamics {
        return dynamics(&model, args);
    }
    if args.fk {
        let frame = args
            .frame
            .as_deref()
            .ok_or_else(|| "--fk needs --frame LINK".to_string())?;
        fk(&model, frame, args.q.as_deref().unwrap_or(""), args.json)
    } else if args.json {
        Ok(serde_json::to_string_pretty(&tree_json(&model)).expect("JSON values serialize"))
    } else {
        Ok(tree_text(&model))
    }
}

fn opt(v: Option<f64>) -> Json {
    v.map_or(Json::Null, |x| json!(x))
}

/// The tree as JSON (`root`, `links`, `joints`).
pub fn tree_json(model: &RobotModel) -> Json {
    let links = model.links();
    let joints: Vec<Json> = model
        .joints()
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "type": j.kind.as_str(),
                "parent": links[j.parent].name,
                "child": links[j.child].name,
                "axis": [j.axis.x, j.axis.y, j.axis.z],
                "lower": opt(j.limits.lower),
                "upper": opt(j.limits.upper),
                "velocity": opt(j.limits.velocity),
                "effort": opt(j.limits.effort),
                "mimic": j.mimic.as_ref().map_or(Json::Null, |m| json!({
                    "joint": model.joints()[m.leader].name,
                    "multiplier": m.multiplier,
                    "offset": m.offset,
                })),
            })
        })
        .collect();
    json!({
        "robot": model.name(),
        "root": links[model.root()].name,
        "links": links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
        "joints": joints,
        "independent_joints": model
            .independent_joints()
            .iter()
            .map(|&k| model.joints()[k].name.as_str())
            .collect::<Vec<_>>(),
        "warnings": model.warnings(),
    })
}

fn num(x: f64) -> String {
    // Short but round-trippable enough for reading; `-0` is printed as `0`.
    let s = format!("{:.6}", x + 0.0);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The tree as indented text, in the manner of `check_urdf`.
pub fn tree_text(model: &RobotModel) -> String {
    let links = model.links();
    let mut out = format!(
        "robot '{}' ({})\nroot link: {}\n{} links, {} joints, {} independent\n\n{}\n",
        model.name(),
        model.source(),
        links[0].name,
        links.len(),
        model.joints().len(),
        model.dof(),
        links[0].name
    );
    let mut depth = vec![0usize; links.len()];
    for j in model.joints() {
        let d = depth[j.parent] + 1;
        depth[j.child] = d;
        let pad = "    ".repeat(d - 1);
        let mut desc = format!(
            "{pad}└─ {} [{}] {} -> {}",
            j.name, j.kind, links[j.parent].name, links[j.child].name
        );
        if j.kind != JointKind::Fixed {
            desc += &format!(
                ", axis [{} {} {}]",
                num(j.axis.x),
                num(j.axis.y),
                num(j.axis.z)
            );
        }
        if let (Some(lo), Some(hi)) = (j.limits.lower, j.limits.upper) {
            desc += &format!(", limits [{}, {}]", num(lo), num(hi));
        }
        if let Some(v) = j.limits.velocity {
            desc += &format!(", velocity {}", num(v));
        }
        if let Some(m) = &j.mimic {
            desc += &format!(
                ", mimics {} (multiplier {}, offset {})",
                model.joints()[m.leader].name,
                num(m.multiplier),
                num(m.offset)
            );
        }
        out += &desc;
        out.push('\n');
        out += &format!("{pad}   {}\n", links[j.child].name);
    }
    out.truncate(out.trim_end().len());
    out
}

/// Parses `name=value,...` into a full `q` (one entry per independent joint, default 0).
pub fn parse_q(model: &RobotModel, spec: &str) -> Result<Vec<f64>, String> {
    let mut q = vec![0.0; model.dof()];
    let mut given = vec![false; model.dof()];
    let items = super::parse::parse_assignments(spec).map_err(|e| format!("--q: {e}"))?;
    for (name, value) in items {
        let Some(k) = model.joint_index(name) else {
            let names = model
                .independent_joints()
                .iter()
                .map(|&k| model.joints()[k].name.as_str());
            let hint = suggest(name, names)
                .map(|s| format!("; did you mean '{s}'?"))
                .unwrap_or_default();
            return Err(format!(
                "unknown joint '{name}' in --q for {}{hint}",
                model.source()
            ));
        };
        let j = &model.joints()[k];
        if let Some(m) = &j.mimic {
            return Err(format!(
                "joint '{name}' is a mimic joint (it follows '{}'); give a value for '{}' instead",
                model.joints()[m.leader].name,
                model.joints()[m.leader].name
            ));
        }
        let Some(c) = model.column(k) else {
            return Err(format!("joint '{name}' is {} and takes no value", j.kind));
        };
        if given[c] {
            return Err(format!("joint '{name}' is given twice in --q"));
        }
        given[c] = true;
        q[c] = value;
    }
    Ok(q)
}

fn fk(model: &RobotModel, frame: &str, spec: &str, as_json: bool) -> Result<String, String> {
    let link = model.link_index(frame).ok_or_else(|| {
        let hint = model
            .suggest_link(frame)
            .map(|s| format!("; did you mean '{s}'?"))
            .unwrap_or_default();
        format!("unknown link '{frame}' in {}{hint}", model.source())
    })?;
    let q = parse_q(model, spec)?;
    let poses = model.forward_kinematics(&q).map_err(|e| e.to_string())?;
    let jac = model.jacobian(&q, link).map_err(|e| e.to_string())?;
    let pose = poses[link];
    let p = pose.translation.vector;
    let r = pose.rotation.to_rotation_matrix();
    let r = r.matrix();
    let names: Vec<&str> = model
        .independent_joints()
        .iter()
        .map(|&k| model.joints()[k].name.as_str())
        .collect();
    if as_json {
        let rot: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|k| r[(i, k)]).collect())
            .collect();
        let jrows: Vec<Vec<f64>> = (0..6)
            .map(|i| (0..jac.ncols()).map(|k| jac[(i, k)]).collect())
            .collect();
        let v = json!({
            "frame": frame,
            "base": model.links()[0].name,
            "joints": names,
            "q": q,
            "position": [p.x, p.y, p.z],
            "rotation": rot,
            "jacobian": jrows,
        });
        return Ok(serde_json::to_string_pretty(&v).expect("JSON values serialize"));
    }
    let mut out = format!(
        "frame '{frame}' in base frame '{}' ({})\n",
        model.links()[0].name,
        model.source()
    );
    out += "q:";
    for (n, v) in names.iter().zip(&q) {
        out += &format!(" {n}={}", num(*v));
    }
    out += &format!(
        "\nposition: [{} {} {}]\nrotation:\n",
        num(p.x),
        num(p.y),
        num(p.z)
    );
    for i in 0..3 {
        out += &format!(
            "  [{:>10} {:>10} {:>10}]\n",
            num(r[(i, 0)]),
            num(r[(i, 1)]),
            num(r[(i, 2)])
        );
    }
    out += "jacobian (rows vx vy vz wx wy wz at the frame origin, base axes; columns:";
    for n in &names {
        out += &format!(" {n}");
    }
    out += "):\n";
    for i in 0..6 {
        out += " ";
        for k in 0..jac.ncols() {
            out += &format!(" {:>10}", num(jac[(i, k)]));
        }
        out.push('\n');
    }
    out.truncate(out.trim_end().len());
    Ok(out)
}

/// `--gravity GX,GY,GZ`.
fn parse_gravity(spec: Option<&str>) -> Result<nalgebra::Vector3<f64>, String> {
    let Some(spec) = spec else {
        return Ok(tasl::dynamics::standard_gravity());
    };
    let v: Vec<f64> = spec
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--gravity: expected three numbers GX,GY,GZ, got `{spec}`"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(nalgebra::Vector3::new(x, y, z)),
        _ => Err(format!(
            "--gravity: expected three finite numbers GX,GY,GZ, got `{spec}`"
        )),
    }
}

fn dynamics(model: &RobotModel, args: &UrdfArgs) -> Result<String, String> {
    use tasl::dynamics::{bias_torques, check_inertials, gravity_torques, mass_matrix, rnea};
    for p in check_inertials(model) {
        eprintln!("warning: {}: {p}", model.source());
    }
    let q = parse_q(model, args.q.as_deref().unwrap_or(""))?;
    let qd =
        parse_q(model, args.qd.as_deref().unwrap_or("")).map_err(|e| e.replace("--q", "--qd"))?;
    let qdd =
        parse_q(model, args.qdd.as_deref().unwrap_or("")).map_err(|e| e.replace("--q", "--qdd"))?;
    let g = parse_gravity(args.gravity.as_deref())?;
    let e = |e: tasl::dynamics::DynamicsError| e.to_string();
    let tau = rnea(model, &q, &qd, &qdd, &g).map_err(e)?;
    let m = mass_matrix(model, &q).map_err(e)?;
    let grav = gravity_torques(model, &q, &g).map_err(e)?;
    let coriolis = bias_torques(model, &q, &qd, &g).map_err(e)? - &grav;
    let names: Vec<&str> = model
        .independent_joints()
        .iter()
        .map(|&k| model.joints()[k].name.as_str())
        .collect();
    let n = names.len();
    if args.json {
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|k| m[(i, k)]).collect())
            .collect();
        let v = json!({
            "joints": names,
            "q": q,
            "qd": qd,
            "qdd": qdd,
            "gravity": [g.x, g.y, g.z],
            "tau": tau.as_slice(),
            "mass_matrix": rows,
            "gravity_torques": grav.as_slice(),
            "coriolis_torques": coriolis.as_slice(),
        });
        return Ok(serde_json::to_string_pretty(&v).expect("JSON values serialize"));
    }
    let mut out = format!(
        "dynamics of {} (gravity [{} {} {}] m/s²; N·m for revolute, N for prismatic joints)\n",
        model.source(),
        num(g.x),
        num(g.y),
        num(g.z)
    );
    let width = names.iter().map(|s| s.len()).max().unwrap_or(0);
    out += &format!(
        "{:width$}  {:>12} {:>12} {:>12} {:>12}\n",
        "joint", "tau", "G", "C qd", "q"
    );
    for (i, name) in names.iter().enumerate() {
        out += &format!(
            "{name:width$}  {:>12} {:>12} {:>12} {:>12}\n",
            num(tau[i]),
            num(grav[i]),
            num(coriolis[i]),
            num(q[i])
        );
    }
    out += "mass matrix M (kg·m², rows and columns in the joint order above):\n";
    for i in 0..n {
        out += " ";
        for k in 0..n {
            out += &format!(" {:>10}", num(m[(i, k)]));
        }
        out.push('\n');
    }
    out.truncate(out.trim_end().len());
    Ok(out)
}
