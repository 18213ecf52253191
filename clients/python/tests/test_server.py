"""The Python client against a real `robot-server --backend mock` on loopback.

The server binary is $ROBOT_SERVER, or target/debug/robot-server of this repository (built
by `cargo build`). Each test class starts its own server on an ephemeral port.
"""

import os
import signal
import socket
import struct
import sys
import time
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_client import Closed, Refused, joints, wire  # noqa: E402
from robot_client.connection import read_message  # noqa: E402
from robot_client.local import LocalServer  # noqa: E402
from robot_client.wire import ErrorCode, Fault, Frame, RejectReason, Role, ServerState, Status  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SERVER = Path(os.environ.get("ROBOT_SERVER", ROOT / "target" / "debug" / "robot-server"))


def RobotServer(**kw):
    """The server under test: the mock backend, normal scheduling, a short calibration."""
    if not SERVER.exists() and "ROBOT_SERVER" not in os.environ:
        raise unittest.SkipTest(f"{SERVER} is not built (cargo build -p robot-server)")
    return LocalServer(SERVER, "mock", **kw)


def raw_frames(sock, timeout_s=2.0):
    """Every message the server sends on `sock` until it closes it."""
    sock.settimeout(timeout_s)
    data = bytearray()
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            break
        data += chunk
    msgs = []
    while len(data) >= 2:
        (n,) = struct.unpack(">H", data[:2])
        if len(data) < 2 + n:
            break
        msgs.append(wire.decode_server(bytes(data[2 : 2 + n])))
        del data[: 2 + n]
    return msgs


def raw_controller(server):
    deadline = time.monotonic() + 2
    while True:
        s = socket.create_connection(("127.0.0.1", server.port))
        s.sendall(wire.encode(wire.Hello(Role.CONTROLLER)))
        s.settimeout(2.0)
        if isinstance(read_message(s), wire.Welcome):
            return s
        s.close()
        if time.monotonic() > deadline:
            raise RuntimeError("the controller's place stayed taken")
        time.sleep(0.01)


