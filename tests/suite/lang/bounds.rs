//! A variable bounded twice keeps the intersection of its velocity bounds: a later bound on
//! one joint tightens an earlier bound on the robot's joint array (eTaSL habit), a later wider
//! one does not loosen it, and bounds that do not overlap are an error naming both.

use std::path::Path;
use tasl::lang::{load_source, LoadedTask};

const ROBOT: &str = "robot arm = urdf(\"../../urdf/ur5e.urdf\")\n";

fn load(src: &str) -> Result<LoadedTask, String> {
    load_source(
        Path::new("case.task"),
        src,
        Path::new("tests/lang_fixtures"),
        &[],
    )
    .map_err(|d| d.render(false))
}

/// The (lower, upper) velocity bound of each joint, in the robot's order.
fn joint_bounds(t: &LoadedTask) -> Vec<(String, Option<f64>, Option<f64>)> {
    t.joints
        .iter()
        .map(|(name, v)| {
            let b = t
                .task
                .velocity_bounds()
                .iter()
                .filter(|b| b.var == *v)
                .collect::<Vec<_>>();
            assert!(b.len() <= 1, "one bound per variable, found {}", b.len());
            (
                name.clone(),
                b.first().and_then(|b| b.lower),
                b.first().and_then(|b| b.upper),
            )
        })
        .collect()
}

#[test]
fn a_later_joint_bound_tightens_the_array_bound() {
    let src = format!(
        "{ROBOT}bound velocity arm.joints() in [-1, 1]\n\
         bound velocity arm.joint(\"elbow_joint\") in [-0.5, 2]\n"
    );
    let t = load(&src).unwrap_or_else(|d| panic!("no longer \"bounded twice\":\n{d}"));
    for (name, lower, upper) in joint_bounds(&t) {
        if name.ends_with("elbow_joint") {
            // [−1, 1] ∩ [−0.5, 2]
            assert_eq!((lower, upper), (Some(-0.5), Some(1.0)), "{name}");
        } else {
            assert_eq!((lower, upper), (Some(-1.0), Some(1.0)), "{name}");
        }
    }
}

#[test]
fn the_intersection_does_not_depend_on_the_order_and_keeps_open_ends_open() {
    let a = format!(
        "{ROBOT}bound velocity arm.joint(\"elbow_joint\") in [-0.5, inf]\n\
         bound velocity arm.joints() in [-inf, 1]\n"
    );
    let t = load(&a).unwrap();
    let elbow = joint_bounds(&t)
        .into_iter()
        .find(|b| b.0.ends_with("elbow_joint"))
        .unwrap();
    assert_eq!((elbow.1, elbow.2), (Some(-0.5), Some(1.0)));
    let b = format!(
        "{ROBOT}bound velocity arm.joints() in [-inf, 1]\n\
         bound velocity arm.joint(\"elbow_joint\") in [-inf, 3]\n"
    );
    let t = load(&b).unwrap();
    let elbow = joint_bounds(&t)
        .into_iter()
        .find(|b| b.0.ends_with("elbow_joint"))
        .unwrap();
    assert_eq!((elbow.1, elbow.2), (None, Some(1.0)));
}

#[test]
fn disjoint_bounds_of_one_joint() {
    let src = format!(
        "{ROBOT}bound velocity arm.joints() in [-1, 1]\n\
         bound velocity arm.joint(\"elbow_joint\") in [1.5, 2]\n"
    );
    let Err(d) = load(&src) else {
        panic!("expected a diagnostic")
    };
    assert!(!d.contains("bounded twice"), "{d}");
    insta::assert_snapshot!("disjoint_joint_bounds", d);
}
