//! Opt-in cross-check against Pinocchio (`pip install pin`): link poses and geometric Jacobians
//! (LOCAL_WORLD_ALIGNED) of the shipped arms at random configurations. Runs only when
//! `TASL_PINOCCHIO=1`; the default `cargo test` needs no Python.

use std::io::Write;
use std::process::{Command, Stdio};
use tasl::robot::RobotModel;

const SCRIPT: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin
req = json.load(sys.stdin)
m = pin.buildModelFromUrdf(req["urdf"])
d = m.createData()
out = []
for qs in req["configs"]:
    q = pin.neutral(m)
    for name, v in zip(req["joints"], qs):
        j = m.joints[m.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = np.cos(v), np.sin(v)
        else:
            q[j.idx_q] = v
    pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    pin.computeJointJacobians(m, d, q)
    frames = {}
    for link in req["links"]:
        fid = m.getFrameId(link)
        J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
        cols = [m.joints[m.getJointId(n)].idx_v for n in req["joints"]]
        frames[link] = {
            "p": d.oMf[fid].translation.tolist(),
            "R": d.oMf[fid].rotation.tolist(),
            "J": J[:, cols].tolist(),
        }
    out.append(frames)
json.dump(out, sys.stdout)
"#;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn link_poses_and_jacobians_match_pinocchio() {
    if std::env::var("TASL_PINOCCHIO").as_deref() != Ok("1") {
        eprintln!("skipped: set TASL_PINOCCHIO=1 (and pip install pin) to compare with Pinocchio");
        return;
    }
    let mut seed = 7;
    for urdf in ["urdf/ur5e.urdf", "urdf/panda.urdf", "urdf/planar_2r.urdf"] {
        let model = RobotModel::from_file(urdf).unwrap();
        let joints: Vec<String> = model
            .independent_joints()
            .iter()
            .map(|&j| model.joints()[j].name.clone())
            .collect();
        let links: Vec<String> = model.links().iter().map(|l| l.name.clone()).collect();
        let configs: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                model
                    .independent_joints()
                    .iter()
                    .map(|&j| {
                        let l = &model.joints()[j].limits;
                        let (lo, hi) = (l.lower.unwrap_or(-3.0), l.upper.unwrap_or(3.0));
                        lo + (hi - lo) * lcg(&mut seed)
                    })
                    .collect()
            })
            .collect();
        let request = serde_json::json!({
            "urdf": urdf, "joints": joints, "links": links, "configs": configs,
        });
        let mut child = Command::new("python3")
            .args(["-c", SCRIPT])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3");
        child
            .stdin
            .take()
            .unwrap()
            .write_all(request.to_string().as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "pinocchio script failed for {urdf}");
        let reference: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
        for (q, frames) in configs.iter().zip(&reference) {
            let poses = model.forward_kinematics(q).unwrap();
            for (li, link) in links.iter().enumerate() {
                let f = &frames[link];
                let p = poses[li].translation.vector;
                let r = poses[li].rotation.to_rotation_matrix();
                for k in 0..3 {
                    let pk = f["p"][k].as_f64().unwrap();
                    assert!((p[k] - pk).abs() < 1e-9, "{urdf} {link} p[{k}]");
                    for c in 0..3 {
                        let rkc = f["R"][k][c].as_f64().unwrap();
                        assert!((r[(k, c)] - rkc).abs() < 1e-9, "{urdf} {link} R");
                    }
                }
                let jac = model.jacobian(q, li).unwrap();
                for row in 0..6 {
                    for col in 0..joints.len() {
                        let jr = f["J"][row][col].as_f64().unwrap();
                        assert!(
                            (jac[(row, col)] - jr).abs() < 1e-9,
                            "{urdf} {link} J[{row}][{col}]: {} vs {jr}",
                            jac[(row, col)]
                        );
                    }
                }
            }
        }
    }
}
