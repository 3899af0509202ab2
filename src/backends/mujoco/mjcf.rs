//! MJCF for a tasl robot model, merged into a scene file's `<worldbody>`.
//!
//! The robot is exported from tasl's own [`RobotModel`] rather than through MuJoCo's URDF
//! importer: the importer fuses fixed links away (so the tip/flange frames the task names
//! disappear), ignores `package://` paths and cannot be merged into a scene without a second
//! file. The export keeps one MuJoCo body per URDF link and one joint per URDF joint, with the
//! same names, so the task's names resolve unchanged.
use super::error::MujocoError;
use super::world::{SiteSpec, ToolSpec, WorldOptions, TOOL_INERTIA_RADIUS};
use crate::robot::{Geometry, JointKind, RobotModel};
use nalgebra::{Isometry3, Vector3};
use std::path::{Path, PathBuf};

/// Element with attributes, without namespace.
fn element(name: &str, attrs: &[(&str, String)]) -> xml::Element {
    xml::Element::new(
        name.to_string(),
        None,
        attrs
            .iter()
            .map(|(k, v)| (k.to_string(), None, v.clone()))
            .collect::<Vec<_>>(),
    )
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("{:e} {:e} {:e}", v.x, v.y, v.z)
}

/// `pos` and `quat` (w x y z, as MJCF wants) of a pose.
fn pose_attrs(pose: &Isometry3<f64>) -> [(&'static str, String); 2] {
    let q = pose.rotation.quaternion();
    [
        ("pos", vec3(&pose.translation.vector)),
        ("quat", format!("{:e} {:e} {:e} {:e}", q.w, q.i, q.j, q.k)),
    ]
}

/// Geom attributes for a shape; mesh shapes need the asset name.
fn geom_shape(geometry: &Geometry, mesh_asset: Option<&str>) -> Vec<(&'static str, String)> {
    match geometry {
        // URDF sizes are full extents, MJCF sizes are half extents.
        Geometry::Box { size } => vec![("type", "box".into()), ("size", vec3(&(size / 2.0)))],
        Geometry::Cylinder { radius, length } => vec![
            ("type", "cylinder".into()),
            ("size", format!("{radius:e} {:e}", length / 2.0)),
        ],
        Geometry::Capsule { radius, length } => vec![
            ("type", "capsule".into()),
            ("size", format!("{radius:e} {:e}", length / 2.0)),
        ],
        Geometry::Sphere { radius } => {
            vec![("type", "sphere".into()), ("size", format!("{radius:e}"))]
        }
        Geometry::Mesh { .. } => vec![
            ("type", "mesh".into()),
            ("mesh", mesh_asset.unwrap_or_default().to_string()),
        ],
    }
}

/// Angles in the scene's unit: MJCF reads `range` in degrees unless `<compiler angle="radian">`.
#[derive(Clone, Copy)]
struct AngleUnit {
    degrees: bool,
}

impl AngleUnit {
    fn angle(self, radians: f64) -> f64 {
        if self.degrees {
            radians.to_degrees()
        } else {
            radians
        }
    }
}

struct Exporter<'a> {
    model: &'a RobotModel,
    urdf_dir: Option<PathBuf>,
    search: &'a [PathBuf],
    unit: AngleUnit,
    assets: Vec<xml::Element>,
    equalities: Vec<xml::Element>,
    /// Links whose collision geometry a tool carries (see [`ToolSpec::absorbed_links`]).
    absorbed: Vec<&'a str>,
}

