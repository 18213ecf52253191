#!/usr/bin/env python3
"""Fault and load tests of robot-server, with the Python client; one JSON line per test.

    python3 scripts/reliability.py                 # the full suite: release binaries, sim backend,
                                                   # 1000-connection floods, a 10-minute soak
    python3 scripts/reliability.py --smoke         # the CI version: debug binaries, mock backend,
                                                   # 200-connection floods, a 15 s soak

Tests: `flood` (observers beyond max_clients, then a controller), `stall` (a controller that
pauses 200 ms), `kill9` (kill -9 of `controller walk` mid-walk, then a new controller),
`sigterm` (with clients connected), `silent` (connections that never send a hello), `soak`
(`controller walk` for the soak's length while two observers count frame gaps and the
server's RSS is sampled). Every test asserts its outcome and the script exits 1 if one fails.
"""

import argparse
import json
import select
import selectors
import signal
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "clients" / "python"))

from robot_client import wire  # noqa: E402
from robot_client.connection import Closed, read_message  # noqa: E402
from robot_client.joints import clamped  # noqa: E402
from robot_client.local import LocalServer  # noqa: E402
from robot_client.wire import ErrorCode, Fault, Frame, RejectReason, Role, ServerState, Status  # noqa: E402

FAILED = []


def report(name, ok, **figures):
    print(json.dumps({"test": name, "ok": bool(ok), **figures}), flush=True)
    if not ok:
        FAILED.append(name)


class GapCounter(threading.Thread):
    """An observer that reads every frame and counts the ones it never saw (seq jumps)."""

    def __init__(self, server):
        super().__init__(daemon=True)
        self.conn = server.connect(Role.OBSERVER)
        self.frames = 0
        self.missed = 0
        self.gaps = 0
        self.worst_gap = 0
        self.last = None
        self.overruns = 0
        self.stop = threading.Event()

    def run(self):
        try:
            while not self.stop.is_set():
                m = self.conn.recv(0.5)
                if isinstance(m, Frame):
                    if self.last is not None and m.seq > self.last + 1:
                        gap = m.seq - self.last - 1
                        self.missed += gap
                        self.gaps += 1
                        self.worst_gap = max(self.worst_gap, gap)
                    self.last = m.seq
                    self.frames += 1
                    self.overruns = m.health.overruns
        except (Closed, OSError):
            pass

    def figures(self):
        return {"frames": self.frames, "missed": self.missed, "gaps": self.gaps, "worst_gap": self.worst_gap}


class Discarder(threading.Thread):
    """Reads and discards whatever arrives on its sockets, so that accepted observers that the
    test holds open are not dropped as too slow (which would free their places)."""

    def __init__(self):
        super().__init__(daemon=True)
        self.socks = []
        self.lock = threading.Lock()
        self.stop = threading.Event()

    def add(self, s):
        with self.lock:
            self.socks.append(s)

    def run(self):
        while not self.stop.is_set():
            with self.lock:
                socks = list(self.socks)
            if not socks:
                time.sleep(0.01)
                continue
            readable, _, _ = select.select(socks, [], [], 0.05)
            for s in readable:
                try:
                    s.recv(65536)
                except OSError:
                    pass


def test_flood(args):
    server = LocalServer(args.server, args.backend)
    discarder = Discarder()
    discarder.start()
    try:
        socks = []
        accepted = refused = other = 0
        for _ in range(args.connections):
            s = socket.create_connection(("127.0.0.1", server.port))
            s.sendall(wire.encode(wire.Hello(Role.OBSERVER)))
            s.settimeout(5)
            m = read_message(s)
            if isinstance(m, wire.Welcome):
                accepted += 1
                discarder.add(s)
            elif isinstance(m, wire.Rejected) and m.reason == RejectReason.TOO_MANY_CLIENTS:
                refused += 1
            else:
                other += 1
            socks.append(s)
        t = time.monotonic()
        c = server.connect(Role.CONTROLLER)
        controller_ms = (time.monotonic() - t) * 1e3
        first = c.recv(1.0)
        c.close()
        discarder.stop.set()
        discarder.join()
        for s in socks:
            s.close()
        report(
            "flood", accepted == 16 and refused == args.connections - 16 and other == 0 and isinstance(first, Status),
            connections=args.connections, observers_accepted=accepted, too_many_clients=refused, other=other,
            controller_accepted=True, controller_welcome_ms=round(controller_ms, 1),
        )
    finally:
        server.stop()


def test_stall(args):
    server = LocalServer(args.server, args.backend)
    try:
        c = server.connect(Role.CONTROLLER)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            c.recv(0.1)
        naive, fresh, queued = [], [], []
        for _ in range(args.rounds):
            time.sleep(0.2)
            first = c.next_frame()  # what a reader that does not drain acts on
            naive.append(c.last_age_s * 1e3)
            frame, n, _ = c.drain()
            queued.append(n + 1)
            _, age = c.fresh_frame(max_age_s=0.010, wait_s=0.020)
            fresh.append(age * 1e3)
            del first, frame
        c.close()
        report(
            "stall", max(fresh) <= 10.0,
            pause_ms=200, rounds=args.rounds, queued_frames_median=statistics.median(queued),
            first_frame_age_ms_median=round(statistics.median(naive), 1),
            fresh_frame_age_ms_median=round(statistics.median(fresh), 2), fresh_frame_age_ms_max=round(max(fresh), 2),
        )
    finally:
        server.stop()


