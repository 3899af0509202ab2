//! What the runtime needs from a robot, a clock and an input source.

use crate::expr::{InputId, Value};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Errors a robot can report.
#[derive(Debug, Error)]
pub enum RobotError {
    /// A buffer does not have one entry per joint.
    #[error("robot has {expected} joints but {got} values were given")]
    WrongLength {
        /// Joints of the robot.
        expected: usize,
        /// Values supplied.
        got: usize,
    },
    /// A commanded velocity is NaN or infinite.
    #[error("commanded velocity for joint `{joint}` is not finite ({value})")]
    NonFiniteVelocity {
        /// Joint name.
        joint: String,
        /// The offending value.
        value: f64,
    },
    /// The period is not a positive finite number.
    #[error("time step must be positive and finite, got {0}")]
    BadTimeStep(f64),
    /// The robot's joints are not the stepper's.
    #[error("robot joints [{robot}] do not match the task's joints [{task}]")]
    JointMismatch {
        /// The robot's joint names.
        robot: String,
        /// The stepper's joint names.
        task: String,
    },
    /// A sensor feeds an input channel the task does not have.
    #[error("the task has no input `{0}` for the robot's sensor")]
    UnknownInput(String),
    /// A driver-specific failure (connection lost, controller fault).
    #[error("robot driver: {0}")]
    Driver(Box<dyn std::error::Error + Send + Sync>),
    /// The link to the robot failed (no state in time, a NaN or out-of-limits state, a
    /// sequence reset, a fault, the robot ended the session). The [`super::Runner`] ends the
    /// run with [`super::StopReason::Robot`] instead of an error, so the trace and summary are
    /// written as usual.
    #[error("{message}")]
    Link {
        /// A stable snake_case code (e.g. `robot_timeout`).
        code: &'static str,
        /// What happened, in words.
        message: String,
    },
}

/// A robot: measured joint state and sensors in, joint velocity commands out.
///
/// Reading and commanding never wait: pacing is the [`Clock`]'s job, so the same robot serves a
/// simulated run, a real-time run, and a driver whose own cycle calls the [`Stepper`].
/// Every slice follows the order of [`Robot::joint_names`].
pub trait Robot {
    /// Joint names, in the order used by every other method.
    fn joint_names(&self) -> &[String];
    /// Current joint positions (rad or m), written into `q`.
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError>;
    /// Current joint velocities into `qdot`, if the robot measures them (returns whether it
    /// did). The default measures none.
    fn read_velocities(&mut self, _qdot: &mut [f64]) -> Result<bool, RobotError> {
        Ok(false)
    }
    /// Measured joint torques (N·m, or N for prismatic joints) into `tau`, if the robot
    /// measures them (returns whether it did): the torque each joint transmits, motor side, as
    /// joint torque sensors report it. The default measures none.
    fn read_torques(&mut self, _tau: &mut [f64]) -> Result<bool, RobotError> {
        Ok(false)
    }
    /// Gives the task's input channels the sensor samples taken since the last call (see
    /// [`InputSink::set_input`]). The default has no sensors.
    fn read_sensors(&mut self, _t: f64, _inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        Ok(())
    }
    /// Sends a joint velocity command; it holds until the next command.
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError>;
    /// Lets `dt` seconds of simulated time pass under the last command. A real robot moves by
    /// itself, so the default does nothing.
    fn advance(&mut self, _dt: f64) -> Result<(), RobotError> {
        Ok(())
    }
}

/// Where robots and input sources deliver samples: the task's input channels, as the
/// [`super::Stepper`] keeps them (with their watchdogs). A source gets this, not the stepper:
/// it can give samples and read what the task saw, nothing else.
pub trait InputSink {
    /// A sample of channel `input` taken at `sample_time`, applied at the next step. A
    /// non-finite value is a dropout: the steps fail until a finite sample arrives.
    fn set_input(&mut self, input: InputId, sample_time: f64, value: Value);
    /// Says where the sample just given for `input` came from when it is not finite (e.g.
    /// "column `goal.y` is empty at recording time 0.01 s"): a dropout's failure names it.
    fn note_input(&mut self, input: InputId, note: String);
    /// The value of channel `input` as the task saw it at the last step, or `None` when the
    /// last step did not evaluate the task (before the first step, or after a failure that
    /// stopped before the evaluation).
    fn seen(&self, input: InputId) -> Option<Value>;
    /// The channel called `name`, if the task has one.
    fn input_id(&self, name: &str) -> Option<InputId>;
}

