//! tasl: constraint-based task specification for robots, in the eTaSL tradition.
//!
//! A task is written in a small language (`.task` files): robot frames, feature variables,
//! input channels, and constraints on expressions of them, each hard or soft with a gain and a
//! weight. tasl checks the task, compiles it to an expression graph with forward-mode automatic
//! differentiation, and at every control tick solves one weighted quadratic program for the
//! joint (and feature) velocities that best satisfy the constraints.
//!
//! Data flows one way: text → syntax tree → checked [`Task`] → compiled [`Controller`] →
//! one [`Stepper::step`] per tick → joint velocity command.
//!
//! # The API
//!
//! * [`load_task`] / [`load_source`] give a [`LoadedTask`]: the task and the names of its
//!   joints, features and inputs.
//! * [`Controller::new`] compiles it; a [`Stepper`] wraps the controller with the safety policy
//!   (zero command on any failure, input watchdogs, failure stop, monitors).
//! * Drive the stepper from your own loop or robot callback, or let a [`Runner`] drive it with
//!   a [`Robot`], a [`Clock`], [`InputSource`]s and [`Observer`]s (recorders). The built-in
//!   simulated robot is [`KinematicArm`].
//!
//! # Embedding tasl in your own control loop
//!
//! ```
//! use std::path::Path;
//! use tasl::{Controller, ControllerSettings, JointState, Stepper, StepperSettings};
//!
//! let source = r#"
//!     robot arm = urdf("urdf/ur5e.urdf") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
//!     let tcp = arm.frame("tool0")
//!     let goal = tcp.origin + vector(0.05, 0, 0)
//!     let goal_fixed = initial_value(goal)
//!     constraint reach: error tcp.origin - goal_fixed gain 4
//!     output distance = norm(tcp.origin - goal_fixed)
//! "#;
//! let base = Path::new(env!("CARGO_MANIFEST_DIR"));
//! let loaded = tasl::load_source(Path::new("reach.task"), source, base, &[])
//!     .map_err(|d| d.to_string())?;
//! let distance = loaded.task.outputs()[0].expr;
//! let joints = loaded.joints.clone();
//! let ctrl = Controller::new(loaded.task, &ControllerSettings::default())?;
//! // The robot's state, as your driver would measure it.
//! let mut q = ctrl.joint_positions(&joints);
//! let mut stepper = Stepper::new(ctrl, joints, StepperSettings::default())?;
//!
//! let dt = 0.002;
//! let mut first = None;
//! for k in 0..500 {
//!     let step = stepper.step(k as f64 * dt, JointState::positions(&q))?;
//!     assert!(step.failure.is_none());
//!     let d = stepper.value(distance).as_scalar().unwrap();
//!     first.get_or_insert(d);
//!     // Apply the command: here a perfect velocity-controlled arm.
//!     for (qi, v) in q.iter_mut().zip(stepper.command()) {
//!         *qi += dt * v;
//!     }
//!     stepper.advance(dt);
//! }
//! let last = stepper.value(distance).as_scalar().unwrap();
//! // A first-order decay at gain 4 for 1 s: e^-4 ≈ 0.018 of the initial 5 cm.
//! assert!((first.unwrap() - 0.05).abs() < 1e-9);
//! assert!(last < 0.05 * 0.03, "{last}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod backends;
pub mod control;
pub mod dynamics;
pub mod expr;
pub mod geometry;
pub mod lang;
pub mod lfd;
pub mod metrics;
pub mod robot;
pub mod runtime;
pub mod session;
pub mod solver;
pub mod stream;
pub mod support;
pub mod task;

pub use backends::KinematicArm;
pub use control::{CompileError, Controller, ControllerSettings, TickError};
pub use lang::{load_source, load_task, LoadedTask};
pub use runtime::{
    Clock, FailureReason, InputSource, JointState, Observer, Outcome, Robot, Runner, SimClock,
    Step, Stepper, StepperSettings, StopReason, WallClock,
};
pub use task::Task;
