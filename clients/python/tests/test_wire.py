"""The wire format against docs/protocol.md: every hex example decodes to what its prose says
and re-encodes to the same bytes; the joint table is the document's; bad payloads are refused."""

import math
import re
import struct
import sys
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_client import joints, wire  # noqa: E402
from robot_client.wire import ErrorCode, Fault, RejectReason, Role, ServerState, WireError  # noqa: E402

DOC = Path(__file__).resolve().parents[3] / "docs" / "protocol.md"

CLIENT_EXAMPLES = {
    "hello_controller", "hello_observer_token", "command", "arm", "disarm", "reset", "push", "ping", "status_request",
}


def doc_examples():
    text = DOC.read_text()
    found = re.findall(r"<!-- example: (\w+) -->\n```hex\n(.*?)\n```", text, re.S)
    return {name: bytes.fromhex(body.replace("\n", " ")) for name, body in found}


class HexExamples(unittest.TestCase):
    def setUp(self):
        self.examples = doc_examples()

    def decode(self, name):
        frame = self.examples[name]
        (n,) = struct.unpack(">H", frame[:2])
        self.assertEqual(n + 2, len(frame), f"{name}: the length prefix is wrong")
        decode = wire.decode_client if name in CLIENT_EXAMPLES else wire.decode_server
        msg = decode(frame[2:])
        self.assertEqual(wire.encode(msg), frame, f"{name} does not re-encode to the same bytes")
        return msg

    def test_every_example_round_trips(self):
        self.assertGreaterEqual(len(self.examples), 15)
        for name in self.examples:
            with self.subTest(name=name):
                self.decode(name)

    def test_client_examples_say_what_the_prose_says(self):
        self.assertEqual(self.decode("hello_controller"), wire.Hello(Role.CONTROLLER, None))
        self.assertEqual(self.decode("hello_observer_token"), wire.Hello(Role.OBSERVER, "s3cret"))
        cmd = self.decode("command")
        self.assertEqual((cmd.seq, cmd.horizon_us), (42, 8000))
        self.assertAlmostEqual(cmd.target_rad[joints.index("lleg_joint_4")], math.radians(40))
        self.assertAlmostEqual(cmd.target_rad[joints.index("rarm_joint_1")], math.radians(90))
        self.assertIsInstance(self.decode("arm"), wire.Arm)
        self.assertIsInstance(self.decode("disarm"), wire.Disarm)
        self.assertIsInstance(self.decode("reset"), wire.Reset)
        self.assertEqual(self.decode("push"), wire.Push([0.0, 20.0, 0.0], 100_000))
        self.assertEqual(self.decode("ping"), wire.Ping(7))
        self.assertIsInstance(self.decode("status_request"), wire.StatusRequest)

    def test_server_examples_say_what_the_prose_says(self):
        w = self.decode("welcome")
        self.assertEqual((w.version, w.session, w.role, w.period_us), (3, 3, Role.CONTROLLER, 1000))
        self.assertEqual((w.backend, w.can_reset, w.can_push), (wire.BackendKind.SIM, True, True))
        self.assertEqual(self.decode("rejected"), wire.Rejected(3, RejectReason.CONTROLLER_PRESENT))
        f = self.decode("frame")
        self.assertEqual((f.seq, f.time_ns, f.state, f.fault), (1500, 1_500_000_000, ServerState.ARMED, None))
        self.assertEqual((f.last_command_seq, f.health.worst_lateness_us, f.health.worst_compute_us), (42, 87, 312))
        self.assertEqual(f.foot_force_n, [35.0, 35.0])
        self.assertEqual(f.truth.position_m, [0.25, 0.0, 0.27])
        self.assertEqual(len(self.examples["frame"]) - 2, 771)
        s = self.decode("status")
        self.assertEqual((s.state, s.fault, s.rt.fifo_priority, s.rt.cpu), (ServerState.FAULTED, Fault.WATCHDOG_TIMEOUT, 80, 1))
        self.assertEqual(s.timing_us, [14, 49, 412, 6, 11, 95])
        self.assertTrue(s.controller_connected)
        self.assertEqual(self.decode("error"), wire.Error(ErrorCode.WRONG_STATE, "not armed"))
        self.assertEqual(self.decode("pong"), wire.Pong(7, 1_234_567))


