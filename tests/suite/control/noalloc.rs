//! A compiled controller's tick allocates no memory of its own: evaluation, assembly, the
//! active-set fast path and the in-place Clarabel data updates reuse buffers made at compile
//! time.
//!
//! On the fast path (the default) a tick allocates nothing at all. Clarabel 0.11's `solve`
//! itself makes one small allocation per call, in its internal timer bookkeeping (`timers.rs`,
//! `start_as_current`), which cannot be switched off from outside; with `--solver clarabel`
//! the test allows exactly that one per tick and no more.

use crate::alloc_count::{ALLOCATIONS, COUNTING};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{ExprGraph, VarInfo, VarKind};
use tasl::solver::{SolverKind, SolverSettings};
use tasl::task::{Constraint, ConstraintKind, LimitSettings, Priority, Target, Task};

fn arm_task(levels: bool) -> Task {
    // A 7-joint chain with a 6-D pose constraint, joint limits and a posture row; with
    // `levels`, the posture and a soft band on q0 at priority level 2.
    let mut g = ExprGraph::new();
    let mut frame = None;
    let mut qs = Vec::new();
    for i in 0..7 {
        let mut info = VarInfo::new(format!("q{i}"), VarKind::Joint, 0.1 * i as f64);
        info.position_limits = Some((-2.8, 2.8));
        info.velocity_limit = Some(2.0);
        let (_, q) = g.add_variable(info);
        qs.push(q);
        let axis = if i % 2 == 0 {
            Vector3::z()
        } else {
            Vector3::y()
        };
        let r = g.rot_axis_const(axis, q);
        let zero = g.const_vector(Vector3::zeros());
        let joint = g.frame(r, zero);
        let link = g.const_frame(&Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.2),
            UnitQuaternion::identity(),
        ));
        let step = g.frame_compose(joint, link);
        frame = Some(match frame {
            None => step,
            Some(f) => g.frame_compose(f, step),
        });
    }
    let goal = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.3, 0.2, 0.8),
        UnitQuaternion::from_euler_angles(0.2, 0.1, 0.0),
    ));
    let w = g.constant(1.0);
    let small = g.constant(1e-3);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    task.add_constraint(
        Constraint::new(
            "pose",
            ConstraintKind::Error {
                expr: frame.unwrap().into(),
                gain: 4.0,
            },
            Target::Equal(goal.into()),
            Priority::Soft,
            w,
        )
        .unwrap(),
    )
    .unwrap();
    for (i, q) in qs.iter().enumerate() {
        task.add_constraint(
            Constraint::new(
                format!("posture{i}"),
                ConstraintKind::Error {
                    expr: (*q).into(),
                    gain: 1.0,
                },
                Target::Zero,
                Priority::Soft,
                small,
            )
            .unwrap()
            .with_level(if levels { 2 } else { 1 })
            .unwrap(),
        )
        .unwrap();
    }
    if levels {
        task.add_constraint(
            Constraint::new(
                "band",
                ConstraintKind::Error {
                    expr: qs[0].into(),
                    gain: 1.0,
                },
                Target::Band {
                    lower: vec![Some(0.05)],
                    upper: vec![Some(0.5)],
                },
                Priority::Soft,
                w,
            )
            .unwrap()
            .with_level(2)
            .unwrap(),
        )
        .unwrap();
    }
    task
}

/// Allocations of ticks 1..100 after a first tick, and the fallbacks among them.
fn allocations(solver: SolverKind, levels: bool) -> (usize, u64) {
    let settings = ControllerSettings {
        solver: SolverSettings {
            backend: solver,
            ..SolverSettings::default()
        },
        ..ControllerSettings::default()
    };
    let mut ctl = Controller::new(arm_task(levels), &settings).unwrap();
    assert_eq!(ctl.priority_levels(), if levels { 2 } else { 0 });
    ctl.tick(0.0).unwrap();
    ctl.integrate(1e-3);
    let before = ALLOCATIONS.with(|n| n.get());
    COUNTING.with(|c| c.set(true));
    for k in 1..100 {
        ctl.tick(k as f64 * 1e-3).unwrap();
        ctl.integrate(1e-3);
    }
    COUNTING.with(|c| c.set(false));
    (
        ALLOCATIONS.with(|n| n.get()) - before,
        ctl.solver_fallbacks(),
    )
}

