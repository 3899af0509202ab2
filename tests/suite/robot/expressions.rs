//! Link frames built in the expression graph agree with the numeric kinematics: values and
//! the graph's forward-mode Jacobians against `RobotModel::forward_kinematics` / `jacobian`.
use std::f64::consts::PI;
use tasl::expr::{AnyExpr, Evaluator, ExprGraph, Value, VarKind};
use tasl::robot::{RobotExpressions, RobotModel, UrdfError};
use tasl::support::random::SplitMix64 as Rng;

fn load(name: &str) -> RobotModel {
    RobotModel::from_file(format!("{}/urdf/{name}", env!("TASL_ROOT"))).unwrap()
}

#[test]
fn graph_frames_and_jacobians_match_numeric_kinematics() {
    for (seed, name) in [
        "planar_2r.urdf",
        "ur5e.urdf",
        "panda.urdf",
        "two_arm_gripper.urdf",
    ]
    .iter()
    .enumerate()
    {
        let model = load(name);
        let mut graph = ExprGraph::new();
        let rx = RobotExpressions::build(&model, &mut graph).unwrap();
        assert_eq!(rx.joint_vars().len(), model.dof());
        for (c, &k) in model.independent_joints().iter().enumerate() {
            let j = &model.joints()[k];
            let (v, _) = rx.joint_var(&j.name).unwrap();
            assert_eq!(v, rx.joint_vars()[c].0);
            let info = &graph.variables()[v.0 as usize];
            assert_eq!(info.name, j.name);
            assert_eq!(info.kind, VarKind::Joint);
            assert_eq!(info.position_limits, j.limits.lower.zip(j.limits.upper));
            assert_eq!(info.velocity_limit, j.limits.velocity);
        }
        let mut ev = Evaluator::for_all(&graph);
        let mut rng = Rng::new(seed as u64 + 100);
        let (mut worst_v, mut worst_j) = (0.0f64, 0.0f64);
        for _ in 0..50 {
            let q: Vec<f64> = model
                .independent_joints()
                .iter()
                .map(|&k| {
                    let l = &model.joints()[k].limits;
                    rng.range(l.lower.unwrap_or(-PI), l.upper.unwrap_or(PI))
                })
                .collect();
            for (c, &(v, _)) in rx.joint_vars().iter().enumerate() {
                ev.set_position(v, q[c]);
            }
            ev.evaluate(&graph, 0.0);
            let poses = model.forward_kinematics(&q).unwrap();
            for (l, link) in model.links().iter().enumerate() {
                let f = rx.link_frame(&link.name).unwrap();
                let Value::Frame { rotation, origin } = ev.value(AnyExpr::from(f)) else {
                    panic!("not a frame")
                };
                let iso = poses[l];
                worst_v = worst_v.max((origin - iso.translation.vector).norm());
                worst_v =
                    worst_v.max((rotation - iso.rotation.to_rotation_matrix().into_inner()).norm());
                let jg = ev.jacobian(AnyExpr::from(f));
                let jn = model.jacobian(&q, l).unwrap();
                assert_eq!((jg.nrows(), jg.ncols()), (6, jn.ncols()));
                worst_j = worst_j.max((jg - jn).abs().max());
            }
        }
        eprintln!("{name}: graph vs numeric: value {worst_v:e}, jacobian {worst_j:e}");
        assert!(
            worst_v <= 1e-9 && worst_j <= 1e-9,
            "{name}: value {worst_v}, jacobian {worst_j}"
        );
    }
}

#[test]
fn floating_joint_is_rejected_by_the_builder() {
    let text = r#"<robot name="r"><link name="world"/><link name="body"/>
        <joint name="free" type="floating"><parent link="world"/><child link="body"/></joint></robot>"#;
    let model = RobotModel::from_str(text, "f.urdf").unwrap();
    let mut graph = ExprGraph::new();
    let e = RobotExpressions::build(&model, &mut graph).unwrap_err();
    assert!(matches!(e, UrdfError::Unsupported { .. }));
    let s = e.to_string();
    assert!(
        s.starts_with("floating joint 'free' is not supported by the kinematics")
            && s.contains("make the joint fixed"),
        "{s}"
    );
}

#[test]
fn unknown_names_are_none() {
    let model = load("planar_2r.urdf");
    let mut graph = ExprGraph::new();
    let rx = RobotExpressions::build(&model, &mut graph).unwrap();
    assert!(rx.link_frame("nope").is_none());
    assert!(
        rx.joint_var("tip_joint").is_none(),
        "fixed joints have no variable"
    );
    assert!(rx.joint_var("joint2").is_some());
}
