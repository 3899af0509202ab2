//! The bottle-opening teacher (seed 002, section V.A): a scripted human who hooks a crown cork
//! with the opener of `urdf/ur5e_opener.urdf` and levers it off, in `tasks/scenes/bottle.xml`.
//!
//! # The gesture
//!
//! Everything is planned in the frame of the bottle's mouth (the scene body `bottle_top`,
//! tilted with the bottle), relative to the scene site `cork_contact`: the middle of the
//! cork skirt's face on the hand's side, where the hook first touches. The teacher sees the
//! bottle, as a human does; it never sees a controller. With the opener's blade along the
//! mouth's +y and its tooth pointing down the bottle's axis:
//!
//! 1. approach from the robot's home pose to a point 10 mm outside the skirt and 14 mm above
//!    the contact point, turning the tool to the bottle's tilt on the way (the tooth stays
//!    outside the cork: the approach avoids the bottle);
//! 2. down beside the skirt, the blade 1 mm above the cork's top;
//! 3. slide in along +y until the tooth's face meets the skirt (the first contact, at the
//!    `cork_contact` site), the hand going [`PRESS`] (5 mm) further along the blade: the tool
//!    stops at the skirt, the lip under the tooth is under it, and the wrist presses the
//!    tooth against it (about 6.5 N along the blade);
//! 4. the blade onto the cork's top (2.5 mm lower than the hand's hover), still pressing;
//! 5. lever: turn the opener about the blade's end (the fulcrum on the cork, 34 mm beyond the
//!    hook) by 1–1.2 rad, raising the handle; the lip lifts the skirt and the cork turns
//!    on its hinge. The press stays along the turning blade and eases to [`PRESS_LEVER`]
//!    (2 mm) as the handle rises and the cork gives;
//! 6. retract: back to 4 mm outside the first contact (the lip comes out from under the
//!    skirt), lift 4 cm, then up and back, out of contact.
//!
//! The hand's reference is piecewise linear through these points at the session's speed,
//! smoothed by a critically damped second-order filter (time constant [`HAND_SMOOTHING`]), so
//! the hand never stops between sub-motions, as a person's does not. The hand holds the tool
//! through the compliant [`Wrist`]: contact forces come from how far the hand goes "into"
//! the cork (the press along the blade against the skirt, 2.5 mm onto the top).
//!
//! The press along the blade is what a person does with an opener (push the hook under the
//! crimp, then lift), and it is what gives the execution's wrench constraint its reach: at
//! Table I's stiffness (1800 N/m) and equal weights, constraint 4 moves the hook u_f/K_x
//! beyond the generated path, 1.4 mm for the 2.6 N of a 2 mm press and about 3.5 mm for the
//! 6.5 N of this one, so a vision error that puts p* short of the skirt along the blade still
//! ends with the lip under it. The press is along the tool's blade (it turns with the lever),
//! not along the mouth's y: held along a fixed direction, the tooth left the skirt halfway
//! through the lever.
//!
//! # Noise
//!
//! The tracker ([`Tracker`]): white jitter 0.5 mm, a drift of 2 mm per axis (about 3.5 mm in
//! norm) with a 2 s correlation time, orientation jitter 0.002 rad, sampled at 120 Hz: "a few
//! millimetres", inside the Vive's "up to 8 mm". The F/T sensor: white noise 0.1 N and
//! 0.0015 N·m per axis and MuJoCo step. The JR3 67M's 1 % of range (2 N, 0.12 N·m) is its
//! accuracy, not its per-sample noise; noise of that size would bury the paper's contact
//! thresholds (0.9 N, 0.01 N·m), which the authors chose by lowering them until false contacts
//! appeared, so the per-sample noise must lie below them: the norm of three axes of 0.0015 N·m
//! stays under 0.01 N·m on five consecutive samples. The sensor is balanced before every
//! demonstration (the paper's tare), and the change of the tool's weight in the sensor since
//! then (0.1 kg, [`TOOL_COM`]) is removed with the tracker's orientation, as a real pipeline
//! with a known tool does: the lever turns the tool by 50°, which would otherwise read about
//! 0.8 N and 0.03 N·m after the retract.
use crate::{in_task_frame, DemoRecorder, Teacher, TeachingTool, Tracker, Wrist};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};
use tasl::backends::mujoco::{tool_from_urdf, FtNoise, MujocoError, MujocoWorld, UrdfTool, Wrench};
use tasl::lfd::Demonstration;
use tasl::robot::RobotModel;
use tasl::support::random::SplitMix64;
use thiserror::Error;

