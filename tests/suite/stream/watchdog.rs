//! The stream watchdog: a stream that stops sending, or whose reference runs out, stops the
//! run with zero velocity and names the reason; `end` stops it normally. Through the library
//! API (the channel feed) and over the socket.

use nalgebra::{UnitQuaternion, Vector3};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use tasl::runtime::{Robot, RobotError, Runner, SimClock, StopReason, WallClock};
use tasl::stream::tcp::StreamListener;
use tasl::stream::{
    channel, Chunk, ChunkFeed, Field, FileFeed, Pose, Sample, StreamSettings, StreamSource,
};
use tasl::{Controller, ControllerSettings, KinematicArm, Stepper, StepperSettings};

const TASK: &str = r#"
robot arm = urdf("urdf/ur5e.urdf") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
input x_ref: frame
constraint track: error arm.frame("tcp") = x_ref gain 5
"#;

/// The tcp's start pose (see tasks/admittance.task's trace) moved 2 cm along x.
fn pose() -> Pose {
    Pose {
        position: Vector3::new(-0.4719, -0.1333, 0.3879),
        rotation: UnitQuaternion::from_scaled_axis(Vector3::new(-2.2214415, -2.2214415, 0.0)),
    }
}

fn chunk(t0: f64, t1: f64) -> Chunk {
    let n = ((t1 - t0) / 0.05).round() as usize;
    Chunk::new(
        (0..=n)
            .map(|k| Sample {
                pose: Some(pose()),
                ..Sample::at(t0 + (t1 - t0) * k as f64 / n as f64)
            })
            .collect(),
    )
    .unwrap()
}

/// The kinematic arm, recording every command.
struct Recording {
    arm: KinematicArm,
    commands: Vec<Vec<f64>>,
}

impl Robot for Recording {
    fn joint_names(&self) -> &[String] {
        self.arm.joint_names()
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.arm.read_positions(q)
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.commands.push(qdot.to_vec());
        self.arm.write_command(qdot)
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.arm.advance(dt)
    }
}

fn setup() -> (Stepper, Recording) {
    let root = Path::new(env!("TASL_ROOT"));
    let loaded = tasl::load_source(Path::new("t.task"), TASK, root, &[]).unwrap();
    let joints = loaded.joints.clone();
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let arm = KinematicArm::at(&joints, ctrl.joint_positions(&joints)).unwrap();
    let stepper = Stepper::new(ctrl, joints, StepperSettings::default()).unwrap();
    let robot = Recording {
        arm,
        commands: Vec::new(),
    };
    (stepper, robot)
}

fn source(feed: Box<dyn ChunkFeed>, stepper: &Stepper, timeout: f64) -> StreamSource {
    let x_ref = stepper.input("x_ref").unwrap();
    let settings = StreamSettings {
        timeout,
        ..StreamSettings::default()
    };
    let inputs = stepper.controller().task().graph().inputs();
    StreamSource::new(feed, &[(Field::Pose, x_ref)], inputs, settings).unwrap()
}

/// Runs for up to 5 s at 1 kHz simulated; returns the stop, its time and the commands.
fn run(
    mut stream: StreamSource,
    mut stepper: Stepper,
    mut robot: Recording,
) -> (StopReason, f64, Vec<Vec<f64>>) {
    let out = Runner::new(5.0)
        .run(
            &mut stepper,
            &mut robot,
            &mut SimClock::new(0.001),
            &mut [&mut stream],
            &mut [],
        )
        .unwrap();
    (out.stop, out.sim_time, robot.commands)
}

fn moving_then_zero(commands: &[Vec<f64>]) {
    let norm = |c: &Vec<f64>| c.iter().map(|v| v * v).sum::<f64>().sqrt();
    let (last, before) = commands.split_last().unwrap();
    assert_eq!(norm(last), 0.0, "the stop must command zero velocity");
    assert!(
        norm(before.last().unwrap()) > 1e-3,
        "the arm was tracking before the stop"
    );
}

