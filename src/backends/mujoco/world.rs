//! A MuJoCo scene with the task's robot in it, driven like a velocity-resolved industrial arm.
use super::error::MujocoError;
use super::mjcf;
use super::noise::FtNoise;
use crate::robot::{Geometry, RobotModel};
use crate::support::random::Gaussian;
use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use nalgebra::{DVector, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

/// The task's robot, placed in the scene.
#[derive(Clone, Debug)]
pub struct RobotPlacement {
    /// The robot (the task's own URDF model: the MuJoCo bodies and joints get its names).
    pub model: RobotModel,
    /// Pose of the URDF root link in the MuJoCo world.
    pub base: Isometry3<f64>,
    /// Folders searched for collision meshes: `package://NAME/rest` is looked up as
    /// `DIR/NAME/rest` and `DIR/rest`; relative paths beside the URDF first.
    pub mesh_search_path: Vec<PathBuf>,
}

/// A rigid tool welded to a link: a body of its own with one geom, so that a sensor site on it
/// measures everything the tool carries and touches.
#[derive(Clone, Debug)]
pub struct ToolSpec {
    /// Name of the tool body (and `NAME_geom` for its geom).
    pub name: String,
    /// The link (or any body of the scene) it is welded to.
    pub link: String,
    /// Pose of the tool body frame in the link frame.
    pub origin: Isometry3<f64>,
    /// Shape of the tool's geom.
    pub geometry: Geometry,
    /// Pose of the geom in the tool body frame.
    pub geometry_origin: Isometry3<f64>,
    /// Mass of the tool, kg.
    pub mass: f64,
    /// Centre of mass in the tool body frame, m. `None`: the geom's centre, with the inertia of
    /// the shape at uniform density. `Some`: the mass sits there, with the inertia of a solid
    /// sphere of [`TOOL_INERTIA_RADIUS`] (a tool whose mass is not where it touches, such as a
    /// bearing on a heavy holder).
    pub com: Option<Vector3<f64>>,
    /// Further massless collision shapes of the tool (a hook, a bearing holder), each with its
    /// pose in the tool body frame: the collision geometry of the URDF links rigidly attached
    /// beyond the sensor link (see [`contact_tool`](super::contact_tool)).
    pub extra_geoms: Vec<(Geometry, Isometry3<f64>)>,
    /// URDF links whose collision geometry the tool carries instead of them: the robot export
    /// leaves those links without geoms, so nothing the tool touches escapes its sensor.
    pub absorbed_links: Vec<String>,
}

/// Radius (m) of the solid sphere whose inertia a tool with an explicit centre of mass gets.
pub const TOOL_INERTIA_RADIUS: f64 = 0.03;

/// A named frame (MJCF site) on a link, tool or scene body.
#[derive(Clone, Debug)]
pub struct SiteSpec {
    /// Site name.
    pub name: String,
    /// Link, tool or scene body that carries it.
    pub body: String,
    /// Pose of the site in that body's frame.
    pub origin: Isometry3<f64>,
}

/// A six-axis force/torque sensor at a site.
#[derive(Clone, Debug)]
pub struct FtSensorSpec {
    /// Channel name used with [`MujocoWorld::wrench`].
    pub name: String,
    /// The site (in the scene or added through [`WorldOptions::sites`]); the sensor measures
    /// between the site's body and that body's parent.
    pub site: String,
    /// Noise and drift added to the exact reading.
    pub noise: FtNoise,
}

/// The joint servo that follows the commanded velocity.
///
/// Each MuJoCo substep applies the computed-torque law
/// τ = M(q)·(ω_n²·(q_ref − q) + 2ζω_n·(q̇_cmd − q̇)) + c(q, q̇),
/// with q_ref integrated from the command (q_ref += q̇_cmd·h) and c MuJoCo's bias force
/// (gravity, Coriolis). The joint error then obeys ë + 2ζω_n ė + ω_n² e = 0 independently of the
/// arm's inertia: q̇ settles on q̇_cmd within ~5/ω_n. This is how a velocity-resolved industrial
/// arm behaves: a stiff position loop around an integrated reference with velocity
/// feed-forward. Defaults: ω_n = 2π·20 Hz, ζ = 1 (critical damping: no overshoot), a
/// position-loop bandwidth typical of such arms; the joint stiffness M·ω_n² is what a contact
/// pushes against.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoGains {
    /// Natural frequency ω_n of the joint error dynamics, Hz.
    pub natural_frequency_hz: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
    /// Clamp each joint torque to the URDF effort limit (when it has one).
    pub limit_effort: bool,
}

