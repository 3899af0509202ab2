//! A simulated human teacher: demonstrations by passive observation, in the same MuJoCo scene
//! the robot executes in (seed 002, section V: "a device equipped with an HTC-Vive tracker …
//! and a 6-axis JR3-67M F/T sensor").
//!
//! The teacher's hand is a mocap body that a script moves (the human's intent). The tool hangs
//! from it through a compliant wrist: three slide and three hinge joints with springs and
//! critical damping, so contact pushes the tool off the hand's path and the force the human
//! applies follows from how far the hand goes "into" the object, as with a real hand. The tool
//! is the one the robot carries ([`tool_from_urdf`]): the same collision shapes, mass and F/T
//! sensor site. What is recorded is what the paper's device records: the task frame's pose as a
//! tracker sees it ([`Tracker`]) and the F/T reading, balanced before the demonstration
//! ([`Teacher::tare`]), expressed in the task frame. The teacher never sees a controller.
//!
//!
//! [`tool_from_urdf`]: tasl::backends::mujoco::tool_from_urdf
//!
//! Everything here needs MuJoCo: without the `mujoco` feature the crate is empty.
#![cfg(feature = "mujoco")]
#![warn(missing_docs)]
pub mod bottle;
pub mod contour;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;
use tasl::backends::mujoco::ContactTool;
use tasl::backends::mujoco::MujocoError;
use tasl::backends::mujoco::{MujocoWorld, WorldOptions, Wrench, TOOL_INERTIA_RADIUS};
use tasl::lfd::Demonstration;
use tasl::support::random::Gaussian;

/// Name of the teacher's mocap body (the hand's intent) in the merged scene.
pub const HAND_BODY: &str = "teacher_hand";
/// Name of the body between the wrist springs and the tool.
pub const WRIST_BODY: &str = "teacher_wrist";

/// The compliance between the teacher's hand and the tool it holds.
///
/// Human arm end-point stiffness during light manipulation is a few hundred to a few thousand
/// N/m (Mussa-Ivaldi et al. 1985; Burdet et al. 2001); the defaults sit in that range.
#[derive(Clone, Debug, PartialEq)]
pub struct Wrist {
    /// Translational stiffness, N/m.
    pub stiffness: f64,
    /// Rotational stiffness, N·m/rad.
    pub rotational_stiffness: f64,
    /// Damping ratio of each spring with the tool's mass (or inertia) on it.
    pub damping_ratio: f64,
}

impl Default for Wrist {
    fn default() -> Self {
        Wrist {
            stiffness: 1500.0,
            rotational_stiffness: 60.0,
            damping_ratio: 1.0,
        }
    }
}

/// The tool in the teacher's hand: the robot's tool and where its task frame is.
#[derive(Clone, Debug)]
pub struct TeachingTool {
    /// The tool, its sensor site and sensor, as [`tool_from_urdf`](tasl::backends::mujoco::tool_from_urdf)
    /// builds them for the robot; its `link` is replaced by the teacher's wrist.
    pub tool: ContactTool,
    /// The task frame (the hook, the bearing's centre) in the sensor frame.
    pub task_frame: Isometry3<f64>,
}

/// A teacher holding a tool in a scene.
#[derive(Debug)]
pub struct Teacher {
    world: MujocoWorld,
    hand: usize,
    sensor: String,
    site: String,
    task_frame: Isometry3<f64>,
    tare: Wrench,
}

fn finite_positive(what: &'static str, value: f64) -> Result<(), MujocoError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MujocoError::InvalidValue {
            what,
            value,
            why: "must be positive and finite",
        })
    }
}

/// The hand, wrist joints and wrist body as MJCF, at `pose` (the sensor frame's world pose).
fn hand_xml(pose: &Isometry3<f64>, wrist: &Wrist, mass: f64, inertia: f64) -> String {
    let p = pose.translation.vector;
    let q = pose.rotation.quaternion();
    let c = |k: f64, m: f64| 2.0 * wrist.damping_ratio * (k * m).sqrt();
    let (ct, cr) = (
        c(wrist.stiffness, mass),
        c(wrist.rotational_stiffness, inertia),
    );
    let mut joints = String::new();
    for (kind, axis, k, d) in [
        ("slide", "1 0 0", wrist.stiffness, ct),
        ("slide", "0 1 0", wrist.stiffness, ct),
        ("slide", "0 0 1", wrist.stiffness, ct),
        ("hinge", "1 0 0", wrist.rotational_stiffness, cr),
        ("hinge", "0 1 0", wrist.rotational_stiffness, cr),
        ("hinge", "0 0 1", wrist.rotational_stiffness, cr),
    ] {
        let n = joints.matches("<joint").count();
        joints.push_str(&format!(
            r#"<joint name="teacher_wrist_{n}" type="{kind}" axis="{axis}" stiffness="{k:e}" damping="{d:e}" limited="false"/>"#
        ));
    }
    // The wrist body itself is a light, gravity-compensated link: the human holds it up.
    format!(
        r#"<body name="{HAND_BODY}" mocap="true" pos="{:e} {:e} {:e}" quat="{:e} {:e} {:e} {:e}"><body name="{WRIST_BODY}" gravcomp="1">{joints}<inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/></body></body>"#,
        p.x, p.y, p.z, q.w, q.i, q.j, q.k
    )
}

