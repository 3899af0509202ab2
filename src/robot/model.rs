//! The robot model: URDF loading, validation and the kinematic tree.
use super::error::UrdfError;
use super::suggest;
use super::xml_checks;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Joint type, as in the URDF `type` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, between position limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
    /// Six degrees of freedom (not supported by the kinematics).
    Floating,
    /// Motion in a plane (not supported by the kinematics).
    Planar,
}

impl JointKind {
    /// The URDF spelling (`"revolute"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
            JointKind::Floating => "floating",
            JointKind::Planar => "planar",
        }
    }

    /// One-degree-of-freedom joint that the kinematics handles (revolute, continuous, prismatic).
    pub(crate) fn is_single_dof(self) -> bool {
        matches!(
            self,
            JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic
        )
    }

    /// Rotational one-DOF joint (revolute or continuous).
    pub(crate) fn is_rotational(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

impl std::fmt::Display for JointKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Limits of a joint. `None` means "no limit given".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m); always `Some` for revolute and prismatic joints.
    pub lower: Option<f64>,
    /// Upper position limit; always `Some` for revolute and prismatic joints.
    pub upper: Option<f64>,
    /// Velocity limit (> 0); an absent or zero URDF value is `None`.
    pub velocity: Option<f64>,
    /// Effort limit, if given.
    pub effort: Option<f64>,
}

/// A mimic relation `θ = multiplier · θ_leader + offset`, resolved to an independent leader.
///
/// Chains (a mimic of a mimic) are resolved at load time by composing the affine maps, so
/// `leader` is always an independent joint; cycles are rejected.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Index (into [`RobotModel::joints`]) of the independent joint that drives this one.
    pub leader: usize,
    /// Factor on the leader's position.
    pub multiplier: f64,
    /// Offset added (rad or m).
    pub offset: f64,
}

/// Mass properties of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// Mass in kg.
    pub mass: f64,
    /// Pose of the centre-of-mass frame in the link frame.
    pub origin: Isometry3<f64>,
    /// Inertia tensor about the centre of mass, in the centre-of-mass frame (symmetric).
    pub inertia: Matrix3<f64>,
}

/// Collision geometry shape.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A box centred on its frame.
    Box {
        /// Side lengths along x, y, z (m).
        size: Vector3<f64>,
    },
    /// A cylinder along z, centred on its frame.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// A capsule along z, centred on its frame.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m).
        length: f64,
    },
    /// A sphere centred on its frame.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A mesh file.
    Mesh {
        /// The URDF `filename`, unresolved (may be `package://...`).
        filename: String,
        /// Scale along x, y, z, if given.
        scale: Option<Vector3<f64>>,
    },
}

/// One collision element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// The URDF `name` attribute, if any.
    pub name: Option<String>,
    /// Pose of the geometry in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub geometry: Geometry,
}

/// A link of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// `None` when the URDF has no `<inertial>`.
    pub inertial: Option<Inertial>,
    /// Collision elements, in file order.
    pub collisions: Vec<Collision>,
}

