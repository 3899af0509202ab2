//! One protocol round trip over loopback in lock-step mode: the controller sends a `COMMAND`,
//! the robot side (`RobotSide` serving the kinematic UR5e in a thread) steps and answers with a
//! `STATE`, and the controller has received and checked it.

use criterion::{criterion_group, criterion_main, Criterion};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tasl::backends::udp::server::joints_of;
use tasl::backends::udp::{
    ClientSettings, KinematicServedArm, RobotSide, ServerSettings, UdpRobot,
};
use tasl::robot::RobotModel;

fn round_trip(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/ur5e.urdf");
    let model = RobotModel::from_file(path).expect("urdf/ur5e.urdf loads");
    let joints = joints_of(&model);
    let q0 = vec![0.0, -1.2, 1.2, -1.2, -1.2, 0.0];
    let task_joints: Vec<(String, (f64, f64))> = joints
        .iter()
        .map(|j| (j.name.clone(), (j.lower, j.upper)))
        .collect();
    let socket = UdpSocket::bind("127.0.0.1:0").expect("a loopback port");
    let addr = socket.local_addr().expect("bound").to_string();
    let arm = KinematicServedArm::new(joints, q0);
    let mut side = RobotSide::new(socket, arm, ServerSettings::default()).expect("robot side");
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let server = std::thread::spawn(move || side.serve(&s));
    let settings = ClientSettings {
        lockstep: true,
        // Generous: a round trip that takes this long is a broken benchmark machine.
        watchdog_ms: 50,
        connect_timeout: Duration::from_secs(5),
        ..ClientSettings::default()
    };
    let mut robot = UdpRobot::connect(&addr, &task_joints, &[], settings).expect("connects");
    // Small alternating velocities keep the arm near its start, inside its limits.
    let mut sign = 1.0;
    c.bench_function("udp lock-step round trip (COMMAND -> STATE)", |b| {
        b.iter(|| {
            sign = -sign;
            let qd = [0.01 * sign; 6];
            robot.send_command(&qd).expect("sent");
            robot.wait_state().expect("a state");
        })
    });
    robot.close(0, "benchmark done");
    stop.store(true, Ordering::Relaxed);
    let _ = server.join();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(5));
    targets = round_trip
}
criterion_main!(benches);
