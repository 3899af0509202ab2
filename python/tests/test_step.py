"""Controller.step: input layouts, the safety policy (zero command with the reason), and the
errors of arguments that do not fit the task."""

import math

import numpy as np
import pytest

import tasl

FRAME_TASK = """robot arm = urdf("urdf/ur5e.urdf") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
input goal: frame = frame(rot_z(0), vector(0.3, 0.1, 0.4))
input axis: rotation = rot_x(0)
input push: wrench
input speed: twist
input offset: vector = vector(0, 0, 0)
input gain: scalar = 1
let tcp = arm.frame("tool0")
constraint reach: error tcp.origin = goal.origin + offset gain 2 weight gain
output goal_out = goal
output axis_out = axis
output push_out = push
output speed_out = speed
output offset_out = offset
output gain_out = gain
"""


@pytest.fixture(scope="module")
def frames(root):
    return tasl.load(source=FRAME_TASK, base_dir=root, name="frames.task")


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_every_frame_layout_gives_the_same_input(frames):
    R = rot_z(0.4)
    p = np.array([0.2, -0.1, 0.5])
    h = np.eye(4)
    h[:3, :3], h[:3, 3] = R, p
    quat = [0, 0, math.sin(0.2), math.cos(0.2)]
    layouts = [h, [*p, *quat], (p, quat), (p, R), h.tolist()]
    for layout in layouts:
        ctrl = frames.controller(0.001)
        r = ctrl.step(0.0, frames.initial, {"goal": layout})
        assert r.ok, r.failure
        np.testing.assert_allclose(r.outputs["goal_out"], h, atol=1e-15)