/// The cork counts as opened when its hinge turned past this angle (rad, about 29°): the edge
/// under the hook lifted 16 mm (0.5 × the cork's 32 mm diameter), far past the crimp.
pub const CORK_OPEN_RAD: f64 = 0.5;
/// The cork's hinge in the scene.
pub const CORK_HINGE: &str = "cork_hinge";
/// The scene site at the true first-contact point (the vision system's p*).
pub const CONTACT_SITE: &str = "cork_contact";
/// The scene body at the bottle's mouth, tilted with the bottle.
pub const MOUTH_BODY: &str = "bottle_top";
/// How far the hand presses along the blade past the first contact while it hooks the skirt
/// and sets the blade on the cork, m (see [`Session::press`]): about 7 N through the wrist.
pub const PRESS: f64 = 0.005;
/// The press along the blade at the end of the lever, m (see [`Session::press_lever`]).
pub const PRESS_LEVER: f64 = 0.002;
/// Time constant of the hand's smoothing filter, s.
pub const HAND_SMOOTHING: f64 = 0.12;
/// The robot's initial joint positions in tasks/bottle_open.task (the teacher starts there).
pub const HOME_Q: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
/// The teaching tool's mass (kg) and centre of mass in the flange frame (m), as the execution
/// task's `tool mass` clause has them.
pub const TOOL_MASS: f64 = 0.1;
/// See [`TOOL_MASS`].
pub const TOOL_COM: [f64; 3] = [0.06, 0.0, 0.07];
/// The blade's end (the fulcrum on the cork) relative to the hook frame, in the mouth frame
/// when the opener is level: 34 mm along the blade and 5 mm up to the blade's underside.
pub const FULCRUM: [f64; 3] = [0.0, 0.034, 0.005];

/// What can stop a demonstration.
#[derive(Debug, Error)]
pub enum TeachError {
    /// The simulation (scene, tool or stepping).
    #[error(transparent)]
    Mujoco(#[from] MujocoError),
    /// The tool's URDF.
    #[error("{file}: {message}")]
    Urdf {
        /// The URDF file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The scene file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The scene file.
        file: String,
        /// The read error.
        source: std::io::Error,
    },
    /// The scene template could not be filled.
    #[error(transparent)]
    Template(#[from] tasl::backends::scene_template::TemplateError),
    /// A session parameter out of range.
    #[error("{what} = {value}: {why}")]
    Invalid {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The range.
        why: &'static str,
    },
}

/// A clamped bottle: the scene placeholders of tasks/scenes/bottle.xml.
#[derive(Clone, Debug, PartialEq)]
pub struct Bottle {
    /// Base position in the world, m.
    pub x: f64,
    /// Base position in the world, m.
    pub y: f64,
    /// From the base to the mouth, m.
    pub height: f64,
    /// Body radius, m.
    pub radius: f64,
    /// Tilt about the world x axis, degrees.
    pub tilt_x: f64,
    /// Tilt about the world y axis (after x), degrees.
    pub tilt_y: f64,
}

impl Default for Bottle {
    /// The scene's defaults.
    fn default() -> Self {
        Bottle {
            x: -0.50,
            y: 0.05,
            height: 0.22,
            radius: 0.03,
            tilt_x: 0.0,
            tilt_y: 0.0,
        }
    }
}

impl Bottle {
    /// The values for the scene's placeholders.
    pub fn scene_values(&self) -> Vec<(String, String)> {
        [
            ("bottle_x", self.x),
            ("bottle_y", self.y),
            ("bottle_height", self.height),
            ("bottle_radius", self.radius),
            ("tilt_x", self.tilt_x),
            ("tilt_y", self.tilt_y),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), format!("{v:.5}")))
        .collect()
    }
}