impl Exporter<'_> {
    fn unsupported(&self, what: String, why: &str) -> MujocoError {
        MujocoError::Unsupported {
            urdf: self.model.source().to_string(),
            what,
            why: why.to_string(),
        }
    }

    fn link_body(
        &mut self,
        link: usize,
        pose: &Isometry3<f64>,
    ) -> Result<xml::Element, MujocoError> {
        let model = self.model;
        let l = &model.links()[link];
        let mut attrs = vec![("name", l.name.clone())];
        attrs.extend(pose_attrs(pose));
        let mut body = element("body", &attrs);
        if let Some(joint) = model.parent_joint(link) {
            let j = &model.joints()[joint];
            let kind = match j.kind {
                JointKind::Revolute | JointKind::Continuous => Some("hinge"),
                JointKind::Prismatic => Some("slide"),
                JointKind::Fixed => None,
                JointKind::Floating | JointKind::Planar => {
                    return Err(self.unsupported(
                        format!("joint `{}` ({})", j.name, j.kind),
                        "only revolute, continuous, prismatic and fixed joints are exported",
                    ))
                }
            };
            if let Some(kind) = kind {
                let mut jattrs = vec![
                    ("name", j.name.clone()),
                    ("type", kind.to_string()),
                    ("axis", vec3(&j.axis)),
                ];
                if let (Some(lo), Some(hi)) = (j.limits.lower, j.limits.upper) {
                    if j.kind != JointKind::Continuous {
                        let (lo, hi) = if j.kind.is_rotational() {
                            (self.unit.angle(lo), self.unit.angle(hi))
                        } else {
                            (lo, hi)
                        };
                        jattrs.push(("limited", "true".into()));
                        jattrs.push(("range", format!("{lo:e} {hi:e}")));
                    }
                }
                body.tag(element("joint", &jattrs));
                if let Some(m) = &j.mimic {
                    // θ = offset + multiplier·θ_leader, as a joint equality constraint.
                    let leader = &model.joints()[m.leader].name;
                    self.equalities.push(element(
                        "joint",
                        &[
                            ("joint1", j.name.clone()),
                            ("joint2", leader.clone()),
                            (
                                "polycoef",
                                format!("{:e} {:e} 0 0 0", m.offset, m.multiplier),
                            ),
                        ],
                    ));
                }
            }
        }
        if let Some(inertial) = &l.inertial {
            // The inertia rotated into the link frame, so no `quat` is needed with `fullinertia`.
            let r = inertial.origin.rotation.to_rotation_matrix();
            let i = r.matrix() * inertial.inertia * r.matrix().transpose();
            body.tag(element(
                "inertial",
                &[
                    ("pos", vec3(&inertial.origin.translation.vector)),
                    ("mass", format!("{:e}", inertial.mass)),
                    (
                        "fullinertia",
                        format!(
                            "{:e} {:e} {:e} {:e} {:e} {:e}",
                            i[(0, 0)],
                            i[(1, 1)],
                            i[(2, 2)],
                            i[(0, 1)],
                            i[(0, 2)],
                            i[(1, 2)]
                        ),
                    ),
                ],
            ));
        }
        let absorbed = self.absorbed.contains(&l.name.as_str());
        for (k, c) in l.collisions.iter().enumerate().filter(|_| !absorbed) {
            let mut gattrs: Vec<(&str, String)> = Vec::new();
            let asset_name = format!("{}_collision_{k}", l.name);
            if let Geometry::Mesh { filename, scale } = &c.geometry {
                let lower = filename.to_ascii_lowercase();
                if !(lower.ends_with(".stl") || lower.ends_with(".obj") || lower.ends_with(".msh"))
                {
                    return Err(self.unsupported(
                        format!("link `{}`: mesh `{filename}`", l.name),
                        "MuJoCo reads STL, OBJ and MSH meshes only; convert it or give a primitive collision shape",
                    ));
                }
                let file =
                    crate::geometry::mesh::resolve(filename, self.urdf_dir.as_deref(), self.search)
                        .map_err(|tried| MujocoError::MeshNotFound {
                            urdf: model.source().to_string(),
                            link: l.name.clone(),
                            filename: filename.clone(),
                            tried: crate::geometry::mesh::tried_list(&tried),
                        })?;
                let mut mattrs = vec![
                    ("name", asset_name.clone()),
                    ("file", file.display().to_string()),
                ];
                if let Some(s) = scale {
                    mattrs.push(("scale", vec3(s)));
                }
                self.assets.push(element("mesh", &mattrs));
            }
            if let Some(name) = &c.name {
                gattrs.push(("name", name.clone()));
            }
            gattrs.extend(geom_shape(&c.geometry, Some(&asset_name)));
            gattrs.extend(pose_attrs(&c.origin));
            // Collision geometry carries no mass: the URDF's <inertial> is the mass model.
            gattrs.push(("density", "0".into()));
            body.tag(element("geom", &gattrs));
        }
        // Children in tree order: joint k has child link k + 1.
        for (k, j) in model.joints().iter().enumerate() {
            if j.parent == link {
                let child = self.link_body(k + 1, &j.origin)?;
                body.tag(child);
            }
        }
        Ok(body)
    }
}

