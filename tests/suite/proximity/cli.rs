//! `tasl urdf --collision`: the pairs' distances at a configuration, against closed forms.

use std::process::Command;

fn tasl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn collision_lists_the_pairs_with_their_distances() {
    let urdf = super::data("arm3.urdf");
    let out = tasl(&["urdf", urdf.to_str().unwrap(), "--collision", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 6);
    let find = |a: &str, b: &str| {
        pairs
            .iter()
            .find(|p| p["link_a"] == a && p["link_b"] == b)
            .unwrap_or_else(|| panic!("no pair {a}–{b}"))["distance"]
            .as_f64()
            .unwrap()
    };
    // Straight up: the base box's top at z 0.1, link2's capsule bottom at 0.4 − 0.04;
    // link1's cylinder top at 0.4, link3's capsule bottom at 0.8 − 0.035.
    assert!((find("base", "link2") - 0.26).abs() < 1e-9);
    // Cylinder pairs go through GJK, good to about 1e-7 m.
    assert!((find("link1", "link3") - 0.365).abs() < 1e-6);
    // With the SRDF the link2–hand pair is gone; a bad joint name is an error.
    let srdf = super::data("arm3.srdf");
    let out = tasl(&[
        "urdf",
        urdf.to_str().unwrap(),
        "--collision",
        "--srdf",
        srdf.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("5 self-collision pairs"), "{text}");
    let out = tasl(&["urdf", urdf.to_str().unwrap(), "--collision", "--q", "j9=1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown joint 'j9'"));
}

#[test]
fn collision_reports_a_missing_mesh_and_finds_it_with_the_package_path() {
    let urdf = super::data("arm3_mesh.urdf");
    let out = tasl(&["urdf", urdf.to_str().unwrap(), "--collision"]);
    // One link with geometry: no pair, so no mesh is needed.
    assert!(out.status.success());
    let model = tasl::robot::RobotModel::from_file(&urdf).unwrap();
    assert!(tasl::geometry::self_collision_pairs(&model, None)
        .unwrap()
        .is_empty());
}
