//! The task shown in the README checks, and reaches its goal on the simulated arm.

use std::path::Path;
use tasl::control::{Controller, ControllerSettings};

#[test]
fn readme_task_example_checks_and_runs_to_its_monitor() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let section = readme
        .split("## What a task looks like")
        .nth(1)
        .expect("README has the example section");
    let src = section.split("```").nth(1).expect("a code block");
    let loaded = tasl::lang::load_source(Path::new("README.md"), src, Path::new("tasks"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)));
    let mut ctl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let dt = 0.002;
    let mut exited = None;
    for k in 0..4000 {
        let t = k as f64 * dt;
        if let Some(name) = ctl.tick(t).unwrap().exit.clone() {
            exited = Some((name, t));
            break;
        }
        ctl.integrate(dt);
    }
    let (name, t) = exited.expect("the monitor fires within 8 s");
    assert_eq!(name, "reached");
    assert!(t > 1.0, "a 1e-5 m goal is not reached instantly (t = {t})");
}