/// Finds the body element named `name` anywhere below `e`.
fn find_body_mut<'e>(e: &'e mut xml::Element, name: &str) -> Option<&'e mut xml::Element> {
    if e.name == "body" && e.get_attribute("name", None) == Some(name) {
        return Some(e);
    }
    e.children.iter_mut().find_map(|c| match c {
        xml::Xml::ElementNode(child) => find_body_mut(child, name),
        _ => None,
    })
}

fn child_mut<'e>(root: &'e mut xml::Element, name: &str) -> &'e mut xml::Element {
    let position = root
        .children
        .iter()
        .position(|c| matches!(c, xml::Xml::ElementNode(e) if e.name == name));
    let index = match position {
        Some(i) => i,
        None => {
            root.children
                .push(xml::Xml::ElementNode(element(name, &[])));
            root.children.len() - 1
        }
    };
    match &mut root.children[index] {
        xml::Xml::ElementNode(e) => e,
        _ => unreachable!("index points at an element"),
    }
}

/// Makes relative `file`/`*dir` paths absolute, since the merged model is compiled from a
/// string and MuJoCo would otherwise resolve them against the working directory.
fn absolutize_paths(e: &mut xml::Element, scene_dir: &Path) {
    for attr in ["file", "meshdir", "texturedir", "assetdir"] {
        if let Some(value) = e.get_attribute(attr, None) {
            if Path::new(value).is_relative() {
                let absolute = scene_dir.join(value).display().to_string();
                e.set_attribute(attr.to_string(), None, absolute);
            }
        }
    }
    for c in e.children.iter_mut() {
        if let xml::Xml::ElementNode(child) = c {
            absolutize_paths(child, scene_dir);
        }
    }
}

fn tool_body(tool: &ToolSpec) -> xml::Element {
    let mut attrs = vec![("name", tool.name.clone())];
    attrs.extend(pose_attrs(&tool.origin));
    let mut body = element("body", &attrs);
    let mut gattrs = vec![("name", format!("{}_geom", tool.name))];
    gattrs.extend(geom_shape(&tool.geometry, None));
    gattrs.extend(pose_attrs(&tool.geometry_origin));
    match &tool.com {
        None => gattrs.push(("mass", format!("{:e}", tool.mass))),
        Some(com) => {
            // An explicit <inertial> overrides the geoms' mass model (inertiafromgeom="auto").
            let i = 0.4 * tool.mass * TOOL_INERTIA_RADIUS * TOOL_INERTIA_RADIUS;
            body.tag(element(
                "inertial",
                &[
                    ("pos", vec3(com)),
                    ("mass", format!("{:e}", tool.mass)),
                    ("diaginertia", format!("{i:e} {i:e} {i:e}")),
                ],
            ));
            gattrs.push(("density", "0".into()));
        }
    }
    body.tag(element("geom", &gattrs));
    for (k, (geometry, origin)) in tool.extra_geoms.iter().enumerate() {
        let mut gattrs = vec![("name", format!("{}_geom_{}", tool.name, k + 1))];
        gattrs.extend(geom_shape(geometry, None));
        gattrs.extend(pose_attrs(origin));
        // The tool's mass model is its declared mass; the extra shapes only touch.
        gattrs.push(("density", "0".into()));
        body.tag(element("geom", &gattrs));
    }
    body
}

fn site(spec: &SiteSpec) -> xml::Element {
    let mut attrs = vec![("name", spec.name.clone()), ("size", "0.005".to_string())];
    attrs.extend(pose_attrs(&spec.origin));
    element("site", &attrs)
}