def test_kill9(args):
    server = LocalServer(args.server, args.backend, calibration_ms=1000)
    try:
        o = server.connect(Role.OBSERVER)
        walker = subprocess.Popen(
            [str(args.controller), "walk", "--server", server.address, "--seconds", "60"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT,
        )
        # Let it arm, approach the stance (3 s) and walk for a while.
        o.wait_for(lambda m: isinstance(m, Frame) and m.state == ServerState.ARMED, 15)
        end = time.monotonic() + 3.0 + args.walk_before_kill_s
        while time.monotonic() < end:
            o.recv(0.1)
        o.drain()
        last_cmd = o.next_frame()
        walker.send_signal(signal.SIGKILL)
        walker.wait()
        # The server's view: the fault, in the server's time, after the last command it took.
        last_seen = last_cmd
        fault = None
        while fault is None:
            m = o.recv(2.0)
            if m is None:
                break
            if isinstance(m, Frame):
                if m.state == ServerState.FAULTED:
                    fault = m
                elif m.last_command_seq != last_seen.last_command_seq:
                    last_seen = m
        held = fault.joint_target_rad if fault else None
        drift = 0.0
        fell = False
        end = time.monotonic() + 1.0
        while time.monotonic() < end and fault:
            m = o.recv(0.5)
            if isinstance(m, Frame):
                drift = max(drift, max(abs(a - b) for a, b in zip(m.joint_target_rad, held)))
                fell |= bool(m.truth and m.truth.fallen)
        # A new controller takes over after Arm.
        t = time.monotonic()
        c = server.connect(Role.CONTROLLER)
        c.arm()
        armed = c.wait_state(ServerState.ARMED, 2.0)
        takeover_ms = (time.monotonic() - t) * 1e3
        c.command(clamped(armed.joint_angle_rad))
        c.disarm()
        c.close()
        o.close()
        ok = fault is not None and fault.fault == Fault.CONTROLLER_DISCONNECTED and drift == 0.0
        report(
            "kill9", ok,
            fault=fault.fault.name if fault else None,
            fault_after_last_command_ms=round((fault.time_ns - last_seen.time_ns) / 1e6, 1) if fault else None,
            held_target_drift_rad=drift, fell_while_held=fell, new_controller_armed_ms=round(takeover_ms, 1),
        )
    finally:
        server.stop()


def test_sigterm(args):
    server = LocalServer(args.server, args.backend)
    try:
        conns = [server.armed()] + [server.connect(Role.OBSERVER) for _ in range(10)]
        t = time.monotonic()
        server.proc.send_signal(signal.SIGTERM)
        told = 0
        for c in conns:
            try:
                e = c.wait_for(lambda m: isinstance(m, wire.Error), 2.0)
                told += e.code == ErrorCode.SHUTTING_DOWN
                c.wait_for(lambda m: False, 2.0)
            except Closed:
                pass
            c.close()
        code = server.proc.wait(10)
        took_ms = (time.monotonic() - t) * 1e3
        report("sigterm", code == 0 and told == len(conns) and took_ms < 2000,
               clients=len(conns), told_shutting_down=told, exit_code=code, exit_ms=round(took_ms, 1))
    finally:
        server.stop()


def test_silent(args):
    server = LocalServer(args.server, args.backend)
    try:
        gaps = GapCounter(server)
        gaps.start()
        sel = selectors.DefaultSelector()
        opened, closed, data = {}, {}, {}

        def watch(timeout):
            for key, _ in sel.select(timeout):
                i = key.data
                chunk = key.fileobj.recv(4096)
                if chunk:
                    data[i] += chunk
                else:
                    closed[i] = time.monotonic()
                    sel.unregister(key.fileobj)

        socks = []
        for i in range(args.connections):
            s = socket.create_connection(("127.0.0.1", server.port))
            opened[i], data[i] = time.monotonic(), b""
            s.setblocking(False)
            sel.register(s, selectors.EVENT_READ, i)
            socks.append(s)
            watch(0)
        # A controller is served while they wait.
        c = server.connect(Role.CONTROLLER)
        first = c.recv(1.0)
        c.close()
        deadline = time.monotonic() + 5
        while len(closed) < len(socks) and time.monotonic() < deadline:
            watch(0.1)
        told = 0
        for i in range(len(socks)):
            b = data[i]
            if len(b) >= 2 and len(b) == 2 + struct.unpack(">H", b[:2])[0]:
                m = wire.decode_server(b[2:])
                told += isinstance(m, wire.Error) and m.code == ErrorCode.MALFORMED and "no hello" in m.detail
            socks[i].close()
        after = sorted(closed[i] - opened[i] for i in closed)
        time.sleep(0.2)
        gaps.stop.set()
        gaps.join()
        report(
            "silent", told == args.connections and len(closed) == args.connections and isinstance(first, Status),
            connections=args.connections, opened_in_s=round(opened[len(socks) - 1] - opened[0], 2), told_no_hello=told,
            closed=len(closed), closed_after_open_s_median=round(statistics.median(after), 3) if after else None,
            closed_after_open_s_max=round(max(after), 3) if after else None, observer=gaps.figures(),
        )
    finally:
        server.stop()


def test_soak(args):
    server = LocalServer(args.server, args.backend, calibration_ms=1000)
    try:
        observers = [GapCounter(server) for _ in range(2)]
        for o in observers:
            o.start()
        samples = []  # (s since start, RSS KiB, overruns so far)
        stop = threading.Event()
        t0 = time.monotonic()

        def sample():
            while not stop.is_set():
                samples.append((time.monotonic() - t0, server.rss_kib(), observers[0].overruns))
                stop.wait(min(10.0, args.soak_s / 20))

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        # Walks back to back until the soak's time is up: a walk that falls ends early, and
        # the next one resets the simulated robot and starts again.
        walks = []
        while (left := args.soak_s - (time.monotonic() - t0)) > 10.0:
            out = subprocess.run(
                [str(args.controller), "walk", "--server", server.address, "--seconds", f"{left - 4.0:.0f}"],
                capture_output=True, text=True, cwd=ROOT,
            )
            lines = out.stdout.strip().splitlines()
            walks.append(json.loads(lines[-1]) if out.returncode == 0 and lines else {"error": out.stderr.strip()[-200:]})
            if "error" in walks[-1]:
                break
        stop.set()
        sampler.join()
        for o in observers:
            o.stop.set()
            o.join()
        status = server.connect(Role.OBSERVER).request_status()
        rss = [r for _, r, _ in samples]
        # Flat: the last quarter's mean within 2 % (or 1 MiB) of the second quarter's.
        q = max(1, len(rss) // 4)
        early, late = statistics.mean(rss[q : 2 * q]), statistics.mean(rss[-q:])
        flat = abs(late - early) <= max(1024, 0.02 * early)
        bursts = [b[2] - a[2] for a, b in zip(samples, samples[1:])]
        ok_walks = [w for w in walks if "error" not in w]
        report(
            "soak", flat and len(ok_walks) == len(walks) and status.fault is None,
            seconds=round(time.monotonic() - t0), backend=args.backend,
            walks=len(walks), falls=sum(1 for w in ok_walks if w["fell"]),
            walked_s=[round(w["walked_s"], 1) for w in ok_walks],
            late_commands=sum(w["late_commands"] for w in ok_walks),
            stale_agent_steps=sum(w["stale_agent_steps"] for w in ok_walks),
            rss_kib_first=rss[0], rss_kib_second_quarter=round(early), rss_kib_last_quarter=round(late),
            rss_kib_max=max(rss), rss_samples=len(rss), server_overruns=status.health.overruns,
            worst_overruns_per_sample=max(bursts, default=0), sample_s=round(min(10.0, args.soak_s / 20), 1),
            lateness_p99_us=status.timing_us[1], observers=[o.figures() for o in observers],
            errors=[w["error"] for w in walks if "error" in w],
        )
    finally:
        server.stop()


TESTS = {"flood": test_flood, "stall": test_stall, "kill9": test_kill9, "sigterm": test_sigterm,
         "silent": test_silent, "soak": test_soak}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="the short CI version (debug binaries, mock backend)")
    ap.add_argument("--only", choices=sorted(TESTS), action="append", help="run only these tests")
    ap.add_argument("--soak-s", type=float, help="soak length (default 600; smoke 15)")
    args = ap.parse_args()
    profile = "debug" if args.smoke else "release"
    args.server = ROOT / "target" / profile / "robot-server"
    args.controller = ROOT / "target" / profile / "controller"
    for b in (args.server, args.controller):
        if not b.exists():
            sys.exit(f"{b} is not built: cargo build {'--release ' if profile == 'release' else ''}-p robot-server -p controller")
    args.backend = "mock" if args.smoke else "sim"
    args.connections = 200 if args.smoke else 1000
    args.rounds = 3 if args.smoke else 10
    args.walk_before_kill_s = 1.0 if args.smoke else 5.0
    if args.soak_s is None:
        args.soak_s = 15.0 if args.smoke else 600.0
    for name in args.only or TESTS:
        try:
            TESTS[name](args)
        except Exception as e:  # a test that crashes is a failed test, with its reason
            report(name, False, error=f"{type(e).__name__}: {e}")
    if FAILED:
        sys.exit(f"failed: {', '.join(FAILED)}")


if __name__ == "__main__":
    main()
