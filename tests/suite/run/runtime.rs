//! The runtime without the CLI and without files: robots written here, driven pull-style by the
//! `Runner` and push-style from the robot's own cycle; the watchdog on live input channels;
//! the failure stop and monitors. Expected trajectories are the closed forms of the explicit
//! Euler loop, not outputs of the code under test.

use tasl::backends::KinematicArm;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{AnyExpr, ExprGraph, InputId, Scalar, Value, VarId, VarInfo, VarKind};
use tasl::runtime::trace::TraceRecorder;
use tasl::runtime::{
    FailureReason, InputSource, JointState, Robot, RobotError, Runner, SimClock, Stepper,
    StepperSettings, StopReason, FAILURE_EVENT,
};
use tasl::task::{
    Constraint, LimitSettings, Monitor, MonitorAction, Output, Priority, Target, Task,
};

const DT: f64 = 0.01;
const K: f64 = 2.0;

fn error_constraint(name: &str, e: AnyExpr, gain: f64, weight: Scalar, hard: bool) -> Constraint {
    let priority = if hard { Priority::Hard } else { Priority::Soft };
    Constraint::error(name, e, gain, Target::Zero, priority, weight).unwrap()
}

/// One joint `j` starting at `q0` with the hard constraint `j − target = 0` at gain K, where
/// `target` is an input channel (default 0): the loop is `q̇ = −K (q − target)`.
fn joint_task(q0: f64) -> (Task, VarId, InputId) {
    let mut g = ExprGraph::new();
    let (j, q) = g.add_variable(VarInfo::new("j", VarKind::Joint, q0));
    let (input, target) = g.input("target", Value::Scalar(0.0));
    let AnyExpr::Scalar(target) = target else {
        unreachable!("a scalar input")
    };
    let e = g.sub(q, target);
    let w = g.constant(1.0);
    // The closed forms below are exact exponentials from rest, which the acceleration
    // limits (on by default) would round off at the start.
    let limits = LimitSettings {
        acceleration: false,
        ..LimitSettings::default()
    };
    let mut task = Task::new(g, limits).unwrap();
    task.add_constraint(error_constraint("follow", e.into(), K, w, true))
        .unwrap();
    (task, j, input)
}

fn stepper(task: Task, j: VarId, max_failures: u64) -> Stepper {
    let ctrl = Controller::new(task, &ControllerSettings::default()).unwrap();
    Stepper::new(
        ctrl,
        vec![("j".into(), j)],
        StepperSettings {
            max_consecutive_failures: max_failures,
        },
    )
    .unwrap()
}

/// A robot written for this test: one joint that integrates its command when time passes,
/// logging every command it received.
struct LoggingArm {
    names: Vec<String>,
    q: f64,
    qdot: f64,
    commands: Vec<f64>,
}

impl LoggingArm {
    fn new(q: f64) -> LoggingArm {
        LoggingArm {
            names: vec!["j".into()],
            q,
            qdot: 0.0,
            commands: Vec::new(),
        }
    }
}

impl Robot for LoggingArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        q[0] = self.q;
        Ok(())
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.qdot = qdot[0];
        self.commands.push(qdot[0]);
        Ok(())
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.q += dt * self.qdot;
        Ok(())
    }
}

#[test]
fn a_robot_written_here_follows_the_euler_closed_form_pull_style() {
    let (task, j, _) = joint_task(0.5);
    let mut s = stepper(task, j, 10);
    let mut arm = LoggingArm::new(0.5);
    let out = Runner::new(1.0)
        .run(&mut s, &mut arm, &mut SimClock::new(DT), &mut [], &mut [])
        .unwrap();
    assert_eq!(out.stop, StopReason::Duration);
    assert_eq!(out.ticks, 101);
    assert!((out.sim_time - 1.0).abs() < 1e-12);
    assert_eq!(out.failures, 0);
    // 100 commands moved the arm, then the stop command was zero.
    assert_eq!(arm.commands.len(), 101);
    assert_eq!(*arm.commands.last().unwrap(), 0.0);
    for (k, c) in arm.commands[..100].iter().enumerate() {
        let qk = 0.5 * (1.0 - K * DT).powi(k as i32);
        assert!((c + K * qk).abs() < 1e-6, "tick {k}: {c} vs {}", -K * qk);
    }
    let expect = 0.5 * (1.0 - K * DT).powi(100);
    assert!((arm.q - expect).abs() < 1e-6, "{} vs {expect}", arm.q);
}

/// A libfranka-style robot: its own cycle calls the stepper each period.
struct PushArm {
    q: f64,
}

