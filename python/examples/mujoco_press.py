"""The Panda presses the box, simulated by the `mujoco` Python package, commanded by tasl.

    pip install mujoco==3.17.0
    python python/examples/mujoco_press.py [--duration 10]

The loop is written the way a mink user writes one: the MuJoCo model and data are ours, and
every tick we read the joint positions and the wrist F/T sensor, ask tasl for the joint
velocity command (tasks/panda_press.task, seed 002's constraint 4: hold 10 N on the box) and
step the physics. tasl only sees q and the wrench; it works with any tasl wheel (MuJoCo need
not be built into it).

The scene is composed here from the same parts `tasl run --robot mujoco` uses: the Panda from
urdf/panda.urdf, the box on its compliant mount of tasks/scenes/box.xml, a 5 mm contact ball
at the tcp, a 0.5 kg tool on the flange sensor (the task compensates its weight), and a
velocity-resolved joint servo (computed torque around the integrated command, 20 Hz,
critically damped) as an industrial arm's controller behaves.
"""

from __future__ import annotations

import argparse
import math
import pathlib

import mujoco
import numpy as np

import tasl

ROOT = pathlib.Path(__file__).resolve().parents[2]
TASK = ROOT / "tasks" / "panda_press.task"
URDF = ROOT / "urdf" / "panda.urdf"
SCENE = ROOT / "tasks" / "scenes" / "box.xml"
JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
SERVO_HZ, SERVO_DAMPING = 20.0, 1.0
TOOL_MASS, TOOL_COM = 0.5, [0.0, 0.0, 0.05]     # as the task declares them


def scene():
    """The box scene with the Panda in it, a contact ball at the tcp, the tool's mass on the
    hand and an F/T sensor site at the flange (panda_link8's origin and axes)."""
    urdf = URDF.read_text().replace(
        '<robot name="panda">',
        '<robot name="panda"><mujoco><compiler fusestatic="false" discardvisual="true"/>'
        '</mujoco>')
    # Everything beyond the sensor is the tool: its mass and centre as the task declares.
    start = urdf.index('<link name="panda_hand">')
    end = urdf.index("</link>", start)
    urdf = urdf[:start] + (
        '<link name="panda_hand"><inertial>'
        f'<origin xyz="{TOOL_COM[0]} {TOOL_COM[1]} {TOOL_COM[2]}" rpy="0 0 0"/>'
        f'<mass value="{TOOL_MASS}"/>'
        '<inertia ixx="1.8e-4" ixy="0" ixz="0" iyy="1.8e-4" iyz="0" izz="1.8e-4"/>'
        "</inertial>") + urdf[end:]
    panda = mujoco.MjSpec.from_string(urdf)
    # The hand is the flange turned by -pi/4 about z: the site turns back to the flange's axes.
    panda.body("panda_hand").add_site(
        name="ft_site", quat=[math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)])
    panda.body("tcp").add_geom(name="tcp_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                               size=[0.005, 0, 0], mass=0, friction=[0.3, 0.005, 0.0001])
    panda.add_sensor(name="ft_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                     objtype=mujoco.mjtObj.mjOBJ_SITE, objname="ft_site")
    panda.add_sensor(name="ft_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                     objtype=mujoco.mjtObj.mjOBJ_SITE, objname="ft_site")
    # The box scene, its options (1 ms steps, elliptic cones) included.
    box = mujoco.MjSpec.from_file(str(SCENE))
    panda.option.timestep = box.option.timestep
    panda.option.cone = box.option.cone
    panda.option.impratio = box.option.impratio
    panda.attach(box, frame=panda.worldbody.add_frame(), prefix="scene/")
    return panda.compile()


class Servo:
    """Joint velocity command through a stiff position loop: per MuJoCo step
    τ = M(q)·(ω²(q_ref − q) + 2ζω(q̇_cmd − q̇)) + bias, with q_ref += q̇_cmd·h."""

    def __init__(self, model, data, q0):
        self.m, self.d = model, data
        self.qpos = np.array([model.joint(j).qposadr[0] for j in JOINTS])
        self.dof = np.array([model.joint(j).dofadr[0] for j in JOINTS])
        self.q_ref = np.array(q0, dtype=float)
        self.qd_cmd = np.zeros(len(JOINTS))
        self.M = np.zeros((model.nv, model.nv))
        w = 2 * math.pi * SERVO_HZ
        self.kp, self.kd = w * w, 2 * SERVO_DAMPING * w
        data.qpos[self.qpos] = q0
        mujoco.mj_forward(model, data)
        # At rest the servo holds the arm against gravity: what the sensor reads at t = 0.
        data.qfrc_applied[self.dof] = data.qfrc_bias[self.dof]
        mujoco.mj_forward(model, data)

    def q(self):
        return self.d.qpos[self.qpos].copy()

    def step(self, dt):
        m, d = self.m, self.d
        for _ in range(max(1, round(dt / m.opt.timestep))):
            mujoco.mj_step1(m, d)
            mujoco.mj_fullM(m, d, self.M)
            a = (self.kp * (self.q_ref - d.qpos[self.qpos])
                 + self.kd * (self.qd_cmd - d.qvel[self.dof]))
            d.qfrc_applied[self.dof] = self.M[np.ix_(self.dof, self.dof)] @ a + d.qfrc_bias[self.dof]
            mujoco.mj_step2(m, d)
            self.q_ref += self.qd_cmd * m.opt.timestep
        # Sensors and kinematics of the state the next tick reads.
        mujoco.mj_forward(m, d)


def wrench(model, data):
    """The F/T reading as a wrist sensor gives it: what the tool side applies to the sensor,
    in the sensor's axes (MuJoCo's sensors give the opposite, the parent's push on the tool)."""
    f = data.sensor("ft_force").data
    t = data.sensor("ft_torque").data
    return -np.concatenate([f, t])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args(argv)

    model = scene()
    data = mujoco.MjData(model)
    task = tasl.load(TASK)
    assert task.joints == JOINTS
    dt = model.opt.timestep
    ctrl = task.controller(dt)
    servo = Servo(model, data, task.initial)
    peak = 0.0
    for k in range(int(round(args.duration / dt)) + 1):
        t = k * dt
        r = ctrl.step(t, servo.q(), {"ft": wrench(model, data)})
        if r.failure:
            raise SystemExit(f"t = {t:.3f} s: {r.failure.code}: {r.failure.message}")
        force = r.outputs["f_normal"]
        peak = max(peak, force)
        if k % 500 == 0:
            print(f"t = {t:5.2f} s  tcp z = {r.outputs['tcp_z']:.4f} m  normal force {force:6.2f} N")
        if r.stop:
            break
        servo.qd_cmd = r.command
        servo.step(dt)
    print(f"{r.stop or 'duration'} at t = {r.time:.3f} s: normal force {force:.3f} N "
          f"(target {task.params['f_press']:g} N, peak {peak:.2f} N)")
    if r.stop != "monitor:held" or abs(force - task.params["f_press"]) > 0.1:
        raise SystemExit("the press did not settle on its target force")


if __name__ == "__main__":
    main()
