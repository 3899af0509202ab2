//! The runner's handling of a robot link failure: a typed stop with the link's code, the
//! robot told to hold, and the ticks before it counted (as opposed to other robot errors,
//! which end the run with an error).

use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{ExprGraph, VarInfo, VarKind};
use tasl::runtime::{Robot, RobotError, Runner, SimClock, Stepper, StepperSettings, StopReason};
use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};

/// One joint pulled towards 1; its link fails (or its driver errs) after `fail_after` ticks.
struct FailingArm {
    names: Vec<String>,
    q: f64,
    advances: u64,
    fail_after: u64,
    link: bool,
    commands: Vec<f64>,
}

impl Robot for FailingArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        q[0] = self.q;
        Ok(())
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.commands.push(qdot[0]);
        Ok(())
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.advances += 1;
        if self.advances > self.fail_after {
            return Err(if self.link {
                RobotError::Link {
                    code: "robot_timeout",
                    message: "no state from the robot for 50 ms (watchdog)".into(),
                }
            } else {
                RobotError::Driver("controller box unplugged".into())
            });
        }
        self.q += dt * self.commands.last().copied().unwrap_or(0.0);
        Ok(())
    }
}

fn stepper() -> Stepper {
    let mut g = ExprGraph::new();
    let (j, q) = g.add_variable(VarInfo::new("j", VarKind::Joint, 0.0));
    let one = g.constant(1.0);
    let e = g.sub(q, one);
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let c = Constraint::error("pull", e.into(), 2.0, Target::Zero, Priority::Soft, w).unwrap();
    task.add_constraint(c).unwrap();
    let ctrl = Controller::new(task, &ControllerSettings::default()).unwrap();
    Stepper::new(ctrl, vec![("j".into(), j)], StepperSettings::default()).unwrap()
}

fn arm(link: bool) -> FailingArm {
    FailingArm {
        names: vec!["j".into()],
        q: 0.0,
        advances: 0,
        fail_after: 5,
        link,
        commands: Vec::new(),
    }
}

#[test]
fn a_link_failure_is_a_robot_stop_with_its_code_and_a_hold() {
    let mut s = stepper();
    let mut robot = arm(true);
    let out = Runner::new(1.0)
        .run(
            &mut s,
            &mut robot,
            &mut SimClock::new(0.01),
            &mut [],
            &mut [],
        )
        .expect("a link failure is a stop, not an error");
    assert_eq!(
        out.stop,
        StopReason::Robot {
            code: "robot_timeout".into(),
            message: "no state from the robot for 50 ms (watchdog)".into(),
        }
    );
    assert_eq!(out.stop.to_string(), "robot:robot_timeout");
    assert!(!out.stop.is_normal());
    // Six ticks stepped (five advances succeeded, the sixth failed after its command).
    assert_eq!(out.ticks, 6);
    assert_eq!(robot.commands.len(), 7, "six commands, then the hold");
    assert!(
        robot.commands[..6].iter().all(|v| *v > 0.0),
        "{:?}",
        robot.commands
    );
    assert_eq!(
        *robot.commands.last().unwrap(),
        0.0,
        "the robot was told to hold"
    );
}

#[test]
fn any_other_robot_error_still_ends_the_run_with_an_error() {
    let mut s = stepper();
    let mut robot = arm(false);
    let err = Runner::new(1.0)
        .run(
            &mut s,
            &mut robot,
            &mut SimClock::new(0.01),
            &mut [],
            &mut [],
        )
        .unwrap_err();
    assert!(err.to_string().contains("unplugged"), "{err}");
}