/// What the hand does.
#[derive(Clone, Debug, PartialEq)]
pub enum Gesture {
    /// Hook the cork and lever it off (the demonstration), then retract.
    Open,
    /// The whole opening gesture displaced by this vector (mouth frame, m): with 3 cm along x
    /// the hook closes beside the cork and levers nothing.
    Miss(Vector3<f64>),
    /// The tooth straight down onto the cork's top, 8 mm "into" it (12 N), then up.
    Press,
    /// The tooth against the skirt and 10 mm further (15 N sideways), back out, then up.
    Push,
}

/// One teaching session: the gesture and its human variability.
#[derive(Clone, Debug, PartialEq)]
pub struct Session {
    /// The bottle.
    pub bottle: Bottle,
    /// What the hand does.
    pub gesture: Gesture,
    /// Speed factor of the whole gesture (1: the nominal timing, about 8 s).
    pub speed: f64,
    /// Lever angle, rad (raising the handle about the fulcrum).
    pub lever: f64,
    /// How far the hand presses along the blade past the first contact while it slides in and
    /// sets the blade on the cork, m ([`PRESS`] nominal): the whole tool's reference is this
    /// far inside the skirt along the blade (the tool's x, turning with the lever).
    pub press: f64,
    /// The press along the blade at the end of the lever, m ([`PRESS_LEVER`] nominal), eased
    /// linearly from `press` while the handle rises (the cork gives).
    pub press_lever: f64,
    /// The hand's start, relative to the hook at the robot's home pose (world, m).
    pub start_offset: Vector3<f64>,
    /// Seed of the tracker and F/T noise.
    pub seed: u64,
}

impl Session {
    /// The nominal opening of the default bottle, without variability.
    pub fn nominal(gesture: Gesture) -> Session {
        Session {
            bottle: Bottle::default(),
            gesture,
            speed: 1.0,
            lever: 1.1,
            press: PRESS,
            press_lever: PRESS_LEVER,
            start_offset: Vector3::zeros(),
            seed: 1,
        }
    }

    /// Session `k` of a seeded series of demonstrations: bottles at different places (x
    /// ±5 cm, y ±3 cm), of different sizes (height 0.20–0.24 m, radius 28–34 mm), tilted up to
    /// ±10° about x and y; speed 0.8–1.25, lever 1–1.2 rad, start within ±1.5 cm.
    pub fn random(seed: u64, k: u64) -> Session {
        let mut r = Uniform::new(seed.wrapping_mul(1_000_003).wrapping_add(k));
        Session {
            bottle: Bottle {
                x: r.range(-0.55, -0.45),
                y: r.range(0.02, 0.08),
                height: r.range(0.20, 0.24),
                radius: r.range(0.028, 0.034),
                tilt_x: r.range(-10.0, 10.0),
                tilt_y: r.range(-10.0, 10.0),
            },
            gesture: Gesture::Open,
            speed: r.range(0.8, 1.25),
            lever: r.range(1.0, 1.2),
            press: PRESS,
            press_lever: PRESS_LEVER,
            start_offset: Vector3::new(
                r.range(-0.015, 0.015),
                r.range(-0.015, 0.015),
                r.range(-0.015, 0.015),
            ),
            seed: seed.wrapping_mul(7919).wrapping_add(k),
        }
    }
}

/// Uniform draws from the project's seeded source (the sessions' variability).
struct Uniform(SplitMix64);

impl Uniform {
    fn new(seed: u64) -> Uniform {
        Uniform(SplitMix64::new(seed ^ 0x6F70_656E_6572_0001))
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }
}

/// The files and the sensors of a teaching run.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The scene template (tasks/scenes/bottle.xml).
    pub scene: PathBuf,
    /// The robot with the opener (urdf/ur5e_opener.urdf): the teacher holds its tool.
    pub urdf: PathBuf,
    /// The hand's compliance.
    pub wrist: Wrist,
    /// Tracker: white jitter, drift σ (m), drift correlation time (s), orientation jitter (rad).
    pub tracker: [f64; 4],
    /// F/T white noise per axis: force (N), torque (N·m).
    pub ft_noise: [f64; 2],
    /// Sampling rate of the recording, Hz.
    pub rate_hz: f64,
}