/// A joint of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Index of the parent link in [`RobotModel::links`].
    pub parent: usize,
    /// Index of the child link in [`RobotModel::links`].
    pub child: usize,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`; rpy is fixed-axis
    /// roll-pitch-yaw, R = Rz(yaw)·Ry(pitch)·Rx(roll)).
    pub origin: Isometry3<f64>,
    /// Joint axis in the joint frame; unit length for movable joints (normalized on load).
    pub axis: Vector3<f64>,
    /// Limits from `<limit>`.
    pub limits: JointLimits,
    /// The `<mimic>` relation, resolved to an independent leader.
    pub mimic: Option<Mimic>,
}

/// A validated kinematic tree loaded from a URDF.
///
/// Ordering invariants: `links()[0]` is the root; joints are in depth-first (topological)
/// order and `joints()[k].child == k + 1`, so every parent comes before its children.
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub(crate) name: String,
    pub(crate) source: String,
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) independent: Vec<usize>,
    pub(crate) column: Vec<Option<usize>>,
    pub(crate) warnings: Vec<String>,
}

impl RobotModel {
    /// Reads and validates a URDF file. Errors name the file as given.
    pub fn from_file(path: impl AsRef<Path>) -> Result<RobotModel, UrdfError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Xml, path)
                .map_err(|source| UrdfError::Io {
                    file: file.clone(),
                    source,
                })?;
        RobotModel::from_str(&text, &file)
    }

    /// Parses and validates URDF text; `source_name` is used in error messages.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, source_name: &str) -> Result<RobotModel, UrdfError> {
        Loader {
            file: source_name.to_string(),
            warnings: Vec::new(),
        }
        .load(text)
    }

    /// The `<robot name=..>`.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The file or source name given when loading.
    pub fn source(&self) -> &str {
        &self.source
    }
    /// All links; index 0 is the root.
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    /// All joints in topological order (`joints()[k].child == k + 1`).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// Index of the root link (always 0).
    pub fn root(&self) -> usize {
        0
    }
    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    /// The joint whose child is `link` (`None` for the root or an out-of-range index).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        (link >= 1 && link < self.links.len()).then(|| link - 1)
    }
    /// Joint indices of the independent joints: revolute, continuous and prismatic joints
    /// that are not mimic joints, in tree order. This is the column order of `q` and of
    /// Jacobians everywhere.
    pub fn independent_joints(&self) -> &[usize] {
        &self.independent
    }
    /// Number of independent joints.
    pub fn dof(&self) -> usize {
        self.independent.len()
    }
    /// Column (position in [`independent_joints`](Self::independent_joints)) of joint `joint`,
    /// `None` if it is not independent.
    pub fn column(&self, joint: usize) -> Option<usize> {
        self.column.get(joint).copied().flatten()
    }
    /// Non-fatal remarks collected while loading (absent velocity limits, normalized axes, ...).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
    /// A "did you mean" suggestion among the link names.
    pub fn suggest_link(&self, name: &str) -> Option<&str> {
        suggest(name, self.links.iter().map(|l| l.name.as_str()))
    }
}

/// What the raw XML says that urdf-rs hides (it defaults missing `<limit>`s to zeros).
#[derive(Default)]
struct JointScan {
    has_limit: bool,
    has_lower: bool,
    has_upper: bool,
    has_velocity: bool,
    has_effort: bool,
}

struct Scan {
    patched: String,
    joints: HashMap<String, JointScan>,
    has_inertial: HashMap<String, bool>,
}

struct RawJoint {
    name: String,
    kind: JointKind,
    parent: usize,
    child: usize,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    limits: JointLimits,
    mimic: Option<(String, f64, f64)>,
}

struct Loader {
    file: String,
    warnings: Vec<String>,
}

fn child_elements(e: &xml::Element) -> impl Iterator<Item = &xml::Element> {
    e.children.iter().filter_map(|c| match c {
        xml::Xml::ElementNode(e) => Some(e),
        _ => None,
    })
}

impl Loader {
    fn malformed(&self, message: String) -> UrdfError {
        UrdfError::Malformed {
            file: self.file.clone(),
            message,
        }
    }

    /// Structural checks on the raw XML with messages naming the element, plus the facts
    /// urdf-rs loses. Also patches `<limit>` without `velocity` (which urdf-rs rejects with
    /// an anonymous "missing field" error) to `velocity="0"`, which we read as "no limit".
    fn prescan(&mut self, text: &str) -> Result<Scan, UrdfError> {
        // A UTF-8 byte-order mark (files saved by some Windows exporters) is not XML.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if let Some(line) = xml_checks::too_deep(text) {
            return Err(UrdfError::Xml {
                file: self.file.clone(),
                message: format!(
                    "line {line}: elements nested more than {} deep; a URDF nests about five",
                    xml_checks::MAX_XML_DEPTH
                ),
            });
        }
        let mut root: xml::Element =
            text.parse()
                .map_err(|e: xml::BuilderError| UrdfError::Xml {
                    file: self.file.clone(),
                    message: e.to_string(),
                })?;
        if root.name != "robot" {
            return Err(self.malformed(format!(
                "the top-level element is <{}>, expected <robot>",
                root.name
            )));
        }
        xml_checks::normalize_whitespace(&mut root);
        let dropped = xml_checks::drop_meshes_without_filename(&mut root);
        self.warnings.extend(dropped);
        if let Some(x) = xml_checks::find_xacro_element(&root, "<robot>") {
            return Err(self.malformed(format!(
                "the file contains the xacro macro element {x}; it is an unexpanded xacro file: run `xacro` on it first and load the resulting URDF"
            )));
        }
        // urdf-rs (like urdfdom) reads `quat_xyzw` only from URDF 1.1 on; say so rather than
        // silently dropping a rotation.
        let version_1_1 = root
            .get_attribute("version", None)
            .and_then(|v| v.trim().split_once('.'))
            .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
            .is_some_and(|v| v >= (1, 1));
        let mut joints = HashMap::new();
        let mut has_inertial = HashMap::new();
        for c in root.children.iter_mut() {
            let xml::Xml::ElementNode(e) = c else {
                continue;
            };
            match e.name.as_str() {
                "link" => self.scan_link(e, version_1_1, &mut has_inertial)?,
                "joint" => self.scan_joint(e, version_1_1, &mut joints)?,
                _ => {}
            }
        }
        Ok(Scan {
            patched: root.to_string(),
            joints,
            has_inertial,
        })
    }

    /// The prescan of one `<link>`: its name, at most one `<inertial>` with a mass and a full
    /// inertia, and whether it has one.
    fn scan_link(
        &mut self,
        e: &xml::Element,
        version_1_1: bool,
        has_inertial: &mut HashMap<String, bool>,
    ) -> Result<(), UrdfError> {
        let Some(name) = e.get_attribute("name", None) else {
            return Err(self.malformed("a <link> has no name attribute".into()));
        };
        let name = name.to_string();
        xml_checks::at_most_one(e, "inertial", &format!("link '{name}'"))
            .and_then(|()| xml_checks::visuals_and_collisions(e, &name))
            .map_err(|m| self.malformed(m))?;
        if !version_1_1 {
            self.warn_quat(e, &format!("link '{name}'"));
        }
        if has_inertial.contains_key(&name) {
            return Err(UrdfError::DuplicateLink {
                file: self.file.clone(),
                link: name,
            });
        }
        let mut inertial = false;
        for sub in child_elements(e) {
            if sub.name == "inertial" {
                inertial = true;
                for (tag, attr) in [("mass", "value"), ("inertia", "ixx")] {
                    match sub.get_child(tag, None) {
                        None => {
                            return Err(self
                                .malformed(format!("<inertial> of link '{name}' has no <{tag}>")))
                        }
                        Some(m) => {
                            let attrs: &[&str] = if tag == "mass" {
                                &[attr]
                            } else {
                                &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
                            };
                            for a in attrs {
                                if m.get_attribute(a, None).is_none() {
                                    return Err(self.malformed(format!(
                                        "<{tag}> of link '{name}' has no {a} attribute"
                                    )));
                                }
                            }
                        }
                    }
                }
                xml_checks::inertial(sub, &name).map_err(|m| self.malformed(m))?;
            }
        }
        has_inertial.insert(name, inertial);
        Ok(())
    }

    /// The prescan of one `<joint>`: its name, type, parent and child, and what its `<limit>`
    /// says (patching an `<axis>` without xyz and a `<limit>` without velocity).
    fn scan_joint(
        &mut self,
        e: &mut xml::Element,
        version_1_1: bool,
        joints: &mut HashMap<String, JointScan>,
    ) -> Result<(), UrdfError> {
        let Some(name) = e.get_attribute("name", None) else {
            return Err(self.malformed("a <joint> has no name attribute".into()));
        };
        let name = name.to_string();
        if joints.contains_key(&name) {
            return Err(UrdfError::DuplicateJoint {
                file: self.file.clone(),
                joint: name,
            });
        }
        match e.get_attribute("type", None) {
            None => {
                return Err(
                    self.malformed(format!("joint '{name}' has no type attribute"))
                )
            }
            Some(
                "revolute" | "continuous" | "prismatic" | "fixed" | "floating"
                | "planar",
            ) => {}
            Some(t) => {
                return Err(self.malformed(format!(
                    "joint '{name}' has type '{t}'; expected one of revolute, continuous, prismatic, fixed, floating, planar"
                )))
            }
        }
        for tag in ["parent", "child"] {
            let ok = e
                .get_child(tag, None)
                .and_then(|p| p.get_attribute("link", None))
                .is_some();
            if !ok {
                return Err(self.malformed(format!("joint '{name}' has no <{tag} link=\"...\"/>")));
            }
        }
        if let Some(m) = e.get_child("mimic", None) {
            if m.get_attribute("joint", None).is_none() {
                return Err(
                    self.malformed(format!("<mimic> of joint '{name}' has no joint attribute"))
                );
            }
        }
        xml_checks::joint(e, &name).map_err(|m| self.malformed(m))?;
        if !version_1_1 {
            self.warn_quat(e, &format!("joint '{name}'"));
        }
        let mut scan = JointScan::default();
        for sub in e.children.iter_mut() {
            let xml::Xml::ElementNode(l) = sub else {
                continue;
            };
            if l.name == "axis" && l.get_attribute("xyz", None).is_none() {
                // urdfdom's default; urdf-rs would reject the element.
                self.warnings.push(format!(
                    "<axis> of joint '{name}' has no xyz attribute; using the default 1 0 0"
                ));
                l.set_attribute("xyz".into(), None, "1 0 0".into());
            }
            if l.name != "limit" {
                continue;
            }
            scan.has_limit = true;
            scan.has_lower = l.get_attribute("lower", None).is_some();
            scan.has_upper = l.get_attribute("upper", None).is_some();
            scan.has_effort = l.get_attribute("effort", None).is_some();
            scan.has_velocity = l.get_attribute("velocity", None).is_some();
            if !scan.has_velocity {
                l.set_attribute("velocity".into(), None, "0".into());
            }
        }
        joints.insert(name, scan);
        Ok(())
    }

    /// Warns about `quat_xyzw` on `e`'s own `<origin>` or on that of its direct children
    /// (`<inertial>`, `<visual>`, `<collision>`), which URDF before 1.1 ignores.
    fn warn_quat(&mut self, e: &xml::Element, owner: &str) {
        let mut holders = vec![e];
        holders.extend(child_elements(e));
        for h in holders {
            if let Some(o) = h.get_child("origin", None) {
                if o.get_attribute("quat_xyzw", None).is_some() {
                    self.warnings.push(format!(
                        "an <origin> of {owner} has quat_xyzw, which URDF before version 1.1 ignores (as urdfdom does); add version=\"1.1\" to <robot> to use it"
                    ));
                }
            }
        }
    }

    fn finite(&self, what: impl FnOnce() -> String, value: f64) -> Result<f64, UrdfError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(UrdfError::NonFinite {
                file: self.file.clone(),
                what: what(),
                value,
            })
        }
    }

    fn pose(&self, p: &urdf_rs::Pose, what: &str) -> Result<Isometry3<f64>, UrdfError> {
        for (i, v) in p.xyz.iter().enumerate() {
            self.finite(|| format!("origin xyz[{i}] of {what}"), *v)?;
        }
        for (i, v) in p.rpy.iter().enumerate() {
            self.finite(|| format!("origin rpy[{i}] of {what}"), *v)?;
        }
        Ok(Isometry3::from_parts(
            Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
            rpy_rotation(p.rpy[0], p.rpy[1], p.rpy[2]),
        ))
    }

    fn link(&self, l: &urdf_rs::Link, has_inertial: bool) -> Result<Link, UrdfError> {
        let name = &l.name;
        let inertial = if has_inertial {
            let i = &l.inertial;
            let mass = self.finite(|| format!("mass of link '{name}'"), i.mass.value)?;
            if mass < 0.0 {
                return Err(self.malformed(format!("link '{name}' has negative mass {mass}")));
            }
            let t = &i.inertia;
            for (n, v) in [
                ("ixx", t.ixx),
                ("ixy", t.ixy),
                ("ixz", t.ixz),
                ("iyy", t.iyy),
                ("iyz", t.iyz),
                ("izz", t.izz),
            ] {
                self.finite(|| format!("inertia {n} of link '{name}'"), v)?;
            }
            Some(Inertial {
                mass,
                origin: self.pose(&i.origin, &format!("the inertial of link '{name}'"))?,
                inertia: Matrix3::new(
                    t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
                ),
            })
        } else {
            None
        };
        let mut collisions = Vec::new();
        for c in &l.collision {
            let what = format!("collision geometry of link '{name}'");
            let origin = self.pose(&c.origin, &what)?;
            let v3 = |v: &urdf_rs::Vec3| -> Result<Vector3<f64>, UrdfError> {
                for x in v.iter() {
                    self.finite(|| what.clone(), *x)?;
                }
                Ok(Vector3::new(v[0], v[1], v[2]))
            };
            let geometry = match &c.geometry {
                urdf_rs::Geometry::Box { size } => Geometry::Box { size: v3(size)? },
                urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                    radius: self.finite(|| what.clone(), *radius)?,
                    length: self.finite(|| what.clone(), *length)?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                    radius: self.finite(|| what.clone(), *radius)?,
                    length: self.finite(|| what.clone(), *length)?,
                },
                urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                    radius: self.finite(|| what.clone(), *radius)?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => Geometry::Mesh {
                    filename: filename.clone(),
                    scale: scale.as_ref().map(v3).transpose()?,
                },
            };
            collisions.push(Collision {
                name: c.name.clone(),
                origin,
                geometry,
            });
        }
        Ok(Link {
            name: name.clone(),
            inertial,
            collisions,
        })
    }

    fn joint(
        &mut self,
        j: &urdf_rs::Joint,
        scan: &JointScan,
        link_index: &HashMap<&str, usize>,
    ) -> Result<RawJoint, UrdfError> {
        let name = j.name.clone();
        let file = self.file.clone();
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Floating => JointKind::Floating,
            urdf_rs::JointType::Planar => JointKind::Planar,
            // The prescan only lets the six URDF types through.
            urdf_rs::JointType::Spherical => {
                return Err(self.malformed(format!("joint '{name}' has type 'spherical'")))
            }
        };
        let hint = |n: &str| {
            suggest(n, link_index.keys().copied())
                .map(|s| format!("; did you mean '{s}'?"))
                .unwrap_or_default()
        };
        let parent =
            *link_index
                .get(j.parent.link.as_str())
                .ok_or_else(|| UrdfError::UnknownParent {
                    file: file.clone(),
                    joint: name.clone(),
                    link: j.parent.link.clone(),
                    hint: hint(&j.parent.link),
                })?;
        let child =
            *link_index
                .get(j.child.link.as_str())
                .ok_or_else(|| UrdfError::UnknownChild {
                    file: file.clone(),
                    joint: name.clone(),
                    link: j.child.link.clone(),
                    hint: hint(&j.child.link),
                })?;
        let origin = self.pose(&j.origin, &format!("joint '{name}'"))?;
        let mut axis = Vector3::from_row_slice(&j.axis.xyz[..]);
        for (i, v) in axis.iter().enumerate() {
            self.finite(|| format!("axis[{i}] of joint '{name}'"), *v)?;
        }
        if kind.is_single_dof() {
            let n = axis.norm();
            if n == 0.0 {
                return Err(UrdfError::ZeroAxis {
                    file,
                    joint: name,
                    kind: kind.to_string(),
                });
            }
            if (n - 1.0).abs() > 1e-12 {
                self.warnings
                    .push(format!("axis of joint '{name}' has length {n}; normalized"));
                axis /= n;
            }
        }

        let limits = self.joint_limits(&name, kind, scan, &j.limit)?;
        let mimic = self.joint_mimic(&name, kind, j.mimic.as_ref())?;
        Ok(RawJoint {
            name,
            kind,
            parent,
            child,
            origin,
            axis,
            limits,
            mimic,
        })
    }

    /// A joint's limits: the position bounds a revolute or prismatic joint must have, and the
    /// velocity and effort limits of a single-DOF joint, as the prescan found them.
    fn joint_limits(
        &mut self,
        name: &str,
        kind: JointKind,
        scan: &JointScan,
        lim: &urdf_rs::JointLimit,
    ) -> Result<JointLimits, UrdfError> {
        let mut limits = JointLimits::default();
        if matches!(kind, JointKind::Revolute | JointKind::Prismatic) {
            let detail = if !scan.has_limit {
                Some("there is no <limit> element")
            } else {
                None
            };
            // The URDF specification's default for a missing bound is 0 (urdfdom and Pinocchio
            // load such files); say so, since it is rarely what the author meant.
            for (has, bound) in [(scan.has_lower, "lower"), (scan.has_upper, "upper")] {
                if scan.has_limit && !has {
                    self.warnings.push(format!(
                        "joint '{name}': <limit> has no {bound} attribute; the URDF default 0 is used"
                    ));
                }
            }
            if let Some(detail) = detail {
                return Err(UrdfError::MissingLimits {
                    file: self.file.clone(),
                    joint: name.to_string(),
                    kind: kind.to_string(),
                    detail: detail.into(),
                });
            }
            let lower = self.finite(|| format!("lower limit of joint '{name}'"), lim.lower)?;
            let upper = self.finite(|| format!("upper limit of joint '{name}'"), lim.upper)?;
            if lower > upper {
                return Err(UrdfError::LowerAboveUpper {
                    file: self.file.clone(),
                    joint: name.to_string(),
                    lower,
                    upper,
                });
            }
            limits.lower = Some(lower);
            limits.upper = Some(upper);
        }
        if kind.is_single_dof() {
            if scan.has_velocity {
                let v =
                    self.finite(|| format!("velocity limit of joint '{name}'"), lim.velocity)?;
                if v < 0.0 {
                    return Err(UrdfError::NegativeLimit {
                        file: self.file.clone(),
                        joint: name.to_string(),
                        what: "velocity".into(),
                        value: v,
                    });
                }
                if v > 0.0 {
                    limits.velocity = Some(v);
                } else {
                    self.warnings.push(format!(
                        "joint '{name}' has velocity limit 0, read as no velocity limit"
                    ));
                }
            } else {
                self.warnings
                    .push(format!("joint '{name}' has no velocity limit"));
            }
            if scan.has_effort {
                let v = self.finite(|| format!("effort limit of joint '{name}'"), lim.effort)?;
                if v < 0.0 {
                    return Err(UrdfError::NegativeLimit {
                        file: self.file.clone(),
                        joint: name.to_string(),
                        what: "effort".into(),
                        value: v,
                    });
                }
                limits.effort = Some(v);
            }
        }
        Ok(limits)
    }

    /// A joint's `<mimic>`: its leader's name, multiplier and offset (ignored on a fixed joint).
    fn joint_mimic(
        &mut self,
        name: &str,
        kind: JointKind,
        mimic: Option<&urdf_rs::Mimic>,
    ) -> Result<Option<(String, f64, f64)>, UrdfError> {
        Ok(match mimic {
            None => None,
            Some(m) => {
                let mult = self.finite(
                    || format!("mimic multiplier of joint '{name}'"),
                    m.multiplier.unwrap_or(1.0),
                )?;
                let off = self.finite(
                    || format!("mimic offset of joint '{name}'"),
                    m.offset.unwrap_or(0.0),
                )?;
                match kind {
                    JointKind::Fixed => {
                        self.warnings.push(format!(
                            "fixed joint '{name}' has a <mimic>, which is ignored"
                        ));
                        None
                    }
                    JointKind::Floating | JointKind::Planar => {
                        return Err(self
                            .malformed(format!("{kind} joint '{name}' cannot be a mimic joint")))
                    }
                    _ => Some((m.joint.clone(), mult, off)),
                }
            }
        })
    }

    /// The links and joints in depth-first order from the root: each link has at most one
    /// parent joint, and exactly one link has none.
    fn tree_order(
        &self,
        raw: &[RawJoint],
        links: &[Link],
    ) -> Result<(Vec<usize>, Vec<usize>), UrdfError> {
        // Topology: each link has at most one parent joint; exactly one root.
        let n = links.len();
        let mut parent_of: Vec<Option<usize>> = vec![None; n];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (k, j) in raw.iter().enumerate() {
            if let Some(first) = parent_of[j.child] {
                return Err(UrdfError::TwoParents {
                    file: self.file.clone(),
                    link: links[j.child].name.clone(),
                    first: raw[first].name.clone(),
                    second: j.name.clone(),
                });
            }
            if j.parent == j.child {
                return Err(UrdfError::Cycle {
                    file: self.file.clone(),
                    links: vec![links[j.child].name.clone()],
                });
            }
            parent_of[j.child] = Some(k);
            children[j.parent].push(k);
        }
        let roots: Vec<usize> = (0..n).filter(|&l| parent_of[l].is_none()).collect();
        if roots.len() > 1 {
            return Err(UrdfError::MultipleRoots {
                file: self.file.clone(),
                roots: roots.iter().map(|&l| links[l].name.clone()).collect(),
            });
        }
        let mut link_order = Vec::with_capacity(n);
        let mut joint_order = Vec::with_capacity(raw.len());
        if let Some(&root) = roots.first() {
            link_order.push(root);
            let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
            while let Some(k) = stack.pop() {
                joint_order.push(k);
                let c = raw[k].child;
                link_order.push(c);
                stack.extend(children[c].iter().rev().copied());
            }
        }
        if link_order.len() < n {
            // Links not reached from the root hang off a loop: walk up parents to find it.
            let mut seen = vec![false; n];
            for &l in &link_order {
                seen[l] = true;
            }
            let start = (0..n).find(|&l| !seen[l]).unwrap_or(0);
            let mut path = vec![start];
            let mut l = start;
            while let Some(k) = parent_of[l] {
                l = raw[k].parent;
                if let Some(pos) = path.iter().position(|&x| x == l) {
                    path.drain(..pos);
                    break;
                }
                path.push(l);
            }
            path.reverse();
            return Err(UrdfError::Cycle {
                file: self.file.clone(),
                links: path.iter().map(|&l| links[l].name.clone()).collect(),
            });
        }
        Ok((link_order, joint_order))
    }

    /// Loads a mimic of a joint the file does not define as an independent joint.
    fn drop_undefined_mimics(&mut self, raw: &mut [RawJoint]) {
        // A mimic of a joint the file does not define: urdfdom keeps the name unchecked and
        // Pinocchio (which builds mimic joints only on request) loads the joint as an
        // independent one; do the same, and say so.
        let names: std::collections::HashSet<String> = raw.iter().map(|j| j.name.clone()).collect();
        for j in raw.iter_mut() {
            if let Some((leader, _, _)) = &j.mimic {
                if !names.contains(leader) {
                    let hint = suggest(leader, names.iter().map(String::as_str))
                        .map(|s| format!(" (did you mean '{s}'?)"))
                        .unwrap_or_default();
                    self.warnings.push(format!(
                        "joint '{}' mimics joint '{leader}', which is not defined{hint}; it is loaded as an independent joint",
                        j.name
                    ));
                    j.mimic = None;
                }
            }
        }
    }

    /// Each mimic joint's independent leader (at its index in the new joint order
    /// `new_joint`), with the affine maps of a chain of mimics composed.
    fn resolve_mimics(
        &mut self,
        raw: &[RawJoint],
        new_joint: &[usize],
    ) -> Result<Vec<Option<Mimic>>, UrdfError> {
        let joint_by_name: HashMap<&str, usize> = raw
            .iter()
            .enumerate()
            .map(|(k, j)| (j.name.as_str(), k))
            .collect();

        // Mimic: resolve chains to an independent leader by composing the affine maps.
        let mut resolved: Vec<Option<Mimic>> = vec![None; raw.len()];
        for (k, j) in raw.iter().enumerate() {
            let Some((leader, _, _)) = &j.mimic else {
                continue;
            };
            let mut chain = vec![k];
            let (mut mult, mut off) = (1.0, 0.0);
            let mut cur = k;
            let mut lname = leader.clone();
            loop {
                let (_, m, o) = raw[cur].mimic.as_ref().expect("chain holds mimic joints");
                // θ_k = mult·θ_cur + off and θ_cur = m·θ_next + o.
                off += mult * o;
                mult *= m;
                let Some(&next) = joint_by_name.get(lname.as_str()) else {
                    return Err(UrdfError::UnknownMimicLeader {
                        file: self.file.clone(),
                        joint: raw[cur].name.clone(),
                        leader: lname.clone(),
                        hint: suggest(&lname, raw.iter().map(|r| r.name.as_str()))
                            .map(|s| format!("; did you mean '{s}'?"))
                            .unwrap_or_default(),
                    });
                };
                let nj = &raw[next];
                if !nj.kind.is_single_dof() {
                    return Err(UrdfError::MimicOfImmovable {
                        file: self.file.clone(),
                        joint: raw[cur].name.clone(),
                        leader: nj.name.clone(),
                        kind: nj.kind.to_string(),
                    });
                }
                if let Some(pos) = chain.iter().position(|&c| c == next) {
                    return Err(UrdfError::MimicCycle {
                        file: self.file.clone(),
                        joints: chain[pos..].iter().map(|&c| raw[c].name.clone()).collect(),
                    });
                }
                match &nj.mimic {
                    None => {
                        if chain.len() > 1 {
                            self.warnings.push(format!(
                                "mimic chain {} resolved to leader '{}'",
                                chain
                                    .iter()
                                    .map(|&c| format!("'{}'", raw[c].name))
                                    .collect::<Vec<_>>()
                                    .join(" -> "),
                                nj.name
                            ));
                        }
                        resolved[k] = Some(Mimic {
                            leader: new_joint[next],
                            multiplier: mult,
                            offset: off,
                        });
                        break;
                    }
                    Some((l2, _, _)) => {
                        chain.push(next);
                        cur = next;
                        lname = l2.clone();
                    }
                }
            }
        }
        Ok(resolved)
    }

    fn load(mut self, text: &str) -> Result<RobotModel, UrdfError> {
        let scan = self.prescan(text)?;
        let robot = urdf_rs::read_from_string(&scan.patched)
            .map_err(|e| self.malformed(format!("cannot parse URDF: {e}")))?;
        if robot.links.is_empty() {
            return Err(UrdfError::NoLinks { file: self.file });
        }
        let mut links = Vec::with_capacity(robot.links.len());
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for l in &robot.links {
            link_index.insert(&l.name, links.len());
            let has = scan.has_inertial.get(&l.name).copied().unwrap_or(false);
            links.push(self.link(l, has)?);
        }
        let mut raw = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let s = scan.joints.get(&j.name);
            let default = JointScan::default();
            raw.push(self.joint(j, s.unwrap_or(&default), &link_index)?);
        }

        let (link_order, joint_order) = self.tree_order(&raw, &links)?;
        let n = links.len();
        let mut new_link = vec![0; n];
        for (i, &l) in link_order.iter().enumerate() {
            new_link[l] = i;
        }
        let mut new_joint = vec![0; raw.len()];
        for (i, &k) in joint_order.iter().enumerate() {
            new_joint[k] = i;
        }
        self.drop_undefined_mimics(&mut raw);
        let resolved = self.resolve_mimics(&raw, &new_joint)?;

        let mut raw_opt: Vec<Option<RawJoint>> = raw.into_iter().map(Some).collect();
        let mut mimic_opt = resolved;
        let joints: Vec<Joint> = joint_order
            .iter()
            .map(|&k| {
                let r = raw_opt[k].take().expect("each joint is visited once");
                Joint {
                    name: r.name,
                    kind: r.kind,
                    parent: new_link[r.parent],
                    child: new_link[r.child],
                    origin: r.origin,
                    axis: r.axis,
                    limits: r.limits,
                    mimic: mimic_opt[k].take(),
                }
            })
            .collect();
        let mut link_opt: Vec<Option<Link>> = links.into_iter().map(Some).collect();
        let links: Vec<Link> = link_order
            .iter()
            .map(|&l| link_opt[l].take().expect("each link is visited once"))
            .collect();
        let mut independent = Vec::new();
        let mut column = vec![None; joints.len()];
        for (k, j) in joints.iter().enumerate() {
            if j.kind.is_single_dof() && j.mimic.is_none() {
                column[k] = Some(independent.len());
                independent.push(k);
            }
        }
        Ok(RobotModel {
            name: robot.name,
            source: self.file,
            links,
            joints,
            independent,
            column,
            warnings: self.warnings,
        })
    }
}

/// URDF rpy (fixed-axis roll about x, then pitch about y, then yaw about z):
/// R = Rz(yaw)·Ry(pitch)·Rx(roll).
pub fn rpy_rotation(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll)
}
