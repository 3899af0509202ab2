//! Opt-in cross-check against Pinocchio (`pip install pin`): link poses and geometric Jacobians
//! (LOCAL_WORLD_ALIGNED) at random configurations. It is `#[ignore]`d, so the
//! default `cargo test` needs no Python and reports it as ignored; run it with
//! `cargo test -- --ignored pinocchio`.
//!
//! Besides the shipped arms, every `*.urdf` in the directory named by `TASL_URDF_DIR` is
//! checked (all links of every file); the worst errors per robot are printed (run with
//! `--nocapture` to see them).
//!
//! Pinocchio (3.x and later) reads a `<mimic>` joint as an independent joint unless asked
//! otherwise, so the script sets it to `multiplier·q_leader + offset` and adds
//! `multiplier ×` its column to the leader's column: the same chain rule tasl applies.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tasl::robot::RobotModel;
use tasl::support::random::SplitMix64;

const SCRIPT: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin
req = json.load(sys.stdin)
m = pin.buildModelFromUrdf(req["urdf"])
d = m.createData()
def set_q(q, name, v):
    j = m.joints[m.getJointId(name)]
    if j.nq == 2:
        q[j.idx_q], q[j.idx_q + 1] = np.cos(v), np.sin(v)
    else:
        q[j.idx_q] = v
out = []
for qs in req["configs"]:
    q = pin.neutral(m)
    val = dict(zip(req["joints"], qs))
    for name, v in val.items():
        set_q(q, name, v)
    for mim in req["mimics"]:
        set_q(q, mim["joint"], mim["multiplier"] * val[mim["leader"]] + mim["offset"])
    pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    pin.computeJointJacobians(m, d, q)
    frames = {}
    for link in req["links"]:
        # BODY: a joint may share its child link's name.
        fid = m.getFrameId(link, pin.BODY)
        J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
        cols = [J[:, m.joints[m.getJointId(n)].idx_v] for n in req["joints"]]
        for mim in req["mimics"]:
            c = req["joints"].index(mim["leader"])
            cols[c] = cols[c] + mim["multiplier"] * J[:, m.joints[m.getJointId(mim["joint"])].idx_v]
        Jc = np.stack(cols, axis=1) if cols else np.zeros((6, 0))
        frames[link] = {
            "p": d.oMf[fid].translation.tolist(),
            "R": d.oMf[fid].rotation.tolist(),
            "J": Jc.tolist(),
        }
    out.append(frames)
json.dump(out, sys.stdout)
"#;

/// Largest absolute differences of one robot.
#[derive(Default, Debug)]
struct Worst {
    position: f64,
    rotation: f64,
    jacobian: f64,
    links: usize,
    configs: usize,
}

/// The independent joints' names, and each mimic joint as the scripts read it.
fn joints_and_mimics(model: &RobotModel) -> (Vec<String>, Vec<serde_json::Value>) {
    let joints = model
        .independent_joints()
        .iter()
        .map(|&j| model.joints()[j].name.clone())
        .collect();
    let mimics = model
        .joints()
        .iter()
        .filter_map(|j| {
            j.mimic.as_ref().map(|m| {
                serde_json::json!({
                    "joint": j.name,
                    "leader": model.joints()[m.leader].name,
                    "multiplier": m.multiplier,
                    "offset": m.offset,
                })
            })
        })
        .collect();
    (joints, mimics)
}