impl PushArm {
    fn cycle(&mut self, stepper: &mut Stepper, k: u64, dt: f64) -> f64 {
        let step = stepper
            .step(k as f64 * dt, JointState::positions(&[self.q]))
            .unwrap();
        assert!(step.failure.is_none());
        let qdot = stepper.command()[0];
        self.q += dt * qdot;
        stepper.advance(dt);
        qdot
    }
}

#[test]
fn a_push_style_robot_calls_the_stepper_from_its_cycle() {
    let (task, j, _) = joint_task(0.5);
    let mut s = stepper(task, j, 10);
    let mut arm = PushArm { q: 0.5 };
    for k in 0..100 {
        let qk = 0.5 * (1.0 - K * DT).powi(k as i32);
        let qdot = arm.cycle(&mut s, k, DT);
        assert!((qdot + K * qk).abs() < 1e-6, "tick {k}");
    }
    let expect = 0.5 * (1.0 - K * DT).powi(100);
    assert!((arm.q - expect).abs() < 1e-6);
    assert_eq!(s.tally().ticks, 100);

    // Pull-style on the same task and robot model gives the same trajectory to the bit.
    let (task, j, _) = joint_task(0.5);
    let mut pulled = stepper(task, j, 10);
    let mut arm2 = LoggingArm::new(0.5);
    Runner::new(99.0 * DT)
        .run(
            &mut pulled,
            &mut arm2,
            &mut SimClock::new(DT),
            &mut [],
            &mut [],
        )
        .unwrap();
    let mut arm3 = PushArm { q: 0.5 };
    let (task, j, _) = joint_task(0.5);
    let mut pushed = stepper(task, j, 10);
    let mut log = Vec::new();
    for k in 0..100 {
        log.push(arm3.cycle(&mut pushed, k, DT));
    }
    assert_eq!(&arm2.commands[..99], &log[..99]);
}

/// A live input source: `target` sampled at every tick from `f(t)` while `t < until`, then
/// silent (a sensor that died).
struct Live<F: Fn(f64) -> f64> {
    input: InputId,
    f: F,
    until: f64,
}

impl<F: Fn(f64) -> f64> InputSource for Live<F> {
    fn poll(&mut self, t: f64, inputs: &mut dyn tasl::runtime::InputSink) {
        if t < self.until {
            inputs.set_input(self.input, t, Value::Scalar((self.f)(t)));
        }
    }
}

/// Runs the joint task with a live `target` source and a watchdog; returns the arm and outcome.
fn run_live(
    f: impl Fn(f64) -> f64,
    until: f64,
    timeout: f64,
    max_failures: u64,
) -> (LoggingArm, tasl::runtime::Outcome) {
    let (task, j, input) = joint_task(0.5);
    let mut s = stepper(task, j, max_failures);
    assert_eq!(s.input("target").unwrap(), input);
    s.set_timeout(input, timeout).unwrap();
    let mut live = Live { input, f, until };
    let mut arm = LoggingArm::new(0.5);
    let out = Runner::new(1.0)
        .run(
            &mut s,
            &mut arm,
            &mut SimClock::new(DT),
            &mut [&mut live],
            &mut [],
        )
        .unwrap();
    (arm, out)
}

#[test]
fn a_live_channel_that_goes_stale_stops_the_arm_naming_the_channel() {
    // Samples until t = 0.2, timeout 0.05 s: ticks with t − 0.19 > 0.05, i.e. from t = 0.25,
    // are stale.
    let (arm, out) = run_live(|_| 0.1, 0.195, 0.05, 5);
    let StopReason::Failures { consecutive, last } = &out.stop else {
        panic!("expected a failure stop, got {:?}", out.stop)
    };
    assert_eq!(*consecutive, 5);
    assert_eq!(
        last.reason,
        FailureReason::StaleInput {
            channel: "target".into()
        }
    );
    assert!(last.message.contains("target") && last.message.contains("stale"));
    assert!(out.stop.to_string().contains("target"), "{}", out.stop);
    // Fresh through t = 0.24 (k = 24), stale from k = 25 to 29, the stop at 29.
    assert_eq!(out.ticks, 30);
    assert_eq!(out.failures, 5);
    assert_eq!(out.failures_by_reason.get("stale_input"), Some(&5));
    assert_eq!(out.events.get(FAILURE_EVENT), Some(&5));
    for (k, c) in arm.commands.iter().enumerate() {
        if k >= 25 {
            assert_eq!(*c, 0.0, "tick {k} must command exactly zero");
        } else {
            assert!(*c != 0.0, "tick {k} moves");
        }
    }
}

