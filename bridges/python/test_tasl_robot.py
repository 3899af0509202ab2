"""Checks the Python robot side against the protocol document, with a minimal controller
side written here from the document (standard library only).

    python3 -m unittest discover -s bridges/python
"""

import math
import socket
import struct
import threading
import time
import unittest

import tasl_robot as tr


class Controller:
    """Just enough of a controller side to exercise the robot side."""

    def __init__(self, addr):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(2.0)
        self.addr, self.session, self.seq, self.peer_t = addr, 0x1234ABCD, 0, 0.0

    def header(self, kind, version=tr.VERSION):
        self.seq += 1
        return struct.pack("<4sHHIIdd", b"TASL", version, kind, self.session, self.seq,
                           time.monotonic(), self.peer_t)

    def hello(self, joints, channels=(), mode=1, version=tr.VERSION, watchdog_ms=50):
        body = struct.pack("<dIB", 0.001, watchdog_ms, mode)
        body += struct.pack("<H", len(joints)) + b"".join(tr.pack_string(j) for j in joints)
        body += struct.pack("<H", len(channels))
        for name, ty in channels:
            body += tr.pack_string(name) + struct.pack("<B", ty)
        self.sock.sendto(self.header(tr.HELLO, version) + body, self.addr)

    def command(self, answers, qd, mode=0, seq=None):
        if seq is not None:
            self.seq = seq - 1
        body = struct.pack("<IB", answers, mode) + struct.pack(f"<{len(qd)}d", *qd)
        self.sock.sendto(self.header(tr.COMMAND) + body, self.addr)

    def receive(self):
        data, _ = self.sock.recvfrom(8192)
        magic, version, kind, session, seq, t_send, t_echo = tr.HEADER.unpack_from(data)
        self.assert_magic = magic == b"TASL"
        self.peer_t = t_send
        return kind, seq, data

    def state(self, n, n_payload=0):
        while True:
            kind, seq, data = self.receive()
            if kind == tr.STATE:
                r = tr.Reader(data, tr.HEADER.size)
                flags, ack, _t = r.take("IId")
                q = [r.take("d") for _ in range(n)]
                qd = [r.take("d") for _ in range(n)] if flags & tr.FLAG_QD else None
                valid = r.take("Q")
                payload = [r.take("d") for _ in range(n_payload)]
                return seq, flags, ack, q, qd, valid, payload


class RobotSideTest(unittest.TestCase):
    def start(self, channels=None, watchdog_ms=50):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        self.addCleanup(sock.close)
        joints = [{"name": "a", "lower": -1.0, "upper": 1.0, "velocity": 2.0},
                  {"name": "b", "lower": -2.0, "upper": 2.0, "velocity": 2.0}]
        self.arm = tr.KinematicArm(joints, [0.1, -0.2])
        self.side = tr.RobotSide(sock, self.arm, 0.001, watchdog_ms, channels=channels)
        self.thread = threading.Thread(target=self.side.serve, kwargs={"stop_after": 3.0},
                                       daemon=True)
        self.thread.start()
        c = Controller(sock.getsockname())
        self.addCleanup(c.sock.close)
        self.addCleanup(self.thread.join)
        self.addCleanup(setattr, self.side, "stopped", True)
        return c

    def test_lockstep_integrates_the_command_exactly(self):
        c = self.start(channels={"laser": (1, lambda: [0.25])})
        c.hello(["b", "a"], [("laser", 1)])
        kind, _, data = c.receive()
        self.assertEqual(kind, tr.WELCOME)
        seq, flags, ack, q, qd, valid, payload = c.state(2, 1)
        self.assertEqual(q, [-0.2, 0.1])  # HELLO order: b, a
        self.assertEqual((valid, payload), (1, [0.25]))
        for _ in range(10):
            c.command(seq, [0.5, -1.0])
            seq, flags, ack, q, qd, valid, payload = c.state(2, 1)
        self.assertAlmostEqual(q[0], -0.2 + 10 * 0.001 * 0.5, places=15)
        self.assertAlmostEqual(q[1], 0.1 - 10 * 0.001 * 1.0, places=15)
        self.assertEqual(ack, c.seq)

    def test_duplicate_and_stale_commands_are_discarded(self):
        c = self.start()
        c.hello(["a", "b"])
        c.receive()
        seq, *_ = c.state(2)
        c.command(seq, [1.0, 0.0])
        seq2, _, _, q, *_ = c.state(2)
        c.command(seq2, [1.0, 0.0], seq=c.seq)  # same seq again: a duplicate
        time.sleep(0.02)
        self.assertEqual(self.side.counts["discarded"], 1)
        self.assertEqual(self.arm.q[0], 0.1 + 0.001)

    def test_version_mismatch_is_rejected(self):
        c = self.start()
        c.hello(["a", "b"], version=2)
        kind, _, data = c.receive()
        self.assertEqual(kind, tr.REJECT)
        r = tr.Reader(data, tr.HEADER.size)
        code, version = r.take("HH")
        self.assertEqual((code, version), (tr.REJECT_VERSION, 1))
        self.assertIn("version 2", r.string())

    def test_unknown_joint_and_wrong_channel_type_are_named(self):
        c = self.start(channels={"ft": (3, lambda: [0.0] * 6)})
        c.hello(["a", "elbow"])
        kind, _, data = c.receive()
        r = tr.Reader(data, tr.HEADER.size)
        self.assertEqual((kind, r.take("HH")[0]), (tr.REJECT, tr.REJECT_JOINTS))
        self.assertIn("'elbow'", r.string())
        c.hello(["a", "b"], [("ft", 2)])
        kind, _, data = c.receive()
        r = tr.Reader(data, tr.HEADER.size)
        self.assertEqual((kind, r.take("HH")[0]), (tr.REJECT, tr.REJECT_CHANNELS))
        self.assertIn("is a wrench here, the task expects a vector", r.string())

    def test_watchdog_holds_position_when_commands_stop(self):
        c = self.start(watchdog_ms=30)
        c.hello(["a", "b"], mode=0)
        c.receive()
        seq, *_ = c.state(2)
        c.command(seq, [1.0, 1.0])
        time.sleep(0.1)  # no more commands: the robot must hold within 30 ms
        q_a = self.arm.q[0]
        time.sleep(0.05)
        self.assertEqual(self.arm.q[0], q_a)
        self.assertTrue(self.side.holding)
        self.assertLess(q_a - 0.1, 0.03 + 0.01)  # moved at most ~watchdog x 1 rad/s

    def test_command_beyond_the_velocity_limit_ends_the_session(self):
        c = self.start()
        c.hello(["a", "b"])
        c.receive()
        seq, *_ = c.state(2)
        c.command(seq, [2.5, 0.0])  # a's limit is 2 rad/s
        kind, _, data = c.receive()
        self.assertEqual(kind, tr.BYE)
        r = tr.Reader(data, tr.HEADER.size)
        self.assertEqual(r.take("H"), 2)
        self.assertIn("joint 'a' commanded 2.5", r.string())
        self.assertEqual(self.arm.q, [0.1, -0.2])

    def test_non_finite_command_is_refused(self):
        c = self.start()
        c.hello(["a", "b"])
        c.receive()
        seq, *_ = c.state(2)
        c.command(seq, [math.nan, 0.0])
        time.sleep(0.02)
        self.assertEqual(self.arm.q, [0.1, -0.2])
        self.assertEqual(self.side.counts["discarded"], 1)


if __name__ == "__main__":
    unittest.main()