/// Compares every link of `urdf` at `n_configs` random configurations.
fn compare(urdf: &Path, n_configs: usize, seed: &mut SplitMix64) -> Worst {
    let model = RobotModel::from_file(urdf).unwrap_or_else(|e| panic!("{e}"));
    let (joints, mimics) = joints_and_mimics(&model);
    let links: Vec<String> = model.links().iter().map(|l| l.name.clone()).collect();
    let configs: Vec<Vec<f64>> = (0..n_configs)
        .map(|_| {
            model
                .independent_joints()
                .iter()
                .map(|&j| {
                    let l = &model.joints()[j].limits;
                    let (lo, hi) = (l.lower.unwrap_or(-3.0), l.upper.unwrap_or(3.0));
                    lo + (hi - lo) * seed.uniform()
                })
                .collect()
        })
        .collect();
    let request = serde_json::json!({
        "urdf": urdf, "joints": joints, "mimics": mimics, "links": links, "configs": configs,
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
    assert!(
        out.status.success(),
        "pinocchio script failed for {}",
        urdf.display()
    );
    let reference: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let mut worst = Worst {
        links: links.len(),
        configs: n_configs,
        ..Worst::default()
    };
    let name = urdf.display();
    for (q, frames) in configs.iter().zip(&reference) {
        let poses = model.forward_kinematics(q).unwrap();
        for (li, link) in links.iter().enumerate() {
            let f = &frames[link];
            let p = poses[li].translation.vector;
            let r = poses[li].rotation.to_rotation_matrix();
            for k in 0..3 {
                let pk = f["p"][k].as_f64().unwrap();
                worst.position = worst.position.max((p[k] - pk).abs());
                assert!((p[k] - pk).abs() < 1e-9, "{name} {link} p[{k}]");
                for c in 0..3 {
                    let rkc = f["R"][k][c].as_f64().unwrap();
                    worst.rotation = worst.rotation.max((r[(k, c)] - rkc).abs());
                    assert!((r[(k, c)] - rkc).abs() < 1e-9, "{name} {link} R");
                }
            }
            let jac = model.jacobian(q, li).unwrap();
            for row in 0..6 {
                for col in 0..joints.len() {
                    let jr = f["J"][row][col].as_f64().unwrap();
                    worst.jacobian = worst.jacobian.max((jac[(row, col)] - jr).abs());
                    assert!(
                        (jac[(row, col)] - jr).abs() < 1e-9,
                        "{name} {link} J[{row}][{col}]: {} vs {jr}",
                        jac[(row, col)]
                    );
                }
            }
        }
    }
    worst
}

#[test]
#[ignore = "opt-in: needs Pinocchio (pip install pin); run with `cargo test -- --ignored pinocchio`"]
fn link_poses_and_jacobians_match_pinocchio() {
    let mut seed = SplitMix64::new(7);
    let mut files: Vec<PathBuf> = ["urdf/ur5e.urdf", "urdf/panda.urdf", "urdf/planar_2r.urdf"]
        .iter()
        .map(PathBuf::from)
        .collect();
    if let Ok(dir) = std::env::var("TASL_URDF_DIR") {
        let mut extra: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("TASL_URDF_DIR={dir}: {e}"))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
            .collect();
        extra.sort();
        assert!(!extra.is_empty(), "TASL_URDF_DIR={dir} holds no .urdf file");
        files.extend(extra);
    }
    println!("robot: links x configs, worst |Δp| (m), |ΔR|, |ΔJ| vs Pinocchio");
    for urdf in &files {
        let w = compare(urdf, 20, &mut seed);
        println!(
            "{}: {} x {}, {:.2e}, {:.2e}, {:.2e}",
            urdf.display(),
            w.links,
            w.configs,
            w.position,
            w.rotation,
            w.jacobian
        );
    }
}

/// Pinocchio's RNEA, CRBA and generalized gravity, reduced to the independent joints with the
/// mimic map θ = A q + b (τ_q = Aᵀ τ_θ, M_q = Aᵀ M_θ A), the chain rule tasl applies.
const DYNAMICS_SCRIPT: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin
req = json.load(sys.stdin)
m = pin.buildModelFromUrdf(req["urdf"])
d = m.createData()
names = req["joints"]
A = np.zeros((m.nv, len(names)))
for c, n in enumerate(names):
    A[m.joints[m.getJointId(n)].idx_v, c] = 1.0
for mim in req["mimics"]:
    A[m.joints[m.getJointId(mim["joint"])].idx_v, names.index(mim["leader"])] += mim["multiplier"]
def full(vals, offsets):
    out = np.zeros(m.nq)
    q = pin.neutral(m)
    for n, v in zip(names, vals):
        j = m.joints[m.getJointId(n)]
        q[j.idx_q] = v
    for mim in offsets:
        j = m.joints[m.getJointId(mim["joint"])]
        q[j.idx_q] = mim["multiplier"] * vals[names.index(mim["leader"])] + mim["offset"]
    return q
out = []
for s in req["states"]:
    q = full(s["q"], req["mimics"])
    v = A @ np.array(s["qd"])
    a = A @ np.array(s["qdd"])
    tau = pin.rnea(m, d, q, v, a)
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.computeGeneralizedGravity(m, d, q)
    out.append({"tau": (A.T @ tau).tolist(), "M": (A.T @ M @ A).tolist(), "G": (A.T @ g).tolist()})
json.dump(out, sys.stdout)
"#;

#[test]
#[ignore = "opt-in: needs Pinocchio (pip install pin); run with `cargo test -- --ignored pinocchio`"]
fn dynamics_match_pinocchio() {
    use tasl::dynamics::{gravity_torques, mass_matrix, rnea, standard_gravity};
    let mut seed = SplitMix64::new(3);
    for urdf in [
        "urdf/ur5e.urdf",
        "urdf/panda.urdf",
        "urdf/two_arm_gripper.urdf",
    ] {
        let model = RobotModel::from_file(urdf).unwrap_or_else(|e| panic!("{e}"));
        // Pinocchio 3+ reads revolute joints with nq = 1; continuous joints (nq = 2) are not
        // used by these arms.
        let (joints, mimics) = joints_and_mimics(&model);
        let n = joints.len();
        let mut rand = |scale: f64| -> Vec<f64> {
            (0..n)
                .map(|_| scale * (2.0 * seed.uniform() - 1.0))
                .collect()
        };
        let states: Vec<serde_json::Value> = (0..20)
            .map(|_| serde_json::json!({"q": rand(2.5), "qd": rand(1.5), "qdd": rand(3.0)}))
            .collect();
        let request =
            serde_json::json!({"urdf": urdf, "joints": joints, "mimics": mimics, "states": states});
        let mut child = Command::new("python3")
            .args(["-c", DYNAMICS_SCRIPT])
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
        let (mut wt, mut wm, mut wg) = (0.0f64, 0.0f64, 0.0f64);
        let g = standard_gravity();
        for (s, r) in states.iter().zip(&reference) {
            let v = |k: &str| -> Vec<f64> {
                s[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            };
            let (q, qd, qdd) = (v("q"), v("qd"), v("qdd"));
            let tau = rnea(&model, &q, &qd, &qdd, &g).unwrap();
            let m = mass_matrix(&model, &q).unwrap();
            let grav = gravity_torques(&model, &q, &g).unwrap();
            for i in 0..n {
                wt = wt.max((tau[i] - r["tau"][i].as_f64().unwrap()).abs());
                wg = wg.max((grav[i] - r["G"][i].as_f64().unwrap()).abs());
                for k in 0..n {
                    wm = wm.max((m[(i, k)] - r["M"][i][k].as_f64().unwrap()).abs());
                }
            }
        }
        println!("{urdf}: worst |Δτ| {wt:.2e}, |ΔM| {wm:.2e}, |ΔG| {wg:.2e} vs Pinocchio");
        assert!(
            wt < 1e-9 && wm < 1e-9 && wg < 1e-9,
            "{urdf}: {wt} {wm} {wg}"
        );
    }
}
