//! `tasl urdf` run as a binary: JSON output against the library and against standard DH.
use nalgebra::Matrix4;
use serde_json::Value;
use std::f64::consts::PI;
use std::process::Command;
use tasl::robot::RobotModel;

fn tasl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .current_dir(env!("TASL_ROOT"))
        .args(args)
        .output()
        .expect("run tasl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json_ok(args: &[&str]) -> Value {
    let (code, out, err) = tasl(args);
    assert_eq!(code, 0, "stderr: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn tree_json_lists_joints() {
    let v = json_ok(&["urdf", "urdf/two_arm_gripper.urdf", "--json"]);
    assert_eq!(v["root"], "base_link");
    let links: Vec<&str> = v["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(links[0], "base_link");
    assert!(links.contains(&"right_tool_tip"));
    let joints = v["joints"].as_array().unwrap();
    let by_name = |n: &str| joints.iter().find(|j| j["name"] == n).unwrap();
    let torso = by_name("torso_joint");
    assert_eq!(torso["type"], "revolute");
    assert_eq!(torso["parent"], "base_link");
    assert_eq!(torso["child"], "torso");
    assert_eq!(torso["axis"], serde_json::json!([0.0, 0.0, 1.0]));
    assert_eq!(f(&torso["lower"]), -PI);
    assert_eq!(f(&torso["velocity"]), 1.0);
    assert!(torso["mimic"].is_null());
    let finger = by_name("right_finger_joint");
    assert_eq!(finger["type"], "prismatic");
    assert_eq!(finger["mimic"]["joint"], "left_finger_joint");
    assert_eq!(f(&finger["mimic"]["multiplier"]), -1.0);
    assert_eq!(f(&finger["mimic"]["offset"]), 0.0);
    let hand = by_name("left_hand_joint");
    assert_eq!(hand["type"], "fixed");
    assert!(hand["lower"].is_null() && hand["velocity"].is_null());
}

#[test]
fn tree_text_shows_structure() {
    let (code, out, err) = tasl(&["urdf", "urdf/ur5e.urdf"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("root link: base_link"), "{out}");
    assert!(
        out.contains("elbow_joint [revolute] upper_arm_link -> forearm_link"),
        "{out}"
    );
    assert!(out.contains("limits [-3.141593, 3.141593]"), "{out}");
    // Depth grows along the chain: tcp is indented deeper than shoulder_link.
    let indent = |name: &str| {
        out.lines()
            .find(|l| l.trim() == name)
            .map(|l| l.len() - l.trim_start().len())
            .unwrap()
    };
    assert!(indent("tcp") > indent("shoulder_link"));
}

/// UR5e flange by standard DH (T_i = Rz(θ) Tz(d) Tx(a) Rx(α)).
fn ur5e_dh(q: &[f64]) -> Matrix4<f64> {
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let alpha = [PI / 2.0, 0.0, 0.0, PI / 2.0, -PI / 2.0, 0.0];
    let mut t = Matrix4::identity();
    for i in 0..6 {
        let (st, ct) = q[i].sin_cos();
        let (sa, ca) = alpha[i].sin_cos();
        #[rustfmt::skip]
        let ti = Matrix4::new(
            ct, -st * ca, st * sa, a[i] * ct,
            st, ct * ca, -ct * sa, a[i] * st,
            0.0, sa, ca, d[i],
            0.0, 0.0, 0.0, 1.0,
        );
        t *= ti;
    }
    t
}

#[test]
fn fk_json_matches_library_and_dh() {
    let q = [0.3, -1.1, 1.4, -0.6, 1.2, 0.4];
    let spec = format!(
        "shoulder_pan_joint={},shoulder_lift_joint={},elbow_joint={},wrist_1_joint={},wrist_2_joint={},wrist_3_joint={}",
        q[0], q[1], q[2], q[3], q[4], q[5]
    );
    let v = json_ok(&[
        "urdf",
        "urdf/ur5e.urdf",
        "--fk",
        "--frame",
        "tool0",
        "--q",
        &spec,
        "--json",
    ]);
    assert_eq!(v["frame"], "tool0");
    let cols: Vec<&str> = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap())
        .collect();
    assert_eq!(cols[0], "shoulder_pan_joint");
    assert_eq!(cols.len(), 6);

    let t = ur5e_dh(&q);
    for i in 0..3 {
        assert!((f(&v["position"][i]) - t[(i, 3)]).abs() < 1e-9);
        for k in 0..3 {
            assert!((f(&v["rotation"][i][k]) - t[(i, k)]).abs() < 1e-9);
        }
    }
    let m = RobotModel::from_file(format!("{}/urdf/ur5e.urdf", env!("TASL_ROOT"))).unwrap();
    let link = m.link_index("tool0").unwrap();
    let j = m.jacobian(&q, link).unwrap();
    let rows = v["jacobian"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for (r, row) in rows.iter().enumerate() {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), 6);
        for (c, x) in row.iter().enumerate() {
            assert!((f(x) - j[(r, c)]).abs() < 1e-12);
        }
    }
    let p = m.forward_kinematics(&q).unwrap()[link].translation.vector;
    assert!((f(&v["position"][2]) - p.z).abs() < 1e-12);
}

#[test]
fn fk_unnamed_joints_are_zero_and_mimic_follows() {
    // left_finger_joint = 0.01 opens both fingers; the right finger mimics with multiplier -1.
    let v = json_ok(&[
        "urdf",
        "urdf/two_arm_gripper.urdf",
        "--fk",
        "--frame",
        "right_finger",
        "--q",
        "left_finger_joint=0.01",
        "--json",
    ]);
    // At q = 0 elsewhere: torso z 0.5, shoulder (0, 0.3, 0.4), elbow +0.4, hand +0.3,
    // finger (0.05, -0.01 - 0.01, 0).
    let expected = [0.75, 0.28, 0.9];
    for (i, e) in expected.iter().enumerate() {
        assert!(
            (f(&v["position"][i]) - e).abs() < 1e-12,
            "{}",
            v["position"]
        );
    }
    // The finger column (index 3) moves the right finger along -y.
    assert!((f(&v["jacobian"][1][3]) + 1.0).abs() < 1e-12);
}

#[test]
fn fk_text_output() {
    let (code, out, err) = tasl(&[
        "urdf",
        "urdf/planar_2r.urdf",
        "--fk",
        "--frame",
        "tip",
        "--q",
        "joint2=1.5707963267948966",
    ]);
    assert_eq!(code, 0, "{err}");
    // q2 = π/2: tip at (1, 0.8, 0).
    assert!(out.contains("position: [1 0.8 0]"), "{out}");
    assert!(out.contains("jacobian"), "{out}");
}

#[test]
fn fk_errors() {
    let cases: &[(&[&str], &str)] = &[
        (&["urdf", "urdf/ur5e.urdf", "--fk", "--frame", "tool1"], "error: unknown link 'tool1' in urdf/ur5e.urdf; did you mean 'tool0'?"),
        (&["urdf", "urdf/ur5e.urdf", "--fk", "--frame", "tool0", "--q", "elbow_jiont=1"], "unknown joint 'elbow_jiont' in --q for urdf/ur5e.urdf; did you mean 'elbow_joint'?"),
        (&["urdf", "urdf/two_arm_gripper.urdf", "--fk", "--frame", "torso", "--q", "right_finger_joint=0.01"], "joint 'right_finger_joint' is a mimic joint (it follows 'left_finger_joint')"),
        (&["urdf", "urdf/ur5e.urdf", "--fk", "--frame", "tool0", "--q", "elbow_joint=abc"], "not a number"),
        (&["urdf", "urdf/ur5e.urdf", "--fk", "--frame", "tool0", "--q", "elbow_joint=nan"], "not finite"),
        (&["urdf", "urdf/ur5e.urdf", "--fk", "--frame", "tool0", "--q", "elbow_joint=1,elbow_joint=2"], "given twice"),
        (&["urdf", "urdf/ur5e.urdf", "--fk"], "--fk needs --frame"),
        (&["urdf", "tests/data/urdf_bad/missing_limit.urdf"], "error: tests/data/urdf_bad/missing_limit.urdf: revolute joint 'elbow' has no position limits"),
        (&["urdf", "urdf/nope.urdf"], "error: cannot read urdf/nope.urdf"),
    ];
    for (args, expected) in cases {
        let (code, out, err) = tasl(args);
        assert_eq!(code, 1, "{args:?}: {out} {err}");
        assert!(err.contains(expected), "{args:?}: stderr was {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn closed_output_pipe_is_not_a_panic() {
    // `tasl urdf big.urdf | head -1`: the reader goes away before the output is written.
    // The tree text of 3000 links exceeds any pipe buffer, so the write must meet EPIPE.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long_chain.urdf");
    let mut text = String::from("<robot name=\"chain\"><link name=\"l0\"/>");
    for i in 1..3000 {
        text += &format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"fixed\"><parent link=\"l{}\"/><child link=\"l{i}\"/></joint>",
            i - 1
        );
    }
    text += "</robot>";
    std::fs::write(&path, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(["urdf", path.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run tasl");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(0), "{err}");
}

/// `tasl urdf --dynamics --json` prints the library's τ, M, G and C q̇; the closed-form 2R
/// Coriolis term checks the numbers independently; bad input is an error naming the option.
#[test]
fn dynamics_json_against_the_library_and_closed_form() {
    use tasl::dynamics::{mass_matrix, rnea};
    let v = json_ok(&[
        "urdf",
        "urdf/panda.urdf",
        "--dynamics",
        "--q",
        "panda_joint2=0.4,panda_joint4=-1.5",
        "--qd",
        "panda_joint1=0.3,panda_joint4=-0.2",
        "--qdd",
        "panda_joint6=1",
        "--json",
    ]);
    let model = RobotModel::from_file("urdf/panda.urdf").unwrap();
    let num = |x: &Value| -> Vec<f64> { x.as_array().unwrap().iter().map(f).collect() };
    let (q, qd, qdd) = (num(&v["q"]), num(&v["qd"]), num(&v["qdd"]));
    assert_eq!(q[1], 0.4);
    assert_eq!(qd[3], -0.2);
    let tau = rnea(&model, &q, &qd, &qdd, &tasl::dynamics::standard_gravity()).unwrap();
    let m = mass_matrix(&model, &q).unwrap();
    for (i, t) in num(&v["tau"]).iter().enumerate() {
        assert!((t - tau[i]).abs() < 1e-12, "tau[{i}]");
        for (k, x) in num(&v["mass_matrix"][i]).iter().enumerate() {
            assert!((x - m[(i, k)]).abs() < 1e-12);
        }
    }
    // The 2R arm: C q̇ of joint 2 is m2 l1 lc2 sin(q2) q̇1² (planar_2r.urdf's 0.8 kg, 1 m, 0.4 m).
    let v = json_ok(&[
        "urdf",
        "urdf/planar_2r.urdf",
        "--dynamics",
        "--q",
        "joint2=0.5",
        "--qd",
        "joint1=2",
        "--gravity",
        "0,0,0",
        "--json",
    ]);
    let c = f(&v["coriolis_torques"][1]);
    let want = 0.8 * 1.0 * 0.4 * 0.5f64.sin() * 4.0;
    assert!((c - want).abs() < 1e-12, "{c} vs {want}");
    assert_eq!(f(&v["gravity_torques"][0]), 0.0);
    let (code, _, err) = tasl(&[
        "urdf",
        "urdf/planar_2r.urdf",
        "--dynamics",
        "--qd",
        "joint3=1",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--qd") && err.contains("joint3"), "{err}");
    let (code, _, err) = tasl(&[
        "urdf",
        "urdf/planar_2r.urdf",
        "--dynamics",
        "--gravity",
        "0,0",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--gravity"), "{err}");
}
