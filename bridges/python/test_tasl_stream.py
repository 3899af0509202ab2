"""Checks the Python policy side against the stream protocol document, with a minimal run
side written here from the document (standard library only).

    python3 -m unittest discover -s bridges/python
"""

import json
import math
import socket
import threading
import time
import unittest

import tasl_stream as ts


class FakeRun:
    """Accepts one client, says hello at run time 5.0, acks chunks, stops on `end`."""

    def __init__(self):
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(1)
        self.port = self.server.getsockname()[1]
        self.lines = []
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        conn, _ = self.server.accept()
        start = time.monotonic()
        now = lambda: 5.0 + time.monotonic() - start
        out = conn.makefile("w", encoding="utf-8")
        out.write(json.dumps({"type": "hello", "version": 1, "time": 5.0,
                              "fields": ["pose"], "timeout": 0.5, "blend": 0.1}) + "\n")
        out.flush()
        for line in conn.makefile("r", encoding="utf-8"):
            msg = json.loads(line)
            self.lines.append(msg)
            if msg["type"] == "chunk":
                out.write(json.dumps({"type": "ack", "seq": msg["seq"], "time": now(),
                                      "status": "on_time"}) + "\n")
            else:
                out.write(json.dumps({"type": "stop", "time": now(),
                                      "reason": "stream_end"}) + "\n")
                out.flush()
                break
            out.flush()
        conn.close()


class StreamClientTest(unittest.TestCase):
    def test_chunks_acks_and_stop(self):
        run = FakeRun()
        c = ts.StreamClient("127.0.0.1", run.port)
        self.assertEqual(c.fields, ["pose"])
        self.assertLess(abs(c.now() - 5.0), 0.5)
        t = c.now()
        q = ts.quaternion_from_rotvec([0, 0, math.pi])
        seq = c.send_chunk([ts.sample(t + 0.1 * k, pose=[0.1 * k, 0, 0] + q) for k in range(3)])
        c.end()
        stop = c.wait_stop(5.0)
        self.assertEqual(stop["reason"], "stream_end")
        self.assertEqual([a["seq"] for a in c.acks], [seq])
        chunk = run.lines[0]
        self.assertEqual(chunk["type"], "chunk")
        self.assertEqual(len(chunk["samples"]), 3)
        self.assertEqual(set(chunk["samples"][1]), {"t", "pose"})
        self.assertAlmostEqual(chunk["samples"][1]["t"] - chunk["samples"][0]["t"], 0.1)
        self.assertEqual(run.lines[1], {"type": "end"})
        c.close()

    def test_samples_and_quaternions(self):
        s = ts.sample(1, wrench=[1, 2, 3, 4, 5, 6], grip_width=0.02)
        self.assertEqual(s, {"t": 1.0, "wrench": [1, 2, 3, 4, 5, 6], "grip_width": 0.02})
        with self.assertRaises(ValueError):
            ts.sample(0, pose=[0, 0, 0])
        q = ts.quaternion_from_rotvec([0, 0, math.pi])
        for a, b in zip(q, [0, 0, 1, 0]):
            self.assertAlmostEqual(a, b)
        q = ts.quaternion_from_rotvec([0.3, -0.2, 0.1])
        self.assertAlmostEqual(sum(v * v for v in q), 1.0)


if __name__ == "__main__":
    unittest.main()