impl Default for ServoGains {
    fn default() -> Self {
        ServoGains {
            natural_frequency_hz: 20.0,
            damping_ratio: 1.0,
            limit_effort: false,
        }
    }
}

/// What to put into the scene besides its own contents.
#[derive(Clone, Debug, Default)]
pub struct WorldOptions {
    /// The robot; `None` for a scene without a robot.
    pub robot: Option<RobotPlacement>,
    /// Tools welded to links.
    pub tools: Vec<ToolSpec>,
    /// Extra sites.
    pub sites: Vec<SiteSpec>,
    /// Force/torque sensors.
    pub ft_sensors: Vec<FtSensorSpec>,
    /// Joint servo gains.
    pub servo: ServoGains,
    /// MuJoCo timestep, s; `None` keeps the scene's `<option timestep>` (MuJoCo's default 2 ms).
    pub timestep: Option<f64>,
}

/// A wrench: force and torque, about a point, in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N·m.
    pub torque: Vector3<f64>,
}

struct FtChannel {
    spec: FtSensorSpec,
    site: usize,
    force_adr: usize,
    torque_adr: usize,
    rng: Gaussian,
    force_noise: Vector3<f64>,
    torque_noise: Vector3<f64>,
}

/// A MuJoCo simulation of a scene with the task's robot, stepped on the caller's tick.
pub struct MujocoWorld {
    data: MjData<Box<MjModel>>,
    scene_file: String,
    mjcf: String,
    joint_names: Vec<String>,
    qpos_adr: Vec<usize>,
    dof_adr: Vec<usize>,
    effort: Vec<Option<f64>>,
    q_ref: DVector<f64>,
    qdot_cmd: DVector<f64>,
    servo: ServoGains,
    sensors: Vec<FtChannel>,
    tick_time: f64,
    mass_matrix: Vec<f64>,
}

impl std::fmt::Debug for MujocoWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoWorld")
            .field("scene_file", &self.scene_file)
            .field("joint_names", &self.joint_names)
            .field("time", &self.time())
            .finish_non_exhaustive()
    }
}

fn check_finite(what: &'static str, value: f64) -> Result<(), MujocoError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MujocoError::InvalidValue {
            what,
            value,
            why: "must be finite",
        })
    }
}

