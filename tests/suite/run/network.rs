//! `tasl run --robot udp://…` end to end over loopback: against `tasl robot-sim` (a separate
//! process), against an in-process robot side (to observe it), and against the Python robot
//! side; compared with the in-process simulated arm.

use crate::run_common::*;
use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tasl::backends::udp::server::joints_of;
use tasl::backends::udp::wire::{Channel, ChannelType, JointInfo};
use tasl::backends::udp::{KinematicServedArm, RobotSide, ServedArm, ServerSettings};
use tasl::robot::RobotModel;

const TASK: &str = "tasks/move_to_pose.task";
/// The task's `initial` joint positions (tasks/move_to_pose.task).
const Q0: &str = "shoulder_pan_joint=0,shoulder_lift_joint=-1.5708,elbow_joint=1.5708,wrist_1_joint=-1.5708,wrist_2_joint=-1.5708,wrist_3_joint=0";
const JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// A robot side process; killed when dropped.
pub(super) struct Served {
    child: Child,
    addr: String,
    log: Arc<Mutex<Vec<(Instant, String)>>>,
}

impl Served {
    /// Starts `program args…`, which prints its address on stderr (`…127.0.0.1:PORT`).
    pub(super) fn start(mut cmd: Command) -> Served {
        let mut child = cmd
            .current_dir(root())
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .expect("the robot side starts");
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let first = lines.next().expect("a first line").unwrap();
        let at = first
            .rfind("127.0.0.1:")
            .expect("an address in the first line");
        let addr = first[at..].trim().to_string();
        let log = Arc::new(Mutex::new(Vec::new()));
        let l = log.clone();
        std::thread::spawn(move || {
            for line in lines.map_while(Result::ok) {
                l.lock().unwrap().push((Instant::now(), line));
            }
        });
        Served { child, addr, log }
    }

    fn robot_sim(extra: &[&str]) -> Served {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tasl"));
        cmd.args([
            "robot-sim",
            "--listen",
            "127.0.0.1:0",
            "urdf/ur5e.urdf",
            "--q0",
            Q0,
        ])
        .args(extra);
        Served::start(cmd)
    }

