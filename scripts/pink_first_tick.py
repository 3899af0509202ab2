#!/usr/bin/env python3
"""The first tick of the Panda pose problem (benches/common/panda.rs, the `panda` tick bench)
solved by tasl, by pink + DAQP and by mink + DAQP, with the acceleration limits off.

An opt-in check (not run by `cargo test`): the Python packages come from PyPI,

    python3 -m venv /tmp/venv-pink && /tmp/venv-pink/bin/pip install pin pin-pink mink daqp qpsolvers
    cargo build --release
    /tmp/venv-pink/bin/python scripts/pink_first_tick.py [--tasl target/release/tasl]

and the script exits with status 1 if tasl's first-tick joint velocities differ from pink's
by more than 1e-6 rad/s.

The same problem in the three: the tool frame `tcp` to a pose with gain 4 and weight 1, a
posture on every joint with gain 1 and weight 1e-2, the joints' regularization 1e-4, URDF
position limits as rows `K (lo − q) ≤ q̇ ≤ K (hi − q)` with K = 10 1/s and the URDF velocity
limits, period 1 ms. tasl's frame error is `(p − p_goal, rotvec(R R_goalᵀ))` in the world
frame; pink's and mink's own frame tasks use the body-frame SE(3) logarithm instead, so the
pose task is written here for both with tasl's error (its Jacobian from their kinematics,
Pinocchio's and MuJoCo's): the QP is then the same, and the comparison is of the solvers
and the controllers around them. Mapped to pink's and mink's displacement `Δq = q̇ dt`: task
gain α = K dt, cost √w, Tikhonov damping = regularization, configuration-limit gain K dt.
"""

import argparse
import csv
import math
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "urdf" / "panda.urdf"
Q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
GOAL_P = np.array([0.45, 0.1, 0.4])
# URDF's rpy(roll = pi, pitch = 0, yaw = 0.3) = Rz(0.3) Rx(pi), as the bench's
# UnitQuaternion::from_euler_angles(pi, 0, 0.3).
GOAL_R = pin.utils.rotate("z", 0.3) @ pin.utils.rotate("x", math.pi)
K_POSE, W_POSE, K_POSTURE, W_POSTURE = 4.0, 1.0, 1.0, 1e-2
REGULARIZATION, LIMIT_GAIN, DT = 1e-4, 10.0, 1e-3

TASK = f"""
robot arm = urdf("{URDF}") initial [{", ".join(repr(float(x)) for x in Q0)}]
limits acceleration off
constraint pose: error arm.frame("tcp") = frame(rpy(pi, 0, 0.3), vector({GOAL_P[0]}, {GOAL_P[1]}, {GOAL_P[2]})) gain {K_POSE} weight {W_POSE}
constraint posture: error arm.joints() = [{", ".join(repr(float(x)) for x in Q0)}] gain {K_POSTURE} weight {W_POSTURE}
"""


def tasl_first_tick(tasl: str) -> np.ndarray:
    """tasl's first command: `tasl run` for one tick, the trace's qdot columns."""
    with tempfile.TemporaryDirectory() as d:
        task = pathlib.Path(d) / "panda.task"
        task.write_text(TASK)
        out = pathlib.Path(d) / "out"
        subprocess.run(
            [tasl, "run", str(task), "--duration", "0.001", "--out", str(out)],
            check=True,
            capture_output=True,
        )
        with open(out / "trace.csv") as f:
            row = next(csv.DictReader(f))
        return np.array([float(row[f"qdot.panda_joint{i}"]) for i in range(1, 8)])


def tasl_error(p, r):
    """tasl's frame error and the matrix taking the world angular velocity to its rotation
    part's rate: d/dt rotvec(R R_gᵀ) = Jlog3(M) Mᵀ ω for M = R R_gᵀ (a left perturbation)."""
    m = r @ GOAL_R.T
    e = np.concatenate([p - GOAL_P, pin.log3(m)])
    return e, pin.Jlog3(m) @ m.T


