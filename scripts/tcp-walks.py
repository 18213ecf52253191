#!/usr/bin/env python3
"""The shipped gait and policy over TCP, N seeded walks, beside the same policy in-process.

    python3 scripts/tcp-walks.py --walks 20 --parallel 2      # about 30 minutes of real time

Walk k runs a fresh `robot-server` (the simulated HOAP-2, rapier) whose IMU draws gyro noise
of 0.005 rad/s per sample from seed k, and `controller walk --push-seed k`, which pushes the
robot once (up to 5 N sideways for 0.1 s, 5 to 20 s in): the conditions of `controller
balance eval`, which is run after them on the same seeds for the in-process figures. One JSON
line per walk, then a summary line for each side.
"""

import argparse
import json
import statistics
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "clients" / "python"))

from robot_client.local import LocalServer  # noqa: E402

CAP_STEPS = 2500


def one_walk(k, args, results, lock):
    server = LocalServer(
        ROOT / "target" / "release" / "robot-server", "sim", calibration_ms=1000,
        sim={"seed": str(k), "imu": "{ gyro_bias_rad_s = [0.0, 0.0, 0.0], gyro_noise_rad_s = 0.005, accel_noise_m_s2 = 0.0 }"},
    )
    try:
        out = subprocess.run(
            [str(ROOT / "target" / "release" / "controller"), "walk", "--server", server.address,
             "--seconds", str(args.seconds), "--push-seed", str(k)],
            capture_output=True, text=True, cwd=ROOT,
        )
        lines = out.stdout.strip().splitlines()
        walk = json.loads(lines[-1]) if out.returncode == 0 and lines else {"error": out.stderr.strip()[-300:]}
    finally:
        server.stop()
    walk["seed"] = k
    with lock:
        results.append(walk)
        print(json.dumps(walk), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--parallel", type=int, default=2, help="walks at a time (each is real time)")
    ap.add_argument("--seconds", type=float, default=160.0)
    args = ap.parse_args()
    if args.walks < 1 or args.parallel < 1:
        sys.exit("--walks and --parallel must be at least 1")
    results, lock = [], threading.Lock()
    for first in range(0, args.walks, args.parallel):
        threads = [threading.Thread(target=one_walk, args=(k, args, results, lock))
                   for k in range(first, min(first + args.parallel, args.walks))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    ok = [r for r in results if "error" not in r]
    print(json.dumps({
        "side": "tcp", "walks": len(results), "errors": len(results) - len(ok),
        "mean_agent_steps": statistics.mean(r["agent_steps"] for r in ok) if ok else None,
        "reached_cap": sum(1 for r in ok if not r["fell"] and r["agent_steps"] >= CAP_STEPS * args.seconds / 160.0 - 1),
        "fell": sum(1 for r in ok if r["fell"]),
        "mean_walked_m": statistics.mean(r["walked_m"] for r in ok) if ok else None,
        "late_commands": sum(r["late_commands"] for r in ok),
        "stale_agent_steps": sum(r["stale_agent_steps"] for r in ok),
        "cadence_p99_us_median": statistics.median(r["cadence_p99_us"] for r in ok) if ok else None,
    }), flush=True)
    inproc = subprocess.run(
        [str(ROOT / "target" / "release" / "controller"), "balance", "eval", "--engine", "rapier",
         "--episodes", str(args.walks), "--seed", "0"],
        capture_output=True, text=True, cwd=ROOT,
    )
    lines = inproc.stdout.strip().splitlines()
    print(json.dumps({"side": "in-process", **(json.loads(lines[-1]) if lines else {"error": inproc.stderr[-300:]})}))


if __name__ == "__main__":
    main()
