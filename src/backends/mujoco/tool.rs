//! The tool of a task's `environment` declaration, made physical in a MuJoCo scene.
//!
//! The declaration `environment … touching "LINK" radius r sensor CH in "SENSOR_LINK" [tool
//! mass M com c]` says what touches (a sphere on a link), where the force/torque sensor sits and
//! reports, and what the sensor carries. On the built-in arm `backends/contact.rs` simulates exactly
//! that. In MuJoCo the same declaration becomes a tool body welded to the sensor link, with the
//! sphere where the task says it touches, the tool's mass at its centre of mass, and a six-axis
//! sensor at the sensor link's origin measuring everything the tool carries and touches. The
//! scene's own objects replace the declared obstacles, so one task runs in both worlds.
use super::error::MujocoError;
use super::noise::FtNoise;
use super::world::{FtSensorSpec, SiteSpec, ToolSpec};
use crate::robot::{Geometry, JointKind, RobotModel};
use crate::task::environment::ContactSetup;
use nalgebra::{Isometry3, Vector3};

/// The MuJoCo pieces of one contact declaration: the tool, its sensor site and the sensor.
#[derive(Clone, Debug)]
pub struct ContactTool {
    /// The tool body, welded to the sensor link.
    pub tool: ToolSpec,
    /// The sensor site: the sensor link's origin and axes, on the tool body.
    pub site: SiteSpec,
    /// The force/torque sensor feeding the declaration's `wrench` input.
    pub sensor: FtSensorSpec,
}

/// Builds the MuJoCo tool, site and sensor of `setup` on the robot `model`.
///
/// The touching link must be rigidly attached to the sensor link (only fixed joints between
/// them), since the tool is one rigid body; the sphere needs a positive radius. The collision
/// geometry of every link rigidly attached beyond the sensor link (a hook, a bearing holder)
/// becomes part of the tool, so the sensor measures every contact on it.
pub fn contact_tool(
    model: &RobotModel,
    setup: &ContactSetup,
    noise: FtNoise,
) -> Result<ContactTool, MujocoError> {
    tool_from_urdf(
        model,
        &UrdfTool {
            sensor_link: &setup.sensor_link,
            touching_link: &setup.touching_link,
            offset: setup.offset,
            radius: setup.radius,
            tool: setup.tool,
            channel: &setup.channel,
        },
        noise,
    )
}

/// A tool as a robot's URDF and a contact declaration describe it: what [`tool_from_urdf`]
/// builds, on the robot or in a teacher's hand.
#[derive(Clone, Copy, Debug)]
pub struct UrdfTool<'a> {
    /// The link at the F/T sensor: the tool is everything rigidly attached beyond it.
    pub sensor_link: &'a str,
    /// The link carrying the contact sphere.
    pub touching_link: &'a str,
    /// Sphere centre in the touching link's frame, m.
    pub offset: Vector3<f64>,
    /// Sphere radius, m (positive).
    pub radius: f64,
    /// Tool mass (kg) and centre of mass in the sensor frame (m); `None` for a massless tool.
    pub tool: Option<(f64, Vector3<f64>)>,
    /// The F/T channel's name (the sensor, and the prefix of the tool body and site names).
    pub channel: &'a str,
}

/// Builds the MuJoCo tool, site and sensor of `tool` on `model`; see [`contact_tool`].
pub fn tool_from_urdf(
    model: &RobotModel,
    tool: &UrdfTool<'_>,
    noise: FtNoise,
) -> Result<ContactTool, MujocoError> {
    let sensor_to_touch = rigid_offset(model, tool.sensor_link, tool.touching_link)?;
    if !(tool.radius.is_finite() && tool.radius > 0.0) {
        return Err(MujocoError::InvalidValue {
            what: "the contact radius of the environment's `touching` clause",
            value: tool.radius,
            why: "must be positive for a MuJoCo tool (a sphere); give `radius r`",
        });
    }
    let centre = sensor_to_touch * nalgebra::Point3::from(tool.offset);
    let (mass, com) = match tool.tool {
        Some((m, c)) if m > 0.0 => (m, Some(c)),
        // A massless tool reads only what it touches, as the built-in world does.
        _ => (0.0, None),
    };
    let (extra_geoms, absorbed_links) = beyond_sensor(model, tool.sensor_link)?;
    let name = format!("{}_tool", tool.channel);
    let site = format!("{}_ft_site", tool.channel);
    Ok(ContactTool {
        tool: ToolSpec {
            name: name.clone(),
            link: tool.sensor_link.to_string(),
            origin: Isometry3::identity(),
            geometry: Geometry::Sphere {
                radius: tool.radius,
            },
            geometry_origin: Isometry3::translation(centre.x, centre.y, centre.z),
            mass,
            com,
            extra_geoms,
            absorbed_links,
        },
        site: SiteSpec {
            name: site.clone(),
            body: name,
            origin: Isometry3::identity(),
        },
        sensor: FtSensorSpec {
            name: tool.channel.to_string(),
            site,
            noise,
        },
    })
}

