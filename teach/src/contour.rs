//! The contour-following teacher of seed 002, section V.B: a simulated hand moves the bearing
//! tool of `urdf/ur5e_bearing.urdf` in `tasks/scenes/contour.xml` — approach, first contact just
//! before the contour section, follow the section pressing the bearing against it
//! through the hand's compliant wrist, retract — while a tracker and the tool's F/T sensor
//! record a demonstration. The same strokes, done wrong on purpose, test the scene's success
//! detectors (coverage of the section, the workpiece not dragged).
//!
//! The hand never sees a controller: it commands where it holds the task frame (the bearing
//! centre) along a path planned from the true workpiece pose, and the contact pushes the tool
//! off that path as far as the wrist's springs let it. The normal force is the wrist's
//! stiffness times how far inside the contour the hand aims.
use crate::{DemoRecorder, Teacher, TeachingTool, Tracker, Wrist};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use tasl::backends::mujoco::{tool_from_urdf, FtNoise, MujocoError, MujocoWorld, UrdfTool};
use tasl::lfd::Demonstration;
use tasl::robot::{JointKind, RobotModel};
use tasl::support::random::SplitMix64;

/// Radius of the workpiece's contour (the disk), m.
pub const CONTOUR_RADIUS: f64 = 0.08;
/// Radius of the bearing (a ball) whose centre is the task frame, m.
pub const BEARING_RADIUS: f64 = 0.011;
/// Height of the contour's mid-plane above the workpiece's origin (the mat's top), m.
pub const CONTOUR_MID_HEIGHT: f64 = 0.023;
/// Height of the mat's top in the world, m (the workpiece's origin lies on it).
pub const MAT_TOP: f64 = 0.2;
/// Start and end of the section to follow, angles about the disk's axis from its x axis, rad.
pub const SECTION: [f64; 2] = [-PI / 4.0, PI / 4.0];
/// Where the first contact is, before the section starts (so that a contact point seen 5 mm
/// off still starts before the section), rad.
pub const FIRST_CONTACT: f64 = -52.0 * PI / 180.0;
/// Number of touch-sensor sites along the section (`touch_00` …), at the centres of equal bins.
pub const SECTION_SITES: usize = 20;
/// A site counts as followed when its touch sensor read at least this normal force, N.
pub const TOUCH_THRESHOLD: f64 = 1.0;
/// The workpiece counts as dragged when it moved farther than this from where it lay, m.
pub const DRAG_THRESHOLD: f64 = 0.005;
/// Where the teacher starts: the robot's task frame at the execution task's initial joint
/// positions `[0, -1.57, 1.57, -1.57, -1.57, 0]`, to 0.02 mm (`tasl urdf
/// urdf/ur5e_bearing.urdf --fk --frame bearing`), m: the bearing 0.12 m below the flange.
pub const ROBOT_START: [f64; 3] = [-0.492079, -0.133459, 0.367821];
/// Default workpiece position in the scene (`wp_x`, `wp_y`), m.
pub const DEFAULT_WORKPIECE: [f64; 2] = [-0.585, -0.04];
/// Mass of the sensed tool (the bearing and its holder), kg, as the task's `tool mass` clause
/// declares it.
pub const TOOL_MASS: f64 = 0.5;
/// Centre of mass of the sensed tool in the flange frame, m.
pub const TOOL_COM: [f64; 3] = [0.0, 0.0, 0.06];

/// Where the workpiece lies: the scene's `wp_x`, `wp_y` (m) and `wp_yaw` (degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// World x of the disk's axis, m.
    pub x: f64,
    /// World y of the disk's axis, m.
    pub y: f64,
    /// Rotation about the vertical, rad.
    pub yaw: f64,
}

impl Default for Placement {
    /// The scene's defaults.
    fn default() -> Self {
        Placement {
            x: DEFAULT_WORKPIECE[0],
            y: DEFAULT_WORKPIECE[1],
            yaw: 0.0,
        }
    }
}

impl Placement {
    /// The scene placeholders' values, for [`tasl::backends::mujoco::instantiate_scene`].
    pub fn scene_values(&self) -> Vec<(String, String)> {
        vec![
            ("wp_x".into(), format!("{:.6}", self.x)),
            ("wp_y".into(), format!("{:.6}", self.y)),
            ("wp_yaw".into(), format!("{:.6}", self.yaw.to_degrees())),
        ]
    }

