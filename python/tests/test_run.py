"""`tasl.run`: the library's Session from Python, against `tasl run`.

trace.csv is compared byte for byte, summary.json as the Rust suite's Session test compares it
(tests/suite/run/session.rs: everything but the wall-clock `tick_us` and the `task` name,
which is the path as each was given it). The trace's numpy columns are compared exactly with
trace.csv parsed back (its numbers are shortest round-trip digits).
"""

import json
import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import tasl
from conftest import run_cli
from loops import read_trace
from test_identity import _references


def _summary(path):
    s = json.loads(path.read_text())
    s["tick_us"] = None
    s["task"] = None
    return s


def _assert_columns_are_the_csv(result, csv_path):
    header, rows = read_trace(csv_path)
    assert list(result.trace) == header
    for c, name in enumerate(header):
        cells = [row[c] for row in rows]
        got = result.trace[name]
        if name in ("event", "phase"):
            assert got.tolist() == cells, name
        else:
            want = np.array([float(x) if x else math.nan for x in cells])
            assert got.dtype == np.float64 and np.array_equal(got, want, equal_nan=True), name


def _cases(root, tmp):
    refs = tmp / "refs.csv"
    _references(refs, dropout_at=0.1, gap=(0.2, 0.26))
    hand = root / "tasks" / "proximity" / "hand.csv"
    return {
        "move_to_pose": ("move_to_pose", {}, []),
        "redundancy": ("redundancy", {"duration": 2.0}, ["--duration", "2"]),
        # Phases: the `phase` text column.
        "press_phases": ("press_phases", {}, []),
        # The declared compliant environment: the kinematic arm in the contact world.
        "press": ("press", {"duration": 3.0}, ["--duration", "3"]),
        # Start positions, another period, the Clarabel solver and a parameter override.
        "options": (
            "move_to_pose",
            {"q0": {"elbow_joint": 1.4}, "dt": 0.002, "duration": 1.5, "solver": "clarabel",
             "set": {"k": 2.0}},
            ["--q0", "elbow_joint=1.4", "--dt", "0.002", "--duration", "1.5", "--solver",
             "clarabel", "--set", "k=2"],
        ),
        # Replayed inputs: the person's hand, a frame `with velocity`.
        "avoid_hand_replayed": ("avoid_hand", {"inputs": hand}, ["--inputs", hand]),
        # Replayed references with a dropout and a gap: stale inputs, the failure stop.
        "follow_stale": (
            "follow_ur5e",
            {"inputs": refs, "input_timeout": 0.02, "max_failures": 20, "duration": 0.5},
            ["--inputs", refs, "--input-timeout", "0.02", "--max-failures", "20",
             "--duration", "0.5"],
        ),
    }


CASE_NAMES = ["move_to_pose", "redundancy", "press_phases", "press", "options",
              "avoid_hand_replayed", "follow_stale"]


@pytest.mark.parametrize("case", CASE_NAMES)
def test_run_writes_the_files_tasl_run_writes(case, root, tasl_bin, tmp_path):
    name, kwargs, flags = _cases(root, tmp_path)[case]
    task = root / "tasks" / f"{name}.task"
    cli, lib = tmp_path / "cli", tmp_path / "lib"
    r = run_cli(tasl_bin, "run", task, "--out", cli, "-q", *flags)
    result = tasl.run(task, out=lib, **kwargs)
    assert r.returncode == (0 if result.ok else 2), r.stderr
    assert (cli / "trace.csv").read_bytes() == (lib / "trace.csv").read_bytes()
    assert _summary(cli / "summary.json") == _summary(lib / "summary.json")
    assert result.summary == json.loads((lib / "summary.json").read_text())
    assert result.ticks == result.summary["ticks"] == len(result.trace["time"])
    assert result.stop_reason == result.summary["stop_reason"]
    _assert_columns_are_the_csv(result, lib / "trace.csv")
    if case == "follow_stale":
        assert not result.ok and result.stop_reason.startswith("error: 20 consecutive")
        assert "stale_input" in result.summary["failures_by_reason"]
    if case == "press_phases":
        assert "phase" in result.trace and len(set(result.trace["phase"])) > 1


def test_without_an_output_folder_the_trace_stays_in_memory(root, tmp_path):
    task = root / "tasks" / "move_to_pose.task"
    on_disk = tasl.run(task, duration=0.5, out=tmp_path / "csv")
    binary = tasl.run(task, duration=0.5, out=tmp_path / "bin", trace_format="bin")
    in_memory = tasl.run(task, duration=0.5)
    assert in_memory.out is None and not (tmp_path / "bin" / "trace.csv").exists()
    assert (tmp_path / "bin" / "trace.bin").is_file()
    for other in (binary, in_memory):
        assert list(other.trace) == list(on_disk.trace)
        for name, column in on_disk.trace.items():
            numeric = column.dtype == np.float64
            assert np.array_equal(other.trace[name], column, equal_nan=numeric), name


