//! The Python robot side under `bridges/python` against its protocol checks (standard library
//! only). It needs `python3` on the PATH, as the CI machine has.

use std::path::Path;
use std::process::Command;

#[test]
fn python_robot_side_follows_the_protocol_document() {
    let dir = Path::new(env!("TASL_ROOT")).join("bridges/python");
    let out = Command::new("python3")
        .args(["-m", "unittest", "discover", "-s"])
        .arg(&dir)
        .current_dir(&dir)
        .output()
        .expect("python3 not found: the bridge tests need Python 3 (standard library only)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("OK"), "{stderr}");
}