class AgainstTheServer(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = RobotServer()

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_both_roles_hear_the_welcome_then_a_status_then_frames(self):
        # The observer first: a controller that just left may still count as connected.
        for role in (Role.OBSERVER, Role.CONTROLLER):
            with self.subTest(role=role.name), self.server.connect(role) as c:
                self.assertEqual((c.welcome.version, c.welcome.role, c.welcome.period_us), (3, role, 1000))
                self.assertEqual(c.welcome.backend, wire.BackendKind.MOCK)
                first = c.recv(1.0)
                self.assertIsInstance(first, Status)
                if role == Role.CONTROLLER:
                    self.assertTrue(first.controller_connected)
                a, b = c.next_frame(), c.next_frame()
                self.assertGreater(b.seq, a.seq)
                self.assertLess(abs((b.time_ns - a.time_ns) - 1_000_000 * (b.seq - a.seq)), 500_000)

    def test_a_status_request_is_answered(self):
        with self.server.connect(Role.OBSERVER) as o:
            s = o.request_status()
            self.assertIn(s.state, (ServerState.CALIBRATING, ServerState.DISARMED, ServerState.FAULTED))
            with self.server.armed() as c:
                # The controller's request is also its sign of life for the watchdog.
                s = c.request_status()
                self.assertEqual((s.state, s.controller_connected), (ServerState.ARMED, True))
                o.drain()  # statuses broadcast before this controller came
                self.assertTrue(o.request_status().controller_connected)

    def test_ping_is_answered_on_the_frames_clock(self):
        with self.server.connect(Role.OBSERVER) as o:
            before = o.next_frame().time_ns
            o.ping(99)
            pong = o.wait_for(lambda m: isinstance(m, wire.Pong), 1.0)
            after = o.next_frame().time_ns
            self.assertEqual(pong.nonce, 99)
            self.assertTrue(before <= pong.time_ns <= after + 2_000_000, (before, pong.time_ns, after))

    def test_the_controller_holds_the_pose_and_moves_one_joint(self):
        head = joints.index("head_joint_1")
        with self.server.armed() as c:
            pose = joints.clamped(c.next_frame().joint_angle_rad)
            target = list(pose)
            target[head] = 0.3
            seq = 0
            end = time.monotonic() + 0.4
            while time.monotonic() < end:
                seq = c.command(target, horizon_us=8000)
                c.drain()
                time.sleep(0.008)
            f = c.wait_for(lambda m: isinstance(m, Frame) and m.last_command_seq == seq, 1.0)
            self.assertAlmostEqual(f.joint_target_rad[head], 0.3, places=9)
            self.assertAlmostEqual(f.joint_angle_rad[head], 0.3, delta=0.02)
            for j, name in enumerate(joints.NAMES):
                if j != head:
                    self.assertAlmostEqual(f.joint_target_rad[j], pose[j], places=9, msg=name)
            c.disarm()
            c.wait_state(ServerState.DISARMED)

    def test_a_silent_controller_trips_the_watchdog(self):
        with self.server.armed() as c:
            t = time.monotonic()
            s = c.wait_for(lambda m: isinstance(m, Status) and m.state == ServerState.FAULTED, 1.0)
            self.assertEqual(s.fault, Fault.WATCHDOG_TIMEOUT)
            self.assertLess(time.monotonic() - t, 0.5)
            c.command(joints.clamped([0.0] * 25))
            e = c.wait_for(lambda m: isinstance(m, wire.Error), 1.0)
            self.assertEqual(e.code, ErrorCode.WRONG_STATE)

    def test_an_out_of_limit_target_is_refused_and_nothing_moves(self):
        knee = joints.index("lleg_joint_4")
        with self.server.connect(Role.OBSERVER) as o, self.server.armed() as c:
            before = c.next_frame().joint_target_rad[knee]
            good = bytearray(wire.encode(wire.Command(1, 0, joints.clamped([0.0] * 25))))
            # The knee's f64 sits after prefix (2), variant, seq, horizon (1 + 1 + 1), 4 joints.
            at = 2 + 3 + 8 * knee
            good[at : at + 8] = struct.pack("<d", 3.0)
            c.sock.sendall(bytes(good))
            e = c.wait_for(lambda m: isinstance(m, wire.Error), 1.0)
            self.assertEqual(e.code, ErrorCode.MALFORMED)
            self.assertIn("lleg_joint_4", e.detail)
            with self.assertRaises(Closed):
                c.wait_for(lambda m: False, 2.0)
            end = time.monotonic() + 0.2
            while time.monotonic() < end:
                f = o.next_frame()
                self.assertAlmostEqual(f.joint_target_rad[knee], before, places=9)

    def test_seq_zero_is_malformed(self):
        s = raw_controller(self.server)
        payload = b"\x01\x00\x00" + b"\x00" * (25 * 8)
        s.sendall(struct.pack(">H", len(payload)) + payload)
        errors = [m for m in raw_frames(s) if isinstance(m, wire.Error)]
        s.close()
        self.assertEqual([e.code for e in errors], [ErrorCode.MALFORMED])
        self.assertIn("seq", errors[0].detail)

    def test_a_second_hello_is_wrong_state_and_the_connection_stays(self):
        with self.server.connect(Role.OBSERVER) as o:
            o.send(wire.Hello(Role.OBSERVER))
            e = o.wait_for(lambda m: isinstance(m, wire.Error), 1.0)
            self.assertEqual(e.code, ErrorCode.WRONG_STATE)
            o.next_frame()

    def test_after_a_200_ms_pause_a_drain_gives_a_fresh_frame(self):
        with self.server.connect(Role.CONTROLLER) as c:
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                c.next_frame()
            time.sleep(0.2)
            frame, age = c.fresh_frame(max_age_s=0.010, wait_s=0.020)
            self.assertIsNotNone(frame)
            self.assertLessEqual(age, 0.010)

    def test_no_hello_in_time_gets_an_error_before_the_close(self):
        s = socket.create_connection(("127.0.0.1", self.server.port))
        t = time.monotonic()
        msgs = raw_frames(s, 3.0)
        s.close()
        self.assertEqual(len(msgs), 1)
        self.assertEqual(msgs[0].code, ErrorCode.MALFORMED)
        self.assertIn("no hello within 1000 ms", msgs[0].detail)
        self.assertGreater(time.monotonic() - t, 0.9)

    def test_an_oversized_prefix_gets_an_error_before_the_close(self):
        s = socket.create_connection(("127.0.0.1", self.server.port))
        s.sendall(b"\xff\xff")
        msgs = raw_frames(s)
        s.close()
        self.assertEqual([m.code for m in msgs], [ErrorCode.MALFORMED])
        self.assertIn("65535", msgs[0].detail)


class WithAToken(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = RobotServer(token="s3cret")

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_the_token_is_checked_slowly_and_a_long_one_is_malformed(self):
        with self.assertRaises(Refused) as r:
            self.server.connect(Role.OBSERVER)
        self.assertEqual(r.exception.rejection.reason, RejectReason.TOKEN_REQUIRED)
        t = time.monotonic()
        with self.assertRaises(Refused) as r:
            self.server.connect(Role.OBSERVER, "guess")
        self.assertEqual(r.exception.rejection.reason, RejectReason.BAD_TOKEN)
        self.assertGreater(time.monotonic() - t, 0.9)
        with self.server.connect(Role.OBSERVER, "s3cret") as o:
            o.next_frame()
        s = socket.create_connection(("127.0.0.1", self.server.port))
        payload = b"\x00\x03\x01\x01\x41" + b"x" * 65
        s.sendall(struct.pack(">H", len(payload)) + payload)
        msgs = raw_frames(s)
        s.close()
        self.assertEqual([m.code for m in msgs], [ErrorCode.MALFORMED])


class Shutdown(unittest.TestCase):
    def test_sigterm_tells_every_client_then_exits_0(self):
        server = RobotServer()
        try:
            c = server.armed()
            o = server.connect(Role.OBSERVER)
            t = time.monotonic()
            server.proc.send_signal(signal.SIGTERM)
            for conn in (c, o):
                e = conn.wait_for(lambda m: isinstance(m, wire.Error), 2.0)
                self.assertEqual(e.code, ErrorCode.SHUTTING_DOWN)
                with self.assertRaises(Closed):
                    conn.wait_for(lambda m: False, 2.0)
                conn.close()
            self.assertEqual(server.proc.wait(5), 0)
            self.assertLess(time.monotonic() - t, 2.0)
        finally:
            server.stop()


if __name__ == "__main__":
    unittest.main()
