//! Helpers of the `tasl run` integration tests: run the binary, read its outputs, and an
//! independent UR5e forward kinematics from the published DH parameters.
#![allow(dead_code)]

use nalgebra::{Matrix3, Matrix4, Vector3};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
}

/// Runs `tasl run <task> --out <dir> <extra...>` and returns the process output.
pub fn tasl_run(task: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("run")
        .arg(task)
        .arg("--out")
        .arg(out)
        .args(extra)
        .current_dir(root())
        .output()
        .expect("the tasl binary starts")
}

/// A finished process's stderr, as text.
pub fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A parsed trace.csv.
pub struct Trace {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Trace {
    pub fn read(dir: &Path) -> Trace {
        let text = std::fs::read_to_string(dir.join("trace.csv")).expect("trace.csv exists");
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "trace has NaN/inf"
        );
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len(), "row {i} has {} cells", r.len());
        }
        Trace { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// A numeric column (every cell must be a number).
    pub fn series(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r[c].parse()
                    .unwrap_or_else(|_| panic!("row {i} column {name}: `{}`", r[c]))
            })
            .collect()
    }

    pub fn last(&self, name: &str) -> f64 {
        *self.series(name).last().unwrap()
    }

    /// Joint positions of row `i` for the given joint names.
    pub fn q(&self, i: usize, joints: &[&str]) -> Vec<f64> {
        joints
            .iter()
            .map(|j| self.rows[i][self.col(&format!("q.{j}"))].parse().unwrap())
            .collect()
    }
}

/// summary.json as JSON.
pub fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json exists");
    serde_json::from_str(&text).expect("summary.json is JSON")
}

pub const UR5E_JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// UR5e `tcp` pose from Universal Robots' published DH parameters (d, a, α), plus the
/// 0.1 m tool offset along the flange z axis that urdf/ur5e.urdf declares for `tcp`.
/// Independent of the URDF loader and of the expression graph.
pub fn ur5e_tcp(q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let alpha = [
        std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        0.0,
    ];
    let mut t = Matrix4::identity();
    for i in 0..6 {
        let (ct, st) = (q[i].cos(), q[i].sin());
        let (ca, sa) = (alpha[i].cos(), alpha[i].sin());
        #[rustfmt::skip]
        let ti = Matrix4::new(
            ct, -st * ca,  st * sa, a[i] * ct,
            st,  ct * ca, -ct * sa, a[i] * st,
            0.0,      sa,       ca,      d[i],
            0.0,     0.0,      0.0,       1.0,
        );
        t *= ti;
    }
    let r: Matrix3<f64> = t.fixed_view::<3, 3>(0, 0).into_owned();
    let p: Vector3<f64> = t.fixed_view::<3, 1>(0, 3).into_owned() + r * Vector3::new(0.0, 0.0, 0.1);
    (r, p)
}

/// Angle (rad) of the rotation taking `a` to `b`.
pub fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    // ‖A − B‖_F = 2√2 sin(θ/2): unlike acos of the trace, exact to rounding near θ = 0.
    let chord = (a - b).norm() / (2.0 * std::f64::consts::SQRT_2);
    2.0 * chord.min(1.0).asin()
}

/// Panda `tcp` pose from Franka's published modified-DH parameters (Craig: each link is
/// Rx(α)·Tx(a)·Rz(q)·Tz(d)), the 0.107 m flange offset, and the hand mounted at −π/4 about z
/// with its TCP 0.1034 m along z, as urdf/panda.urdf declares. Independent of the URDF loader.
pub fn panda_tcp(q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use std::f64::consts::FRAC_PI_2;
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let alpha = [
        0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2,
    ];
    let rot = |axis: Vector3<f64>, angle: f64| {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(axis * angle),
        )
    };
    let shift = |v: Vector3<f64>| Isometry3::from_parts(v.into(), UnitQuaternion::identity());
    let mut t = Isometry3::identity();
    for i in 0..7 {
        t = t
            * rot(Vector3::x(), alpha[i])
            * shift(Vector3::new(a[i], 0.0, 0.0))
            * rot(Vector3::z(), q[i])
            * shift(Vector3::new(0.0, 0.0, d[i]));
    }
    t = t
        * shift(Vector3::new(0.0, 0.0, 0.107))
        * rot(Vector3::z(), -std::f64::consts::FRAC_PI_4)
        * shift(Vector3::new(0.0, 0.0, 0.1034));
    (
        t.rotation.to_rotation_matrix().into_inner(),
        t.translation.vector,
    )
}

/// A run made in-process through the library.
pub struct InProcessRun {
    /// trace.csv as text.
    pub trace: String,
    /// Ticks run.
    pub ticks: u64,
    /// The stop reason, as summary.json writes it.
    pub stop: String,
    /// Ticks the fast QP path handed to Clarabel.
    pub fallbacks: u64,
}

/// Runs `loaded` in-process as `tasl run` does by default on the built-in arm (runner,
/// kinematic arm, trace recorder, dt = 0.001 s, 10 consecutive failures), with `settings`.
pub fn run_in_process(
    loaded: tasl::lang::LoadedTask,
    settings: &tasl::control::ControllerSettings,
) -> InProcessRun {
    use tasl::runtime::{Runner, SimClock, Stepper, StepperSettings};
    let duration = loaded.duration.unwrap_or(10.0);
    let features = loaded.features.clone();
    let joints = loaded.joints.clone();
    let ctrl = tasl::control::Controller::new(loaded.task, settings).unwrap();
    let mut arm = tasl::backends::KinematicArm::at(&joints, ctrl.joint_positions(&joints)).unwrap();
    let stepper_settings = StepperSettings {
        max_consecutive_failures: 10,
    };
    let mut stepper = Stepper::new(ctrl, joints, stepper_settings).unwrap();
    let mut trace =
        tasl::runtime::trace::TraceRecorder::new(Vec::new(), &stepper, &features).unwrap();
    let out = Runner::new(duration)
        .run(
            &mut stepper,
            &mut arm,
            &mut SimClock::new(0.001),
            &mut [],
            &mut [&mut trace],
        )
        .unwrap();
    InProcessRun {
        trace: String::from_utf8(trace.finish().unwrap()).unwrap(),
        ticks: out.ticks,
        stop: out.stop.to_string(),
        fallbacks: stepper.controller().solver_fallbacks(),
    }
}