    pub(super) fn url(&self) -> String {
        format!("udp://{}", self.addr)
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn compare_columns(a: &Trace, b: &Trace, tol: f64) {
    assert_eq!(a.rows.len(), b.rows.len(), "same number of ticks");
    for j in JOINTS {
        for col in [format!("q.{j}"), format!("qdot.{j}")] {
            let (x, y) = (a.series(&col), b.series(&col));
            for (k, (u, v)) in x.iter().zip(&y).enumerate() {
                assert!((u - v).abs() <= tol, "{col} tick {k}: {u} vs {v}");
            }
        }
    }
}

#[test]
fn lockstep_against_robot_sim_gives_the_in_process_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let served = Served::robot_sim(&[]);
    let net = dir.path().join("net");
    let o = tasl_run(
        &root().join(TASK),
        &net,
        &["--robot", &served.url(), "--lockstep"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let sim = dir.path().join("sim");
    let o = tasl_run(&root().join(TASK), &sim, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let (tn, ts) = (Trace::read(&net), Trace::read(&sim));
    compare_columns(&tn, &ts, 1e-12);
    let s = summary(&net);
    assert_eq!(s["stop_reason"], summary(&sim)["stop_reason"]);
    // One state per tick, nothing lost on loopback in lock-step.
    assert_eq!(s["link"]["received"], s["ticks"]);
    assert_eq!(s["link"]["missing"], 0);
    assert!(s["link"]["round_trip_us"]["median"].as_f64().unwrap() > 0.0);
    assert!(
        s.get("realtime").is_none(),
        "lock-step has no pacing record"
    );
}

/// `robot-sim --initial-from TASK` stands the arm where the task starts it, so the README's
/// network run retraces the built-in arm's (without it the arm starts at zero and the same
/// task takes another path).
#[test]
fn a_robot_side_started_from_the_task_retraces_the_built_in_run() {
    let dir = tempfile::tempdir().unwrap();
    let task = root().join("tasks/move_to_pose.task");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tasl"));
    cmd.args(["robot-sim", "--listen", "127.0.0.1:0", "urdf/ur5e.urdf"])
        .arg("--initial-from")
        .arg(&task);
    let served = Served::start(cmd);
    let net = dir.path().join("net");
    let o = tasl_run(
        &task,
        &net,
        &["--robot", &served.url(), "--lockstep", "--duration", "1"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let sim = dir.path().join("sim");
    let o = tasl_run(&task, &sim, &["--duration", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    compare_columns(&Trace::read(&net), &Trace::read(&sim), 1e-12);
    // A task whose joints this robot does not serve is refused before serving.
    let o = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["robot-sim", "--listen", "127.0.0.1:0", "urdf/panda.urdf"])
        .arg("--initial-from")
        .arg(&task)
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("the task's joint `shoulder_pan_joint` is not served here"),
        "{err}"
    );
}

#[test]
fn a_killed_robot_stops_the_run_within_two_watchdog_times() {
    let dir = tempfile::tempdir().unwrap();
    let watchdog_ms = 200;
    let mut served = Served::robot_sim(&["--period", "0.004", "--watchdog-ms", "200"]);
    let out = dir.path().join("out");
    let mut tasl = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("run")
        .arg(root().join(TASK))
        .arg("--out")
        .arg(&out)
        .args([
            "--robot",
            &served.url(),
            "--dt",
            "0.004",
            "--duration",
            "60",
        ])
        .args(["--watchdog-ms", &watchdog_ms.to_string()])
        .current_dir(root())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let started = served
        .log
        .lock()
        .unwrap()
        .iter()
        .any(|(_, l)| l.contains("real time"));
    assert!(started, "robot-sim logged the real-time session");
    served.child.kill().unwrap();
    let killed = Instant::now();
    let status = loop {
        if let Some(s) = tasl.try_wait().unwrap() {
            break s;
        }
        assert!(
            killed.elapsed() < Duration::from_secs(10),
            "tasl did not stop"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let stopped = killed.elapsed();
    let mut err = String::new();
    std::io::Read::read_to_string(tasl.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(err.contains("no state from the robot"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        stopped < Duration::from_millis(2 * watchdog_ms),
        "stopped {stopped:?} after the kill"
    );
    let s = summary(&out);
    assert_eq!(s["stop_reason"], "robot:robot_timeout");
    assert!(s["link"]["received"].as_u64().unwrap() > 10);
    let rt = &s["realtime"];
    assert!(rt["period_error_us"]["median"].is_number(), "{rt}");
    assert!(rt["compute_us"]["median"].is_number(), "{rt}");
    assert!(rt["deadline_misses"].is_u64(), "{rt}");
    // The trace has the ticks the summary counts.
    assert_eq!(
        Trace::read(&out).rows.len() as u64,
        s["ticks"].as_u64().unwrap()
    );
}

/// Every step of a served arm: when, and the velocity applied.
type StepLog = Arc<Mutex<Vec<(Instant, Vec<f64>)>>>;

/// The UR5e's kinematic arm, recording every step; optionally its state turns NaN.
struct Recorded {
    inner: KinematicServedArm,
    steps: StepLog,
    channels: Vec<Channel>,
    nan_after: Option<usize>,
    q: Vec<f64>,
    /// Channel 0's sample (x, y, z) while it is valid: for this many steps.
    sample: ([f64; 3], usize),
}

impl ServedArm for Recorded {
    fn joints(&self) -> &[JointInfo] {
        self.inner.joints()
    }
    fn positions(&self) -> &[f64] {
        &self.q
    }
    fn velocities(&self) -> Option<&[f64]> {
        self.inner.velocities()
    }
    fn channels(&self) -> &[Channel] {
        &self.channels
    }
    fn read_channel(&mut self, index: usize, out: &mut [f64]) -> bool {
        let valid = index == 0 && self.steps.lock().unwrap().len() < self.sample.1;
        if valid {
            out.copy_from_slice(&self.sample.0);
        }
        valid
    }
    fn step(&mut self, qd: &[f64], dt: f64) {
        self.inner.step(qd, dt);
        self.q = self.inner.positions().to_vec();
        let mut steps = self.steps.lock().unwrap();
        steps.push((Instant::now(), qd.to_vec()));
        if self.nan_after.is_some_and(|n| steps.len() > n) {
            self.q[2] = f64::NAN;
        }
    }
}

struct InProcess {
    addr: String,
    steps: StepLog,
    stop: Arc<AtomicBool>,
}

impl Drop for InProcess {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn in_process(urdf: &str, channels: Vec<Channel>, nan_after: Option<usize>) -> InProcess {
    in_process_with(urdf, channels, nan_after, ([0.0; 3], 0))
}

fn in_process_with(
    urdf: &str,
    channels: Vec<Channel>,
    nan_after: Option<usize>,
    sample: ([f64; 3], usize),
) -> InProcess {
    let model = RobotModel::from_file(root().join(urdf)).unwrap();
    let joints = joints_of(&model);
    let q0: Vec<f64> = match urdf {
        // The task's `initial` values, as written in tasks/move_to_pose.task.
        #[allow(clippy::approx_constant)]
        "urdf/ur5e.urdf" => vec![0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
        _ => vec![0.0; joints.len()],
    };
    let steps = Arc::new(Mutex::new(Vec::new()));
    let arm = Recorded {
        inner: KinematicServedArm::new(joints, q0.clone()),
        steps: steps.clone(),
        channels,
        nan_after,
        q: q0,
        sample,
    };
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap().to_string();
    let settings = ServerSettings {
        period: 0.004,
        max_watchdog_ms: 100,
    };
    let mut side = RobotSide::new(socket, arm, settings).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    std::thread::spawn(move || side.serve(&s));
    InProcess { addr, steps, stop }
}

#[test]
fn a_killed_tasl_makes_the_robot_hold_within_its_watchdog() {
    let served = in_process("urdf/ur5e.urdf", Vec::new(), None);
    let dir = tempfile::tempdir().unwrap();
    let mut tasl = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("run")
        .arg(root().join(TASK))
        .arg("--out")
        .arg(dir.path())
        .args(["--robot", &format!("udp://{}", served.addr)])
        .args(["--dt", "0.004", "--duration", "60", "--watchdog-ms", "100"])
        .current_dir(root())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    tasl.kill().unwrap();
    let killed = Instant::now();
    let _ = tasl.wait();
    std::thread::sleep(Duration::from_millis(400));
    let steps = served.steps.lock().unwrap().clone();
    let moving_before = steps
        .iter()
        .filter(|(t, qd)| *t < killed && qd.iter().any(|v| *v != 0.0))
        .count();
    assert!(moving_before > 10, "the arm moved under tasl's commands");
    // After the kill: the last non-zero command is applied within the watchdog time, and from
    // then on the robot holds (zero velocity) on every cycle.
    let last_moving = steps
        .iter()
        .filter(|(_, qd)| qd.iter().any(|v| *v != 0.0))
        .map(|(t, _)| *t)
        .max()
        .unwrap();
    let held_after = last_moving.saturating_duration_since(killed);
    assert!(
        // The watchdog, plus one 4 ms cycle and scheduling slack on a shared machine.
        held_after <= Duration::from_millis(100 + 25),
        "still moving {held_after:?} after the kill"
    );
    assert!(
        steps
            .iter()
            .any(|(t, _)| *t > killed + Duration::from_millis(150)),
        "the robot keeps cycling while holding"
    );
}

#[test]
fn nan_in_the_state_stops_the_run_naming_the_joint() {
    let served = in_process("urdf/ur5e.urdf", Vec::new(), Some(20));
    let dir = tempfile::tempdir().unwrap();
    let url = format!("udp://{}", served.addr);
    let o = tasl_run(
        &root().join(TASK),
        dir.path(),
        &["--robot", &url, "--lockstep"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("joint 'elbow_joint' position is not finite"),
        "{err}"
    );
    let s = summary(dir.path());
    assert_eq!(s["stop_reason"], "robot:robot_state_non_finite");
    assert_eq!(
        s["ticks"], 21,
        "20 good states, then the NaN one stops the run"
    );
}

#[test]
fn a_robot_with_other_joints_is_refused_naming_them() {
    let served = in_process("urdf/planar_2r.urdf", Vec::new(), None);
    let dir = tempfile::tempdir().unwrap();
    let url = format!("udp://{}", served.addr);
    let o = tasl_run(
        &root().join(TASK),
        &dir.path().join("o"),
        &["--robot", &url, "--lockstep"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("shoulder_pan_joint"), "{err}");
    assert!(
        err.contains("refused the task") || err.contains("does not fit"),
        "{err}"
    );
    assert!(!dir.path().join("o/trace.csv").exists(), "nothing ran");
    assert!(served.steps.lock().unwrap().is_empty(), "nothing moved");
}

/// tasks/move_to_pose.task with a vector input `p_star`, traced as output `p_star_seen`.
fn task_with_input(dir: &std::path::Path) -> std::path::PathBuf {
    let task = dir.join("with_input.task");
    let text = std::fs::read_to_string(root().join(TASK)).unwrap().replace(
        "../urdf/ur5e.urdf",
        &root().join("urdf/ur5e.urdf").display().to_string(),
    ) + "\ninput p_star: vector = vector(0, 0, 0)\noutput p_star_seen = p_star\n";
    std::fs::write(&task, text).unwrap();
    task
}

#[test]
fn a_robot_channel_feeds_the_task_input_and_its_dropout_goes_stale() {
    let dir = tempfile::tempdir().unwrap();
    let task = task_with_input(dir.path());
    let vector = Channel {
        name: "p_star".into(),
        ty: ChannelType::Vector,
    };
    // Valid for the first 30 robot steps, then dropouts only.
    let served = in_process_with("urdf/ur5e.urdf", vec![vector], None, ([0.1, -0.2, 0.3], 30));
    let url = format!("udp://{}", served.addr);
    let out = dir.path().join("o");
    let o = tasl_run(
        &task,
        &out,
        &["--robot", &url, "--lockstep", "--watchdog-ms", "20"],
    );
    let err = stderr_of(&o);
    let t = Trace::read(&out);
    let cell = |name: &str, k: usize| t.rows[k][t.col(name)].parse::<f64>().unwrap();
    // The sample reaches the task from the first tick on.
    assert_eq!(cell("p_star_seen.x", 0), 0.1);
    assert_eq!(cell("p_star_seen.y", 5), -0.2);
    assert_eq!(cell("p_star_seen.z", 29), 0.3);
    // After the dropouts the channel goes stale (20 ms watchdog at 1 ms per tick) and the
    // consecutive stale ticks stop the run (exit 2, --max-failures 10).
    assert_eq!(o.status.code(), Some(2), "{err}");
    let s = summary(&out);
    assert!(
        s["failures_by_reason"]["stale_input"].as_u64().unwrap() >= 10,
        "{s}"
    );
    let ticks = s["ticks"].as_u64().unwrap();
    assert!(
        (50..=62).contains(&ticks),
        "stale after ~30 + 20 ticks, then 10 more: {ticks}"
    );
}

#[test]
fn a_channel_of_another_type_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let task = task_with_input(dir.path());
    let served = in_process(
        "urdf/ur5e.urdf",
        vec![Channel {
            name: "p_star".into(),
            ty: ChannelType::Scalar,
        }],
        None,
    );
    let url = format!("udp://{}", served.addr);
    let o = tasl_run(
        &task,
        &dir.path().join("o"),
        &["--robot", &url, "--lockstep"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("p_star"), "{err}");
    assert!(err.contains("scalar") && err.contains("vector"), "{err}");
}

#[test]
fn a_robot_speaking_another_version_is_refused_with_both_versions() {
    // A robot side of a future version: it answers every HELLO with REJECT(version).
    use tasl::backends::udp::wire::{self, Header, Kind, Reject, RejectCode};
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let url = format!("udp://{}", socket.local_addr().unwrap());
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 65536];
        let mut out = Vec::new();
        while let Ok((n, from)) = socket.recv_from(&mut buf) {
            let Ok(h) = wire::decode_header(&buf[..n]) else {
                continue;
            };
            let reply = Header {
                version: 2,
                kind: Kind::Reject,
                session: h.session,
                seq: 1,
                t_send: 0.0,
                t_echo: h.t_send,
            };
            let reject = Reject {
                code: RejectCode::Version,
                robot_version: 2,
                reason: "this robot speaks protocol version 2".into(),
            };
            wire::encode_reject(&mut out, &reply, &reject);
            let _ = socket.send_to(&out, from);
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(
        &root().join(TASK),
        dir.path(),
        &["--robot", &url, "--lockstep"],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("version 2") && err.contains("tasl speaks 1"),
        "{err}"
    );
}

#[test]
fn no_robot_at_the_address_is_a_clear_error() {
    // A bound but silent socket: HELLOs go unanswered.
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let url = format!("udp://{}", silent.local_addr().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let o = tasl_run(&root().join(TASK), dir.path(), &["--robot", &url]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("did not answer"), "{err}");
    let o = tasl_run(
        &root().join(TASK),
        dir.path(),
        &["--robot", "udp://nowhere"],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "a malformed --robot is bad input (exit 1, like every option-parse error)"
    );
}

#[test]
fn the_python_robot_side_completes_the_task_at_the_in_process_pose() {
    let mut cmd = Command::new("python3");
    cmd.arg("bridges/python/tasl_robot.py").args([
        "urdf/ur5e.urdf",
        "--listen",
        "127.0.0.1:0",
        "--q0",
        Q0,
    ]);
    let served = Served::start(cmd);
    let dir = tempfile::tempdir().unwrap();
    let net = dir.path().join("net");
    let o = tasl_run(
        &root().join(TASK),
        &net,
        &["--robot", &served.url(), "--lockstep"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let sim = dir.path().join("sim");
    let o = tasl_run(&root().join(TASK), &sim, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    // Python floats are IEEE doubles and the side integrates q += dt·q̇ as tasl does, and the
    // wire carries f64 exactly: the same trajectory, bit for bit up to 1e-12.
    compare_columns(&Trace::read(&net), &Trace::read(&sim), 1e-12);
    assert_eq!(summary(&net)["stop_reason"], "monitor:reached");
}

/// A real-time run through a relay that loses, delays, duplicates or reorders packets.
fn impaired_run(imp: crate::robot::udp::Impairment) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    // A real-time run through a relay: its watchdog has the margin of the relay tests'
    // (tests/suite/robot/udp.rs, IMPAIRED_WATCHDOG_MS), as what is tested is the counting.
    let watchdog = crate::robot::udp::IMPAIRED_WATCHDOG_MS.to_string();
    let served = Served::robot_sim(&["--watchdog-ms", &watchdog]);
    let robot: std::net::SocketAddr = served.addr.parse().unwrap();
    let relay = crate::robot::udp::Relay::start(robot, imp);
    let url = format!("udp://{}", relay.addr);
    let o = tasl_run(
        &root().join(TASK),
        dir.path(),
        &[
            "--robot",
            &url,
            "--duration",
            "1",
            "--watchdog-ms",
            &watchdog,
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let s = summary(dir.path());
    assert_eq!(s["stop_reason"], "duration", "{s}");
    s
}

#[test]
fn ten_percent_loss_and_five_ms_delay_complete_with_the_counts_in_the_summary() {
    let s = impaired_run(crate::robot::udp::Impairment {
        loss: 0.1,
        delay: Duration::from_millis(5),
        duplicate: 0.0,
        swap: 0.0,
    });
    let link = &s["link"];
    assert!(link["missing"].as_u64().unwrap() > 10, "{link}");
    // Two 5 ms legs.
    assert!(
        link["round_trip_us"]["median"].as_f64().unwrap() >= 10_000.0,
        "{link}"
    );
}

#[test]
fn duplicated_and_reordered_packets_are_counted_in_the_summary() {
    let s = impaired_run(crate::robot::udp::Impairment {
        loss: 0.0,
        delay: Duration::ZERO,
        duplicate: 0.2,
        swap: 0.2,
    });
    assert!(
        s["link"]["late_or_duplicate"].as_u64().unwrap() > 10,
        "{}",
        s["link"]
    );
}