impl Teacher {
    /// The scene (`scene_text`, already instantiated: see
    /// [`scene_template`](tasl::backends::scene_template)) with the teacher's hand holding `tool`, its
    /// task frame at `start` in the world.
    pub fn new(
        scene_text: &str,
        scene_file: &str,
        scene_dir: &Path,
        tool: TeachingTool,
        wrist: Wrist,
        start: Isometry3<f64>,
    ) -> Result<Teacher, MujocoError> {
        finite_positive("wrist stiffness", wrist.stiffness)?;
        finite_positive("wrist rotational_stiffness", wrist.rotational_stiffness)?;
        finite_positive("wrist damping_ratio", wrist.damping_ratio)?;
        let sensor_pose = start * tool.task_frame.inverse();
        let t = &tool.tool.tool;
        // Mass and rotational inertia the wrist springs carry, for their damping.
        let mass = t.mass.max(0.05) + 0.01;
        let com = t.com.unwrap_or_default();
        let inertia = mass * (0.4 * TOOL_INERTIA_RADIUS * TOOL_INERTIA_RADIUS + com.norm_squared());
        let hand = hand_xml(&sensor_pose, &wrist, mass, inertia);
        let Some(at) = scene_text.find("<worldbody>") else {
            return Err(MujocoError::Scene {
                file: scene_file.to_string(),
                message: "no <worldbody> to put the teacher's hand in".into(),
            });
        };
        let at = at + "<worldbody>".len();
        let text = format!("{}{hand}{}", &scene_text[..at], &scene_text[at..]);
        let mut contact = tool.tool.clone();
        contact.tool.link = WRIST_BODY.to_string();
        let options = WorldOptions {
            robot: None,
            tools: vec![contact.tool],
            sites: vec![contact.site.clone()],
            ft_sensors: vec![contact.sensor.clone()],
            ..WorldOptions::default()
        };
        let world = MujocoWorld::from_scene_str(&text, scene_file, scene_dir, options)?;
        let hand = world.body_id(HAND_BODY)?;
        Ok(Teacher {
            world,
            hand,
            sensor: contact.sensor.name,
            site: contact.site.name,
            task_frame: tool.task_frame,
            tare: Wrench {
                force: Vector3::zeros(),
                torque: Vector3::zeros(),
            },
        })
    }

