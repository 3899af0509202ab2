//! [`MujocoRobot`]: a [`MujocoWorld`] as a [`Robot`] (cargo feature `mujoco`).
//!
//! The joints are the task's, in the task's order, mapped by name onto the world's joints; the
//! measured state is MuJoCo's; each F/T sensor of the world feeds the task's `wrench` input of
//! the same name, in the sensor's frame, with the sensor's sign convention (the wrench the
//! environment exerts on the tool), stamped with the tick's time.
use crate::backends::mujoco::{MujocoError, MujocoWorld};
use crate::expr::Value;
use crate::runtime::summary::SeriesStats;
use crate::runtime::Robot;
use crate::runtime::{InputSink, RobotError};
use nalgebra::{DVector, Isometry3, Vector3};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// A quantity of the scene [`MujocoRobot::record`] records after every step: how the world
/// responded, measured from the simulation and not from the task.
#[derive(Clone, Debug, PartialEq)]
pub enum Recorded {
    /// A body: its world position `x`, `y`, `z` (m), its `displacement` from where it started
    /// (m) and its `rotation` from how it started (rad, the angle of R₀ᵀR).
    Body(String),
    /// A hinge or slide joint: its `position` (rad or m).
    Joint(String),
    /// An MJCF `<sensor>` of the scene (touch, jointpos, framepos, …): its values, quantities
    /// `0`, `1`, … (one per dimension).
    Sensor(String),
    /// The robot's joints: objects `q`, `qd` and `tau` (the servo's torque), quantity the
    /// joint name, so scene.csv has `q.J`, `qd.J`, `tau.J` columns (`tasl identify` reads them).
    Torques,
}

impl Recorded {
    /// `body:NAME`, `joint:NAME`, `sensor:NAME`, `torques`, or a bare `NAME` (a body).
    pub fn parse(s: &str) -> Result<Recorded, String> {
        if s.trim() == "torques" {
            return Ok(Recorded::Torques);
        }
        let (kind, name) = s.split_once(':').unwrap_or(("body", s));
        let name = name.trim();
        if name.is_empty() {
            return Err(format!(
                "expected body:NAME, joint:NAME or sensor:NAME, got `{s}`"
            ));
        }
        match kind.trim() {
            "body" => Ok(Recorded::Body(name.to_string())),
            "joint" => Ok(Recorded::Joint(name.to_string())),
            "sensor" => Ok(Recorded::Sensor(name.to_string())),
            other => Err(format!(
                "`{other}:` is not something to record: use body:NAME, joint:NAME or sensor:NAME"
            )),
        }
    }
}

#[derive(Debug)]
enum Resolved {
    Body { id: usize, start: Isometry3<f64> },
    Joint { address: usize },
    Sensor { address: (usize, usize) },
    Torques,
}

/// The series recorded by [`MujocoRobot::record`], one row per step (and one at the start).
#[derive(Debug, Default, Clone)]
pub struct SceneRecord {
    /// (object, quantity) of each column, e.g. (`workpiece`, `displacement`).
    pub columns: Vec<(String, String)>,
    /// MuJoCo's time of each row, s.
    pub time: Vec<f64>,
    /// The values, row after row.
    pub values: Vec<f64>,
}

impl SceneRecord {
    /// First, last, smallest and largest value of every column, by object and quantity.
    pub fn stats(&self) -> BTreeMap<String, BTreeMap<String, SeriesStats>> {
        let n = self.columns.len();
        let mut out: BTreeMap<String, BTreeMap<String, SeriesStats>> = BTreeMap::new();
        for (c, (object, quantity)) in self.columns.iter().enumerate() {
            let column = self.values.iter().skip(c).step_by(n.max(1)).copied();
            if let Some(s) = SeriesStats::of(column) {
                out.entry(object.clone())
                    .or_default()
                    .insert(quantity.clone(), s);
            }
        }
        out
    }

