//! The built-in simulated arm and the run-time recording around it.
//!
//! * [`Arm`] is the small interface a control loop needs from an arm: read joint positions,
//!   command joint velocities for one period. [`SimArm`] implements it by integrating exactly
//!   the commanded velocities (explicit Euler); a real arm driver can implement the same trait.
//! * [`inputs`] replays recorded input channels (zero-order hold, dropouts, a staleness
//!   timeout); [`trace`] writes the per-tick CSV trace, [`stats`] computes tick-time statistics and
//!   [`summary`] is the `summary.json` record of a run.

pub mod inputs;
pub mod stats;
pub mod summary;
pub mod trace;

use thiserror::Error;

/// Errors an arm can report.
#[derive(Debug, Error, PartialEq)]
pub enum ArmError {
    /// The command or read buffer does not have one entry per joint.
    #[error("arm has {expected} joints but {got} values were given")]
    WrongLength {
        /// Number of joints of the arm.
        expected: usize,
        /// Number of values supplied.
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
}

/// What a control loop needs from an arm: positions in, velocities out.
///
/// Joint order is fixed by [`Arm::joint_names`]; every slice passed to or from the arm follows it.
pub trait Arm {
    /// Joint names, in the order used by every other method.
    fn joint_names(&self) -> &[String];
    /// Current joint positions (rad or m), written into `out`.
    fn read_positions(&mut self, out: &mut [f64]) -> Result<(), ArmError>;
    /// Apply joint velocities `qdot` for one period of `dt` seconds.
    ///
    /// A simulated arm advances its state; a real arm driver sends the command and waits
    /// for the next control period.
    fn command_velocities(&mut self, qdot: &[f64], dt: f64) -> Result<(), ArmError>;
}

/// A kinematic simulated arm: its joints follow the commanded velocities exactly.
///
/// It integrates `q += dt · q̇` and clamps nothing: keeping joints within their limits is the
/// controller's job, and the simulator must not hide a controller that fails at it.
#[derive(Debug, Clone)]
pub struct SimArm {
    names: Vec<String>,
    q: Vec<f64>,
}

impl SimArm {
    /// A simulated arm with the given joints at the given initial positions.
    pub fn new(names: Vec<String>, q0: Vec<f64>) -> Result<SimArm, ArmError> {
        if names.len() != q0.len() {
            return Err(ArmError::WrongLength {
                expected: names.len(),
                got: q0.len(),
            });
        }
        Ok(SimArm { names, q: q0 })
    }

    /// Current joint positions.
    pub fn positions(&self) -> &[f64] {
        &self.q
    }
}

impl Arm for SimArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }

    fn read_positions(&mut self, out: &mut [f64]) -> Result<(), ArmError> {
        if out.len() != self.q.len() {
            return Err(ArmError::WrongLength {
                expected: self.q.len(),
                got: out.len(),
            });
        }
        out.copy_from_slice(&self.q);
        Ok(())
    }

    fn command_velocities(&mut self, qdot: &[f64], dt: f64) -> Result<(), ArmError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ArmError::BadTimeStep(dt));
        }
        if qdot.len() != self.q.len() {
            return Err(ArmError::WrongLength {
                expected: self.q.len(),
                got: qdot.len(),
            });
        }
        // Validate everything before touching the state so a bad command leaves it unchanged.
        if let Some((i, &v)) = qdot.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ArmError::NonFiniteVelocity {
                joint: self.names[i].clone(),
                value: v,
            });
        }
        for (q, v) in self.q.iter_mut().zip(qdot) {
            *q += dt * v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> SimArm {
        SimArm::new(vec!["a".into(), "b".into()], vec![0.5, -1.0]).unwrap()
    }

    #[test]
    fn integrates_commanded_velocity_exactly() {
        let mut a = arm();
        // Constant velocity for 1000 steps of 1 ms: closed form q0 + t·v.
        for _ in 0..1000 {
            a.command_velocities(&[0.25, -2.0], 0.001).unwrap();
        }
        let mut q = [0.0; 2];
        a.read_positions(&mut q).unwrap();
        assert!((q[0] - 0.75).abs() < 1e-12, "{}", q[0]);
        assert!((q[1] - -3.0).abs() < 1e-12, "{}", q[1]);
    }

    #[test]
    fn clamps_nothing() {
        // Far beyond any plausible joint limit: the simulator must follow anyway.
        let mut a = arm();
        a.command_velocities(&[1000.0, 0.0], 1.0).unwrap();
        assert_eq!(a.positions()[0], 1000.5);
    }

    #[test]
    fn rejects_bad_commands_without_changing_state() {
        let mut a = arm();
        match a.command_velocities(&[1.0, f64::NAN], 0.001) {
            Err(ArmError::NonFiniteVelocity { joint, value }) => {
                assert_eq!(joint, "b");
                assert!(value.is_nan());
            }
            other => panic!("expected NonFiniteVelocity, got {other:?}"),
        }
        assert_eq!(a.positions(), &[0.5, -1.0]);
        assert!(matches!(
            a.command_velocities(&[1.0], 0.001),
            Err(ArmError::WrongLength {
                expected: 2,
                got: 1
            })
        ));
        assert!(matches!(
            a.command_velocities(&[1.0, 1.0], 0.0),
            Err(ArmError::BadTimeStep(_))
        ));
        assert!(matches!(
            a.command_velocities(&[1.0, 1.0], f64::INFINITY),
            Err(ArmError::BadTimeStep(_))
        ));
        assert_eq!(a.positions(), &[0.5, -1.0]);
        assert!(SimArm::new(vec!["a".into()], vec![]).is_err());
    }
}
