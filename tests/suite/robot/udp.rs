//! The robot protocol over loopback: the controller side (`UdpRobot`) against the robot side
//! (`RobotSide`) in a thread, with an impairing relay between them for loss, delay,
//! duplication and reordering.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tasl::backends::udp::wire::{self, Channel, ChannelType, Header, Hello, JointInfo, Kind};
use tasl::backends::udp::{
    ClientSettings, ConnectError, KinematicServedArm, LinkError, RobotSide, ServedArm,
    ServerSettings, UdpRobot,
};

fn joints() -> Vec<JointInfo> {
    ["j1", "j2", "j3"]
        .iter()
        .map(|n| JointInfo {
            name: n.to_string(),
            lower: -2.0,
            upper: 2.0,
            velocity: 3.0,
        })
        .collect()
}

fn task_joints() -> Vec<(String, (f64, f64))> {
    // The task lists them in another order than the robot: the session maps by name.
    ["j3", "j1", "j2"]
        .iter()
        .map(|n| (n.to_string(), (-2.0, 2.0)))
        .collect()
}

/// An arm with a scalar channel, and a NaN position from tick `nan_at` on.
struct TestArm {
    inner: KinematicServedArm,
    channels: Vec<Channel>,
    steps: u64,
    nan_at: Option<u64>,
    q: Vec<f64>,
}

impl ServedArm for TestArm {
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
    fn read_channel(&mut self, _index: usize, out: &mut [f64]) -> bool {
        // Every channel (the scalar count, the joint torques) reads the step count.
        out.fill(self.steps as f64);
        true
    }
    fn step(&mut self, qd: &[f64], dt: f64) {
        self.inner.step(qd, dt);
        self.steps += 1;
        self.q.copy_from_slice(self.inner.positions());
        if self.nan_at.is_some_and(|k| self.steps >= k) {
            self.q[1] = f64::NAN;
        }
    }
}

struct Served {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<RobotSide<TestArm>>>,
}

impl Served {
    fn start(nan_at: Option<u64>, watchdog_ms: u32) -> Served {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = socket.local_addr().unwrap();
        let q0 = vec![0.1, 0.2, 0.3];
        let arm = TestArm {
            inner: KinematicServedArm::new(joints(), q0.clone()),
            channels: vec![
                Channel {
                    name: "count".into(),
                    ty: ChannelType::Scalar,
                },
                Channel {
                    name: "joint_torques".into(),
                    ty: ChannelType::JointTorques,
                },
            ],
            steps: 0,
            nan_at,
            q: q0,
        };
        let settings = ServerSettings {
            period: 0.001,
            max_watchdog_ms: watchdog_ms,
        };
        let mut side = RobotSide::new(socket, arm, settings).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            side.serve(&s).unwrap();
            side
        });
        Served {
            addr,
            stop,
            thread: Some(thread),
        }
    }

    fn stop(&mut self) -> RobotSide<TestArm> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap()
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn settings(lockstep: bool) -> ClientSettings {
    ClientSettings {
        period: 0.001,
        watchdog_ms: 50,
        lockstep,
        connect_timeout: Duration::from_secs(2),
        limit_tolerance: 0.01,
    }
}

fn channels() -> Vec<Channel> {
    vec![Channel {
        name: "count".into(),
        ty: ChannelType::Scalar,
    }]
}

#[test]
fn lockstep_session_integrates_every_command_exactly() {
    let mut served = Served::start(None, 50);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &channels(),
        settings(true),
    )
    .unwrap();
    // HELLO order j3, j1, j2.
    assert_eq!(robot.state().q, vec![0.3, 0.1, 0.2]);
    let mut expect = [0.3, 0.1, 0.2];
    let dt = 0.001;
    for k in 0..200 {
        let qd = [0.5 * (k as f64 * 0.01).sin(), -0.25, 0.125];
        robot.send_command(&qd).unwrap();
        robot.wait_state().unwrap();
        for i in 0..3 {
            expect[i] += dt * qd[i];
        }
        assert_eq!(robot.state().q, expect, "tick {k}");
        // The channel counts the robot's steps.
        assert_eq!(robot.channel(0), Some(&[(k + 1) as f64][..]));
    }
    assert_eq!(robot.stats().late_or_duplicate, 0);
    assert_eq!(robot.stats().missing, 0);
    drop(robot);
    // Let the robot side take the closing hold before it is stopped (it does not drain its
    // socket on stop, and a loaded machine may delay it).
    std::thread::sleep(Duration::from_millis(100));
    let side = served.stop();
    // 200 commands and the hold that closing the session sends.
    assert_eq!(side.counts().applied, 201);
    assert_eq!(side.counts().discarded, 0);
    assert!(side.holding());
}

