//! End to end: the Python client (bridges/python/tasl_stream.py) streams action chunks at
//! 10 Hz to `tasl run --stream` on the simulated arm, which tracks them in real time.

use super::admittance::start_pose;
use crate::run_common::{root, Trace};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const CLIENT: &str = r#"
import sys, time
sys.path.insert(0, sys.argv[1])
import tasl_stream as ts
port = int(sys.argv[2])
p0 = [float(v) for v in sys.argv[3:6]]
q = ts.quaternion_from_rotvec([float(v) for v in sys.argv[6:9]])
d = [0.04, 0.02, -0.03]
def ref(t):
    u = min(max((t - 0.5) / 2.0, 0.0), 1.0)
    s = u * u * (3 - 2 * u)
    return [p0[i] + d[i] * s for i in range(3)]
c = ts.StreamClient("127.0.0.1", port)
while c.now() < 3.3:
    t = c.now()
    c.send_chunk([ts.sample(t + 0.05 * k, pose=ref(t + 0.05 * k) + q) for k in range(20)])
    time.sleep(0.1)
c.end()
stop = c.wait_stop(10.0)
print(stop["reason"], len(c.acks), len(c.errors))
"#;

/// The reference the client streams.
fn reference(p0: [f64; 3], t: f64) -> [f64; 3] {
    let d = [0.04, 0.02, -0.03];
    let u = ((t - 0.5) / 2.0).clamp(0.0, 1.0);
    let s = u * u * (3.0 - 2.0 * u);
    [p0[0] + d[0] * s, p0[1] + d[1] * s, p0[2] + d[2] * s]
}

#[test]
fn the_python_client_streams_chunks_that_the_simulated_arm_tracks() {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("skipped: python3 is not on the PATH (the end-to-end stream test needs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (p0, rv) = start_pose(&dir.path().join("start"));
    let out_dir = dir.path().join("run");
    let mut run = Command::new(env!("CARGO_BIN_EXE_tasl"))
        .args([
            "run",
            "tasks/admittance.task",
            "--stream",
            "127.0.0.1:0",
            "--dt",
            "0.002",
        ])
        .args(["--duration", "30", "--stream-wait", "20", "-q", "--out"])
        .arg(&out_dir)
        .current_dir(root())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(run.stderr.take().unwrap());
    let mut line = String::new();
    let port = loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "tasl run ended before listening"
        );
        if let Some(addr) = line.trim().strip_prefix("stream: listening on ") {
            break addr.rsplit(':').next().unwrap().to_string();
        }
    };
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).unwrap();
        s
    });
    let script = dir.path().join("client.py");
    std::fs::write(&script, CLIENT).unwrap();
    let mut args = vec![root().join("bridges/python").display().to_string(), port];
    args.extend(p0.iter().chain(&rv).map(|v| v.to_string()));
    let client = Command::new("python3")
        .arg(&script)
        .args(&args)
        .output()
        .unwrap();
    let status = run.wait().unwrap();
    let log = rest.join().unwrap();
    let said = String::from_utf8_lossy(&client.stdout);
    assert!(
        client.status.success(),
        "client: {said}{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(status.success(), "tasl run: {log}");
    let words: Vec<&str> = said.split_whitespace().collect();
    assert_eq!(words[0], "stream_end", "{said}");
    let acks: u64 = words[1].parse().unwrap();
    assert!(acks >= 25, "{acks} chunks acknowledged");
    assert_eq!(words[2], "0", "errors: {said}");

    let t = Trace::read(&out_dir);
    let time = t.series("time");
    let col = |n: &str| t.series(n);
    let (px, py, pz) = (col("tcp.x"), col("tcp.y"), col("tcp.z"));
    let (rx, ry, rz) = (col("reference.x"), col("reference.y"), col("reference.z"));
    let (mut worst_ref, mut worst_track, mut worst_end) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..time.len() {
        // Before the first chunk the input holds its default.
        if time[i] < 0.2 {
            continue;
        }
        let r = reference(p0, time[i]);
        let fed = [rx[i], ry[i], rz[i]];
        let p = [px[i], py[i], pz[i]];
        let dist = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        worst_ref = worst_ref.max(dist(fed, r));
        worst_track = worst_track.max(dist(p, r));
        if time[i] > 3.1 {
            worst_end = worst_end.max(dist(p, r));
        }
    }
    let last = *time.last().unwrap();
    assert!(last > 3.1, "the run ended at {last} s");
    // The interpolated reference is the client's trajectory (up to the clock offset of the
    // hello, about a millisecond at 4 cm/s); the tcp lags it by speed/k_track ≈ 2 mm while it
    // moves and settles once it stops. Measured on the 2-core machine, idle and with eight
    // busy loops beside the build (load ≈ 10): reference within 1.1e-4 m, tracking within
    // 2.0e-3 m in every run, so both bounds keep a margin of 2× or more under load.
    assert!(
        worst_ref < 5e-4,
        "reference off the client's trajectory by {worst_ref} m"
    );
    assert!(worst_track < 4e-3, "tracking error {worst_track} m");
    assert!(worst_end < 3e-4, "error after the motion {worst_end} m");
    eprintln!("fed reference within {worst_ref:.1e} m, tracking within {worst_track:.1e} m, settled within {worst_end:.1e} m; {acks} chunks");
}