impl Setup {
    /// The shipped files under `root` (the repository) and the noise of the module docs.
    pub fn shipped(root: &Path) -> Setup {
        Setup {
            scene: root.join("tasks/scenes/bottle.xml"),
            urdf: root.join("urdf/ur5e_opener.urdf"),
            wrist: Wrist::default(),
            tracker: [0.0005, 0.002, 2.0, 0.002],
            ft_noise: [0.02, 0.0005],
            rate_hz: 120.0,
        }
    }

    /// The same without any measurement noise (the detector tests).
    pub fn noiseless(mut self) -> Setup {
        self.tracker = [0.0, 0.0, 1.0, 0.0];
        self.ft_noise = [0.0, 0.0];
        self
    }
}

/// What a teaching run produced.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The recording (tracker pose and balanced F/T reading of the task frame).
    pub demonstration: Demonstration,
    /// The cork hinge's largest angle, rad.
    pub cork_max: f64,
    /// The cork hinge's final angle, rad.
    pub cork_final: f64,
    /// The largest force norm of the balanced F/T reading (noise included), N.
    pub max_force: f64,
    /// The true first-contact point (the `cork_contact` site) in the world.
    pub contact_site: Vector3<f64>,
}

impl Outcome {
    /// Whether the cork came off: its hinge turned past [`CORK_OPEN_RAD`].
    pub fn opened(&self) -> bool {
        self.cork_max > CORK_OPEN_RAD
    }
}

/// The hook frame at the robot's home configuration [`HOME_Q`], and the hook in the flange
/// frame (the teaching tool's task frame).
pub fn hook_frames(model: &RobotModel) -> Result<(Isometry3<f64>, Isometry3<f64>), TeachError> {
    let urdf_error = |message: String| TeachError::Urdf {
        file: model.source().to_string(),
        message,
    };
    let poses = model
        .forward_kinematics(&HOME_Q)
        .map_err(|e| urdf_error(e.to_string()))?;
    let link = |name: &str| {
        model
            .link_index(name)
            .ok_or_else(|| urdf_error(format!("no link `{name}` (the opener URDF has it)")))
    };
    let hook = poses[link("hook")?];
    let flange = poses[link("tool0")?];
    Ok((hook, flange.inverse() * hook))
}

/// Removes the change of the tool's weight since the tare from each sample's wrench, with the
/// tracker's orientation of the task frame (what a real pipeline knows): the reading was
/// balanced with the task frame at `tare_rotation` (world), and turning the tool turns its weight in
/// the sensor. Without this the lever's 50° turn would read as contact after the retract.
fn compensate_weight(
    demo: &mut Demonstration,
    task_frame: &Isometry3<f64>,
    tare_rotation: &UnitQuaternion<f64>,
) {
    let weight = Vector3::new(0.0, 0.0, -TOOL_MASS * 9.81);
    let com = Vector3::from(TOOL_COM);
    // The weight as the sensor (flange axes, about its origin) reads it with the task frame at
    // world orientation `r`.
    let reading = |r: &UnitQuaternion<f64>| {
        let sensor = r * task_frame.rotation.inverse();
        let f = sensor.inverse() * weight;
        Wrench {
            force: f,
            torque: com.cross(&f),
        }
    };
    let at_tare = reading(tare_rotation);
    for k in 0..demo.len() {
        let now = reading(&demo.orientation[k]);
        let change = in_task_frame(
            &Wrench {
                force: now.force - at_tare.force,
                torque: now.torque - at_tare.torque,
            },
            task_frame,
        );
        demo.force[k] -= change.force;
        demo.moment[k] -= change.torque;
    }
}

/// A point of the hand's plan: the hook (lever angle 0, no press) relative to the contact
/// site, in the mouth frame; the lever angle; the press along the blade (the tool's x, turning
/// with the lever); how long the move to it takes at speed 1.
struct Waypoint {
    hook: Vector3<f64>,
    lever: f64,
    press: f64,
    duration: f64,
}

