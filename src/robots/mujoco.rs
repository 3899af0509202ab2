//! [`MujocoRobot`]: a [`MujocoWorld`] as a [`Robot`] (cargo feature `mujoco`).
//!
//! The joints are the task's, in the task's order, mapped by name onto the world's joints; the
//! measured state is MuJoCo's; each F/T sensor of the world feeds the task's `wrench` input of
//! the same name, in the sensor's frame, with the sensor's sign convention (the wrench the
//! environment exerts on the tool), stamped with the tick's time.
use crate::expr::Value;
use crate::mujoco::{MujocoError, MujocoWorld};
use crate::runtime::Robot;
use crate::runtime::{RobotError, Stepper};
use nalgebra::DVector;

/// A MuJoCo world driven through the robot trait.
#[derive(Debug)]
pub struct MujocoRobot {
    world: MujocoWorld,
    names: Vec<String>,
    /// `world_index[k]`: the world's column of the task's joint `k`.
    world_index: Vec<usize>,
    sensors: Vec<String>,
    command: DVector<f64>,
}

fn driver(e: MujocoError) -> RobotError {
    RobotError::Driver(Box::new(e))
}

impl MujocoRobot {
    /// Drives `world` with the joints `task_joints` (every one must be a world joint, and every
    /// world joint a task joint); `sensors` are the world's F/T sensors that feed the task's
    /// `wrench` inputs of the same names.
    pub fn new(
        world: MujocoWorld,
        task_joints: Vec<String>,
        sensors: Vec<String>,
    ) -> Result<MujocoRobot, RobotError> {
        let mismatch = || RobotError::JointMismatch {
            robot: world.joint_names().join(", "),
            task: task_joints.join(", "),
        };
        if task_joints.len() != world.joint_names().len() {
            return Err(mismatch());
        }
        let mut world_index = Vec::with_capacity(task_joints.len());
        for name in &task_joints {
            match world.joint_names().iter().position(|n| n == name) {
                Some(i) => world_index.push(i),
                None => return Err(mismatch()),
            }
        }
        for s in &sensors {
            world.wrench_exact(s).map_err(driver)?;
        }
        let command = DVector::zeros(task_joints.len());
        Ok(MujocoRobot {
            world,
            names: task_joints,
            world_index,
            sensors,
            command,
        })
    }

    /// The simulated world.
    pub fn world(&self) -> &MujocoWorld {
        &self.world
    }

    /// Puts the robot at rest at `q` (task joint order).
    pub fn set_positions(&mut self, q: &[f64]) -> Result<(), RobotError> {
        self.check_length(q.len())?;
        let mut wq = DVector::zeros(q.len());
        for (k, &i) in self.world_index.iter().enumerate() {
            wq[i] = q[k];
        }
        self.world.set_joint_positions(&wq).map_err(driver)
    }

    fn check_length(&self, got: usize) -> Result<(), RobotError> {
        if got != self.names.len() {
            return Err(RobotError::WrongLength {
                expected: self.names.len(),
                got,
            });
        }
        Ok(())
    }

    fn gather(&self, v: &DVector<f64>, out: &mut [f64]) -> Result<(), RobotError> {
        self.check_length(out.len())?;
        for (k, &i) in self.world_index.iter().enumerate() {
            out[k] = v[i];
        }
        Ok(())
    }
}

impl Robot for MujocoRobot {
    fn joint_names(&self) -> &[String] {
        &self.names
    }

    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.gather(&self.world.joint_positions(), q)
    }

    fn read_velocities(&mut self, qdot: &mut [f64]) -> Result<bool, RobotError> {
        self.gather(&self.world.joint_velocities(), qdot)?;
        Ok(true)
    }

    fn read_sensors(&mut self, t: f64, inputs: &mut Stepper) -> Result<(), RobotError> {
        for name in &self.sensors {
            let id = inputs
                .input(name)
                .map_err(|e| RobotError::Driver(Box::new(e)))?;
            let w = self.world.wrench(name).map_err(driver)?;
            inputs.set_input(
                id,
                t,
                Value::Wrench {
                    force: w.force,
                    torque: w.torque,
                },
            );
        }
        Ok(())
    }

    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.check_length(qdot.len())?;
        for (k, &v) in qdot.iter().enumerate() {
            if !v.is_finite() {
                return Err(RobotError::NonFiniteVelocity {
                    joint: self.names[k].clone(),
                    value: v,
                });
            }
        }
        for (k, &i) in self.world_index.iter().enumerate() {
            self.command[i] = qdot[k];
        }
        self.world
            .set_joint_velocity_command(&self.command)
            .map_err(driver)
    }

    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RobotError::BadTimeStep(dt));
        }
        self.world.step(dt).map_err(driver)
    }
}
