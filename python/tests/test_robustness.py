"""Nothing a caller does crashes the interpreter, steps do not leak, and controllers run in
threads as they do alone."""

import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import tasl

ABUSE = textwrap.dedent("""
    import math, sys
    import numpy as np
    import tasl

    root = sys.argv[1]
    task = tasl.load(root + "/tasks/follow_ur5e.task")
    ctrl = task.controller(0.001)
    q = task.initial
    attempts = [
        lambda: tasl.load(root + "/tasks/nope.task"),
        lambda: tasl.load(source="robot = ", name="x.task"),
        lambda: tasl.load(source="robot arm = urdf(\\"missing.urdf\\")", base_dir=root),
        lambda: tasl.load(root + "/tasks/circle.task", set={"r": math.inf}),
        lambda: tasl.load(root + "/tasks/circle.task", set={3: 1.0}),
        lambda: task.controller(-1.0),
        lambda: task.controller(0.001, solver=""),
        lambda: ctrl.step(0.0, q[:3]),
        lambda: ctrl.step(0.0, object()),
        lambda: ctrl.step(0.0, q, {"q_ref_elbow_joint": "x"}),
        lambda: ctrl.step(0.0, q, {"q_ref_elbow_joint": np.zeros((1000, 1000))}),
        lambda: ctrl.step(0.0, q, {"nope": 1.0}),
        lambda: ctrl.step(0.0, q, {"q_ref_elbow_joint": None}),
        lambda: ctrl.step(0.0, np.full(6, np.nan), {"q_ref_elbow_joint": math.inf}),
        lambda: ctrl.step(math.inf, q),
        lambda: ctrl.step(-1e300, q),
        lambda: ctrl.step(0.0, np.full(6, 1e308)),
        lambda: ctrl.step(0.0, q, {"q_ref_elbow_joint": 1e300}),
        lambda: tasl.learn([]),
        lambda: tasl.learn(root + "/tasks"),
        lambda: tasl.learn({"t": [1, 2]}),
        lambda: tasl.Model.from_json("{}"),
        lambda: tasl.Model.load(root + "/tasks/circle.task"),
        lambda: tasl.eval([], []),
        lambda: tasl.eval([[1.0, math.nan]], [np.zeros((2, 2))]),
    ]
    raised = 0
    for f in attempts:
        try:
            f()
        except tasl.Error:
            raised += 1
        except TypeError:
            raised += 1
    print("survived", len(attempts), "raised", raised)
    # The last one is not caught: a normal traceback and exit status 1, not a signal.
    tasl.load(root + "/tasks/nope.task")
""")


def test_bad_calls_raise_and_never_crash_the_interpreter(root, tmp_path):
    script = tmp_path / "abuse.py"
    script.write_text(ABUSE)
    p = subprocess.run([sys.executable, str(script), str(root)], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert p.returncode == 1, (p.returncode, p.stdout, p.stderr)
    assert "survived 25 raised" in p.stdout
    raised = int(p.stdout.split("raised")[1])
    # Every call but the finite-but-absurd steps raises (those fail as steps, with zero).
    assert raised >= 18, p.stdout
    assert "tasl.FileError" in p.stderr and "cannot read task file" in p.stderr
    assert "panicked" not in p.stderr and "PanicException" not in p.stderr


def _resident_kib():
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import resource
    return pages * resource.getpagesize() // 1024


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")
def test_a_hundred_thousand_steps_do_not_grow_memory(root):
    task = tasl.load(root / "tasks" / "follow_ur5e.task")
    ctrl = task.controller(0.001, max_failures=0)
    q = task.initial.copy()
    inputs = {"q_ref_elbow_joint": 1.6, "qd_ref_elbow_joint": 0.0}

    def steps(n, k0):
        for k in range(k0, k0 + n):
            r = ctrl.step(k * 0.001, q, inputs)
            # Read everything a result holds, so that the conversions run too.
            _ = (r.command, r.outputs, r.features, r.events, r.failure, r.phase, r.stop)
            q[:] = q + 0.001 * r.command
    steps(20_000, 0)
    before = _resident_kib()
    steps(100_000, 20_000)
    after = _resident_kib()
    # A leak of one result per step (hundreds of bytes) would be tens of MiB here.
    assert after - before < 1024, (before, after)


def _run(task, steps, out):
    ctrl = task.controller(0.001)
    q = task.initial.copy()
    for k in range(steps):
        r = ctrl.step(k * 0.001, q)
        out.append((r.command.copy(), r.outputs["tcp_position"].copy()))
        q += 0.001 * r.command


def test_two_controllers_in_two_threads_give_what_they_give_alone(root):
    task = tasl.load(root / "tasks" / "litmus_learned.task")
    alone = []
    _run(task, 600, alone)
    results = [[], []]
    threads = [threading.Thread(target=_run, args=(task, 600, results[i])) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for res in results:
        assert len(res) == len(alone)
        for (c1, p1), (c0, p0) in zip(res, alone):
            np.testing.assert_array_equal(c1, c0)
            np.testing.assert_array_equal(p1, p0)


def test_steps_release_the_gil(root):
    """With the interpreter's forced switching all but off, another thread runs only when this
    one releases the GIL: it counts during the steps only if the steps release it."""
    import time

    task = tasl.load(root / "tasks" / "panda_avoid.task")     # a slow tick (~1 ms)
    ctrl = task.controller(0.001)
    q = task.initial
    done = threading.Event()
    count = [0]

    def counter():
        while not done.is_set():
            count[0] += 1
            time.sleep(0)          # gives the GIL back at once when the main thread wants it

    interval = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        t = threading.Thread(target=counter)
        t.start()
        start, k = count[0], 0
        began = time.monotonic()
        # Step until the other thread has counted during a step (or 5 s have passed): without
        # the release it never can, with it the first step long enough to wake it does.
        while count[0] == start and time.monotonic() - began < 5.0:
            ctrl.step(k * 0.001, q)
            k += 1
        during = count[0] - start
        done.set()
        t.join()
    finally:
        sys.setswitchinterval(interval)
    assert during > 0, (during, k)


def test_one_controller_shared_by_threads_takes_turns(root):
    task = tasl.load(root / "tasks" / "move_to_pose.task")
    ctrl = task.controller(0.001)
    q = task.initial
    errors = []

    def hammer():
        try:
            for k in range(300):
                assert ctrl.step(k * 0.001, q).ok
        except Exception as e:            # noqa: BLE001 - reported below
            errors.append(e)
    threads = [threading.Thread(target=hammer) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and ctrl.stats()["ticks"] == 1200
