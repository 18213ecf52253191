"""A robot-server process on loopback, for tests and scripts: started from the repository's
built-in configuration with normal scheduling, on an ephemeral port, and stopped again."""

import re
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from .connection import Connection, Refused
from .wire import Frame, RejectReason, Role, ServerState

ROOT = Path(__file__).resolve().parents[3]


class LocalServer:
    """`robot-server --config <derived>` with `backend` ("mock" or "sim") on 127.0.0.1:0.

    The real-time settings are off (no SCHED_FIFO, no memory lock), so that it runs without
    privileges; `port` and `pid` are known once the constructor returns.
    """

    def __init__(self, binary, backend="mock", token=None, max_clients=16, calibration_ms=100, sim=None):
        """`sim` maps keys of the `[sim]` section to TOML values to replace (e.g. `{"seed": "3"}`)."""
        binary = Path(binary)
        if not binary.exists():
            raise FileNotFoundError(f"{binary} is not built (cargo build -p robot-server)")
        cfg = (ROOT / "config" / "robot-server.toml").read_text()
        subs = {
            r"^listen = .*$": 'listen = "127.0.0.1:0"',
            r"^max_clients = .*$": f"max_clients = {max_clients}",
            r"^priority = .*$": "priority = 0",
            r"^relay_priority = .*$": "relay_priority = 0",
            r"^backend_priority = .*$": "backend_priority = 0",
            r"^lock_memory = .*$": "lock_memory = false",
            r"^cpu_dma_latency_us = .*$": "",
            r"^calibration_ms = .*$": f"calibration_ms = {calibration_ms}",
            r'^kind = "sim".*$': f'kind = "{backend}"',
        }
        for pattern, repl in subs.items():
            cfg, n = re.subn(pattern, repl, cfg, count=1, flags=re.M)
            if n != 1:
                raise RuntimeError(f"config/robot-server.toml has no line matching {pattern}")
        for key, value in (sim or {}).items():
            head, sep, rest = cfg.partition("\n[sim]\n")
            if not sep:
                raise RuntimeError("config/robot-server.toml has no [sim] section")
            rest, n = re.subn(rf"^{re.escape(key)} = .*$", f"{key} = {value}", rest, count=1, flags=re.M)
            if n != 1:
                raise RuntimeError(f"config/robot-server.toml's [sim] has no key {key}")
            cfg = head + sep + rest
        if token:
            cfg = cfg.replace("[server]\n", f'[server]\ntoken = "{token}"\n', 1)
        self.dir = tempfile.TemporaryDirectory()
        path = Path(self.dir.name) / "robot-server.toml"
        path.write_text(cfg)
        self.proc = subprocess.Popen(
            [str(binary), "--config", str(path)], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True
        )
        self.pid = self.proc.pid
        self.port = None
        self.log = []
        found = threading.Event()

        def read():
            for line in self.proc.stderr:
                self.log.append(line)
                m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
                if m:
                    self.port = int(m.group(1))
                    found.set()

        threading.Thread(target=read, daemon=True).start()
        if not found.wait(10):
            self.stop()
            raise RuntimeError("robot-server did not start:\n" + "".join(self.log))

    @property
    def address(self):
        return f"127.0.0.1:{self.port}"

    def connect(self, role, token=None, wait_s=2.0):
        """A connection; a controller waits (up to `wait_s`) for the previous one's place."""
        deadline = time.monotonic() + wait_s
        while True:
            try:
                return Connection.open("127.0.0.1", self.port, role, token)
            except Refused as e:
                if e.rejection.reason != RejectReason.CONTROLLER_PRESENT or time.monotonic() > deadline:
                    raise
                time.sleep(0.01)

    def armed(self, token=None):
        """A controller, after calibration, armed."""
        c = self.connect(Role.CONTROLLER, token)
        c.wait_for(lambda m: isinstance(m, Frame) and m.state != ServerState.CALIBRATING, 10)
        c.arm()
        c.wait_state(ServerState.ARMED)
        return c

    def rss_kib(self):
        """The server's resident set size (KiB), from /proc."""
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        raise RuntimeError("no VmRSS in /proc status")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        if self.proc.stderr:
            self.proc.stderr.close()
        self.dir.cleanup()