def pink_first_tick() -> np.ndarray:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import PostureTask, Task

    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    frame = model.getFrameId("tcp")

    class TaslPose(Task):
        """The pose row of tasl: error (p − p_g, rotvec(R R_gᵀ)), world frame."""

        def compute_error(self, configuration):
            pose = configuration.get_transform_frame_to_world("tcp")
            return tasl_error(pose.translation, pose.rotation)[0]

        def compute_jacobian(self, configuration):
            pin.computeJointJacobians(model, data, configuration.q)
            pin.updateFramePlacements(model, data)
            j = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            pose = data.oMf[frame]
            _, rot = tasl_error(pose.translation, pose.rotation)
            return np.vstack([j[:3], rot @ j[3:]])

        def __repr__(self):
            return "TaslPose"

    configuration = pink.Configuration(model, data, Q0.copy())
    pose = TaslPose(cost=math.sqrt(W_POSE), gain=K_POSE * DT)
    posture = PostureTask(cost=math.sqrt(W_POSTURE), gain=K_POSTURE * DT)
    posture.set_target(Q0.copy())
    limits = [
        ConfigurationLimit(model, config_limit_gain=LIMIT_GAIN * DT),
        VelocityLimit(model),
    ]
    return pink.solve_ik(
        configuration,
        [pose, posture],
        DT,
        solver="daqp",
        damping=REGULARIZATION,
        limits=limits,
    )


def mink_first_tick() -> np.ndarray:
    import mink
    import mujoco

    # MuJoCo compiles the URDF with its fixed links merged; the tool frame is a site on the
    # last moving body, placed where the URDF's `tcp` is (a constant offset).
    spec = mujoco.MjSpec.from_file(str(URDF))
    model_pin = pin.buildModelFromUrdf(str(URDF))
    data_pin = model_pin.createData()
    pin.framesForwardKinematics(model_pin, data_pin, Q0)
    link7 = data_pin.oMf[model_pin.getFrameId("panda_link7")]
    tcp = data_pin.oMf[model_pin.getFrameId("tcp")]
    offset = link7.actInv(tcp)
    body = spec.body("panda_link7")
    quat = pin.Quaternion(offset.rotation)
    body.add_site(
        name="tcp", pos=offset.translation, quat=[quat.w, quat.x, quat.y, quat.z]
    )
    model = spec.compile()
    site = model.site("tcp").id

    class TaslPose(mink.Task):
        def __init__(self):
            super().__init__(cost=np.full(6, math.sqrt(W_POSE)), gain=K_POSE * DT)

        def _pose(self, configuration):
            d = configuration.data
            return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()

        def compute_error(self, configuration):
            return tasl_error(*self._pose(configuration))[0]

        def compute_jacobian(self, configuration):
            jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacSite(model, configuration.data, jp, jr, site)
            _, rot = tasl_error(*self._pose(configuration))
            return np.vstack([jp, rot @ jr])

    configuration = mink.Configuration(model, Q0.copy())
    posture = mink.PostureTask(model, cost=math.sqrt(W_POSTURE), gain=K_POSTURE * DT)
    posture.set_target(Q0.copy())
    velocity = {
        model.joint(i).name: model_pin.velocityLimit[i] for i in range(model.njnt)
    }
    limits = [
        mink.ConfigurationLimit(model, gain=LIMIT_GAIN * DT),
        mink.VelocityLimit(model, velocity),
    ]
    return mink.solve_ik(
        configuration,
        [TaslPose(), posture],
        DT,
        solver="daqp",
        damping=REGULARIZATION,
        limits=limits,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasl", default=str(ROOT / "target" / "release" / "tasl"))
    args = parser.parse_args()
    tasl = tasl_first_tick(args.tasl)
    pink_v = pink_first_tick()
    print("tasl ", np.array2string(tasl, precision=12))
    print("pink ", np.array2string(pink_v, precision=12))
    diff = np.abs(tasl - pink_v).max()
    print(f"max |tasl - pink| = {diff:.3e} rad/s")
    try:
        mink_v = mink_first_tick()
        print("mink ", np.array2string(mink_v, precision=12))
        print(f"max |mink - pink| = {np.abs(mink_v - pink_v).max():.3e} rad/s")
        print(f"max |tasl - mink| = {np.abs(tasl - mink_v).max():.3e} rad/s")
    except Exception as e:  # mink is a second opinion, not the check
        print(f"mink: not run ({e})")
    return 0 if diff <= 1e-6 else 1


if __name__ == "__main__":
    sys.exit(main())