fn waypoints(session: &Session) -> Vec<Waypoint> {
    let w = |x: f64, y: f64, z: f64, lever: f64, press: f64, duration: f64| Waypoint {
        hook: Vector3::new(x, y, z),
        lever,
        press,
        duration,
    };
    let (a, d, dl) = (session.lever, session.press, session.press_lever);
    let opening = |o: Vector3<f64>| {
        vec![
            w(o.x, o.y - 0.010, o.z + 0.014, 0.0, 0.0, 2.0),
            w(o.x, o.y - 0.010, o.z, 0.0, 0.0, 0.8),
            w(o.x, o.y, o.z, 0.0, d, 1.0),
            w(o.x, o.y, o.z - 0.0025, 0.0, d, 0.5),
            w(o.x, o.y, o.z - 0.0025, -a, dl, 1.5),
            w(o.x, o.y - 0.004, o.z - 0.0025, -a, 0.0, 0.5),
            w(o.x, o.y - 0.004, o.z + 0.040, -a, 0.0, 1.0),
            w(o.x, o.y - 0.018, o.z + 0.080, -a, 0.0, 1.0),
        ]
    };
    match &session.gesture {
        Gesture::Open => opening(Vector3::zeros()),
        Gesture::Miss(o) => opening(*o),
        // The tooth's tip is 6.5 mm under the hook frame, the cork's top 5 mm above it.
        Gesture::Press => vec![
            w(0.0, 0.016, 0.030, 0.0, 0.0, 2.0),
            w(0.0, 0.016, 0.0115, 0.0, 0.0, 1.0),
            w(0.0, 0.016, 0.0035, 0.0, 0.0, 1.0),
            w(0.0, 0.016, 0.030, 0.0, 0.0, 1.0),
        ],
        Gesture::Push => vec![
            w(0.0, -0.010, 0.014, 0.0, 0.0, 2.0),
            w(0.0, -0.010, 0.0, 0.0, 0.0, 0.8),
            w(0.0, 0.010, 0.0, 0.0, 0.0, 1.5),
            w(0.0, -0.010, 0.0, 0.0, 0.0, 1.0),
            w(0.0, -0.010, 0.030, 0.0, 0.0, 1.0),
        ],
    }
}