    /// The bearing centre's position touching the contour at `angle` (section angles, in the
    /// workpiece's frame), `inside` m closer to the axis than touching, at the contour's
    /// mid-height plus `dz`.
    pub fn on_contour(&self, angle: f64, inside: f64, dz: f64) -> Vector3<f64> {
        let a = angle + self.yaw;
        let r = CONTOUR_RADIUS + BEARING_RADIUS - inside;
        Vector3::new(
            self.x + r * a.cos(),
            self.y + r * a.sin(),
            MAT_TOP + CONTOUR_MID_HEIGHT + dz,
        )
    }

    /// Where the task frame is at the first contact: the scene's `first_contact` site.
    pub fn first_contact(&self) -> Vector3<f64> {
        self.on_contour(FIRST_CONTACT, 0.0, 0.0)
    }

    /// The outward normal of the contour at section angle `angle`, in the world.
    pub fn outward(&self, angle: f64) -> Vector3<f64> {
        let a = angle + self.yaw;
        Vector3::new(a.cos(), a.sin(), 0.0)
    }
}

/// How the hand does one demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Stroke {
    /// The normal force the hand pushes with along the section (through the wrist), N.
    pub normal_force: f64,
    /// Mean speed along the section, m/s.
    pub speed: f64,
    /// Duration of the approach from the start to the pre-contact point, s.
    pub approach_time: f64,
    /// Where the hand starts, relative to [`ROBOT_START`], m.
    pub start_offset: Vector3<f64>,
    /// The hand path's offset from the contour, outward, m (0: it follows the contour; a
    /// stroke that misses it has a positive offset).
    pub radial_offset: f64,
    /// Height of the bearing above the contour's mid-plane, m.
    pub height_offset: f64,
    /// How far past the section's end the hand follows before it retracts, rad.
    pub overrun: f64,
    /// A constant tilt of the tool about the world x and y axes, rad.
    pub tilt: [f64; 2],
    /// Amplitude of the hand's slow radial and vertical wobble, m.
    pub wobble: f64,
    /// Phase of the wobble, rad.
    pub wobble_phase: f64,
}

impl Default for Stroke {
    /// A calm, central demonstration: 8 N, 25 mm/s.
    fn default() -> Self {
        Stroke {
            normal_force: 8.0,
            speed: 0.025,
            approach_time: 2.5,
            start_offset: Vector3::zeros(),
            radial_offset: 0.0,
            height_offset: 0.0,
            overrun: 6f64.to_radians(),
            tilt: [0.0, 0.0],
            wobble: 0.0,
            wobble_phase: 0.0,
        }
    }
}

/// The sensor noise of a demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensing {
    /// Tracker: white jitter of the position, m.
    pub tracker_jitter: f64,
    /// Tracker: standard deviation of the slow position error, m.
    pub tracker_drift: f64,
    /// Tracker: correlation time of the slow error, s.
    pub tracker_drift_time: f64,
    /// Tracker: orientation jitter, rad.
    pub tracker_orientation: f64,
    /// F/T white noise per sample on each force axis, N.
    pub force_std: f64,
    /// F/T white noise per sample on each moment axis, N·m.
    pub torque_std: f64,
    /// Samples recorded per second.
    pub rate: f64,
    /// Seed of the tracker and the F/T noise.
    pub seed: u64,
}

impl Default for Sensing {
    /// An HTC-Vive-like tracker (0.5 mm jitter, a slow 2 mm error with a 10 s correlation time:
    /// over one demonstration mostly an offset, as the Vive's error is mostly a smooth
    /// distortion of its tracking volume; 0.1° orientation jitter) and F/T white noise well below the paper's contact thresholds
    /// (0.15 N, 0.0015 N·m per axis against 0.9 N and 0.01 N·m), sampled at 100 Hz.
    fn default() -> Self {
        Sensing {
            tracker_jitter: 0.0005,
            tracker_drift: 0.002,
            tracker_drift_time: 10.0,
            tracker_orientation: 0.1f64.to_radians(),
            force_std: 0.02,
            torque_std: 0.0007,
            rate: 100.0,
            seed: 0,
        }
    }
}

/// What one stroke did: the recorded demonstration and the detectors' measurements, read
/// from the simulation (exact, not through the noisy sensors).
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The demonstration as the tracker and the F/T sensor recorded it.
    pub demonstration: Demonstration,
    /// The largest reading of each section site's touch sensor, N.
    pub touch_max: Vec<f64>,
    /// The workpiece's largest displacement from where it lay, m.
    pub displacement_max: f64,
    /// The largest exact contact force on the tool (the F/T sensor without noise, minus its
    /// reading in free space before the stroke), N.
    pub force_max: f64,
}