def test_progress_is_called_with_the_gil_and_can_stop_the_run(root):
    task = root / "tasks" / "move_to_pose.task"
    calls = []
    result = tasl.run(task, duration=0.3, progress=lambda k, n: calls.append((k, n)),
                      progress_interval=0.0)
    assert calls[-1] == (result.ticks, 301)
    assert [k for k, _ in calls[:-1]] == list(range(1, result.ticks + 1))

    class Enough(Exception):
        pass

    def stop(k, n):
        if k == 50:
            raise Enough(k)

    with pytest.raises(Enough):
        tasl.run(task, duration=0.3, progress=stop, progress_interval=0.0)


def test_a_run_releases_the_gil(root):
    """With forced switching all but off, another thread counts during the run only if the
    run releases the GIL (as in test_robustness for `step`)."""
    task = root / "tasks" / "panda_avoid.task"     # about 1 ms a tick
    done = threading.Event()
    count = [0]

    def counter():
        while not done.is_set():
            count[0] += 1
            time.sleep(0)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        t = threading.Thread(target=counter)
        t.start()
        time.sleep(0.05)
        start = count[0]
        tasl.run(task, duration=0.3, progress_interval=10.0)
        during = count[0] - start
        done.set()
        t.join()
    finally:
        sys.setswitchinterval(interval)
    assert during > 0