/// Runs one session in the scene and records it.
pub fn teach(setup: &Setup, session: &Session) -> Result<Outcome, TeachError> {
    if !(session.speed.is_finite() && session.speed > 0.0) {
        return Err(TeachError::Invalid {
            what: "speed",
            value: session.speed,
            why: "must be positive",
        });
    }
    let file = setup.scene.display().to_string();
    let template = tasl::support::input_file::read_text(
        tasl::support::input_file::FileKind::Xml,
        &setup.scene,
    )
    .map_err(|source| TeachError::Io {
        file: file.clone(),
        source,
    })?;
    let text = tasl::backends::scene_template::instantiate(
        &template,
        &file,
        &session.bottle.scene_values(),
    )?;
    let model = RobotModel::from_file(&setup.urdf).map_err(|e| TeachError::Urdf {
        file: setup.urdf.display().to_string(),
        message: e.to_string(),
    })?;
    let (home, task_frame) = hook_frames(&model)?;
    let tool = tool_from_urdf(
        &model,
        &UrdfTool {
            sensor_link: "tool0",
            touching_link: "opener",
            offset: Vector3::zeros(),
            radius: 0.001,
            tool: Some((TOOL_MASS, Vector3::from(TOOL_COM))),
            channel: "ft",
        },
        FtNoise {
            force_std: setup.ft_noise[0],
            torque_std: setup.ft_noise[1],
            seed: session.seed,
            ..FtNoise::default()
        },
    )?;
    let start = Isometry3::from_parts(
        Translation3::from(home.translation.vector + session.start_offset),
        home.rotation,
    );
    let mut teacher = Teacher::new(
        &text,
        &file,
        &MujocoWorld::scene_dir(&setup.scene),
        TeachingTool { tool, task_frame },
        setup.wrist.clone(),
        start,
    )?;
    let mouth = teacher.world().body_pose(MOUTH_BODY)?;
    let site = teacher.world().site_pose(CONTACT_SITE)?.translation.vector;
    let hinge = teacher.world().scene_joint_address(CORK_HINGE)?;
    // The tool level in the mouth frame: blade along +y, tooth down the bottle's axis.
    let level = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0),
    ));
    let site_b = mouth.inverse_transform_point(&site.into()).coords;
    let fulcrum = Vector3::from(FULCRUM);
    // The hook in the mouth frame and the tool's orientation in the world, for a reference.
    let pose_of = |hook_b: &Vector3<f64>, lever: f64, press: f64, blend: f64| {
        let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), lever);
        // The press moves the whole tool along its blade (mouth +y when level).
        let p = hook_b + turn * (Vector3::new(0.0, press, 0.0) - fulcrum) + fulcrum;
        let target = mouth.rotation * turn * level;
        let r = start.rotation.slerp(&target, blend);
        Isometry3::from_parts(Translation3::from(mouth * nalgebra::Point3::from(p)), r)
    };

    // Settle in the start pose, then balance the sensor (the paper's tare).
    teacher.command(&start)?;
    let h = teacher.timestep();
    for _ in 0..((0.3 / h).round() as usize) {
        teacher.step()?;
    }
    teacher.tare()?;
    let [jitter, drift, drift_time, orient] = setup.tracker;
    let mut recorder = DemoRecorder::new(
        setup.rate_hz,
        Tracker::new(
            jitter,
            drift,
            drift_time,
            orient,
            session.seed ^ 0x7472_6163_6B65_7201,
        ),
    );

    let plan = waypoints(session);
    let mut points = vec![(
        mouth
            .inverse_transform_point(&start.translation.vector.into())
            .coords,
        0.0,
        0.0,
    )];
    let mut ends = Vec::new();
    let mut t_end = 0.0;
    for w in &plan {
        points.push((site_b + w.hook, w.lever, w.press));
        t_end += w.duration / session.speed;
        ends.push(t_end);
    }
    let first = ends[0];
    let reference = |t: f64| -> (Vector3<f64>, f64, f64) {
        let mut t0 = 0.0;
        for (i, &t1) in ends.iter().enumerate() {
            if t < t1 {
                let u = (t - t0) / (t1 - t0);
                let (a, b) = (&points[i], &points[i + 1]);
                return (
                    a.0 + (b.0 - a.0) * u,
                    a.1 + (b.1 - a.1) * u,
                    a.2 + (b.2 - a.2) * u,
                );
            }
            t0 = t1;
        }
        *points.last().expect("the plan has points")
    };
    // Critically damped second-order smoothing of (hook, lever, press).
    let (mut x, mut v) = ((points[0].0, 0.0, 0.0), (Vector3::zeros(), 0.0, 0.0));
    let tau = HAND_SMOOTHING;
    let (mut cork_max, mut max_force) = (f64::NEG_INFINITY, 0.0f64);
    let steps = ((t_end + 1.0) / h).round() as usize;
    recorder.sample(&teacher)?;
    for k in 0..steps {
        let t = k as f64 * h;
        let (rp, ra, rd) = reference(t);
        let acc_p = (rp - x.0) / (tau * tau) - v.0 * (2.0 / tau);
        let acc_a = (ra - x.1) / (tau * tau) - v.1 * (2.0 / tau);
        let acc_d = (rd - x.2) / (tau * tau) - v.2 * (2.0 / tau);
        v.0 += acc_p * h;
        v.1 += acc_a * h;
        v.2 += acc_d * h;
        x.0 += v.0 * h;
        x.1 += v.1 * h;
        x.2 += v.2 * h;
        let blend = (t / first).clamp(0.0, 1.0);
        teacher.command(&pose_of(&x.0, x.1, x.2, blend))?;
        teacher.step()?;
        recorder.sample(&teacher)?;
        cork_max = cork_max.max(teacher.world().qpos_at(hinge));
        max_force = max_force.max(teacher.wrench()?.force.norm());
    }
    let mut demonstration = recorder.finish(&format!("bottle session seed {}", session.seed));
    compensate_weight(&mut demonstration, &task_frame, &start.rotation);
    Ok(Outcome {
        demonstration,
        cork_max,
        cork_final: teacher.world().qpos_at(hinge),
        max_force,
        contact_site: site,
    })
}
