//! The dual-mode gripper controller of seed 001, section 4.4: position control of the grip
//! width before contact, PID control of the grip force once contact is established.
//!
//! Forces follow the seed's sign: a grip (squeezing) force is negative. Contact is assumed
//! when both the target force f_d and the measured force f̂ are below the threshold (−0.5 N
//! in the seed, set by the tactile force estimate's noise); then the width command moves by
//! Δg = K_P e + K_I ∫e dt + K_D ė per update. The seed writes e = f̂ − f_d and adds Δg to the
//! width, which with negative grip forces closes the gripper only for negative gains; here
//! e = f_d − f̂, so positive gains close it when the grip is weaker than wanted (the same law).
//! Otherwise the command is the target width g_d.
//!
//! - **Output limits**: the width command stays within the gripper's range, and moves by at
//!   most `max_speed · dt` per update, in both modes: the command never jumps, including when
//!   the mode switches either way (on leaving force control it slews from where it is to g_d).
//! - **Anti-windup**: the integral only accumulates while the PID output is not limited (or
//!   when the error drives it back inside), and K_I ∫e is clamped to the output limit, so a
//!   saturated loop cannot wind up.
//! - **Bumpless entry**: force control starts from the current width command with a zero
//!   integral and the derivative primed with the current error, so the first step has no kick.
//!
//! It runs at its own period (the seed: 25 Hz, the GelSight Mini's rate) and is stepped with
//! [`DualModeGripper::update`] at that period.
//!
//! **Performance of the defaults** (tests/suite/contact/gripper.rs: a spring object, a motor
//! with a 20 ms lag, ±0.05 N of estimate noise, −5 N asked): within 0.5 s of the switch to
//! force control the force is within 5 % of its target and stays there, for grip stiffnesses
//! k from 1000 to 4000 N/m (K_P·k from 0.2 to 0.8 per update: below 1 the loop approaches
//! without ringing, at 2 it is unstable, so much stiffer objects need a smaller K_P). The
//! overshoot is at most 5 % up to 2000 N/m; beyond, the closing motion before the switch
//! dominates it, bounded by k·v·(T + τ) for the closing speed v (at most `max_speed`), the
//! period T and the motor lag τ.
use thiserror::Error;

/// Settings of the dual-mode controller.
#[derive(Clone, Debug, PartialEq)]
pub struct GripperSettings {
    /// Contact threshold, N (seed 001: −0.5 N): force control when both f_d and f̂ are below.
    pub threshold: f64,
    /// Proportional gain, m/N.
    pub kp: f64,
    /// Integral gain, m/(N·s).
    pub ki: f64,
    /// Derivative gain, m·s/N.
    pub kd: f64,
    /// Update period, s (seed 001: 0.04 s, 25 Hz).
    pub period: f64,
    /// The width command's range, m.
    pub width_range: (f64, f64),
    /// Largest rate of change of the width command, m/s (the output limit).
    pub max_speed: f64,
}

impl Default for GripperSettings {
    /// The seed's threshold and rate; gains for grip stiffnesses of 1000 to 4000 N/m.
    fn default() -> Self {
        GripperSettings {
            threshold: -0.5,
            kp: 2.0e-4,
            ki: 1.0e-4,
            kd: 0.0,
            period: 0.04,
            width_range: (0.0, 0.1),
            max_speed: 0.05,
        }
    }
}

/// Settings that cannot work.
#[derive(Debug, Error, PartialEq)]
pub enum GripperError {
    /// A setting is out of range.
    #[error("gripper setting `{what}` is {value}: {why}")]
    Setting {
        /// Which.
        what: &'static str,
        /// Its value.
        value: f64,
        /// Why it cannot be used.
        why: &'static str,
    },
    /// A target or measurement is not finite.
    #[error("gripper {what} is {value}, not a finite number; the width command is held")]
    NonFinite {
        /// Which.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Which loop drives the width.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GripMode {
    /// The width follows the target width.
    Position,
    /// The width is adjusted by the force PID.
    Force,
}

/// The controller's state.
#[derive(Clone, Debug)]
pub struct DualModeGripper {
    settings: GripperSettings,
    mode: GripMode,
    command: f64,
    integral: f64,
    last_error: f64,
}

impl DualModeGripper {
    /// A controller whose width command starts at `width` (the gripper's current width).
    pub fn new(settings: GripperSettings, width: f64) -> Result<DualModeGripper, GripperError> {
        let check = |what, value: f64, ok: bool, why| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(GripperError::Setting { what, value, why })
            }
        };
        let s = &settings;
        check("period", s.period, s.period > 0.0, "must be positive")?;
        check(
            "max_speed",
            s.max_speed,
            s.max_speed > 0.0,
            "must be positive",
        )?;
        for (what, v) in [("kp", s.kp), ("ki", s.ki), ("kd", s.kd)] {
            check(what, v, v >= 0.0, "must be >= 0")?;
        }
        check("threshold", s.threshold, true, "must be finite")?;
        let (lo, hi) = s.width_range;
        check("width_range", hi - lo, hi > lo, "needs min < max")?;
        check("width", width, true, "must be finite")?;
        Ok(DualModeGripper {
            command: width.clamp(lo, hi),
            settings,
            mode: GripMode::Position,
            integral: 0.0,
            last_error: 0.0,
        })
    }

    /// The current mode.
    pub fn mode(&self) -> GripMode {
        self.mode
    }

    /// The current width command, m.
    pub fn command(&self) -> f64 {
        self.command
    }

    /// The integral of the force error, N·s.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// One update: the new width command from the targets (g_d, f_d) and the measured force
    /// f̂. A non-finite value holds the last command and is an error.
    pub fn update(
        &mut self,
        target_width: f64,
        target_force: f64,
        measured_force: f64,
    ) -> Result<f64, GripperError> {
        for (what, value) in [
            ("target width", target_width),
            ("target force", target_force),
            ("measured force", measured_force),
        ] {
            if !value.is_finite() {
                return Err(GripperError::NonFinite { what, value });
            }
        }
        let s = &self.settings;
        let step_limit = s.max_speed * s.period;
        let (lo, hi) = s.width_range;
        let contact = target_force < s.threshold && measured_force < s.threshold;
        let error = target_force - measured_force;
        let desired = if contact {
            if self.mode != GripMode::Force {
                // Bumpless entry: no integral yet, no derivative kick.
                self.mode = GripMode::Force;
                self.integral = 0.0;
                self.last_error = error;
            }
            // e = f_d − f̂ < 0 when the grip is weaker than wanted (forces negative), and
            // Δg = K_P e + K_I ∫e + K_D ė < 0 closes the gripper.
            let derivative = (error - self.last_error) / s.period;
            let candidate = self.integral + error * s.period;
            let pid = |integral: f64| s.kp * error + s.ki * integral + s.kd * derivative;
            let unclamped = pid(candidate);
            // Integrate only while the output is not limited, or when the error drives it
            // back inside (conditional integration).
            let saturated = unclamped.abs() > step_limit;
            if !saturated || unclamped.signum() != pid(self.integral).signum() {
                self.integral = candidate;
            }
            if s.ki > 0.0 {
                let bound = step_limit / s.ki;
                self.integral = self.integral.clamp(-bound, bound);
            }
            self.last_error = error;
            self.command + pid(self.integral)
        } else {
            self.mode = GripMode::Position;
            target_width
        };
        let next = desired
            .clamp(self.command - step_limit, self.command + step_limit)
            .clamp(lo, hi);
        self.command = next;
        Ok(next)
    }
}
