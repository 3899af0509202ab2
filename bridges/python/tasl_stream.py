#!/usr/bin/env python3
"""A policy side of the tasl stream protocol, version 1 (docs/streaming.md).

Standard library only. A policy sends action chunks (timestamped reference poses, wrenches
and gripper targets) to a task running under `tasl run --stream HOST:PORT`:

    client = StreamClient("127.0.0.1", 30300)     # waits for the run's hello
    t = client.now()                              # the run's time (s)
    client.send_chunk([sample(t + 0.1 * k, pose=[x, y, z, qx, qy, qz, qw]) for k in range(10)])
    ...
    client.end()                                  # the run stops normally
    print(client.wait_stop())

As a program it replays a file of stream messages in real time, each sent at its `at` time
(or its first sample's time) less a lead:

    python3 tasl_stream.py 127.0.0.1:30300 chunks.jsonl [--lead 0.05]
"""

import argparse
import json
import math
import socket
import sys
import threading
import time

VERSION = 1
FIELDS = ("pose", "wrench", "grip_width", "grip_force")


class StreamError(Exception):
    """The run refused the connection or spoke another protocol."""


def sample(t, pose=None, wrench=None, grip_width=None, grip_force=None):
    """One reference sample: pose as [x, y, z, qx, qy, qz, qw], wrench as
    [fx, fy, fz, tx, ty, tz]; fields left at None are not sent."""
    s = {"t": float(t)}
    if pose is not None:
        if len(pose) != 7:
            raise ValueError("pose needs x, y, z, qx, qy, qz, qw")
        s["pose"] = [float(v) for v in pose]
    if wrench is not None:
        if len(wrench) != 6:
            raise ValueError("wrench needs fx, fy, fz, tx, ty, tz")
        s["wrench"] = [float(v) for v in wrench]
    if grip_width is not None:
        s["grip_width"] = float(grip_width)
    if grip_force is not None:
        s["grip_force"] = float(grip_force)
    return s


def quaternion_from_rotvec(r):
    """The unit quaternion [x, y, z, w] of a rotation vector (axis times angle)."""
    angle = math.sqrt(sum(c * c for c in r))
    if angle < 1e-12:
        return [0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0]
    s = math.sin(0.5 * angle) / angle
    return [s * r[0], s * r[1], s * r[2], math.cos(0.5 * angle)]


class StreamClient:
    """One connection to a running task. Replies (acks, errors, the stop) are read by a
    background thread; `now()` is the run's time, from the hello and the acks."""

    def __init__(self, host, port, timeout=10.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.file = self.sock.makefile("r", encoding="utf-8", newline="\n")
        line = self.file.readline()
        received = time.monotonic()
        if not line:
            raise StreamError("the run closed the connection before its hello")
        hello = json.loads(line)
        if hello.get("type") != "hello" or hello.get("version") != VERSION:
            raise StreamError("expected a version %d hello, got %r" % (VERSION, hello))
        self.hello = hello
        self.fields = hello["fields"]
        # run time = local monotonic time + offset; the hello left at run time `time`.
        self.offset = hello["time"] - received
        self.seq = 0
        self.acks, self.errors, self.stop = [], [], None
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self.sock.settimeout(None)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def now(self):
        """The run's time (s)."""
        return time.monotonic() + self.offset

    def _read(self):
        try:
            for line in self.file:
                msg = json.loads(line)
                with self._lock:
                    kind = msg.get("type")
                    if kind == "ack":
                        self.acks.append(msg)
                    elif kind == "error":
                        self.errors.append(msg)
                    elif kind == "stop":
                        self.stop = msg
                        break
        except (OSError, ValueError):
            pass
        self._stopped.set()

    def _send(self, msg):
        self.sock.sendall((json.dumps(msg, separators=(",", ":")) + "\n").encode("utf-8"))

    def send_chunk(self, samples, seq=None):
        """Sends one chunk (a list of `sample(...)`); returns its sequence number."""
        if seq is None:
            self.seq += 1
            seq = self.seq
        self._send({"type": "chunk", "seq": seq, "samples": list(samples)})
        return seq

    def end(self):
        """Ends the stream: the run stops normally."""
        self._send({"type": "end"})

    def stopped(self):
        """True once the run has said it stopped (or the connection is gone)."""
        return self._stopped.is_set()

    def wait_stop(self, timeout=10.0):
        """Waits for the run's stop message and returns it (None on timeout)."""
        self._stopped.wait(timeout)
        with self._lock:
            return self.stop

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def replay(client, messages, lead=0.05):
    """Sends file messages in real time, each `lead` seconds before it is due."""
    for m in messages:
        if m.get("type") == "chunk":
            due = m.get("at", m["samples"][0]["t"])
        else:
            due = m.get("at", client.now())
        wait = due - lead - client.now()
        if wait > 0:
            time.sleep(wait)
        if client.stopped():
            break
        if m.get("type") == "end":
            client.end()
        else:
            client.send_chunk(m["samples"], m.get("seq"))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("address", help="HOST:PORT of `tasl run --stream`")
    p.add_argument("file", help="a file of stream messages, one JSON object per line")
    p.add_argument("--lead", type=float, default=0.05, help="send this early (s)")
    a = p.parse_args(argv)
    host, _, port = a.address.rpartition(":")
    with open(a.file, encoding="utf-8") as f:
        messages = [json.loads(l) for l in f if l.strip() and not l.lstrip().startswith("#")]
    client = StreamClient(host, int(port))
    replay(client, messages, a.lead)
    stop = client.wait_stop()
    print("stop:", stop and stop["reason"], "acks:", len(client.acks), "errors:", len(client.errors))
    client.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
