#!/usr/bin/env python3
"""A robot side of the tasl robot protocol, version 1 (docs/robot-protocol.md).

Standard library only. It serves a kinematic simulated arm (joints follow the commanded
velocity exactly: q <- q + period * qd), read from a URDF, over UDP. It is written from the
protocol document alone, as a second implementation beside `tasl robot-sim`, and as the
starting point for an adapter to a real robot: replace `KinematicArm` with your robot's API.

    python3 tasl_robot.py --listen 127.0.0.1:30200 ../../urdf/panda.urdf [--q0 name=v,...]

Only the network and the watchdog logic are meant to be kept as they are.
"""

import argparse
import math
import select
import socket
import struct
import sys
import time
import xml.etree.ElementTree as ET

MAGIC = b"TASL"
VERSION = 1
HELLO, WELCOME, REJECT, STATE, COMMAND, BYE = 1, 2, 3, 4, 5, 6
HEADER = struct.Struct("<4sHHIIdd")  # magic, version, kind, session, seq, t_send, t_echo
CHANNEL_LEN = {1: 1, 2: 3, 3: 6, 4: 7}  # scalar, vector, wrench, frame; 5 = joint torques
CHANNEL_NAMES = {1: "scalar", 2: "vector", 3: "wrench", 4: "frame", 5: "joint_torques"}
REJECT_VERSION, REJECT_JOINTS, REJECT_CHANNELS, REJECT_BUSY = 1, 2, 3, 4
FLAG_QD, FLAG_HOLDING, FLAG_FAULT = 1, 2, 4


class ProtocolError(Exception):
    """A malformed message."""


class Reader:
    """Reads little-endian fields from a message body."""

    def __init__(self, data, offset=0):
        self.data, self.pos = data, offset

    def take(self, fmt):
        s = struct.Struct("<" + fmt)
        if self.pos + s.size > len(self.data):
            raise ProtocolError("message too short")
        v = s.unpack_from(self.data, self.pos)
        self.pos += s.size
        return v if len(v) > 1 else v[0]

    def string(self):
        n = self.take("H")
        if self.pos + n > len(self.data):
            raise ProtocolError("string runs past the message")
        s = self.data[self.pos:self.pos + n].decode("utf-8")
        self.pos += n
        return s


def pack_string(s):
    b = s.encode("utf-8")
    return struct.pack("<H", len(b)) + b


def now():
    return time.monotonic()


class KinematicArm:
    """Joints follow the commanded velocity exactly; nothing is clamped (the controller's
    limits must hold), as in tasl's built-in simulated arm."""

    def __init__(self, joints, q0):
        self.names = [j["name"] for j in joints]
        self.joints = joints
        self.q = list(q0)

    def step(self, qd, dt):
        for i, v in enumerate(qd):
            self.q[i] += dt * v


def urdf_joints(path):
    """Movable, non-mimic joints of a URDF, in file order, with their limits."""
    root = ET.parse(path).getroot()
    joints = []
    for j in root.iter("joint"):
        kind = j.get("type")
        if kind not in ("revolute", "continuous", "prismatic") or j.find("mimic") is not None:
            continue
        lo, hi, vel = -math.inf, math.inf, math.inf
        lim = j.find("limit")
        if lim is not None and kind != "continuous":
            lo = float(lim.get("lower", "0"))
            hi = float(lim.get("upper", "0"))
        if lim is not None and lim.get("velocity") is not None:
            vel = float(lim.get("velocity"))
        joints.append({"name": j.get("name"), "lower": lo, "upper": hi, "velocity": vel})
    return joints


