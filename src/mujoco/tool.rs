//! The tool of a task's `environment` declaration, made physical in a MuJoCo scene.
//!
//! The declaration `environment … touching "LINK" radius r sensor CH in "SENSOR_LINK" [tool
//! mass M com c]` says what touches (a sphere on a link), where the force/torque sensor sits and
//! reports, and what the sensor carries. On the built-in arm `src/contact` simulates exactly
//! that. In MuJoCo the same declaration becomes a tool body welded to the sensor link, with the
//! sphere where the task says it touches, the tool's mass at its centre of mass, and a six-axis
//! sensor at the sensor link's origin measuring everything the tool carries and touches. The
//! scene's own objects replace the declared obstacles, so one task runs in both worlds.
use super::error::MujocoError;
use super::noise::FtNoise;
use super::world::{FtSensorSpec, SiteSpec, ToolSpec};
use crate::contact::ContactSetup;
use crate::robot::{Geometry, JointKind, RobotModel};
use nalgebra::Isometry3;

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
/// them), since the tool is one rigid body; the sphere needs a positive radius.
pub fn contact_tool(
    model: &RobotModel,
    setup: &ContactSetup,
    noise: FtNoise,
) -> Result<ContactTool, MujocoError> {
    let sensor_to_touch = rigid_offset(model, &setup.sensor_link, &setup.touching_link)?;
    if !(setup.radius.is_finite() && setup.radius > 0.0) {
        return Err(MujocoError::InvalidValue {
            what: "the contact radius of the environment's `touching` clause",
            value: setup.radius,
            why: "must be positive for a MuJoCo tool (a sphere); give `radius r`",
        });
    }
    let centre = sensor_to_touch * nalgebra::Point3::from(setup.offset);
    let (mass, com) = match setup.tool {
        Some((m, c)) if m > 0.0 => (m, Some(c)),
        // A massless tool reads only what it touches, as the built-in world does.
        _ => (0.0, None),
    };
    let name = format!("{}_tool", setup.channel);
    let site = format!("{}_ft_site", setup.channel);
    Ok(ContactTool {
        tool: ToolSpec {
            name: name.clone(),
            link: setup.sensor_link.clone(),
            origin: Isometry3::identity(),
            geometry: Geometry::Sphere {
                radius: setup.radius,
            },
            geometry_origin: Isometry3::translation(centre.x, centre.y, centre.z),
            mass,
            com,
        },
        site: SiteSpec {
            name: site.clone(),
            body: name,
            origin: Isometry3::identity(),
        },
        sensor: FtSensorSpec {
            name: setup.channel.clone(),
            site,
            noise,
        },
    })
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