    /// The record as CSV: `time`, then `OBJECT.QUANTITY` columns.
    pub(crate) fn write_csv(&self, w: &mut impl std::io::Write) -> std::io::Result<()> {
        write!(w, "time")?;
        for (o, q) in &self.columns {
            write!(w, ",{o}.{q}")?;
        }
        writeln!(w)?;
        let n = self.columns.len();
        for (r, t) in self.time.iter().enumerate() {
            write!(w, "{t}")?;
            for v in &self.values[r * n..(r + 1) * n] {
                write!(w, ",{v}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    }
}

/// A MuJoCo world driven through the robot trait.
#[derive(Debug)]
pub struct MujocoRobot {
    world: MujocoWorld,
    names: Vec<String>,
    /// `world_index[k]`: the world's column of the task's joint `k`.
    world_index: Vec<usize>,
    sensors: Vec<String>,
    command: DVector<f64>,
    recorded: Vec<Resolved>,
    record: Option<Arc<Mutex<SceneRecord>>>,
    vision: Vec<(String, Vector3<f64>)>,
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
            recorded: Vec::new(),
            record: None,
            vision: Vec::new(),
        })
    }

    /// Records `what` after every step from now on (and once now, as the start); the record
    /// is shared with the caller, who reads it after the run.
    pub fn record(&mut self, what: &[Recorded]) -> Result<Arc<Mutex<SceneRecord>>, RobotError> {
        let mut columns = Vec::new();
        let mut resolved = Vec::new();
        for r in what {
            match r {
                Recorded::Body(name) => {
                    let id = self.world.body_id(name).map_err(driver)?;
                    let start = self.world.body_pose_at(id);
                    for q in ["x", "y", "z", "displacement", "rotation"] {
                        columns.push((name.clone(), q.to_string()));
                    }
                    resolved.push(Resolved::Body { id, start });
                }
                Recorded::Joint(name) => {
                    let address = self.world.scene_joint_address(name).map_err(driver)?;
                    columns.push((name.clone(), "position".to_string()));
                    resolved.push(Resolved::Joint { address });
                }
                Recorded::Sensor(name) => {
                    let address = self.world.sensor_address(name).map_err(driver)?;
                    for k in 0..address.1 {
                        columns.push((name.clone(), k.to_string()));
                    }
                    resolved.push(Resolved::Sensor { address });
                }
                Recorded::Torques => {
                    for object in ["q", "qd", "tau"] {
                        for j in self.world.joint_names() {
                            columns.push((object.to_string(), j.clone()));
                        }
                    }
                    resolved.push(Resolved::Torques);
                }
            }
        }
        let record = Arc::new(Mutex::new(SceneRecord {
            columns,
            ..SceneRecord::default()
        }));
        self.recorded = resolved;
        self.record = Some(record.clone());
        self.push_record();
        Ok(record)
    }

    fn push_record(&mut self) {
        let Some(Ok(mut record)) = self.record.as_ref().map(|r| r.lock()) else {
            return;
        };
        record.time.push(self.world.time());
        for r in &self.recorded {
            match r {
                Resolved::Body { id, start } => {
                    let pose = self.world.body_pose_at(*id);
                    let p = pose.translation.vector;
                    record.values.extend([
                        p.x,
                        p.y,
                        p.z,
                        (p - start.translation.vector).norm(),
                        start.rotation.angle_to(&pose.rotation),
                    ]);
                }
                Resolved::Joint { address } => record.values.push(self.world.qpos_at(*address)),
                Resolved::Sensor { address } => record
                    .values
                    .extend_from_slice(self.world.sensor_values(*address)),
                Resolved::Torques => {
                    record.values.extend(self.world.joint_positions().iter());
                    record.values.extend(self.world.joint_velocities().iter());
                    record.values.extend(self.world.joint_torques().iter());
                }
            }
        }
    }

    /// A simulated vision system: the task's `vector` input `channel` reads the world position
    /// of the scene site `site` as it is now, plus `error` (seed 002's p* from a 3D camera,
    /// "± 5 mm"), every tick from now on.
    pub(crate) fn add_vision(
        &mut self,
        channel: &str,
        site: &str,
        error: Vector3<f64>,
    ) -> Result<Vector3<f64>, RobotError> {
        let seen = self
            .world
            .site_pose(site)
            .map_err(driver)?
            .translation
            .vector
            + error;
        self.vision.push((channel.to_string(), seen));
        Ok(seen)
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

    fn read_torques(&mut self, tau: &mut [f64]) -> Result<bool, RobotError> {
        self.gather(&self.world.joint_torques(), tau)?;
        Ok(true)
    }

    fn read_sensors(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        for name in &self.sensors {
            let id = inputs
                .input_id(name)
                .ok_or_else(|| RobotError::UnknownInput(name.clone()))?;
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
        for (name, seen) in &self.vision {
            let id = inputs
                .input_id(name)
                .ok_or_else(|| RobotError::UnknownInput(name.clone()))?;
            inputs.set_input(id, t, Value::Vector(*seen));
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
        self.world.step(dt).map_err(driver)?;
        self.push_record();
        Ok(())
    }
}
