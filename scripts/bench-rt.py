#!/usr/bin/env python3
"""Side-by-side real-time benchmarks on this machine, in interleaved rounds.

  sudo apt-get install rt-tests          # cyclictest
  python3 scripts/bench-rt.py --seconds 10 --rounds 3 --priority 80

Each round runs, one after the other, for --seconds each:
  1. cyclictest -m -p PRIO -i 1000 (it holds /dev/cpu_dma_latency at 0): the machine's floor;
  2. robot-server bench-loop, mock backend, latency request held as the server does;
  3. the same without the latency request (--no-latency-request): what it is worth;
  4. robot-server bench-loop --backend sim: the simulated robot on its physics thread;
  5. robot-server bench-rtt: command -> applied round trip over loopback.
Prints one JSON line per run, then the medians over the rounds as a JSON object (last line).
Needs root or LimitRTPRIO for SCHED_FIFO.
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "robot-server"


def cyclictest(seconds, prio):
    with tempfile.NamedTemporaryFile("r") as hist:
        subprocess.run(["cyclictest", "-m", "-p", str(prio), "-i", "1000", "-D", str(seconds), "-q",
                        "-h", "20000"], stdout=open(hist.name, "w"), check=True)
        counts, mx = {}, 0
        for line in open(hist.name):
            if line.startswith("#"):
                if "Max Latencies" in line:
                    mx = int(line.split(":")[1].split()[0])
                continue
            parts = line.split()
            if len(parts) >= 2 and parts[0].isdigit():
                counts[int(parts[0])] = int(parts[1])
    total = sum(counts.values())

    def q(p):
        rank, seen = max(1, -(-int(p * total * 1000) // 1000)), 0
        for us in sorted(counts):
            seen += counts[us]
            if seen >= rank:
                return us
        return mx
    return {"samples": total, "p50_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999), "max_us": mx}


def run(args):
    out = subprocess.run([str(BIN)] + args, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--priority", type=int, default=80)
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "robot-server"], cwd=ROOT, check=True)
    s, p = str(a.seconds), str(a.priority)
    benches = {
        "cyclictest": lambda: cyclictest(a.seconds, a.priority),
        "bench_loop_mock": lambda: run(["bench-loop", "--seconds", s, "--priority", p]),
        "bench_loop_mock_no_latency_request": lambda: run(["bench-loop", "--seconds", s, "--priority", p,
                                                           "--no-latency-request"]),
        "bench_loop_sim": lambda: run(["bench-loop", "--backend", "sim", "--seconds", s, "--priority", p]),
        "bench_rtt": lambda: run(["bench-rtt", "--seconds", s, "--priority", p,
                                  "--relay-priority", str(max(a.priority - 10, 0))]),
    }
    results = {name: [] for name in benches}
    for r in range(a.rounds):
        for name, bench in benches.items():
            res = bench()
            results[name].append(res)
            print(json.dumps({"round": r + 1, "bench": name, **res}), flush=True)
    keys = ["p50_us", "p99_us", "p999_us", "max_us"]
    medians = {}
    for name, runs in results.items():
        m = {k: statistics.median(x[k] for x in runs if k in x) for k in keys if all(k in x for x in runs)}
        if all("compute" in x for x in runs):
            m["compute"] = {k: statistics.median(x["compute"][k] for x in runs) for k in keys}
        if all("overruns" in x for x in runs):
            m["overruns"] = [x["overruns"] for x in runs]
        medians[name] = m
    print(json.dumps({"seconds": a.seconds, "rounds": a.rounds, "priority": a.priority, "medians": medians}))


if __name__ == "__main__":
    sys.exit(main())