impl MujocoWorld {
    /// Loads the scene file (MJCF) and adds the robot, tools, sites and sensors of `options`.
    pub fn load(
        scene: impl AsRef<Path>,
        options: WorldOptions,
    ) -> Result<MujocoWorld, MujocoError> {
        let scene = scene.as_ref();
        let file = scene.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Xml, scene)
                .map_err(|source| MujocoError::Io {
                    file: file.clone(),
                    source,
                })?;
        MujocoWorld::from_scene_str(&text, &file, &MujocoWorld::scene_dir(scene), options)
    }

    /// The folder a scene file's relative asset paths are resolved against: its own.
    pub fn scene_dir(scene: &Path) -> PathBuf {
        scene
            .canonicalize()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// Like [`load`](Self::load) from text: `scene_file` names it in errors, `scene_dir`
    /// resolves its relative asset paths.
    pub fn from_scene_str(
        text: &str,
        scene_file: &str,
        scene_dir: &Path,
        options: WorldOptions,
    ) -> Result<MujocoWorld, MujocoError> {
        super::check_library_version()?;
        let servo = options.servo.clone();
        for (what, value) in [
            ("servo natural_frequency_hz", servo.natural_frequency_hz),
            ("servo damping_ratio", servo.damping_ratio),
        ] {
            check_finite(what, value)?;
            if value <= 0.0 {
                return Err(MujocoError::InvalidValue {
                    what,
                    value,
                    why: "must be positive",
                });
            }
        }
        if let Some(dt) = options.timestep {
            check_finite("timestep", dt)?;
            if dt <= 0.0 {
                return Err(MujocoError::InvalidValue {
                    what: "timestep",
                    value: dt,
                    why: "must be positive",
                });
            }
        }
        let mjcf = mjcf::merged_scene(text, scene_file, scene_dir, &options)?;
        let model = MjModel::from_xml_string(&mjcf).map_err(|e| MujocoError::Compile {
            file: scene_file.to_string(),
            message: e.to_string(),
        })?;
        let model = Box::new(model);

        let mut joint_names = Vec::new();
        let mut qpos_adr = Vec::new();
        let mut dof_adr = Vec::new();
        let mut effort = Vec::new();
        if let Some(robot) = &options.robot {
            for &j in robot.model.independent_joints() {
                let joint = &robot.model.joints()[j];
                let id = model
                    .name_to_id(MjtObjBase::mjOBJ_JOINT, &joint.name)
                    .ok_or_else(|| MujocoError::NotFound {
                        what: "joint",
                        name: joint.name.clone(),
                        hint: "; the exported robot lost it".into(),
                    })?;
                joint_names.push(joint.name.clone());
                qpos_adr.push(model.jnt_qposadr()[id] as usize);
                dof_adr.push(model.jnt_dofadr()[id] as usize);
                effort.push(joint.limits.effort);
            }
        }
        let mut sensors = Vec::new();
        for spec in &options.ft_sensors {
            let site = model
                .name_to_id(MjtObjBase::mjOBJ_SITE, &spec.site)
                .ok_or_else(|| MujocoError::NotFound {
                    what: "site",
                    name: spec.site.clone(),
                    hint: format!("; F/T sensor `{}` is placed at it", spec.name),
                })?;
            let adr = |suffix: &str| -> Result<usize, MujocoError> {
                let name = format!("{}_{suffix}", spec.name);
                let id = model
                    .name_to_id(MjtObjBase::mjOBJ_SENSOR, &name)
                    .ok_or_else(|| MujocoError::NotFound {
                        what: "sensor",
                        name,
                        hint: String::new(),
                    })?;
                Ok(model.sensor_adr()[id] as usize)
            };
            sensors.push(FtChannel {
                rng: Gaussian::new(spec.noise.seed),
                force_adr: adr("force")?,
                torque_adr: adr("torque")?,
                spec: spec.clone(),
                site,
                force_noise: Vector3::zeros(),
                torque_noise: Vector3::zeros(),
            });
        }
        let nv = model.ffi().nv as usize;
        let data = MjData::try_new(model).map_err(|e| MujocoError::Compile {
            file: scene_file.to_string(),
            message: e.to_string(),
        })?;
        let dof = joint_names.len();
        let mut world = MujocoWorld {
            data,
            scene_file: scene_file.to_string(),
            mjcf,
            joint_names,
            qpos_adr,
            dof_adr,
            effort,
            q_ref: DVector::zeros(dof),
            qdot_cmd: DVector::zeros(dof),
            servo,
            sensors,
            tick_time: 0.0,
            mass_matrix: vec![0.0; nv * nv],
        };
        world.q_ref = world.joint_positions();
        world.data.forward();
        Ok(world)
    }

    /// The merged MJCF that MuJoCo compiled (scene + robot + tools + sensors).
    pub fn mjcf(&self) -> &str {
        &self.mjcf
    }

    /// The scene file as given.
    pub fn scene_file(&self) -> &str {
        &self.scene_file
    }

    /// The robot's independent joints, in the column order of tasl's `q`.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// MuJoCo's timestep, s.
    pub fn timestep(&self) -> f64 {
        self.data.model().opt().timestep
    }

    /// MuJoCo's simulated time, s.
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// The underlying MuJoCo data, for reading anything else.
    pub fn data(&self) -> &MjData<Box<MjModel>> {
        &self.data
    }

    /// Measured joint positions (MuJoCo's `qpos`), column order of [`joint_names`](Self::joint_names).
    pub fn joint_positions(&self) -> DVector<f64> {
        let qpos = self.data.qpos();
        DVector::from_iterator(self.qpos_adr.len(), self.qpos_adr.iter().map(|&a| qpos[a]))
    }

    /// Measured joint velocities (MuJoCo's `qvel`).
    pub fn joint_velocities(&self) -> DVector<f64> {
        let qvel = self.data.qvel();
        DVector::from_iterator(self.dof_adr.len(), self.dof_adr.iter().map(|&a| qvel[a]))
    }

    /// The joint torques the servo applied over the last step (MuJoCo's `qfrc_applied`),
    /// column order of [`joint_names`](Self::joint_names): what a joint torque sensor between
    /// motor and link reads, as the exported joints have no friction or armature.
    pub fn joint_torques(&self) -> DVector<f64> {
        let f = self.data.qfrc_applied();
        DVector::from_iterator(self.dof_adr.len(), self.dof_adr.iter().map(|&a| f[a]))
    }

    /// The servo reference q_ref (the integral of the commanded velocity).
    pub fn servo_reference(&self) -> &DVector<f64> {
        &self.q_ref
    }

    fn check_length(&self, what: &'static str, v: &DVector<f64>) -> Result<(), MujocoError> {
        if v.len() != self.joint_names.len() {
            return Err(MujocoError::Length {
                what,
                expected: self.joint_names.len(),
                got: v.len(),
            });
        }
        for &x in v.iter() {
            check_finite(what, x)?;
        }
        Ok(())
    }

    /// Puts the robot at rest at `q` (reference too) and recomputes the kinematics.
    pub fn set_joint_positions(&mut self, q: &DVector<f64>) -> Result<(), MujocoError> {
        self.check_length("joint positions", q)?;
        for (k, &a) in self.qpos_adr.iter().enumerate() {
            self.data.qpos_mut()[a] = q[k];
        }
        for &a in &self.dof_adr {
            self.data.qvel_mut()[a] = 0.0;
        }
        self.q_ref.copy_from(q);
        self.data.forward();
        // At rest the servo holds the arm against its bias forces (gravity): what the joint
        // torques read before the first step, and what the F/T sensors must see at t = 0 (a
        // second pass, or the first tick's reading is that of an arm in free fall).
        for &a in &self.dof_adr {
            self.data.qfrc_applied_mut()[a] = self.data.qfrc_bias()[a];
        }
        self.data.forward();
        Ok(())
    }

    /// Puts the robot in the state (q, q̇) (servo reference at q) and recomputes everything
    /// that depends on it, including the mass matrix and the bias forces.
    pub fn set_joint_state(
        &mut self,
        q: &DVector<f64>,
        qdot: &DVector<f64>,
    ) -> Result<(), MujocoError> {
        self.check_length("joint velocities", qdot)?;
        self.set_joint_positions(q)?;
        for (k, &a) in self.dof_adr.iter().enumerate() {
            self.data.qvel_mut()[a] = qdot[k];
        }
        self.data.forward();
        Ok(())
    }

    /// MuJoCo's joint-space mass matrix M(q) and bias forces C(q, q̇)q̇ + G(q) (`qfrc_bias`) of
    /// the robot's joints at the current state, in the column order of
    /// [`joint_names`](Self::joint_names): an independent implementation of the rigid-body
    /// dynamics to check tasl's against.
    pub fn robot_dynamics(
        &mut self,
    ) -> Result<(nalgebra::DMatrix<f64>, DVector<f64>), MujocoError> {
        if let Err(e) = self.data.full_m(&mut self.mass_matrix) {
            return Err(MujocoError::Compile {
                file: self.scene_file.clone(),
                message: e.to_string(),
            });
        }
        let nv = self.mass_matrix.len().isqrt();
        let dof = self.dof_adr.len();
        let m = nalgebra::DMatrix::from_fn(dof, dof, |i, k| {
            self.mass_matrix[self.dof_adr[i] * nv + self.dof_adr[k]]
        });
        let bias =
            DVector::from_iterator(dof, self.dof_adr.iter().map(|&a| self.data.qfrc_bias()[a]));
        Ok((m, bias))
    }

    /// Sets the commanded joint velocity q̇_cmd, held until the next call.
    pub fn set_joint_velocity_command(&mut self, qdot: &DVector<f64>) -> Result<(), MujocoError> {
        self.check_length("joint velocity command", qdot)?;
        self.qdot_cmd.copy_from(qdot);
        Ok(())
    }

    /// The number of MuJoCo timesteps in `dt`, which must be a positive integer multiple of
    /// the timestep.
    pub(crate) fn substeps(&self, dt: f64) -> Result<u64, MujocoError> {
        let h = self.timestep();
        let n = (dt / h).round();
        if !dt.is_finite() || n < 1.0 || (n * h - dt).abs() > 1e-9 * dt.max(h) {
            return Err(MujocoError::StepNotMultiple { dt, timestep: h });
        }
        Ok(n as u64)
    }

    /// Advances by `dt`, which must be an integer number n of MuJoCo timesteps: n substeps,
    /// each with the servo torque computed from the state at its start. Afterwards MuJoCo's
    /// time equals the sum of the `dt`s stepped (checked).
    pub fn step(&mut self, dt: f64) -> Result<(), MujocoError> {
        let n = self.substeps(dt)?;
        let h = self.timestep();
        let wn = std::f64::consts::TAU * self.servo.natural_frequency_hz;
        let kp = wn * wn;
        let kd = 2.0 * self.servo.damping_ratio * wn;
        let dof = self.joint_names.len();
        let nv = self.mass_matrix.len().isqrt();
        let mut accel = vec![0.0; dof];
        for _ in 0..n {
            // step1 computes M(q) and the bias force c(q, q̇) at the current state.
            self.data.step1();
            if dof > 0 {
                if let Err(e) = self.data.full_m(&mut self.mass_matrix) {
                    return Err(MujocoError::Compile {
                        file: self.scene_file.clone(),
                        message: e.to_string(),
                    });
                }
                let q = self.joint_positions();
                let qdot = self.joint_velocities();
                for k in 0..dof {
                    accel[k] = kp * (self.q_ref[k] - q[k]) + kd * (self.qdot_cmd[k] - qdot[k]);
                }
                let bias: Vec<f64> = self
                    .dof_adr
                    .iter()
                    .map(|&a| self.data.qfrc_bias()[a])
                    .collect();
                for (i, &ai) in self.dof_adr.iter().enumerate() {
                    let mut tau = bias[i];
                    for (j, &aj) in self.dof_adr.iter().enumerate() {
                        tau += self.mass_matrix[ai * nv + aj] * accel[j];
                    }
                    if self.servo.limit_effort {
                        if let Some(limit) = self.effort[i] {
                            tau = tau.clamp(-limit, limit);
                        }
                    }
                    self.data.qfrc_applied_mut()[ai] = tau;
                }
            }
            self.data.step2();
            for k in 0..dof {
                self.q_ref[k] += self.qdot_cmd[k] * h;
            }
        }
        // The last substep's sensors and kinematics belong to the state before its
        // integration; one forward pass makes positions, contacts and F/T readings those of the
        // state the caller reads (cost: one extra pass per tick, not per substep).
        self.data.forward();
        self.tick_time += n as f64 * h;
        let time = self.data.time();
        if (time - self.tick_time).abs() > 1e-9 * self.tick_time.max(1.0) {
            return Err(MujocoError::TimeBase {
                mujoco: time,
                ticks: self.tick_time,
            });
        }
        if self
            .data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .any(|x| !x.is_finite())
        {
            return Err(MujocoError::Diverged { time });
        }
        for s in &mut self.sensors {
            s.force_noise = s.rng.vector(s.spec.noise.force_std);
            s.torque_noise = s.rng.vector(s.spec.noise.torque_std);
        }
        Ok(())
    }

    fn channel(&self, name: &str) -> Result<&FtChannel, MujocoError> {
        self.sensors
            .iter()
            .find(|s| s.spec.name == name)
            .ok_or_else(|| MujocoError::NotFound {
                what: "F/T sensor",
                name: name.to_string(),
                hint: format!(
                    "; the sensors are: {}",
                    self.sensors
                        .iter()
                        .map(|s| s.spec.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// The exact wrench at sensor `name`, without noise or drift.
    ///
    /// Convention (as an ATI or JR3 sensor reports): the wrench that the side beyond the sensor
    /// (the site body's subtree: tool, payload and whatever they touch) applies to the sensor,
    /// about the site origin, in the site frame. A tool pressed down onto a table reads +N along
    /// the world's up axis; a hanging mass m reads m·g along the world's down axis. (MuJoCo's
    /// force/torque sensors give the opposite: the force of the parent on the subtree.)
    pub fn wrench_exact(&self, name: &str) -> Result<Wrench, MujocoError> {
        let s = self.channel(name)?;
        let d = self.data.sensordata();
        let f = Vector3::new(d[s.force_adr], d[s.force_adr + 1], d[s.force_adr + 2]);
        let t = Vector3::new(d[s.torque_adr], d[s.torque_adr + 1], d[s.torque_adr + 2]);
        Ok(Wrench {
            force: -f,
            torque: -t,
        })
    }

    /// The wrench at sensor `name` as the sensor delivers it: [`wrench_exact`](Self::wrench_exact)
    /// plus drift (rate × time) and this tick's noise sample.
    pub fn wrench(&self, name: &str) -> Result<Wrench, MujocoError> {
        let exact = self.wrench_exact(name)?;
        let s = self.channel(name)?;
        let t = self.time();
        Ok(Wrench {
            force: exact.force + s.spec.noise.force_drift * t + s.force_noise,
            torque: exact.torque + s.spec.noise.torque_drift * t + s.torque_noise,
        })
    }

    /// World pose of site `name` (for example a sensor frame).
    pub fn site_pose(&self, name: &str) -> Result<Isometry3<f64>, MujocoError> {
        let id = self
            .data
            .model()
            .name_to_id(MjtObjBase::mjOBJ_SITE, name)
            .ok_or_else(|| MujocoError::NotFound {
                what: "site",
                name: name.to_string(),
                hint: String::new(),
            })?;
        let p = self.data.site_xpos()[id];
        let r = Matrix3::from_row_slice(&self.data.site_xmat()[id]);
        Ok(Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        ))
    }

    /// World pose of the body `name` (any body of the scene or the robot).
    pub fn body_pose(&self, name: &str) -> Result<Isometry3<f64>, MujocoError> {
        Ok(self.body_pose_at(self.body_id(name)?))
    }

    /// World pose of the body with index `id` (from [`body_id`](Self::body_id)).
    pub fn body_pose_at(&self, id: usize) -> Isometry3<f64> {
        let p = self.data.xpos()[id];
        let q = self.data.xquat()[id];
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
        )
    }

    /// The index of body `name` in MuJoCo's model.
    pub fn body_id(&self, name: &str) -> Result<usize, MujocoError> {
        self.data
            .model()
            .name_to_id(MjtObjBase::mjOBJ_BODY, name)
            .ok_or_else(|| MujocoError::NotFound {
                what: "body",
                name: name.to_string(),
                hint: format!(" in {}", self.scene_file),
            })
    }

    /// The `qpos` address of a one-degree-of-freedom joint of the scene or the robot (a hinge
    /// or a slide), for [`qpos_at`](Self::qpos_at).
    pub fn scene_joint_address(&self, name: &str) -> Result<usize, MujocoError> {
        let model = self.data.model();
        let id = model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, name)
            .ok_or_else(|| MujocoError::NotFound {
                what: "joint",
                name: name.to_string(),
                hint: format!(" in {}", self.scene_file),
            })?;
        use mujoco_rs::mujoco_c::mjtJoint;
        if !matches!(
            model.jnt_type()[id],
            mjtJoint::mjJNT_HINGE | mjtJoint::mjJNT_SLIDE
        ) {
            return Err(MujocoError::Scene {
                file: self.scene_file.clone(),
                message: format!(
                    "joint `{name}` is not a hinge or slide joint (record its body instead)"
                ),
            });
        }
        Ok(model.jnt_qposadr()[id] as usize)
    }

    /// `qpos` at `address` (from [`scene_joint_address`](Self::scene_joint_address)).
    pub fn qpos_at(&self, address: usize) -> f64 {
        self.data.qpos()[address]
    }

    /// The position (`qpos`) of a one-degree-of-freedom joint of the scene or the robot (a
    /// hinge in rad, a slide in m), e.g. a cork's hinge or a mount's spring.
    pub fn scene_joint_position(&self, name: &str) -> Result<f64, MujocoError> {
        Ok(self.qpos_at(self.scene_joint_address(name)?))
    }

    /// Moves the mocap body `id` (from [`body_id`](Self::body_id)) to `pose`; MuJoCo carries
    /// its children along at the next step.
    pub fn set_mocap_pose(&mut self, id: usize, pose: &Isometry3<f64>) -> Result<(), MujocoError> {
        let mocap = self
            .data
            .model()
            .body_mocapid()
            .get(id)
            .copied()
            .unwrap_or(-1);
        if mocap < 0 {
            let name = self
                .data
                .model()
                .id_to_name(MjtObjBase::mjOBJ_BODY, id)
                .unwrap_or_default()
                .to_string();
            return Err(MujocoError::Scene {
                file: self.scene_file.clone(),
                message: format!("body `{name}` is not a mocap body (give it mocap=\"true\")"),
            });
        }
        let p = pose.translation.vector;
        let q = pose.rotation.quaternion();
        for x in [p.x, p.y, p.z, q.w, q.i, q.j, q.k] {
            check_finite("mocap pose", x)?;
        }
        let m = mocap as usize;
        self.data.mocap_pos_mut()[m] = [p.x, p.y, p.z];
        self.data.mocap_quat_mut()[m] = [q.w, q.i, q.j, q.k];
        Ok(())
    }

    /// The `sensordata` address and dimension of the scene's MJCF sensor `name` (a touch,
    /// jointpos, framepos, … sensor), for [`sensor_values`](Self::sensor_values).
    pub fn sensor_address(&self, name: &str) -> Result<(usize, usize), MujocoError> {
        let model = self.data.model();
        let id = model
            .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
            .ok_or_else(|| MujocoError::NotFound {
                what: "sensor",
                name: name.to_string(),
                hint: format!(" in {} (an MJCF <sensor> with that name)", self.scene_file),
            })?;
        Ok((
            model.sensor_adr()[id] as usize,
            model.sensor_dim()[id] as usize,
        ))
    }

    /// The current values of an MJCF sensor at `address` (from
    /// [`sensor_address`](Self::sensor_address)).
    pub fn sensor_values(&self, (address, dim): (usize, usize)) -> &[f64] {
        &self.data.sensordata()[address..address + dim]
    }

    /// World pose of the F/T sensor `name`'s frame.
    pub fn sensor_pose(&self, name: &str) -> Result<Isometry3<f64>, MujocoError> {
        let site = self.channel(name)?.site;
        let site_name = self
            .data
            .model()
            .id_to_name(MjtObjBase::mjOBJ_SITE, site)
            .unwrap_or_default()
            .to_string();
        self.site_pose(&site_name)
    }
}