#[test]
fn wrong_joint_name_and_channel_type_are_refused_by_name() {
    let served = Served::start(None, 50);
    let mut joints = task_joints();
    joints[1].0 = "elbow".into();
    let err = UdpRobot::connect(&served.addr.to_string(), &joints, &[], settings(true))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("'elbow'") && err.contains("robot has: j1, j2, j3"),
        "{err}"
    );
    let wrong = vec![Channel {
        name: "count".into(),
        ty: ChannelType::Wrench,
    }];
    let err = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &wrong,
        settings(true),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("channel 'count' is a scalar here, the task expects a wrench"),
        "{err}"
    );
    let missing = vec![Channel {
        name: "ft".into(),
        ty: ChannelType::Wrench,
    }];
    let err = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &missing,
        settings(true),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("no sensor channel 'ft'"), "{err}");
}

#[test]
fn protocol_version_mismatch_is_refused_both_ways() {
    // Robot side: a HELLO of version 2 gets a REJECT with code `version`.
    let served = Served::start(None, 50);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut buf = Vec::new();
    let h = Header {
        version: 2,
        kind: Kind::Hello,
        session: 5,
        seq: 1,
        t_send: 0.0,
        t_echo: 0.0,
    };
    let hello = Hello {
        period: 0.001,
        watchdog_ms: 50,
        lockstep: true,
        joints: vec!["j1".into(), "j2".into(), "j3".into()],
        channels: vec![],
    };
    wire::encode_hello(&mut buf, &h, &hello).unwrap();
    sock.send_to(&buf, served.addr).unwrap();
    let mut data = [0u8; 8192];
    let (n, _) = sock.recv_from(&mut data).unwrap();
    let reject = wire::decode_reject(&data[..n]).unwrap();
    assert_eq!(reject.code, wire::RejectCode::Version);
    assert_eq!(reject.robot_version, 1);
    assert!(reject.reason.contains("version 2"), "{}", reject.reason);

    // Controller side: a robot that answers REJECT(version 3) gives a version error.
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = fake.local_addr().unwrap();
    let t = std::thread::spawn(move || {
        let mut data = [0u8; 8192];
        let (n, from) = fake.recv_from(&mut data).unwrap();
        let h = wire::decode_header(&data[..n]).unwrap();
        let mut out = Vec::new();
        wire::encode_reject(
            &mut out,
            &Header {
                version: 3,
                seq: 1,
                ..h
            },
            &wire::Reject {
                code: wire::RejectCode::Version,
                robot_version: 3,
                reason: "this robot speaks 3".into(),
            },
        );
        fake.send_to(&out, from).unwrap();
    });
    let err =
        UdpRobot::connect(&addr.to_string(), &task_joints(), &[], settings(true)).unwrap_err();
    t.join().unwrap();
    assert!(
        matches!(
            err,
            ConnectError::Version {
                ours: 1,
                theirs: 3,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_command_beyond_the_velocity_limit_is_a_controller_fault() {
    let mut served = Served::start(None, 50);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &[],
        settings(true),
    )
    .unwrap();
    robot.send_command(&[0.0, 3.5, 0.0]).unwrap();
    let err = robot.wait_state().unwrap_err();
    assert!(
        matches!(&err, LinkError::Bye { reason } if reason.contains("'j1'") && reason.contains("3.5")),
        "{err}"
    );
    let side = served.stop();
    assert!(side.holding());
    assert_eq!(side.arm().positions(), &[0.1, 0.2, 0.3]);
}

#[test]
fn no_robot_side_is_a_clear_error() {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap();
    drop(sock);
    let mut s = settings(true);
    s.connect_timeout = Duration::from_millis(300);
    let err = UdpRobot::connect(&addr.to_string(), &task_joints(), &[], s)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("did not answer") && err.contains("robot side running"),
        "{err}"
    );
}

#[test]
fn nan_in_the_state_stops_with_the_joint_named() {
    let served = Served::start(Some(5), 50);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &[],
        settings(true),
    )
    .unwrap();
    let mut result = Ok(());
    for _ in 0..10 {
        robot.send_command(&[0.0, 0.0, 0.0]).unwrap();
        result = robot.wait_state();
        if result.is_err() {
            break;
        }
    }
    drop(served);
    let err = result.unwrap_err();
    assert_eq!(err.code(), "robot_state_non_finite");
    assert!(err.to_string().contains("'j2'"), "{err}");
}

#[test]
fn a_position_outside_the_limits_stops_the_run() {
    let served = Served::start(None, 50);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &[],
        settings(true),
    )
    .unwrap();
    // Drive j3 (task index 0) past its upper limit of 2 at 2.5 rad/s (its limit is 3).
    let mut err = None;
    for _ in 0..1000 {
        robot.send_command(&[2.5, 0.0, 0.0]).unwrap();
        if let Err(e) = robot.wait_state() {
            err = Some(e);
            break;
        }
    }
    let err = err.expect("the limit check never fired");
    assert!(
        matches!(&err, LinkError::OutOfLimits { joint, position, .. } if joint == "j3" && *position > 2.01),
        "{err}"
    );
}