#[test]
fn a_stream_that_stops_sending_is_a_watchdog_stop() {
    let (stepper, robot) = setup();
    let (tx, feed) = channel();
    // One chunk with a long horizon, then silence: the buffer would last, the timeout fires.
    tx.send(Some(1), chunk(0.0, 4.0));
    let (stop, t, commands) = run(source(Box::new(feed), &stepper, 0.3), stepper, robot);
    match &stop {
        StopReason::Watchdog { code, message } => {
            assert_eq!(code, "stream_timeout");
            assert!(message.contains("0.3 s stream timeout"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!(!stop.is_normal());
    assert!((t - 0.301).abs() < 1e-9, "stopped at {t}");
    moving_then_zero(&commands);
    drop(tx);
}

#[test]
fn a_reference_that_runs_out_is_a_watchdog_stop() {
    let (stepper, robot) = setup();
    let feed = FileFeed::from_text(&format!(
        "# two chunks, the second 40 ms late\n{}\n{}\n",
        r#"{"type":"chunk","seq":1,"samples":[{"t":0,"grip_width":0},{"t":0.5,"grip_width":0}]}"#,
        r#"{"type":"chunk","seq":2,"at":0.44,"samples":[{"t":0.4,"grip_width":0},{"t":0.9,"grip_width":0}]}"#
    ))
    .unwrap();
    // The chunks carry no pose: both are refused, nothing is fed, the timeout stops the run.
    let (stop, _, _) = run(source(Box::new(feed), &stepper, 1.0), stepper, robot);
    assert!(
        matches!(&stop, StopReason::Watchdog { code, .. } if code == "stream_timeout"),
        "{stop:?}"
    );

    let (stepper, robot) = setup();
    let (tx, feed) = channel();
    tx.send(None, chunk(0.0, 0.25));
    let (stop, t, commands) = run(source(Box::new(feed), &stepper, 1.0), stepper, robot);
    match &stop {
        StopReason::Watchdog { code, message } => {
            assert_eq!(code, "stream_exhausted");
            assert!(message.contains("t = 0.250"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!((t - 0.251).abs() < 1e-9, "stopped at {t}");
    moving_then_zero(&commands);
}

#[test]
fn an_end_message_is_a_normal_stop() {
    let (stepper, robot) = setup();
    let (tx, feed) = channel();
    tx.send(None, chunk(0.0, 2.0));
    tx.end();
    let (stop, _, _) = run(source(Box::new(feed), &stepper, 1.0), stepper, robot);
    assert_eq!(stop, StopReason::StreamEnd);
    assert!(stop.is_normal());
}

/// Over the socket: the client gets the hello, sends one chunk and falls silent; the run stops
/// on the timeout and tells the client why.
#[test]
fn a_silent_socket_client_gets_a_watchdog_stop() {
    let (stepper, mut robot) = setup();
    let listener = StreamListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let client = std::thread::spawn(move || {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        let mut r = BufReader::new(s.try_clone().unwrap());
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        let hello: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(hello["type"], "hello");
        assert_eq!(hello["fields"][0], "pose");
        let t = hello["time"].as_f64().unwrap();
        let samples: Vec<String> = (0..=10)
            .map(|k| {
                let p = pose();
                let q = p.rotation.coords;
                format!(
                    r#"{{"t":{},"pose":[{},{},{},{},{},{},{}]}}"#,
                    t + 0.2 * k as f64,
                    p.position.x,
                    p.position.y,
                    p.position.z,
                    q.x,
                    q.y,
                    q.z,
                    q.w
                )
            })
            .collect();
        writeln!(
            s,
            r#"{{"type":"chunk","seq":1,"samples":[{}]}}"#,
            samples.join(",")
        )
        .unwrap();
        let mut replies = Vec::new();
        loop {
            line.clear();
            if r.read_line(&mut line).unwrap() == 0 {
                break;
            }
            let v: serde_json::Value = serde_json::from_str(&line).unwrap();
            let stop = v["type"] == "stop";
            replies.push(v);
            if stop {
                break;
            }
        }
        replies
    });
    let feed = listener.accept(std::time::Duration::from_secs(10)).unwrap();
    let mut stream = source(Box::new(feed), &stepper, 0.2);
    let mut stepper = stepper;
    let out = Runner::new(5.0)
        .run(
            &mut stepper,
            &mut robot,
            &mut WallClock::new(0.002),
            &mut [&mut stream],
            &mut [],
        )
        .unwrap();
    stream.finish(out.sim_time, &out.stop);
    drop(stream);
    let replies = client.join().unwrap();
    assert!(
        matches!(&out.stop, StopReason::Watchdog { code, .. } if code == "stream_timeout"),
        "{:?}",
        out.stop
    );
    assert!(out.sim_time > 0.2 && out.sim_time < 0.5, "{}", out.sim_time);
    assert_eq!(replies[0]["type"], "ack");
    assert_eq!(replies[0]["seq"], 1);
    let last = replies.last().unwrap();
    assert_eq!(last["type"], "stop");
    assert_eq!(last["reason"], "watchdog:stream_timeout");
    moving_then_zero(&robot.commands);
}