def test_every_type_round_trips(frames):
    ctrl = frames.controller(0.001)
    r = ctrl.step(0.0, frames.initial, {
        "axis": [math.sin(0.5), 0, 0, math.cos(0.5)],       # 1 rad about x
        "push": np.arange(6.0), "speed": [1, 2, 3, 4, 5, 6],
        "offset": (0.0, 0.01, 0.02), "gain": np.float64(2.5)})
    assert r.ok
    c, s = math.cos(1.0), math.sin(1.0)
    np.testing.assert_allclose(r.outputs["axis_out"], [[1, 0, 0], [0, c, -s], [0, s, c]],
                               atol=1e-15)
    np.testing.assert_array_equal(r.outputs["push_out"], np.arange(6.0))
    np.testing.assert_array_equal(r.outputs["speed_out"], [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(r.outputs["offset_out"], [0.0, 0.01, 0.02])
    assert r.outputs["gain_out"] == 2.5
    # Inputs hold their last sample.
    r2 = ctrl.step(0.001, frames.initial)
    assert r2.outputs["gain_out"] == 2.5


@pytest.mark.parametrize("name,value,message", [
    ("goal", [1, 2, 3], "expected a 4×4 homogeneous matrix"),
    ("goal", np.eye(3), "expected a 4×4"),
    ("goal", np.diag([1, 1, 2, 1.0]), "not a rotation"),
    ("goal", np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), "last row"),
    ("goal", [0, 0, 0, 0, 0, 0, 2.0], "norm is 2"),
    ("goal", ([0, 0], [0, 0, 0, 1]), "position"),
    ("axis", np.ones((2, 2)), "expected a 3×3 rotation matrix"),
    ("push", [1, 2, 3], "expected 6 numbers [fx, fy, fz, tx, ty, tz], got 3 numbers"),
    ("offset", "abc", "is not an array of numbers"),
    ("offset", {"x": 1}, "is not an array of numbers"),
    ("gain", [1, 2], "expected a number"),
    ("gian", 1.0, "has no input `gian` (did you mean `gain`?)"),
])
def test_a_value_that_does_not_fit_raises_input_error(frames, name, value, message):
    ctrl = frames.controller(0.001)
    with pytest.raises(tasl.InputError) as e:
        ctrl.step(0.0, frames.initial, {name: value})
    assert message in str(e.value)
    assert isinstance(e.value, ValueError)
    # Nothing was stepped: the controller is as new.
    assert ctrl.stats()["ticks"] == 0


def test_joint_vectors_and_other_arguments_are_checked(frames):
    ctrl = frames.controller(0.001)
    with pytest.raises(tasl.InputError, match="q has 5 entries but the task has 6 joints"):
        ctrl.step(0.0, np.zeros(5))
    with pytest.raises(tasl.InputError, match="shoulder_pan_joint"):
        ctrl.step(0.0, [0.0] * 7)
    with pytest.raises(tasl.InputError, match="q"):
        ctrl.step(0.0, "abc")
    with pytest.raises(tasl.InputError, match="vector of 6 numbers"):
        ctrl.step(0.0, np.zeros((2, 3)))
    with pytest.raises(tasl.InputError, match="qd has 2 entries"):
        ctrl.step(0.0, frames.initial, qd=[0, 0])
    with pytest.raises(tasl.InputError, match="keys are input names"):
        ctrl.step(0.0, frames.initial, {1: 2.0})
    with pytest.raises(tasl.InputError, match="not a finite time"):
        ctrl.step(0.0, frames.initial, {"gain": 1.0}, stamps={"gain": math.nan})
    with pytest.raises(tasl.InputError, match="not among the inputs given"):
        ctrl.step(0.0, frames.initial, {"gain": 1.0}, stamps={"goal": 0.0})
    with pytest.raises(TypeError):
        ctrl.step("now", frames.initial)
    # Lists and integer arrays are fine for q.
    assert ctrl.step(0.0, list(frames.initial)).ok
    assert ctrl.step(0.001, np.zeros(6, dtype=int)).ok


def test_a_nan_input_commands_zero_and_names_the_channel(frames):
    ctrl = frames.controller(0.001)
    q = frames.initial
    assert ctrl.step(0.0, q).command.any()
    r = ctrl.step(0.001, q, {"offset": [0, math.nan, 0]})
    assert not r.ok and not r.command.any()
    assert (r.failure.code, r.failure.channel) == ("input_dropout", "offset")
    assert r.events == ["solver_failure"]
    assert np.isnan(r.outputs["gain_out"])          # not evaluated this step
    # It stays failed until a finite sample comes, then recovers.
    assert ctrl.step(0.002, q).failure.code == "input_dropout"
    r = ctrl.step(0.003, q, {"offset": [0, 0, 0]})
    assert r.ok and r.command.any()
    for layout in ([math.nan] * 7, np.full((4, 4), math.nan), ([0, 0, math.nan], [0, 0, 0, 1])):
        r = ctrl.step(0.004, q, {"goal": layout})
        assert r.failure.code == "input_dropout" and r.failure.channel == "goal"
        assert not r.command.any()


def test_a_stale_input_commands_zero_until_a_fresh_sample(frames):
    ctrl = frames.controller(0.001, timeouts={"gain": 0.01})
    q = frames.initial
    assert ctrl.step(0.0, q, {"gain": 1.0}).ok
    assert ctrl.step(0.01, q).ok                      # exactly at the timeout: still fresh
    r = ctrl.step(0.011, q)
    assert (r.failure.code, r.failure.channel) == ("stale_input", "gain")
    assert not r.command.any() and "timeout" in r.failure.message
    assert ctrl.step(0.012, q, {"gain": 1.0}).ok
    # An old stamp is stale at once.
    r = ctrl.step(0.1, q, {"gain": 1.0}, stamps={"gain": 0.05})
    assert r.failure.code == "stale_input"
    ctrl.set_timeout("offset", 0.5)
    with pytest.raises(tasl.OptionError):
        ctrl.set_timeout("offset", -1.0)
    with pytest.raises(tasl.OptionError, match="no input"):
        ctrl.set_timeout("nothing", 1.0)
    with pytest.raises(tasl.OptionError, match="no input"):
        frames.controller(0.001, timeouts={"nothing": 1.0})


def test_nan_positions_and_times_fail_with_zero_command(frames):
    ctrl = frames.controller(0.001)
    q = frames.initial.copy()
    q[2] = math.nan
    r = ctrl.step(0.0, q)
    assert r.failure.code == "non_finite_position" and not r.command.any()
    r = ctrl.step(math.nan, frames.initial)
    assert r.failure.code == "non_finite_time" and r.tick_time is None
    assert not r.command.any()


def test_consecutive_failures_ask_to_stop(frames):
    ctrl = frames.controller(0.001, max_failures=3)
    q = frames.initial
    results = [ctrl.step(0.001 * k, q, {"gain": math.nan}) for k in range(4)]
    assert [r.stop is not None for r in results] == [False, False, True, True]
    assert results[2].stop.startswith("error: 3 consecutive tick failures, last: ")
    stats = ctrl.stats()
    assert stats["ticks"] == 4 and stats["failures"] == 4
    assert stats["failures_by_reason"] == {"input_dropout": 4}
    assert stats["first_failure"].code == "input_dropout"
    with pytest.raises(tasl.OptionError, match="max_failures"):
        frames.controller(0.001, max_failures=-1)
    never = frames.controller(0.001, max_failures=0)
    assert all(never.step(0.001 * k, q, {"gain": math.nan}).stop is None for k in range(20))


def test_phases_monitors_and_features(root):
    task = tasl.load(root / "tasks" / "press_phases.task")
    ctrl = task.controller(0.001)
    q = task.initial
    seen = []
    for k in range(4000):
        r = ctrl.step(k * 0.001, q)
        if not seen or seen[-1] != r.phase:
            seen.append(r.phase)
        if r.stop:
            break
        q = q + 0.001 * r.command
    assert seen == ["approach", "press", "retract"]
    assert r.stop == "monitor:retract->stop" or r.stop.startswith("monitor:")
    assert [p for p, _ in ctrl.stats()["phases"]] == seen
    circle = tasl.load(root / "tasks" / "circle.task").controller(0.001)
    q = circle.initial
    for k in range(100):
        r = circle.step(k * 0.001, q)
        q = q + 0.001 * r.command
    # The feature s advances with its commanded velocity (explicit Euler, one dt per step).
    assert r.feature_velocities["s"] > 0 and 0 < r.features["s"] < 0.1 * 2


def test_results_describe_themselves(frames):
    ctrl = frames.controller(0.002)
    assert ctrl.dt == 0.002 and ctrl.joints == frames.joints
    assert ctrl.inputs == ["goal", "axis", "push", "speed", "offset", "gain"]
    assert ctrl.outputs[0] == "goal_out" and ctrl.task.path == "frames.task"
    np.testing.assert_array_equal(ctrl.initial, frames.initial)
    r = ctrl.step(0.0, frames.initial)
    assert r.time == 0.0 and r.ok and r.failure is None and r.stop is None
    assert r.tick_time > 0 and r.phase is None and r.events == []
    assert r.command.dtype == np.float64 and r.command.shape == (6,)
    assert "StepResult" in repr(r) and "Controller" in repr(ctrl)