#[test]
fn a_stopped_robot_side_ends_the_run_at_once() {
    let mut served = Served::start(None, 50);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &[],
        settings(false),
    )
    .unwrap();
    for _ in 0..20 {
        robot.wait_state().unwrap();
        robot.send_command(&[0.1, 0.0, 0.0]).unwrap();
    }
    let _side = served.stop();
    let start = Instant::now();
    let mut err = None;
    for _ in 0..1000 {
        if let Err(e) = robot.wait_state() {
            err = Some(e);
            break;
        }
        robot.send_command(&[0.1, 0.0, 0.0]).unwrap();
    }
    let elapsed = start.elapsed();
    // A robot side that stops says BYE (a killed one goes quiet: see the end-to-end tests).
    let err = err.expect("the controller never noticed");
    assert!(matches!(err, LinkError::Bye { .. }), "{err}");
    assert!(elapsed < Duration::from_millis(100), "{elapsed:?}");
}

#[test]
fn a_silent_controller_makes_the_robot_hold_within_its_watchdog() {
    let mut served = Served::start(None, 30);
    let mut robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &[],
        settings(false),
    )
    .unwrap();
    for _ in 0..50 {
        robot.wait_state().unwrap();
        robot.send_command(&[1.0, 0.0, 0.0]).unwrap();
    }
    // The controller stops answering (as if killed: no BYE) but keeps reading.
    let q_stop = robot.state().q[0];
    let t_stop = Instant::now();
    let mut q_last = q_stop;
    let mut held_at = None;
    while t_stop.elapsed() < Duration::from_millis(200) {
        if robot.wait_state().is_err() {
            break;
        }
        let q = robot.state().q[0];
        if held_at.is_none() && robot.state().flags & wire::FLAG_HOLDING != 0 {
            held_at = Some(t_stop.elapsed());
        }
        q_last = q;
    }
    std::mem::forget(robot); // no BYE: the robot side must notice by itself
    let held_at = held_at.expect("the robot never held");
    assert!(
        held_at < Duration::from_millis(30 + 15),
        "held after {held_at:?}"
    );
    // At 1 rad/s it moved at most ~watchdog × 1 rad/s after the last command.
    assert!(q_last - q_stop < 0.03 + 0.015, "{q_stop} -> {q_last}");
    let side = served.stop();
    assert!(side.holding());
    assert!(side.counts().watchdog_holds >= 1);
}

