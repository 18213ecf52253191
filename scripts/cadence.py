#!/usr/bin/env python3
"""Which clock keeps `controller walk`'s 8 ms commands on time: its own timer, or the frames?

    cargo build --release -p robot-server -p controller
    python3 scripts/cadence.py --rounds 3 --seconds 20

Starts `robot-server` with its built-in configuration (the simulated robot; SCHED_FIFO where
the OS grants it) and walks in interleaved rounds: each round walks with `--clock timer` and
`--clock frames`, idle and under load (one busy process per CPU at normal priority). The
figure is the cadence as the server saw it: the intervals between the loop taking one command
and the next (`applied_interval_*`, from the frames), and how many exceeded 12 ms. One JSON
line per walk, then the medians per (clock, load).
"""

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ADDR = ("127.0.0.1", 7231)


def busy():
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    server = subprocess.Popen(
        [str(ROOT / "target/release/robot-server"), "--listen", f"{ADDR[0]}:{ADDR[1]}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(100):
            try:
                socket.create_connection(ADDR, timeout=0.2).close()
                break
            except OSError:
                time.sleep(0.1)
        results = {}
        for r in range(args.rounds):
            for load in ("idle", "load"):
                for clock in ("timer", "frames"):
                    hogs = busy() if load == "load" else []
                    try:
                        out = subprocess.run(
                            [str(ROOT / "target/release/controller"), "walk", "--server", f"{ADDR[0]}:{ADDR[1]}",
                             "--seconds", str(args.seconds), "--clock", clock],
                            capture_output=True, text=True, cwd=ROOT,
                        )
                    finally:
                        for h in hogs:
                            h.kill()
                            h.wait()
                    lines = out.stdout.strip().splitlines()
                    rep = json.loads(lines[-1]) if out.returncode == 0 and lines else {"error": out.stderr[-300:]}
                    rep.update(round=r, load=load)
                    print(json.dumps(rep), flush=True)
                    results.setdefault((clock, load), []).append(rep)
        for (clock, load), reps in sorted(results.items()):
            ok = [x for x in reps if "error" not in x]
            med = lambda k: statistics.median(x[k] for x in ok) if ok else None  # noqa: E731
            print(json.dumps({
                "clock": clock, "load": load, "walks": len(reps), "errors": len(reps) - len(ok),
                "applied_interval_p50_us": med("applied_interval_p50_us"),
                "applied_interval_p99_us": med("applied_interval_p99_us"),
                "applied_interval_max_us": med("applied_interval_max_us"),
                "applied_late": med("applied_late"), "fell": sum(1 for x in ok if x["fell"]),
                "server_overruns": med("server_overruns"),
            }), flush=True)
    finally:
        server.kill()
        server.wait()


if __name__ == "__main__":
    main()