#[test]
fn a_live_channel_carrying_nan_stops_the_arm_naming_the_channel() {
    // Finite samples until t = 0.1, then NaN: every tick from k = 10 fails as a dropout.
    let (arm, out) = run_live(|t| if t < 0.095 { 0.1 } else { f64::NAN }, 2.0, 0.5, 3);
    let StopReason::Failures { last, .. } = &out.stop else {
        panic!("expected a failure stop, got {:?}", out.stop)
    };
    assert_eq!(
        last.reason,
        FailureReason::InputDropout {
            channel: "target".into()
        }
    );
    assert!(last.message.contains("target"), "{}", last.message);
    assert_eq!(out.ticks, 13);
    assert_eq!(out.failures_by_reason.get("input_dropout"), Some(&3));
    assert!(arm.commands[..10].iter().all(|c| *c != 0.0));
    assert!(arm.commands[10..].iter().all(|c| *c == 0.0));
}

#[test]
fn a_fresh_sample_after_a_dropout_resumes_the_motion() {
    // NaN only on ticks 10..=12; with no failure stop the arm resumes at tick 13.
    let (arm, out) = run_live(
        |t| {
            if (0.095..0.125).contains(&t) {
                f64::NAN
            } else {
                0.1
            }
        },
        2.0,
        0.5,
        0,
    );
    assert_eq!(out.stop, StopReason::Duration);
    assert_eq!(out.failures, 3);
    for (k, c) in arm.commands[..100].iter().enumerate() {
        assert_eq!(*c == 0.0, (10..=12).contains(&k), "tick {k}: {c}");
    }
}

#[test]
fn a_non_finite_time_is_its_own_failure_with_a_zero_command() {
    let (task, j, _) = joint_task(0.5);
    let mut s = stepper(task, j, 10);
    let ok = s.step(0.0, JointState::positions(&[0.5])).unwrap();
    assert!(ok.failure.is_none());
    assert!(s.command()[0] != 0.0);
    for t in [f64::NAN, f64::INFINITY] {
        let step = s.step(t, JointState::positions(&[0.5])).unwrap();
        let failure = step.failure.expect("a non-finite time fails");
        assert_eq!(failure.reason, FailureReason::NonFiniteTime);
        assert_eq!(failure.reason.channel(), None);
        assert_eq!(s.command(), &[0.0]);
        assert!(s.velocities().iter().all(|v| *v == 0.0));
        assert!(!s.evaluated());
        assert_eq!(s.events().collect::<Vec<_>>(), [FAILURE_EVENT]);
    }
    assert_eq!(
        s.tally().failures_by_reason.get("non_finite_time"),
        Some(&2)
    );
    // A wrong-length state is a usage error, not a tick failure.
    assert!(s.step(0.0, JointState::positions(&[])).is_err());
}

#[test]
fn failing_ticks_command_zero_and_stop_after_the_limit() {
    // A negative weight makes every tick fail.
    let mut g = ExprGraph::new();
    let (j, q) = g.add_variable(VarInfo::new("j", VarKind::Joint, 0.3));
    let w = g.constant(-1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error_constraint("c", q.into(), 1.0, w, false))
        .unwrap();
    let mut s = stepper(task, j, 7);
    let mut arm = LoggingArm::new(0.3);
    let out = Runner::new(1.0)
        .run(
            &mut s,
            &mut arm,
            &mut SimClock::new(0.001),
            &mut [],
            &mut [],
        )
        .unwrap();
    assert!(!out.stop.is_normal());
    assert_eq!(out.ticks, 7);
    assert_eq!(out.failures_by_reason.get("bad_weight"), Some(&7));
    assert!(out.first_failure.unwrap().message.contains("weight"));
    assert!(arm.commands.iter().all(|c| *c == 0.0));
    assert_eq!(arm.q, 0.3);
}