#[test]
fn tick_does_not_allocate_after_the_first() {
    let (n, fallbacks) = allocations(SolverKind::Fast, false);
    assert_eq!(fallbacks, 0, "the fast path fell back to Clarabel");
    assert_eq!(n, 0, "{n} allocations in 99 ticks on the fast path");
    let (n, _) = allocations(SolverKind::Clarabel, false);
    assert!(
        n <= 99,
        "{n} allocations in 99 ticks: more than Clarabel's one per solve"
    );
}

#[test]
fn a_tick_of_priority_levels_does_not_allocate_after_the_first() {
    let (n, fallbacks) = allocations(SolverKind::Fast, true);
    assert_eq!(fallbacks, 0, "the fast path fell back to Clarabel");
    assert_eq!(
        n, 0,
        "{n} allocations in 99 ticks of two levels on the fast path"
    );
    // One Clarabel solve per level.
    let (n, _) = allocations(SolverKind::Clarabel, true);
    assert!(
        n <= 2 * 99,
        "{n} allocations in 99 ticks of two levels: more than Clarabel's one per solve"
    );
}

/// Allocations of a whole `tasl run` loop of `tasks/redundancy.task` (kinematic arm, runner,
/// stepper, and the trace in `format` written to a sink) over `duration` seconds at 1 kHz.
fn run_allocations(format: Option<tasl::runtime::trace::TraceFormat>, duration: f64) -> usize {
    use tasl::backends::KinematicArm;
    use tasl::runtime::trace::TraceRecorder;
    use tasl::runtime::{Observer, Runner, SimClock, Stepper, StepperSettings};
    let path = concat!(env!("TASL_ROOT"), "/tasks/redundancy.task");
    let loaded = tasl::lang::load_task(std::path::Path::new(path), &[]).expect("loads");
    let (features, joints) = (loaded.features.clone(), loaded.joints.clone());
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let mut arm = KinematicArm::at(&joints, ctrl.joint_positions(&joints)).unwrap();
    let mut stepper = Stepper::new(ctrl, joints, StepperSettings::default()).unwrap();
    let mut trace = TraceRecorder::with_format(
        std::io::sink(),
        &stepper,
        &features,
        format.unwrap_or_default(),
    )
    .unwrap();
    let mut observers: Vec<&mut dyn Observer> = Vec::new();
    if format.is_some() {
        observers.push(&mut trace);
    }
    let before = ALLOCATIONS.with(|n| n.get());
    COUNTING.with(|c| c.set(true));
    let out = Runner::new(duration)
        .run(
            &mut stepper,
            &mut arm,
            &mut SimClock::new(1e-3),
            &mut [],
            &mut observers,
        )
        .unwrap();
    COUNTING.with(|c| c.set(false));
    assert_eq!(out.failures, 0);
    ALLOCATIONS.with(|n| n.get()) - before
}

/// The run loop allocates per run (its buffers, the outcome), never per tick: a run ten times
/// as long makes exactly as many allocations, with either trace format or none.
#[test]
fn the_run_loop_does_not_allocate_per_tick() {
    use tasl::runtime::trace::TraceFormat;
    for format in [None, Some(TraceFormat::Csv), Some(TraceFormat::Binary)] {
        let short = run_allocations(format, 0.05);
        let long = run_allocations(format, 0.5);
        assert_eq!(
            short, long,
            "{format:?}: {short} allocations in 51 ticks, {long} in 501"
        );
    }
}
