#!/usr/bin/env python3
"""What recording costs the loop: robot-server with and without `--record`, interleaved.

    cargo build --release -p robot-server
    python3 scripts/record-cost.py --rounds 3 --seconds 20

Each run starts `robot-server` with its built-in configuration (the simulated robot,
SCHED_FIFO where the OS grants it), lets it run `--seconds` with one observer reading, asks for
its status (the loop's wake-up lateness and compute percentiles, overruns), stops it with
SIGTERM, and for the recorded runs reads the recorder's closing line (records, drops) and the
file's size. One JSON line per run, then the medians per mode.
"""

import argparse
import json
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "clients" / "python"))

from robot_client import Connection, Role  # noqa: E402


def run(port, seconds, record):
    args = [str(ROOT / "target/release/robot-server"), "--listen", f"127.0.0.1:{port}"]
    if record:
        args += ["--record", str(record)]
    server = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(100):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                time.sleep(0.1)
        with Connection.open("127.0.0.1", port, Role.OBSERVER) as o:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                o.recv(0.1)
            o.drain()
            s = o.request_status()
        server.send_signal(signal.SIGTERM)
        log = server.communicate(timeout=10)[1]
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    out = {
        "record": bool(record), "lateness_p50_us": s.timing_us[0], "lateness_p99_us": s.timing_us[1],
        "lateness_max_us": s.timing_us[2], "compute_p99_us": s.timing_us[4], "overruns": s.health.overruns,
        "cycles": s.health.cycles,
    }
    if record:
        m = re.search(r"recording closed: (\d+) records in (\d+) file\(s\), (\d+) dropped", log)
        out.update(records=int(m.group(1)) if m else None, dropped=int(m.group(3)) if m else None,
                   mib=round(Path(record).stat().st_size / 2**20, 2))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    results = {False: [], True: []}
    with tempfile.TemporaryDirectory() as d:
        for r in range(args.rounds):
            for record in (False, True):
                path = Path(d) / f"round{r}.mcap" if record else None
                res = run(7240 + 2 * r + int(record), args.seconds, path)
                print(json.dumps(res), flush=True)
                results[record].append(res)
    for record, rs in results.items():
        keys = [k for k in rs[0] if k != "record"]
        print(json.dumps({"record": record, "runs": len(rs),
                          **{k: statistics.median(x[k] for x in rs if x[k] is not None) for k in keys}}))


if __name__ == "__main__":
    main()