#[test]
fn exit_monitor_stops_on_the_predicted_tick_and_the_trace_has_every_tick() {
    let mut g = ExprGraph::new();
    let (_, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 1.0));
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error_constraint("c", x.into(), K, w, true))
        .unwrap();
    task.add_monitor(Monitor {
        name: "half".into(),
        expr: x,
        lower: Some(0.5),
        upper: None,
        action: MonitorAction::Exit,
    })
    .unwrap();
    task.add_output(Output {
        name: "twice".into(),
        expr: AnyExpr::Scalar(x),
    })
    .unwrap();
    let features = vec![("x".to_string(), task.graph().find_variable("x").unwrap())];
    let ctrl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let mut s = Stepper::new(ctrl, vec![], StepperSettings::default()).unwrap();
    let mut trace = TraceRecorder::new(Vec::new(), &s, &features).unwrap();
    let mut arm = KinematicArm::new(vec![], vec![]).unwrap();
    let out = Runner::new(10.0)
        .run(
            &mut s,
            &mut arm,
            &mut SimClock::new(DT),
            &mut [],
            &mut [&mut trace],
        )
        .unwrap();
    // First k with (1 − K dt)^k < 0.5.
    let k = (0..).find(|&k| 0.98f64.powi(k) < 0.5).unwrap() as u64;
    assert_eq!(out.stop, StopReason::Monitor("half".into()));
    assert_eq!(out.stop.to_string(), "monitor:half");
    assert_eq!(out.ticks, k + 1);
    let text = String::from_utf8(trace.finish().unwrap()).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,x,x.dot,twice,event"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').take(4).map(|c| c.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len() as u64, k + 1);
    for (i, r) in rows.iter().enumerate() {
        let xi = 0.98f64.powi(i as i32);
        assert!((r[0] - i as f64 * DT).abs() < 1e-12);
        assert!((r[1] - xi).abs() < 1e-9, "row {i}: {} vs {xi}", r[1]);
        assert!((r[2] + K * r[1]).abs() < 1e-6);
        assert_eq!(r[3], r[1]);
    }
}

#[test]
fn joints_follow_the_kinematic_arm_and_limits_hold() {
    // A soft pull to q = 2 on a joint limited to [-1, 1]: the hard limit rows must keep the
    // simulated joint (which clamps nothing) inside on every tick.
    let mut g = ExprGraph::new();
    let mut info = VarInfo::new("j", VarKind::Joint, 0.0);
    info.position_limits = Some((-1.0, 1.0));
    info.velocity_limit = Some(2.0);
    let (j, q) = g.add_variable(info);
    let two = g.constant(2.0);
    let e = g.sub(q, two);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(error_constraint("pull", e.into(), 5.0, w, false))
        .unwrap();
    let mut s = stepper(task, j, 10);
    struct Watch(Vec<(f64, f64)>);
    impl tasl::runtime::Observer for Watch {
        fn step(
            &mut self,
            s: &Stepper,
            _: &tasl::runtime::Step,
        ) -> Result<(), tasl::runtime::RecordError> {
            let v = s.joints()[0].1;
            self.0
                .push((s.controller().positions()[v.index()], s.command()[0]));
            Ok(())
        }
    }
    let mut watch = Watch(Vec::new());
    let mut arm = KinematicArm::new(vec!["j".into()], vec![0.0]).unwrap();
    let out = Runner::new(3.0)
        .run(
            &mut s,
            &mut arm,
            &mut SimClock::new(0.001),
            &mut [],
            &mut [&mut watch],
        )
        .unwrap();
    assert_eq!(out.stop, StopReason::Duration);
    for &(qk, vk) in &watch.0 {
        assert!(qk <= 1.0 + 1e-9, "joint passed its limit: {qk}");
        assert!(vk.abs() <= 2.0 + 1e-6, "velocity limit: {vk}");
    }
    assert!(watch.0.last().unwrap().0 > 0.99);
}

#[test]
fn a_robot_with_other_joints_is_refused() {
    let (task, j, _) = joint_task(0.0);
    let mut s = stepper(task, j, 10);
    let mut arm = KinematicArm::new(vec!["k".into()], vec![0.0]).unwrap();
    let err = Runner::new(1.0)
        .run(&mut s, &mut arm, &mut SimClock::new(DT), &mut [], &mut [])
        .unwrap_err();
    assert!(err.to_string().contains("do not match"), "{err}");
}

/// The planar arm with joint velocity limits and a hard constraint tying joint 1 to a scalar
/// input: a large target asks for more than the velocity box allows, so the QP is infeasible.
fn planar_follow_stepper() -> (Stepper, InputId) {
    let source = r#"
        robot arm = urdf("../urdf/planar_2r.urdf") initial [0.1, 0.2]
        input target: scalar = 0.1
        constraint follow: error arm.joint("joint1") = target gain 2 hard
        limits position off velocity on
    "#;
    let base = std::path::PathBuf::from(env!("TASL_ROOT")).join("tasks");
    let loaded = tasl::lang::load_source(std::path::Path::new("t.task"), source, &base, &[])
        .unwrap_or_else(|d| panic!("{d}"));
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let s = Stepper::new(ctrl, loaded.joints, StepperSettings::default()).unwrap();
    let input = s.input("target").unwrap();
    (s, input)
}