impl Outcome {
    /// The fraction of the section's sites touched with at least [`TOUCH_THRESHOLD`].
    pub fn coverage(&self) -> f64 {
        let touched = self
            .touch_max
            .iter()
            .filter(|&&f| f >= TOUCH_THRESHOLD)
            .count();
        touched as f64 / self.touch_max.len().max(1) as f64
    }

    /// True when the workpiece moved farther than [`DRAG_THRESHOLD`].
    pub fn dragged(&self) -> bool {
        self.displacement_max > DRAG_THRESHOLD
    }

    /// Success as the sweep counts it: every section site touched (the contact spanned at
    /// least 95 % of the section) and the workpiece not dragged.
    pub fn success(&self) -> bool {
        self.coverage() >= 1.0 && !self.dragged()
    }
}

/// The scene file, the tool URDF and the hand: everything a stroke needs but its choices.
#[derive(Clone, Debug)]
pub struct Setup {
    /// `tasks/scenes/contour.xml`.
    pub scene: PathBuf,
    /// `urdf/ur5e_bearing.urdf`.
    pub urdf: PathBuf,
    /// The hand's compliance.
    pub wrist: Wrist,
}

impl Setup {
    /// The shipped files, relative to the repository root `root`, and the default wrist.
    pub fn shipped(root: &Path) -> Setup {
        Setup {
            scene: root.join("tasks/scenes/contour.xml"),
            urdf: root.join("urdf/ur5e_bearing.urdf"),
            wrist: Wrist::default(),
        }
    }
}