/// Where the time of a tick comes from, and how the loop waits for the next one.
pub trait Clock {
    /// The control period (s).
    fn period(&self) -> f64;
    /// Time of the current tick (s).
    fn now(&mut self) -> f64;
    /// Waits until the next tick (a simulated clock only counts it).
    fn wait_next(&mut self);
    /// How long the robot moved under the last command, from the tick at time `since` to the
    /// one [`Clock::wait_next`] just reached: the period for a simulated clock (the default);
    /// the time that really passed for a wall clock, so that a simulated robot paced in real
    /// time does not fall behind when a tick is late.
    fn elapsed(&mut self, _since: f64) -> f64 {
        self.period()
    }
}

/// The time of tick `k` with period `dt`: `k·dt`, without its rounding noise.
///
/// `1001 × 0.001` is `1.0010000000000001` in floating point. When `dt` is a whole number of
/// nanoseconds, so is every tick time, and rounding to the nanosecond gives `1.001`.
pub fn tick_time(k: u64, dt: f64) -> f64 {
    let t = k as f64 * dt;
    let ns = dt * 1e9;
    if (ns - ns.round()).abs() < 1e-6 && t < 1e6 {
        (t * 1e9).round() / 1e9
    } else {
        t
    }
}

/// Simulated time: tick k is at `k·dt` ([`tick_time`]), and waiting takes no time.
#[derive(Debug, Clone)]
pub struct SimClock {
    dt: f64,
    k: u64,
}

impl SimClock {
    /// A clock at t = 0 with period `dt`.
    pub fn new(dt: f64) -> SimClock {
        SimClock { dt, k: 0 }
    }
}

impl Clock for SimClock {
    fn period(&self) -> f64 {
        self.dt
    }
    fn now(&mut self) -> f64 {
        tick_time(self.k, self.dt)
    }
    fn wait_next(&mut self) {
        self.k += 1;
    }
}

/// Monotonic wall-clock time since the clock was made; waiting sleeps until the next period
/// boundary (late ticks are not made up for, the next boundary after now is used).
#[derive(Debug, Clone)]
pub struct WallClock {
    start: Instant,
    dt: f64,
    k: u64,
}

impl WallClock {
    /// A clock starting now with period `dt` (s).
    pub fn new(dt: f64) -> WallClock {
        WallClock {
            start: Instant::now(),
            dt,
            k: 0,
        }
    }
}

impl Clock for WallClock {
    fn period(&self) -> f64 {
        self.dt
    }
    fn now(&mut self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
    fn wait_next(&mut self) {
        let now = self.start.elapsed().as_secs_f64();
        self.k = (self.k + 1).max((now / self.dt).floor() as u64 + 1);
        let due = Duration::from_secs_f64(self.k as f64 * self.dt);
        if let Some(rest) = due.checked_sub(self.start.elapsed()) {
            std::thread::sleep(rest);
        }
    }
    fn elapsed(&mut self, since: f64) -> f64 {
        (self.now() - since).max(0.0)
    }
}

/// A source of input-channel samples polled before every step (a replayed file, a network
/// stream). It cannot fail: a source that has nothing fresh gives nothing, and the stepper's
/// watchdog turns that into a stale channel.
pub trait InputSource {
    /// Gives `inputs` the samples available at time `t` (see [`InputSink::set_input`]).
    fn poll(&mut self, t: f64, inputs: &mut dyn InputSink);
    /// Asks the run to stop after the last poll (a source's own watchdog, or the end of a
    /// stream). The default never does.
    fn stop(&self) -> Option<super::StopReason> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_ticks_at_exact_multiples() {
        // dt a whole number of nanoseconds: tick k is the double nearest to k·dt written in
        // decimal (0.3, where 3 × 0.1 = 0.30000000000000004).
        let mut c = SimClock::new(0.1);
        for k in 0..5 {
            assert_eq!(c.now(), format!("0.{k}").parse::<f64>().unwrap());
            c.wait_next();
        }
        assert_eq!(tick_time(1001, 0.001), 1.001);
        // Otherwise k·dt as computed.
        let dt = 1.0 / 3000.0;
        assert_eq!(tick_time(7, dt), 7.0 * dt);
    }

    #[test]
    fn wall_clock_waits_for_each_period() {
        let dt = 0.002;
        let mut c = WallClock::new(dt);
        let mut last = c.now();
        for k in 1..=5 {
            c.wait_next();
            let t = c.now();
            assert!(t >= k as f64 * dt, "tick {k} at {t}");
            assert!(t > last);
            last = t;
        }
    }
}