def _robot_sim(tasl_bin, root, task):
    """`tasl robot-sim` standing the UR5e where `task` starts it; returns (process, url)."""
    p = subprocess.Popen(
        [str(tasl_bin), "robot-sim", "--listen", "127.0.0.1:0", "urdf/ur5e.urdf",
         "--initial-from", str(task)],
        cwd=root, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    first = p.stderr.readline()
    at = first.rfind("127.0.0.1:")
    assert at >= 0, first
    # Keep reading its log so that it never blocks on a full pipe.
    threading.Thread(target=p.stderr.read, daemon=True).start()
    return p, "udp://" + first[at:].strip()


def test_a_network_robot_in_lock_step_retraces_the_built_in_arm(root, tasl_bin, tmp_path):
    task = root / "tasks" / "move_to_pose.task"
    servers = [_robot_sim(tasl_bin, root, task) for _ in range(2)]
    try:
        (_, mine), (_, theirs) = servers
        net = tasl.run(task, robot=mine, lockstep=True, duration=1.0, out=tmp_path / "lib")
        r = run_cli(tasl_bin, "run", task, "--robot", theirs, "--lockstep", "--duration", "1",
                    "--out", tmp_path / "cli", "-q")
        assert r.returncode == 0, r.stderr
    finally:
        for p, _ in servers:
            p.kill()
            p.wait()
    assert net.ok and net.summary["link"]["received"] == net.ticks
    assert net.summary["link"]["missing"] == 0
    assert (tmp_path / "lib" / "trace.csv").read_bytes() == \
        (tmp_path / "cli" / "trace.csv").read_bytes()
    sim = tasl.run(task, duration=1.0)
    assert sim.ticks == net.ticks
    for name, column in sim.trace.items():
        if name.startswith(("q.", "qdot.")):
            assert np.max(np.abs(net.trace[name] - column)) <= 1e-12, name


def test_a_network_robot_nobody_serves_is_a_robot_error(root):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(tasl.RobotError):
        tasl.run(root / "tasks" / "move_to_pose.task", robot=f"udp://127.0.0.1:{port}",
                 lockstep=True, duration=0.1)


@pytest.mark.skipif(not tasl.HAS_MUJOCO, reason="this tasl was built without MuJoCo")
def _without_the_held_monitor(root, tmp_path):
    """panda_press.task without its exit monitor (as tests/suite/mujoco_tasks.rs runs it), so
    that the run goes on holding the force; the URDF by its absolute path."""
    text = (root / "tasks" / "panda_press.task").read_text()
    start = text.index("monitor held")
    end = text.index("=> exit", start) + len("=> exit")
    text = text[:start] + text[end:]
    text = text.replace('urdf("../urdf/panda.urdf")', f'urdf("{root / "urdf" / "panda.urdf"}")')
    task = tmp_path / "panda_press_held.task"
    task.write_text(text)
    return task


def test_mujoco_runs_the_panda_pressing_the_box(root, tasl_bin, tmp_path):
    shipped = tasl.run(root / "tasks" / "panda_press.task", robot="mujoco",
                       scene=root / "tasks" / "scenes" / "box.xml")
    # As shipped, the task exits once the force is held (after 3 s, within 0.05 N).
    assert shipped.ok and shipped.stop_reason == "monitor:held", shipped.stop_reason
    assert 3.0 < shipped.trace["time"][-1] < 10.0
    task = _without_the_held_monitor(root, tmp_path)
    scene = root / "tasks" / "scenes" / "box.xml"
    result = tasl.run(task, robot="mujoco", scene=scene, duration=6.0, out=tmp_path / "lib")
    assert result.ok and result.stop_reason == "duration", result.stop_reason
    t = result.trace["time"]
    # docs/mujoco.md: the Panda holds 9.9925–10.0050 N on the box over 4–6 s.
    held = result.trace["f_normal"][(t >= 4.0) & (t <= 6.0)]
    assert len(held) == 2001
    assert held.min() > 9.99 and held.max() < 10.01, (held.min(), held.max())
    r = run_cli(tasl_bin, "run", task, "--robot", "mujoco", "--scene", scene,
                "--duration", "6", "--out", tmp_path / "cli", "-q")
    if "without the `mujoco` feature" in r.stderr:
        pytest.skip("the `tasl` binary to compare with was built without MuJoCo")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cli" / "trace.csv").read_bytes() == \
        (tmp_path / "lib" / "trace.csv").read_bytes()
    assert _summary(tmp_path / "cli" / "summary.json") == _summary(tmp_path / "lib" /
                                                                   "summary.json")


@pytest.mark.skipif(tasl.HAS_MUJOCO, reason="this tasl was built with MuJoCo")
def test_mujoco_without_the_feature_says_so(root):
    with pytest.raises(tasl.RobotError, match="without the `mujoco` feature"):
        tasl.run(root / "tasks" / "panda_press.task", robot="mujoco",
                 scene=root / "tasks" / "scenes" / "box.xml")


def test_what_does_not_fit_raises_typed_errors(root, tmp_path):
    move = root / "tasks" / "move_to_pose.task"
    with pytest.raises(tasl.OptionError) as e:
        tasl.run(root / "tasks" / "press.task", scene=root / "tasks" / "scenes" / "table.xml")
    assert str(e.value) == "--scene needs --robot mujoco"
    with pytest.raises(tasl.OptionError, match="lockstep needs a network robot"):
        tasl.run(move, lockstep=True)
    with pytest.raises(tasl.OptionError, match="udp://HOST:PORT"):
        tasl.run(move, robot="tcp://127.0.0.1:1")
    with pytest.raises(tasl.OptionError, match="did you mean `elbow_joint`"):
        tasl.run(move, q0={"elbow_jiont": 0.1})
    with pytest.raises(tasl.OptionError, match=r"--dt \(2 s\) is longer than the run duration"):
        tasl.run(move, dt=2.0, duration=1.0)
    with pytest.raises(tasl.OptionError, match="duration"):
        tasl.run(move, duration=-1.0)
    with pytest.raises(tasl.OptionError, match="trace format"):
        tasl.run(move, trace_format="json")
    with pytest.raises(tasl.OptionError, match="solver"):
        tasl.run(move, solver="osqp")
    with pytest.raises(tasl.OptionError, match="input_timeout goes with inputs"):
        tasl.run(move, input_timeout=0.1)
    with pytest.raises(tasl.OptionError, match="progress must be callable"):
        tasl.run(move, progress=3)
    # One input fed by two sources (the Rust suite's case).
    replayed = tmp_path / "inputs.csv"
    replayed.write_text("time,q_ref_elbow_joint\n0,1.5\n")
    followed = tmp_path / "q.csv"
    followed.write_text("time,q.elbow_joint\n0,1.5708\n1,1.6\n")
    with pytest.raises(tasl.OptionError) as e:
        tasl.run(root / "tasks" / "follow_ur5e.task", inputs=replayed, follow=followed)
    assert str(e.value) == "input `q_ref_elbow_joint` is fed both by --inputs and by --follow"
    # A replayed file that does not fit the task.
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("time,no_such_input\n0,1\n")
    with pytest.raises(tasl.InputError, match="no_such_input"):
        tasl.run(root / "tasks" / "follow_ur5e.task", inputs=wrong)
    with pytest.raises(tasl.FileError):
        tasl.run(tmp_path / "missing.task")
    bad = tmp_path / "bad.task"
    bad.write_text("param k = \n")
    with pytest.raises(tasl.TaskError) as e:
        tasl.run(bad)
    assert e.value.diagnostics and e.value.diagnostics[0].line == 1
    # An output folder that cannot be made (a file is in the way).
    blocked = tmp_path / "file"
    blocked.write_text("")
    with pytest.raises(tasl.FileError, match="creating output directory"):
        tasl.run(move, out=blocked / "out")
