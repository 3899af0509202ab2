//! The kinematic simulated arm: joints integrate the commanded velocities (explicit Euler).

use crate::expr::VarId;
use crate::runtime::{Robot, RobotError};

/// A kinematic simulated arm: its joints follow the commanded velocities exactly.
///
/// It integrates `q += dt · q̇` and clamps nothing: keeping joints within their limits is the
/// controller's job, and the simulator must not hide a controller that fails at it.
#[derive(Debug, Clone)]
pub struct KinematicArm {
    names: Vec<String>,
    q: Vec<f64>,
    /// The command in force.
    qdot: Vec<f64>,
}

impl KinematicArm {
    /// A simulated arm with the given joints at the given initial positions.
    pub fn new(names: Vec<String>, q0: Vec<f64>) -> Result<KinematicArm, RobotError> {
        if names.len() != q0.len() {
            return Err(RobotError::WrongLength {
                expected: names.len(),
                got: q0.len(),
            });
        }
        let qdot = vec![0.0; q0.len()];
        Ok(KinematicArm { names, q: q0, qdot })
    }

    /// A simulated arm with `joints` (name and variable, in the robot's order,
    /// [`crate::lang::LoadedTask::joints`]) at positions `q` in that order: where the
    /// controller has them ([`crate::control::Controller::joint_positions`]), as `tasl run`
    /// starts its built-in arm.
    pub fn at(joints: &[(String, VarId)], q: Vec<f64>) -> Result<KinematicArm, RobotError> {
        KinematicArm::new(joints.iter().map(|(n, _)| n.clone()).collect(), q)
    }

    /// Current joint positions.
    pub fn positions(&self) -> &[f64] {
        &self.q
    }
}

impl Robot for KinematicArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }

    fn read_positions(&mut self, out: &mut [f64]) -> Result<(), RobotError> {
        if out.len() != self.q.len() {
            return Err(RobotError::WrongLength {
                expected: self.q.len(),
                got: out.len(),
            });
        }
        out.copy_from_slice(&self.q);
        Ok(())
    }

    fn read_velocities(&mut self, out: &mut [f64]) -> Result<bool, RobotError> {
        if out.len() != self.qdot.len() {
            return Err(RobotError::WrongLength {
                expected: self.qdot.len(),
                got: out.len(),
            });
        }
        out.copy_from_slice(&self.qdot);
        Ok(true)
    }

    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        if qdot.len() != self.q.len() {
            return Err(RobotError::WrongLength {
                expected: self.q.len(),
                got: qdot.len(),
            });
        }
        // Validate everything before taking the command so a bad one leaves it unchanged.
        if let Some((i, &v)) = qdot.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(RobotError::NonFiniteVelocity {
                joint: self.names[i].clone(),
                value: v,
            });
        }
        self.qdot.copy_from_slice(qdot);
        Ok(())
    }

    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RobotError::BadTimeStep(dt));
        }
        for (q, v) in self.q.iter_mut().zip(&self.qdot) {
            *q += dt * v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> KinematicArm {
        KinematicArm::new(vec!["a".into(), "b".into()], vec![0.5, -1.0]).unwrap()
    }

    #[test]
    fn integrates_commanded_velocity_exactly() {
        let mut a = arm();
        a.write_command(&[0.25, -2.0]).unwrap();
        // Constant velocity for 1000 steps of 1 ms: closed form q0 + t·v.
        for _ in 0..1000 {
            a.advance(0.001).unwrap();
        }
        let mut q = [0.0; 2];
        a.read_positions(&mut q).unwrap();
        assert!((q[0] - 0.75).abs() < 1e-12, "{}", q[0]);
        assert!((q[1] - -3.0).abs() < 1e-12, "{}", q[1]);
        let mut v = [0.0; 2];
        assert!(a.read_velocities(&mut v).unwrap());
        assert_eq!(v, [0.25, -2.0]);
    }

    #[test]
    fn commanding_does_not_move_until_time_passes() {
        let mut a = arm();
        a.write_command(&[1.0, 1.0]).unwrap();
        assert_eq!(a.positions(), &[0.5, -1.0]);
    }

    #[test]
    fn clamps_nothing() {
        // Far beyond any plausible joint limit: the simulator must follow anyway.
        let mut a = arm();
        a.write_command(&[1000.0, 0.0]).unwrap();
        a.advance(1.0).unwrap();
        assert_eq!(a.positions()[0], 1000.5);
    }

    #[test]
    fn rejects_bad_commands_without_changing_state() {
        let mut a = arm();
        a.write_command(&[0.5, 0.5]).unwrap();
        match a.write_command(&[1.0, f64::NAN]) {
            Err(RobotError::NonFiniteVelocity { joint, value }) => {
                assert_eq!(joint, "b");
                assert!(value.is_nan());
            }
            other => panic!("expected NonFiniteVelocity, got {other:?}"),
        }
        assert!(matches!(
            a.write_command(&[1.0]),
            Err(RobotError::WrongLength {
                expected: 2,
                got: 1
            })
        ));
        assert!(matches!(a.advance(0.0), Err(RobotError::BadTimeStep(_))));
        assert!(matches!(
            a.advance(f64::INFINITY),
            Err(RobotError::BadTimeStep(_))
        ));
        assert_eq!(a.positions(), &[0.5, -1.0]);
        // The refused commands left the previous one in force.
        a.advance(1.0).unwrap();
        assert_eq!(a.positions(), &[1.0, -0.5]);
        assert!(KinematicArm::new(vec!["a".into()], vec![]).is_err());
    }
}