/// The scene text with the robot, tools, sites and F/T sensors added, ready for MuJoCo.
pub(crate) fn merged_scene(
    scene_text: &str,
    scene_file: &str,
    scene_dir: &Path,
    options: &WorldOptions,
) -> Result<String, MujocoError> {
    let scene_error = |message: String| MujocoError::Scene {
        file: scene_file.to_string(),
        message,
    };
    let text = scene_text.strip_prefix('\u{feff}').unwrap_or(scene_text);
    if let Some(line) = crate::robot::xml_checks::too_deep(text) {
        return Err(MujocoError::SceneXml {
            file: scene_file.to_string(),
            message: format!(
                "line {line}: elements nested more than {} deep",
                crate::robot::xml_checks::MAX_XML_DEPTH
            ),
        });
    }
    let mut root: xml::Element =
        text.parse()
            .map_err(|e: xml::BuilderError| MujocoError::SceneXml {
                file: scene_file.to_string(),
                message: e.to_string(),
            })?;
    if root.name != "mujoco" {
        return Err(scene_error(format!(
            "the top-level element is <{}>, expected <mujoco> (an MJCF scene)",
            root.name
        )));
    }
    absolutize_paths(&mut root, scene_dir);
    let degrees = root
        .get_child("compiler", None)
        .and_then(|c| c.get_attribute("angle", None))
        .is_none_or(|a| a != "radian");
    if let Some(option) = root.get_child("option", None) {
        if option.get_attribute("integrator", None) == Some("RK4") {
            return Err(scene_error(
                "<option integrator=\"RK4\">: the joint servo needs a one-stage integrator (Euler or implicitfast)"
                    .into(),
            ));
        }
    }
    if let Some(dt) = options.timestep {
        child_mut(&mut root, "option").set_attribute("timestep".into(), None, format!("{dt:e}"));
    }

    let mut assets = Vec::new();
    let mut equalities = Vec::new();
    if let Some(robot) = &options.robot {
        let mut exporter = Exporter {
            model: &robot.model,
            urdf_dir: Path::new(robot.model.source())
                .parent()
                .map(Path::to_path_buf),
            search: &robot.mesh_search_path,
            unit: AngleUnit { degrees },
            assets: Vec::new(),
            equalities: Vec::new(),
            absorbed: options
                .tools
                .iter()
                .flat_map(|t| t.absorbed_links.iter().map(String::as_str))
                .collect(),
        };
        let body = exporter.link_body(robot.model.root(), &robot.base)?;
        assets = exporter.assets;
        equalities = exporter.equalities;
        child_mut(&mut root, "worldbody").tag(body);
    }
    {
        let worldbody = child_mut(&mut root, "worldbody");
        for tool in &options.tools {
            let parent =
                find_body_mut(worldbody, &tool.link).ok_or_else(|| MujocoError::NotFound {
                    what: "link or body",
                    name: tool.link.clone(),
                    hint: format!("; tool `{}` is attached to it", tool.name),
                })?;
            parent.tag(tool_body(tool));
        }
        for spec in &options.sites {
            let parent =
                find_body_mut(worldbody, &spec.body).ok_or_else(|| MujocoError::NotFound {
                    what: "link or body",
                    name: spec.body.clone(),
                    hint: format!("; site `{}` is attached to it", spec.name),
                })?;
            parent.tag(site(spec));
        }
    }
    if !assets.is_empty() {
        let mut asset = element("asset", &[]);
        for a in assets {
            asset.tag(a);
        }
        root.tag(asset);
    }
    if !equalities.is_empty() {
        let mut equality = element("equality", &[]);
        for e in equalities {
            equality.tag(e);
        }
        root.tag(equality);
    }
    if !options.ft_sensors.is_empty() {
        let mut sensor = element("sensor", &[]);
        for ft in &options.ft_sensors {
            sensor.tag(element(
                "force",
                &[
                    ("name", format!("{}_force", ft.name)),
                    ("site", ft.site.clone()),
                ],
            ));
            sensor.tag(element(
                "torque",
                &[
                    ("name", format!("{}_torque", ft.name)),
                    ("site", ft.site.clone()),
                ],
            ));
        }
        root.tag(sensor);
    }
    Ok(root.to_string())
}