#[test]
fn an_input_out_of_range_is_named_when_the_qp_fails() {
    for (value, named) in [(1e7, true), (1e200, true), (-1e300, true), (50.0, false)] {
        let (mut s, input) = planar_follow_stepper();
        let q = [0.1, 0.2];
        let ok = s.step(0.0, JointState::positions(&q)).unwrap();
        assert!(ok.failure.is_none());
        s.advance(0.001);
        s.set_input(input, 0.001, Value::Scalar(value));
        let step = s.step(0.001, JointState::positions(&q)).unwrap();
        let failure = step.failure.clone().expect("the hard row cannot be met");
        assert!(s.command().iter().all(|c| *c == 0.0));
        if named {
            assert_eq!(
                failure.reason,
                FailureReason::InputOutOfRange {
                    channel: "target".into()
                },
                "{value:e}: {}",
                failure.message
            );
            let expect = format!("input 'target' holds {:e}, out of range", value.abs());
            assert!(failure.message.starts_with(&expect), "{}", failure.message);
        } else {
            // 50 rad is unreachable within the velocity box but not out of range: the
            // hard constraint that cannot hold is the reason, by name.
            assert_eq!(
                failure.reason,
                FailureReason::InfeasibleHard,
                "{}",
                failure.message
            );
            assert!(
                failure
                    .message
                    .starts_with("hard constraint 'follow' cannot hold within the joint limits"),
                "{}",
                failure.message
            );
        }
    }
}

/// The planar arm's joint 1 tracks a scalar input ramp target(t) = 0.2 + v·t through a hard
/// constraint q = target at gain K. Without `with velocity` the row sees the ramp only through
/// its error, and the closed form of q̇ = −K(q − target) lags by v/K; with it the row's ∂/∂t
/// carries the ramp's velocity (a backward difference of the samples, exact on a ramp), so
/// q̇ = v − K(q − target) and the error decays to zero.
#[test]
fn an_input_with_velocity_feeds_its_rate_into_the_rows() {
    let (v, k, dt) = (0.3, 2.0, 0.001);
    for velocity in [false, true] {
        let source = format!(
            r#"
            robot arm = urdf("../urdf/planar_2r.urdf") initial [0.2, 0.2]
            input target: scalar = 0.2{}
            constraint follow: error arm.joint("joint1") = target gain {k} hard
            limits position off velocity off acceleration off
            "#,
            if velocity { " with velocity" } else { "" }
        );
        let base = std::path::PathBuf::from(env!("TASL_ROOT")).join("tasks");
        let loaded = tasl::lang::load_source(std::path::Path::new("t.task"), &source, &base, &[])
            .unwrap_or_else(|d| panic!("{d}"));
        let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
        let mut s = Stepper::new(ctrl, loaded.joints, StepperSettings::default()).unwrap();
        let input = s.input("target").unwrap();
        let mut q = [0.2, 0.2];
        let steps: i32 = 3000;
        for n in 0..steps {
            let t = n as f64 * dt;
            s.set_input(input, t, Value::Scalar(0.2 + v * t));
            let step = s.step(t, JointState::positions(&q)).unwrap();
            assert!(step.failure.is_none(), "{:?}", step.failure);
            q[0] += dt * s.command()[0];
            q[1] += dt * s.command()[1];
            s.advance(dt);
        }
        // After the last step q is at t = steps·dt; the target there:
        let t_end = steps as f64 * dt;
        let error = q[0] - (0.2 + v * t_end);
        // Euler on q_{n+1} = q_n + dt(r − K(q_n − target_n)) along a ramp of slope v: with the
        // rate, the first tick has no previous sample (r = 0), then r = v, so the error is
        // that first tick's −v·dt decayed over 6 time constants.
        if velocity {
            let expect = -v * dt * (1.0 - k * dt).powi(steps - 1);
            assert!(
                (error - expect).abs() < 1e-9,
                "with velocity: {error} vs {expect}"
            );
        } else {
            // e_{n+1} = (1 − K dt) e_n − v dt from e_0 = 0: the lag −v/K, not yet fully reached.
            let expect = -v / k * (1.0 - (1.0 - k * dt).powi(steps));
            assert!(
                (error - expect).abs() < 1e-9,
                "without: {error} vs {expect}"
            );
        }
    }
}

/// `with velocity` on a twist or wrench input is refused, naming the clause.
#[test]
fn with_velocity_on_a_wrench_input_is_refused() {
    let source = r#"
        robot arm = urdf("../urdf/planar_2r.urdf")
        input ft: wrench with velocity
    "#;
    let base = std::path::PathBuf::from(env!("TASL_ROOT")).join("tasks");
    let e = tasl::lang::load_source(std::path::Path::new("t.task"), source, &base, &[])
        .map(|_| ())
        .expect_err("refused")
        .render(false);
    assert!(e.contains("`with velocity` on a wrench input"), "{e}");
}
