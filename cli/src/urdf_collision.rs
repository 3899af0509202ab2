//! `tasl urdf FILE --collision`: the signed distance and witness points of every
//! self-collision pair at a configuration, to check a robot's collision geometry without a
//! task.

use super::urdf::{parse_q, UrdfArgs};
use serde_json::json;
use std::path::PathBuf;
use tasl::geometry::{mesh, self_collision_pairs, signed_distance, Body};
use tasl::robot::RobotModel;

/// The pairs' distances at `--q`, as text or JSON.
pub fn collision(model: &RobotModel, args: &UrdfArgs) -> Result<String, String> {
    let q = match &args.q {
        Some(spec) => parse_q(model, spec)?,
        None => vec![0.0; model.dof()],
    };
    let srdf = match &args.srdf {
        Some(path) => Some((
            tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Xml, path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?,
            path.display().to_string(),
        )),
        None => None,
    };
    let pairs = self_collision_pairs(model, srdf.as_ref().map(|(t, n)| (t.as_str(), n.as_str())))
        .map_err(|e| e.to_string())?;
    let mut search: Vec<PathBuf> = args.package_path.clone();
    search.extend(mesh::ros_package_path());
    let dir = args.file.parent();
    let mut bodies: Vec<Option<Body>> = vec![None; model.links().len()];
    for &(a, b) in &pairs {
        for k in [a, b] {
            if bodies[k].is_none() {
                bodies[k] =
                    Some(Body::from_link(model, k, dir, &search).map_err(|e| e.to_string())?);
            }
        }
    }
    let poses = model.forward_kinematics(&q).map_err(|e| e.to_string())?;
    let links = model.links();
    let rows: Vec<_> = pairs
        .iter()
        .map(|&(a, b)| {
            let (ba, bb) = (bodies[a].as_ref(), bodies[b].as_ref());
            let p = signed_distance(
                ba.expect("built above"),
                &poses[a],
                bb.expect("built above"),
                &poses[b],
                f64::INFINITY,
            );
            (a, b, p)
        })
        .collect();
    if args.json {
        let items: Vec<_> = rows
            .iter()
            .map(|(a, b, p)| {
                json!({
                    "link_a": links[*a].name,
                    "link_b": links[*b].name,
                    "distance": p.distance,
                    "point_a": p.point_a.as_slice(),
                    "point_b": p.point_b.as_slice(),
                    "normal": p.normal.as_slice(),
                })
            })
            .collect();
        return serde_json::to_string_pretty(&json!({ "pairs": items })).map_err(|e| e.to_string());
    }
    let mut out = format!(
        "{} self-collision pairs (adjacent links excluded)\n",
        rows.len()
    );
    for (a, b, p) in &rows {
        out.push_str(&format!(
            "{:>10.6} m  {} – {}{}\n",
            p.distance,
            links[*a].name,
            links[*b].name,
            if p.distance < 0.0 {
                "  (penetrating)"
            } else {
                ""
            }
        ));
    }
    Ok(out.trim_end().to_string())
}
