//! The tick cost of distance rows on the Panda (`urdf/panda.urdf`, 7 DOF): a 6-D pose
//! constraint plus N hard `target_lower` rows, each the signed distance between a link
//! capsule and a sphere obstacle (parry3d's contact query, witness-point Jacobian).
//!
//! * `pairs/0`: the pose constraint alone (the baseline);
//! * `pairs/10`, `pairs/50`: 10 and 50 link–obstacle pairs, every query exact;
//! * `pairs/50_far`: 50 pairs whose obstacles are beyond the 0.2 m activation distance, so
//!   the broad phase skips the exact query.
//!
//! * `query/*`: one query alone (exact capsule–sphere, box–capsule through GJK, pruned).
//!
//! Run with `cargo bench --bench proximity -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::hint::black_box;
use std::sync::Arc;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::ExprGraph;
use tasl::geometry::{Body, DistanceNode, Part};
use tasl::robot::{RobotExpressions, RobotModel};
use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};

const Q0: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
const LINKS: [&str; 7] = [
    "panda_link1",
    "panda_link2",
    "panda_link3",
    "panda_link4",
    "panda_link5",
    "panda_link6",
    "panda_link7",
];

/// The Panda task with `pairs` distance rows; obstacles at `ring` m from the base axis.
fn task(pairs: usize, ring: f64, activation: f64) -> Task {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/panda.urdf");
    let model = RobotModel::from_file(path).expect("urdf/panda.urdf loads");
    let mut g = ExprGraph::new();
    let robot = RobotExpressions::build(&model, &mut g).expect("kinematics");
    for (i, (v, _)) in robot.joint_vars().to_vec().iter().enumerate() {
        g.variable_info_mut(*v).initial = Q0[i];
    }
    let tool = robot.link_frame("tcp").expect("tcp link");
    let goal = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.45, 0.1, 0.4),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.3),
    ));
    // A capsule of radius 6 cm and length 15 cm per link (the URDF has no collision shapes).
    let links: Vec<Arc<Body>> = LINKS
        .iter()
        .map(|l| {
            let part = Part::capsule(Isometry3::translation(0.0, 0.0, -0.05), 0.06, 0.15).unwrap();
            Arc::new(Body::new(*l, vec![part]))
        })
        .collect();
    let mut rows = Vec::new();
    for k in 0..pairs {
        let angle = k as f64 * 2.399; // golden angle: spread around the base
        let centre = Translation3::new(
            ring * angle.cos(),
            ring * angle.sin(),
            0.2 + 0.6 * ((k % 5) as f64 / 4.0),
        );
        let obstacle = Arc::new(Body::new(
            format!("ball{k}"),
            vec![Part::sphere(Isometry3::identity(), 0.05).unwrap()],
        ));
        let frame = g.const_frame(&Isometry3::from_parts(centre, UnitQuaternion::identity()));
        let link = links[k % links.len()].clone();
        let lf = robot.link_frame(LINKS[k % LINKS.len()]).unwrap();
        let node = Arc::new(DistanceNode::new(link, obstacle, activation));
        let out = g.node(node, &[lf.into(), frame.into()]).unwrap();
        rows.push(out[0]);
    }
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let pose = Constraint::error(
        "pose",
        tool.into(),
        4.0,
        Target::Equal(goal.into()),
        Priority::Soft,
        w,
    );
    task.add_constraint(pose.unwrap()).unwrap();
    for (k, d) in rows.into_iter().enumerate() {
        let band = Target::Band {
            lower: vec![Some(0.02)],
            upper: vec![None],
        };
        let c = Constraint::error(format!("avoid{k}"), d, 5.0, band, Priority::Hard, w);
        task.add_constraint(c.unwrap()).unwrap();
    }
    task
}

fn ticks(c: &mut Criterion) {
    let mut group = c.benchmark_group("pairs");
    for (name, pairs, ring, activation) in [
        ("0", 0, 0.6, f64::INFINITY),
        ("10", 10, 0.6, f64::INFINITY),
        ("50", 50, 0.6, f64::INFINITY),
        ("50_far", 50, 3.0, 0.2),
    ] {
        let mut ctl = Controller::new(
            task(pairs, ring, activation),
            &ControllerSettings::default(),
        )
        .unwrap();
        let dt = 1e-3;
        let mut k = 0u64;
        ctl.tick(0.0).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                if k.is_multiple_of(2000) {
                    for (i, q) in Q0.iter().enumerate() {
                        ctl.set_position(tasl::expr::VarId(i as u32), *q);
                    }
                }
                let r = ctl.tick(black_box(k as f64 * dt)).unwrap();
                black_box(r.timing);
                ctl.integrate(dt);
            })
        });
    }
    group.finish();
}

/// One query alone: an exact capsule–sphere pair, a box–capsule pair (GJK) and a pair
/// beyond the activation distance (the broad phase only).
fn queries(c: &mut Criterion) {
    use tasl::geometry::signed_distance;
    let mut group = c.benchmark_group("query");
    let capsule = Body::new(
        "capsule",
        vec![Part::capsule(Isometry3::identity(), 0.06, 0.15).unwrap()],
    );
    let ball = Body::new(
        "ball",
        vec![Part::sphere(Isometry3::identity(), 0.05).unwrap()],
    );
    let cube = Body::new(
        "box",
        vec![Part::cuboid(Isometry3::identity(), nalgebra::Vector3::new(0.1, 0.2, 0.3)).unwrap()],
    );
    let pose_a = Isometry3::from_parts(
        Translation3::new(0.1, 0.0, 0.3),
        UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1),
    );
    let near = Isometry3::translation(0.4, 0.1, 0.2);
    let far = Isometry3::translation(3.0, 0.1, 0.2);
    group.bench_function("capsule_sphere", |b| {
        b.iter(|| {
            black_box(signed_distance(
                &capsule,
                &pose_a,
                &ball,
                black_box(&near),
                f64::INFINITY,
            ))
        })
    });
    group.bench_function("box_capsule", |b| {
        b.iter(|| {
            black_box(signed_distance(
                &cube,
                &pose_a,
                &capsule,
                black_box(&near),
                f64::INFINITY,
            ))
        })
    });
    group.bench_function("pruned", |b| {
        b.iter(|| {
            black_box(signed_distance(
                &capsule,
                &pose_a,
                &ball,
                black_box(&far),
                0.2,
            ))
        })
    });
    group.finish();
}

criterion_group!(benches, ticks, queries);
criterion_main!(benches);