/// The collision shapes of the links rigidly attached beyond `sensor_link` (reached through
/// fixed joints only), posed in the sensor link's frame, and those links' names. A movable
/// joint ends the tool: what lies beyond it (a gripper's fingers) keeps its own bodies.
#[allow(clippy::type_complexity)]
fn beyond_sensor(
    model: &RobotModel,
    sensor_link: &str,
) -> Result<(Vec<(Geometry, Isometry3<f64>)>, Vec<String>), MujocoError> {
    let Some(root) = model.link_index(sensor_link) else {
        return Err(MujocoError::NotFound {
            what: "link",
            name: sensor_link.to_string(),
            hint: format!(" in {} (the sensor link)", model.source()),
        });
    };
    let mut geoms = Vec::new();
    let mut links = Vec::new();
    // Joints are in topological order, so one pass sees each parent before its children.
    let mut pose_of: Vec<Option<Isometry3<f64>>> = vec![None; model.links().len()];
    pose_of[root] = Some(Isometry3::identity());
    for (k, joint) in model.joints().iter().enumerate() {
        let child = k + 1;
        let Some(parent_pose) = pose_of[joint.parent] else {
            continue;
        };
        if joint.kind != JointKind::Fixed {
            continue;
        }
        let pose = parent_pose * joint.origin;
        pose_of[child] = Some(pose);
        let link = &model.links()[child];
        for c in &link.collisions {
            if let Geometry::Mesh { filename, .. } = &c.geometry {
                return Err(MujocoError::Unsupported {
                    urdf: model.source().to_string(),
                    what: format!("link `{}`: mesh `{filename}` on the tool", link.name),
                    why: "the tool beyond the F/T sensor takes primitive collision shapes \
                          (box, cylinder, sphere, capsule); approximate the mesh with them"
                        .to_string(),
                });
            }
            geoms.push((c.geometry.clone(), pose * c.origin));
        }
        links.push(link.name.clone());
    }
    Ok((geoms, links))
}

/// The pose of link `to` in the frame of link `from`, when only fixed joints separate them.
fn rigid_offset(model: &RobotModel, from: &str, to: &str) -> Result<Isometry3<f64>, MujocoError> {
    let index = |name: &str| {
        model.link_index(name).ok_or_else(|| MujocoError::NotFound {
            what: "link",
            name: name.to_string(),
            hint: format!(
                " in {} (named by the task's `environment` declaration)",
                model.source()
            ),
        })
    };
    let (from_i, to_i) = (index(from)?, index(to)?);
    // Each link's pose relative to the root of its rigid group (walking up fixed joints).
    let rigid_root = |mut link: usize| {
        let mut pose = Isometry3::identity();
        while let Some(j) = model.parent_joint(link) {
            let joint = &model.joints()[j];
            if joint.kind != JointKind::Fixed {
                break;
            }
            pose = joint.origin * pose;
            link = joint.parent;
        }
        (link, pose)
    };
    let (root_from, from_pose) = rigid_root(from_i);
    let (root_to, to_pose) = rigid_root(to_i);
    if root_from != root_to {
        return Err(MujocoError::Scene {
            file: model.source().to_string(),
            message: format!(
                "the environment's touching link `{to}` moves relative to its sensor link \
                 `{from}` (a movable joint lies between them); a MuJoCo tool is one rigid body, \
                 so put the sensor on a link rigidly attached to `{to}`"
            ),
        });
    }
    Ok(from_pose.inverse() * to_pose)
}