/// A relay between controller and robot that drops, delays, duplicates and reorders.
pub(crate) struct Relay {
    pub(crate) addr: SocketAddr,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

#[derive(Clone, Copy)]
pub(crate) struct Impairment {
    pub(crate) loss: f64,
    pub(crate) delay: Duration,
    pub(crate) duplicate: f64,
    pub(crate) swap: f64,
}

impl Relay {
    pub(crate) fn start(robot: SocketAddr, imp: Impairment) -> Relay {
        let front = UdpSocket::bind("127.0.0.1:0").unwrap();
        let back = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = front.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let client: Arc<Mutex<Option<SocketAddr>>> = Arc::new(Mutex::new(None));
        let mut threads = Vec::new();
        for dir in 0..2 {
            let (rx, tx) = if dir == 0 {
                (front.try_clone().unwrap(), back.try_clone().unwrap())
            } else {
                (back.try_clone().unwrap(), front.try_clone().unwrap())
            };
            let stop = stop.clone();
            let client = client.clone();
            threads.push(std::thread::spawn(move || {
                rx.set_read_timeout(Some(Duration::from_micros(200)))
                    .unwrap();
                let mut seed = 0x2545_F491_4F6C_DD1Du64 + dir as u64;
                let mut rand = move || {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    (seed >> 11) as f64 / (1u64 << 53) as f64
                };
                let mut queue: Vec<(Instant, Vec<u8>)> = Vec::new();
                let mut held: Option<Vec<u8>> = None;
                let mut buf = [0u8; 8192];
                while !stop.load(Ordering::Relaxed) {
                    if let Ok((n, from)) = rx.recv_from(&mut buf) {
                        if dir == 0 {
                            *client.lock().unwrap() = Some(from);
                        }
                        let data = buf[..n].to_vec();
                        if rand() >= imp.loss {
                            let due = Instant::now() + imp.delay;
                            if let Some(prev) = held.take() {
                                queue.push((due, data.clone()));
                                queue.push((due, prev));
                            } else if rand() < imp.swap {
                                held = Some(data.clone());
                            } else {
                                queue.push((due, data.clone()));
                            }
                            if rand() < imp.duplicate {
                                queue.push((due, data));
                            }
                        }
                    }
                    let now = Instant::now();
                    let target = if dir == 0 {
                        Some(robot)
                    } else {
                        *client.lock().unwrap()
                    };
                    let mut k = 0;
                    while k < queue.len() {
                        if queue[k].0 <= now {
                            let (_, d) = queue.remove(k);
                            if let Some(t) = target {
                                let _ = tx.send_to(&d, t);
                            }
                        } else {
                            k += 1;
                        }
                    }
                }
            }));
        }
        Relay {
            addr,
            stop,
            threads,
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// The watchdog of the impaired runs (ms). These runs are in real time through a relay of
/// three threads, and what they test is the counting, not the watchdog: with 50 ms they
/// failed on a loaded CI machine. A 1 kHz sleep loop on the 2-core machine at load average
/// 9.5 overslept by at most 12 ms in 20 s; 500 ms is 40 times that.
pub(crate) const IMPAIRED_WATCHDOG_MS: u32 = 500;

fn run_impaired(imp: Impairment, ticks: usize) -> (tasl::backends::udp::LinkStats, u64) {
    let mut served = Served::start(None, IMPAIRED_WATCHDOG_MS);
    let relay = Relay::start(served.addr, imp);
    let mut robot = UdpRobot::connect(
        &relay.addr.to_string(),
        &task_joints(),
        &[],
        ClientSettings {
            watchdog_ms: IMPAIRED_WATCHDOG_MS,
            ..settings(false)
        },
    )
    .unwrap();
    for k in 0..ticks {
        robot
            .wait_state()
            .unwrap_or_else(|e| panic!("tick {k}: {e}"));
        robot.send_command(&[0.01, 0.0, -0.01]).unwrap();
    }
    let stats = robot.stats().clone();
    drop(robot);
    drop(relay);
    let side = served.stop();
    (stats, side.counts().discarded)
}

#[test]
fn ten_percent_loss_and_five_ms_delay_complete_and_are_counted() {
    let (stats, _) = run_impaired(
        Impairment {
            loss: 0.1,
            delay: Duration::from_millis(5),
            duplicate: 0.0,
            swap: 0.0,
        },
        500,
    );
    assert!(stats.missing > 10, "{stats:?}");
    let rtts = &stats.round_trips;
    assert!(!rtts.is_empty());
    let mut sorted = rtts.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    // Two 5 ms legs.
    assert!(median >= 0.010, "median round trip {median}");
}

#[test]
fn duplicated_and_reordered_packets_are_discarded_and_counted() {
    let (stats, robot_discarded) = run_impaired(
        Impairment {
            loss: 0.0,
            delay: Duration::ZERO,
            duplicate: 0.2,
            swap: 0.2,
        },
        500,
    );
    assert!(stats.late_or_duplicate > 10, "{stats:?}");
    assert!(
        robot_discarded > 10,
        "robot side discarded {robot_discarded}"
    );
}

/// The `joint_torques` channel after the input channels reaches `Robot::read_torques` (what
/// `tasl run --wrench-from-torques` asks for), in the task's joint order, one per joint.
#[test]
fn joint_torque_channel_reaches_read_torques() {
    use tasl::runtime::Robot;
    let served = Served::start(None, 50);
    let mut channels = channels();
    channels.push(Channel {
        name: "joint_torques".into(),
        ty: ChannelType::JointTorques,
    });
    let robot = UdpRobot::connect(
        &served.addr.to_string(),
        &task_joints(),
        &channels,
        settings(true),
    )
    .unwrap();
    let session = tasl::backends::udp::LinkSession::new(
        robot,
        true,
        vec![(tasl::expr::InputId(0), tasl::expr::Type::Scalar)],
    );
    session.set_torque_channel(1);
    let (mut link, mut clock) = session.split(0.001);
    let mut tau = [0.0; 3];
    assert!(
        link.read_torques(&mut tau).unwrap(),
        "the first state carries them"
    );
    assert_eq!(tau, [0.0; 3]);
    for k in 1..=3 {
        link.write_command(&[0.0; 3]).unwrap();
        tasl::runtime::Clock::wait_next(&mut clock);
        assert!(link.read_torques(&mut tau).unwrap());
        assert_eq!(tau, [k as f64; 3]);
    }
}