    /// MuJoCo's timestep, s.
    pub fn timestep(&self) -> f64 {
        self.world.timestep()
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// Where the hand holds the task frame: the pose it would have if nothing resisted (and
    /// the wrist springs were unloaded).
    pub fn command(&mut self, task_frame_target: &Isometry3<f64>) -> Result<(), MujocoError> {
        let sensor = task_frame_target * self.task_frame.inverse();
        self.world.set_mocap_pose(self.hand, &sensor)
    }

    /// One MuJoCo timestep.
    pub fn step(&mut self) -> Result<(), MujocoError> {
        let h = self.world.timestep();
        self.world.step(h)
    }

    /// The task frame's true world pose.
    pub fn task_frame_pose(&self) -> Result<Isometry3<f64>, MujocoError> {
        Ok(self.world.site_pose(&self.site)? * self.task_frame)
    }

    /// Balances the sensor: from now on [`wrench`](Self::wrench) subtracts the current
    /// reading, as the paper does before every demonstration.
    pub fn tare(&mut self) -> Result<(), MujocoError> {
        self.tare = self.world.wrench(&self.sensor)?;
        Ok(())
    }

    /// The F/T reading (with the sensor's noise) minus the tare, as the environment's wrench
    /// on the tool, in the task frame and about its origin (the demonstration CSV convention).
    pub fn wrench(&self) -> Result<Wrench, MujocoError> {
        let w = self.world.wrench(&self.sensor)?;
        Ok(in_task_frame(
            &Wrench {
                force: w.force - self.tare.force,
                torque: w.torque - self.tare.torque,
            },
            &self.task_frame,
        ))
    }

    /// The simulated world: the scene's bodies, joints and sites.
    pub fn world(&self) -> &MujocoWorld {
        &self.world
    }
}

/// A wrench given in the sensor frame about its origin, expressed in `task_frame` (a pose in
/// the sensor frame) about the task frame's origin: f' = Rᵀf, m' = Rᵀ(m − p × f).
pub fn in_task_frame(w: &Wrench, task_frame: &Isometry3<f64>) -> Wrench {
    let r = task_frame.rotation.inverse();
    let p = task_frame.translation.vector;
    Wrench {
        force: r * w.force,
        torque: r * (w.torque - p.cross(&w.force)),
    }
}

/// A motion tracker in the style of an HTC Vive: a slowly wandering position error (a
/// first-order Gauss–Markov process, the drift of lighthouse tracking) plus white jitter, and
/// white orientation jitter. The Vive's published accuracy is "up to 8 mm" (seed 002).
#[derive(Clone, Debug)]
pub struct Tracker {
    jitter: f64,
    drift: f64,
    drift_time: f64,
    orientation: f64,
    error: Vector3<f64>,
    rng: Gaussian,
}

impl Tracker {
    /// White position jitter σ (m), drift σ (m, stationary) with correlation time (s), white
    /// orientation jitter σ (rad), and the seed. The drift starts from a draw of its
    /// stationary distribution, so each demonstration has its own offset.
    pub fn new(
        position_std: f64,
        drift_std: f64,
        drift_time: f64,
        orientation_std: f64,
        seed: u64,
    ) -> Tracker {
        let mut rng = Gaussian::new(seed);
        let error = rng.vector(drift_std);
        Tracker {
            jitter: position_std,
            drift: drift_std,
            drift_time,
            orientation: orientation_std,
            error,
            rng,
        }
    }

    /// The tracker's reading of `pose`, `dt` seconds after its previous reading.
    pub fn measure(&mut self, dt: f64, pose: &Isometry3<f64>) -> Isometry3<f64> {
        if self.drift > 0.0 && self.drift_time > 0.0 {
            let a = (-dt / self.drift_time).exp();
            let n = self.rng.vector(self.drift * (1.0 - a * a).sqrt());
            self.error = self.error * a + n;
        }
        let p = pose.translation.vector + self.error + self.rng.vector(self.jitter);
        let turn = UnitQuaternion::from_scaled_axis(self.rng.vector(self.orientation));
        Isometry3::from_parts(Translation3::from(p), turn * pose.rotation)
    }
}

/// Records a demonstration: the tracker's pose of the task frame and the balanced F/T reading,
/// at a sampling rate, into the demonstration CSV format.
#[derive(Debug)]
pub struct DemoRecorder {
    period: f64,
    tracker: Tracker,
    next: Option<f64>,
    start: f64,
    last: f64,
    demo: Demonstration,
}

impl DemoRecorder {
    /// A recorder sampling at `rate_hz` (e.g. 120 Hz, a Vive's rate) through `tracker`.
    pub fn new(rate_hz: f64, tracker: Tracker) -> DemoRecorder {
        DemoRecorder {
            period: 1.0 / rate_hz,
            tracker,
            next: None,
            start: 0.0,
            last: 0.0,
            demo: Demonstration::empty(String::new()),
        }
    }

    /// Takes a sample when one is due (call it after every step); the first call starts the
    /// recording's clock.
    pub fn sample(&mut self, teacher: &Teacher) -> Result<(), MujocoError> {
        let now = teacher.time();
        let due = match self.next {
            None => {
                self.start = now;
                self.last = now;
                true
            }
            // Half a timestep of slack against rounding of the accumulated time.
            Some(next) => now + 0.5 * teacher.timestep() >= next,
        };
        if !due {
            return Ok(());
        }
        let pose = self
            .tracker
            .measure(now - self.last, &teacher.task_frame_pose()?);
        let w = teacher.wrench()?;
        self.demo.t.push(now - self.start);
        self.demo.position.push(pose.translation.vector);
        self.demo.orientation.push(pose.rotation);
        self.demo.force.push(w.force);
        self.demo.moment.push(w.torque);
        self.last = now;
        self.next = Some(self.next.unwrap_or(now) + self.period);
        Ok(())
    }

    /// The recorded demonstration, labelled `source`.
    pub fn finish(mut self, source: &str) -> Demonstration {
        self.demo.source = source.to_string();
        self.demo
    }
}