class RobotSide:
    """The protocol state machine of the robot side (section 3 to 5 of the document)."""

    def __init__(self, sock, arm, period=0.001, max_watchdog_ms=100, channels=None, log=None):
        self.sock, self.arm, self.period = sock, arm, period
        self.max_watchdog_ms = max_watchdog_ms
        self.channels = channels or {}  # name -> (type, callable returning the payload)
        self.log = log or (lambda msg: None)
        self.reset()
        self.counts = {"discarded": 0, "applied": 0, "malformed": 0}
        self.stopped = False  # set from another thread to end `serve`

    def reset(self):
        self.peer = None
        self.session = 0
        self.seq = 0
        self.peer_seq = 0
        self.last_peer_t = 0.0
        self.order = []  # HELLO order -> arm index
        self.task_channels = []
        self.lockstep = False
        self.watchdog = self.max_watchdog_ms / 1000.0
        self.qd = [0.0] * len(self.arm.names)
        self.last_command = None  # monotonic time of the last valid command
        self.last_heard = None
        self.sent_states = {}  # seq -> send time
        self.last_state_sent = None
        self.holding = True

    def header(self, kind):
        self.seq += 1
        return HEADER.pack(MAGIC, VERSION, kind, self.session, self.seq, now(), self.last_peer_t)

    def send(self, data, addr=None):
        self.sock.sendto(data, addr or self.peer)

    def reject(self, addr, session, code, reason):
        body = struct.pack("<HH", code, VERSION) + pack_string(reason)
        hdr = HEADER.pack(MAGIC, VERSION, REJECT, session, 1, now(), 0.0)
        self.send(hdr + body, addr)
        self.log("rejected: " + reason)

    def on_hello(self, data, addr, session):
        if self.peer is not None and addr != self.peer:
            self.reject(addr, session, REJECT_BUSY, "another session is running")
            return
        r = Reader(data, HEADER.size)
        period, watchdog_ms, mode = r.take("dIB")
        names = [r.string() for _ in range(r.take("H"))]
        chans = []
        for _ in range(r.take("H")):
            name = r.string()
            chans.append((name, r.take("B")))
        unknown = [n for n in names if n not in self.arm.names]
        if unknown or len(set(names)) != len(self.arm.names):
            missing = [n for n in self.arm.names if n not in names]
            what = []
            if unknown:
                what.append("unknown joint(s) " + ", ".join(f"'{n}'" for n in unknown))
            if missing:
                what.append("joint(s) not in the task: " + ", ".join(missing))
            self.reject(addr, session, REJECT_JOINTS,
                        "; ".join(what) + " (robot has: " + ", ".join(self.arm.names) + ")")
            return
        for name, ty in chans:
            have = self.channels.get(name)
            if have is None:
                self.reject(addr, session, REJECT_CHANNELS, f"no sensor channel '{name}'")
                return
            if have[0] != ty:
                self.reject(addr, session, REJECT_CHANNELS,
                            f"channel '{name}' is a {CHANNEL_NAMES.get(have[0])} here, "
                            f"the task expects a {CHANNEL_NAMES.get(ty, ty)}")
                return
        self.peer, self.session, self.lockstep = addr, session, mode == 1
        self.order = [self.arm.names.index(n) for n in names]
        self.task_channels = chans
        self.watchdog = min(watchdog_ms, self.max_watchdog_ms) / 1000.0
        if not self.lockstep and abs(period - self.period) > 0.01 * self.period:
            self.log(f"controller period {period} differs from the robot's {self.period}")
        if self.lockstep:
            self.period = period
        body = struct.pack("<dI", self.period, int(self.watchdog * 1000))
        body += struct.pack("<H", len(self.arm.names))
        for j in self.arm.joints:
            body += pack_string(j["name"]) + struct.pack("<ddd", j["lower"], j["upper"], j["velocity"])
        body += struct.pack("<H", len(self.channels))
        for name, (ty, _) in self.channels.items():
            body += pack_string(name) + struct.pack("<B", ty)
        self.send(self.header(WELCOME) + body)
        self.last_heard = now()
        self.log(f"session {session:#x} from {addr[0]}:{addr[1]}, "
                 f"{'lock-step' if self.lockstep else 'real time'}")
        self.send_state()

    def send_state(self):
        n = len(self.order)
        flags = FLAG_QD | (FLAG_HOLDING if self.holding else 0)
        ack = self.peer_seq
        body = struct.pack("<IId", flags, ack, now())
        body += struct.pack(f"<{n}d", *[self.arm.q[i] for i in self.order])
        body += struct.pack(f"<{n}d", *[self.qd[i] for i in self.order])
        valid, payload = 0, b""
        for k, (name, ty) in enumerate(self.task_channels):
            values = list(self.channels[name][1]())
            count = n if ty == 5 else CHANNEL_LEN[ty]
            if len(values) == count and all(math.isfinite(v) for v in values):
                valid |= 1 << k
            else:
                values = [math.nan] * count
            payload += struct.pack(f"<{count}d", *values)
        body += struct.pack("<Q", valid) + payload
        hdr = self.header(STATE)
        self.sent_states[self.seq] = self.last_state_sent = now()
        if len(self.sent_states) > 4096:
            oldest = sorted(self.sent_states)[:2048]
            for s in oldest:
                del self.sent_states[s]
        self.send(hdr + body)

    def on_command(self, data, seq):
        r = Reader(data, HEADER.size)
        answers, mode = r.take("IB")
        n = len(self.order)
        qd = [r.take("d") for _ in range(n)]
        sent = self.sent_states.get(answers)
        if (seq <= self.peer_seq or sent is None or now() - sent > self.watchdog
                or not all(math.isfinite(v) for v in qd)):
            self.counts["discarded"] += 1
            return False
        self.peer_seq = seq
        self.last_command = now()
        if mode != 1:
            for k, i in enumerate(self.order):
                limit = self.arm.joints[i]["velocity"]
                if abs(qd[k]) > limit:
                    # A command beyond the limit is the controller's fault (section 4).
                    self.bye(2, f"joint '{self.arm.names[i]}' commanded {qd[k]} rad/s, "
                                f"beyond its limit of {limit}")
                    return False
        self.holding = mode == 1
        for k, i in enumerate(self.order):
            self.qd[i] = 0.0 if self.holding else qd[k]
        self.counts["applied"] += 1
        return True

    def hold(self):
        self.holding = True
        self.qd = [0.0] * len(self.qd)

    def bye(self, code, reason):
        if self.peer is not None:
            msg = self.header(BYE) + struct.pack("<H", code) + pack_string(reason)
            for _ in range(3):
                self.send(msg)
        self.log(f"session ended: {reason}")
        self.reset()

    def handle(self, data, addr):
        """Processes one datagram; returns True when a valid COMMAND was applied."""
        if len(data) < HEADER.size:
            self.counts["malformed"] += 1
            return False
        magic, version, kind, session, seq, t_send, _ = HEADER.unpack_from(data)
        if magic != MAGIC:
            self.counts["malformed"] += 1
            return False
        if version != VERSION:
            if kind == HELLO:
                self.reject(addr, session, REJECT_VERSION,
                            f"protocol version {version} requested, this robot speaks {VERSION}")
            return False
        try:
            if kind == HELLO:
                self.on_hello(data, addr, session)
                return False
            if addr != self.peer or session != self.session:
                self.counts["discarded"] += 1
                return False
            self.last_heard = now()
            self.last_peer_t = t_send
            if kind == COMMAND:
                return self.on_command(data, seq)
            if kind == BYE:
                self.log("controller said bye")
                self.hold()
                self.reset()
        except (ProtocolError, UnicodeDecodeError, struct.error):
            self.counts["malformed"] += 1
        return False

    def serve(self, stop_after=None):
        """Runs until interrupted (or for `stop_after` seconds)."""
        start = now()
        next_cycle = now() + self.period
        while not self.stopped and (stop_after is None or now() - start < stop_after):
            if self.peer is not None and not self.lockstep:
                timeout = max(0.0, next_cycle - now())
            else:
                timeout = 0.05
            ready, _, _ = select.select([self.sock], [], [], timeout)
            applied = False
            if ready:
                data, addr = self.sock.recvfrom(8192)
                applied = self.handle(data, addr)
            if self.peer is None:
                continue
            t = now()
            if self.last_command is None or t - self.last_command > self.watchdog:
                if not self.holding:
                    self.log("watchdog: no valid command, holding position")
                self.hold()
            if self.last_heard is not None and t - self.last_heard > 10 * self.watchdog:
                self.bye(1, "no message from the controller")
                continue
            if self.lockstep:
                if applied:
                    self.arm.step(self.qd, self.period)
                    self.send_state()
                elif t - self.last_state_sent > self.watchdog:
                    # The answer was lost or discarded: offer the same state again, unstepped.
                    self.send_state()
            elif t >= next_cycle:
                self.arm.step(self.qd, self.period)
                self.send_state()
                next_cycle += self.period
                if next_cycle < t:
                    next_cycle = t + self.period


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("urdf")
    p.add_argument("--listen", default="127.0.0.1:30200", help="HOST:PORT to bind")
    p.add_argument("--q0", default="", help="initial joint positions, name=value,...")
    p.add_argument("--period", type=float, default=0.001, help="robot cycle (s)")
    p.add_argument("--watchdog-ms", type=int, default=50, help="longest hold timeout (ms)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    joints = urdf_joints(args.urdf)
    q0 = []
    for j in joints:
        lo, hi = j["lower"], j["upper"]
        # As `tasl robot-sim`: 0, clamped into the joint's limits.
        q0.append(min(max(0.0, lo), hi))
    for item in filter(None, args.q0.split(",")):
        name, _, value = item.partition("=")
        names = [j["name"] for j in joints]
        if name.strip() not in names:
            sys.exit(f"--q0: unknown joint '{name.strip()}' (joints: {', '.join(names)})")
        q0[names.index(name.strip())] = float(value)
    host, _, port = args.listen.rpartition(":")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((host, int(port)))
    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    side = RobotSide(sock, KinematicArm(joints, q0), args.period, args.watchdog_ms, log=log)
    log(f"serving {len(joints)} joints on {host}:{sock.getsockname()[1]}")
    try:
        side.serve()
    except KeyboardInterrupt:
        side.bye(0, "robot side stopped")


if __name__ == "__main__":
    main()