/// The task frame's orientation at [`ROBOT_START`]: the tool pointing down, its x axis along
/// the world y axis (the UR5e's flange at the task's initial joint positions).
pub fn start_rotation() -> UnitQuaternion<f64> {
    let m = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// Minimum-jerk progress 0 → 1 over u ∈ [0, 1].
fn smooth(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// Duration of the retract, s.
const RETRACT: f64 = 1.2;
/// How long before the follow ends the retract starts, s.
const OVERLAP: f64 = 0.7;

/// The hand's plan: where it holds the task frame at time t.
struct Plan {
    start: Vector3<f64>,
    pre: Vector3<f64>,
    placement: Placement,
    stroke: Stroke,
    /// How far inside the contour the hand aims while following, m.
    inside: f64,
    rotation: UnitQuaternion<f64>,
    /// How much higher the hand holds the task frame than where it should be, m.
    lift: f64,
    /// Ends of the phases: rest, approach, press in, dwell, follow, retract, hold.
    t: [f64; 7],
}

impl Plan {
    fn new(placement: Placement, stroke: &Stroke, stiffness: f64) -> Plan {
        let start = Vector3::from(ROBOT_START) + stroke.start_offset;
        let dz = stroke.height_offset;
        let pre = placement.on_contour(FIRST_CONTACT, -0.03 - stroke.radial_offset, dz);
        let inside = stroke.normal_force / stiffness - stroke.radial_offset;
        let arc = (SECTION[1] + stroke.overrun - FIRST_CONTACT) * (CONTOUR_RADIUS + BEARING_RADIUS);
        // A minimum-jerk move's mean speed is its distance over its duration.
        let follow = arc / stroke.speed.max(1e-3);
        let mut t = [
            0.3,
            stroke.approach_time,
            1.2,
            0.3,
            follow,
            RETRACT - OVERLAP,
            0.4,
        ];
        for k in 1..t.len() {
            t[k] += t[k - 1];
        }
        let tilt = UnitQuaternion::from_euler_angles(stroke.tilt[0], stroke.tilt[1], 0.0);
        Plan {
            start,
            pre,
            placement,
            stroke: stroke.clone(),
            inside,
            rotation: tilt * start_rotation(),
            lift: 0.0,
            t,
        }
    }

    fn duration(&self) -> f64 {
        self.t[6]
    }

    /// The angle along the contour while following (minimum jerk from the first contact to
    /// past the section's end).
    fn angle(&self, time: f64) -> f64 {
        let span = SECTION[1] + self.stroke.overrun - FIRST_CONTACT;
        FIRST_CONTACT + span * smooth((time - self.t[3]) / (self.t[4] - self.t[3]))
    }

    fn target(&self, time: f64) -> Isometry3<f64> {
        let dz = self.stroke.height_offset;
        let p = self.placement;
        let wobble = |f: f64| {
            self.stroke.wobble * (std::f64::consts::TAU * f * time + self.stroke.wobble_phase).sin()
        };
        let position = if time < self.t[0] {
            self.start
        } else if time < self.t[1] {
            let s = smooth((time - self.t[0]) / (self.t[1] - self.t[0]));
            // Down first, then across: the height leads, so the bearing stays clear of the
            // workpiece's top on the way.
            let sz = smooth(((time - self.t[0]) / (self.t[1] - self.t[0]) * 1.25).min(1.0));
            let xy = self.start + s * (self.pre - self.start);
            Vector3::new(xy.x, xy.y, self.start.z + sz * (self.pre.z - self.start.z))
        } else if time < self.t[2] {
            let s = smooth((time - self.t[1]) / (self.t[2] - self.t[1]));
            let contact = p.on_contour(FIRST_CONTACT, self.inside, dz);
            self.pre + s * (contact - self.pre)
        } else {
            // Along the contour, then away from it and up; the retract starts before the
            // follow has stopped, so the hand never stands still in contact.
            let a = self.angle(time);
            let s = smooth((time - (self.t[4] - OVERLAP)) / RETRACT);
            let inside = self.inside + wobble(0.3) * (1.0 - s) - 0.04 * s;
            p.on_contour(a, inside, dz) + Vector3::new(0.0, 0.0, 0.5 * wobble(0.21) + 0.05 * s)
        };
        let position = position + Vector3::new(0.0, 0.0, self.lift);
        Isometry3::from_parts(Translation3::from(position), self.rotation)
    }
}

/// The F/T channel of the teaching tool (the execution task's `wrench` input).
pub const CHANNEL: &str = "ft";

/// The pose of link `to` in link `from`'s frame, through fixed joints only (the task frame in
/// the sensor frame).
fn rigid_offset(model: &RobotModel, from: &str, to: &str) -> Result<Isometry3<f64>, MujocoError> {
    let index = |name: &str| {
        model.link_index(name).ok_or_else(|| MujocoError::NotFound {
            what: "link",
            name: name.to_string(),
            hint: format!(" in {}", model.source()),
        })
    };
    let (from, mut link) = (index(from)?, index(to)?);
    let mut pose = Isometry3::identity();
    while link != from {
        let joint = model
            .parent_joint(link)
            .map(|j| &model.joints()[j])
            .filter(|j| j.kind == JointKind::Fixed)
            .ok_or_else(|| MujocoError::Scene {
                file: model.source().to_string(),
                message: "the task frame is not rigidly attached to the sensor link".into(),
            })?;
        pose = joint.origin * pose;
        link = joint.parent;
    }
    Ok(pose)
}

/// The scene text of `setup` for `placement`.
fn scene_text(setup: &Setup, placement: Placement) -> Result<String, MujocoError> {
    let file = setup.scene.display().to_string();
    let text = tasl::support::input_file::read_text(
        tasl::support::input_file::FileKind::Xml,
        &setup.scene,
    )
    .map_err(|e| MujocoError::Scene {
        file: file.clone(),
        message: format!("cannot read: {e}"),
    })?;
    tasl::backends::scene_template::instantiate(&text, &file, &placement.scene_values()).map_err(
        |e| MujocoError::Scene {
            file,
            message: e.to_string(),
        },
    )
}

/// The bearing tool of `setup.urdf` beyond the flange `tool0`, with the task frame `bearing`
/// and the execution task's tool mass, sensed with `noise`.
pub fn teaching_tool(setup: &Setup, noise: FtNoise) -> Result<TeachingTool, MujocoError> {
    let model = RobotModel::from_file(&setup.urdf).map_err(|e| MujocoError::Scene {
        file: setup.urdf.display().to_string(),
        message: e.to_string(),
    })?;
    let tool = tool_from_urdf(
        &model,
        &UrdfTool {
            sensor_link: "tool0",
            touching_link: "bearing",
            offset: Vector3::zeros(),
            // The URDF's bearing ball is the contact; the clause's sphere only has to exist.
            radius: 0.001,
            tool: Some((TOOL_MASS, Vector3::from(TOOL_COM))),
            channel: CHANNEL,
        },
        noise,
    )?;
    Ok(TeachingTool {
        tool,
        task_frame: rigid_offset(&model, "tool0", "bearing")?,
    })
}

/// The bearing's stiffness against the hand's path: the wrist's translational spring in series
/// with its rotational spring acting through the bearing's lever arm below the flange, N/m.
pub fn hand_stiffness(wrist: &Wrist, lever: f64) -> f64 {
    1.0 / (1.0 / wrist.stiffness + lever * lever / wrist.rotational_stiffness)
}

/// Loads the scene for `placement` and the teaching tool, and performs `stroke` with the
/// sensors of `sensing`: the demonstration and what the detectors measured.
pub fn perform(
    setup: &Setup,
    placement: Placement,
    stroke: &Stroke,
    sensing: &Sensing,
) -> Result<Outcome, MujocoError> {
    let text = scene_text(setup, placement)?;
    let noise = FtNoise {
        force_std: sensing.force_std,
        torque_std: sensing.torque_std,
        seed: sensing.seed.wrapping_mul(2).wrapping_add(1),
        ..FtNoise::default()
    };
    let tool = teaching_tool(setup, noise)?;
    let lever = tool.task_frame.translation.vector.norm();
    let mut plan = Plan::new(placement, stroke, hand_stiffness(&setup.wrist, lever));
    // The tool's weight sags the wrist springs: the hand holds it that much higher.
    plan.lift = TOOL_MASS * 9.81 / setup.wrist.stiffness;
    let dir = MujocoWorld::scene_dir(&setup.scene);
    let file = setup.scene.display().to_string();
    let mut teacher = Teacher::new(
        &text,
        &file,
        &dir,
        tool,
        setup.wrist.clone(),
        plan.target(0.0),
    )?;
    let mut touch = Vec::with_capacity(SECTION_SITES);
    for k in 0..SECTION_SITES {
        touch.push(teacher.world().sensor_address(&format!("touch_{k:02}"))?);
    }
    let workpiece = teacher.world().body_id("workpiece")?;
    let tracker = Tracker::new(
        sensing.tracker_jitter,
        sensing.tracker_drift,
        sensing.tracker_drift_time,
        sensing.tracker_orientation,
        sensing.seed,
    );
    let mut recorder = DemoRecorder::new(sensing.rate, tracker);
    // Settle in the hand, then balance the sensor, as before every demonstration.
    teacher.command(&plan.target(0.0))?;
    while teacher.time() < 0.3 {
        teacher.step()?;
    }
    teacher.tare()?;
    let unloaded = teacher.world().wrench_exact(CHANNEL)?.force;
    let rest = teacher.world().body_pose_at(workpiece).translation.vector;
    let t0 = teacher.time();
    let mut touch_max = vec![0.0f64; SECTION_SITES];
    let (mut displacement_max, mut force_max) = (0.0f64, 0.0f64);
    while teacher.time() - t0 < plan.duration() {
        teacher.command(&plan.target(teacher.time() - t0))?;
        teacher.step()?;
        recorder.sample(&teacher)?;
        for (m, &a) in touch_max.iter_mut().zip(&touch) {
            *m = m.max(teacher.world().sensor_values(a)[0]);
        }
        let at = teacher.world().body_pose_at(workpiece).translation.vector;
        displacement_max = displacement_max.max((at - rest).norm());
        let load = teacher.world().wrench_exact(CHANNEL)?.force - unloaded;
        force_max = force_max.max(load.norm());
    }
    Ok(Outcome {
        demonstration: recorder.finish(&format!("contour teacher seed {}", sensing.seed)),
        touch_max,
        displacement_max,
        force_max,
    })
}

/// The `count` demonstrations of a teaching session with seed `seed`, as a person would give
/// them: the workpiece put down in different places (±40 mm, ±1.5° of yaw: the paper's "low
/// variability in the orientation"), and each stroke a little different (8.5–11 N, 20–35 mm/s,
/// ±3 mm in height, ±1.5° of tilt, a 1 mm wobble, a start within ±20 mm, 10–14° past the
/// section's end).
pub fn session(seed: u64, count: usize) -> Vec<(Placement, Stroke, Sensing)> {
    let mut c = SplitMix64::new(seed ^ 0xC0_4710_0F01);
    (0..count)
        .map(|k| {
            let placement = Placement {
                x: DEFAULT_WORKPIECE[0] + c.range(-0.04, 0.04),
                y: DEFAULT_WORKPIECE[1] + c.range(-0.04, 0.04),
                yaw: c.range(-1.5, 1.5).to_radians(),
            };
            let stroke = Stroke {
                normal_force: c.range(8.5, 11.0),
                speed: c.range(0.020, 0.035),
                approach_time: c.range(2.0, 3.0),
                start_offset: Vector3::new(
                    c.range(-0.02, 0.02),
                    c.range(-0.02, 0.02),
                    c.range(-0.02, 0.02),
                ),
                radial_offset: 0.0,
                height_offset: c.range(-0.003, 0.003),
                overrun: c.range(10.0, 14.0).to_radians(),
                tilt: [
                    c.range(-1.5, 1.5).to_radians(),
                    c.range(-1.5, 1.5).to_radians(),
                ],
                wobble: 0.001,
                wobble_phase: c.range(0.0, std::f64::consts::TAU),
            };
            let sensing = Sensing {
                seed: seed.wrapping_mul(1000).wrapping_add(k as u64),
                ..Sensing::default()
            };
            (placement, stroke, sensing)
        })
        .collect()
}
