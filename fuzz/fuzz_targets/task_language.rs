//! The task language from text through the checker, compilation and two ticks. Paths in the
//! text resolve against the repository's tasks/ folder, so `urdf("../urdf/panda.urdf")` and
//! the shipped models load.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};
use tasl::control::{Controller, ControllerSettings};

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tasks");
    let Ok(loaded) = tasl::lang::load_source(Path::new("fuzz.task"), src, &base, &[]) else {
        return;
    };
    let Ok(mut ctrl) = Controller::new(loaded.task, &ControllerSettings::default()) else {
        return;
    };
    for k in 0..2 {
        if ctrl.tick(k as f64 * 0.001).is_ok() {
            assert!(ctrl.velocities().iter().all(|v| v.is_finite()));
        }
        ctrl.integrate(0.001);
    }
});