class JointTable(unittest.TestCase):
    def test_the_limits_are_the_documents(self):
        table = DOC.read_text().split("<!-- joint-limits -->")[1]
        rows = [l.strip("|").split("|") for l in table.splitlines() if l.startswith("|")]
        rows = [[c.strip() for c in r] for r in rows[2:27]]
        self.assertEqual(len(rows), joints.JOINT_COUNT)
        for (i, name, lo, hi), (jname, jlo, jhi) in zip(rows, joints.JOINTS):
            self.assertEqual((name, float(lo), float(hi)), (jname, jlo, jhi), f"row {i}")


class BadInput(unittest.TestCase):
    def test_payloads_the_spec_refuses(self):
        ping = wire.encode(wire.Ping(7))[2:]
        cases = {
            "trailing byte": ping + b"\x00",
            "unknown variant": b"\x09",
            "truncated": wire.encode(wire.Pong(1, 2))[2:-1],
        }
        for what, payload in cases.items():
            with self.subTest(what=what):
                with self.assertRaises(WireError):
                    (wire.decode_client if what != "truncated" else wire.decode_server)(payload)
        frame = bytearray(doc_examples()["frame"][2:])
        frame[-1] = 2  # truth.fallen
        with self.assertRaisesRegex(WireError, "bool"):
            wire.decode_server(bytes(frame))
        nan = bytearray(doc_examples()["frame"][2:])
        # The first joint angle: after variant, seq (2 bytes), time (5), state and fault.
        nan[10:18] = struct.pack("<d", float("nan"))
        with self.assertRaisesRegex(WireError, "finite"):
            wire.decode_server(bytes(nan))
        with self.assertRaisesRegex(WireError, "longer than 10"):
            wire.decode_client(b"\x06" + b"\xff" * 10 + b"\x01")

    def test_an_overlong_varint_decodes_as_the_spec_says(self):
        # `86 00` is an overlong 6: accepted on reading.
        self.assertEqual(wire.decode_client(b"\x86\x00\x07"), wire.Ping(7))

    def test_messages_the_client_will_not_send(self):
        zero = [0.0] * joints.JOINT_COUNT
        knee = list(zero)
        knee[joints.index("lleg_joint_4")] = 2.5
        for what, msg in {
            "seq 0": wire.Command(0, 8000, zero),
            "out of limits": wire.Command(1, 8000, knee),
            "nan": wire.Command(1, 8000, [math.nan] * 25),
            "horizon": wire.Command(1, wire.MAX_HORIZON_US + 1, zero),
            "push force": wire.Push([0.0, 101.0, 0.0], 1000),
            "push duration": wire.Push([0.0, 1.0, 0.0], 0),
            "token": wire.Hello(Role.OBSERVER, "x" * 65),
        }.items():
            with self.subTest(what=what):
                with self.assertRaises(WireError):
                    wire.encode(msg)
        with self.assertRaisesRegex(WireError, "lleg_joint_4"):
            wire.encode(wire.Command(1, 8000, knee))

    def test_limits_are_inclusive(self):
        lo = [j[1] for j in joints.JOINTS]
        hi = [j[2] for j in joints.JOINTS]
        wire.encode(wire.Command(1, 0, lo))
        wire.encode(wire.Command(1, 0, hi))
        with self.assertRaises(WireError):
            wire.encode(wire.Command(1, 0, [math.nextafter(hi[0], math.inf)] + hi[1:]))


if __name__ == "__main__":
    unittest.main()
