#!/usr/bin/env python3
"""Runs `controller rl bench-env` over seeds and prints the README's results tables.

  cargo build --release -p controller
  python3 scripts/rl/results.py            # about 5 minutes on 2 cores

"Episodes to solve" is, per solved seed, the training episodes from which on every greedy check
passed; its median is over the solved seeds only, and "—" when none solved.
"""
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "controller"
MATRIX = [
    ("mountaincar", "sarsa", 500, range(10), "tile coding, 8 tilings of 8×8"),
    ("mountaincar", "sarsa-rbf", 1000, range(10), "normalised RBFs, 18×18"),
    ("cartpole", "sarsa", 300, range(10), "normalised RBFs, 5×7×9×9"),
    ("acrobot", "sarsa", 1000, range(10), "tile coding, 8 tilings of 5⁶"),
    ("car-on-the-hill", "sarsa", 1000, range(3), "normalised RBFs, 15×15"),
    ("car-on-the-hill", "fqi", 1000, range(2), "Extra-Trees, M 50, K 3, n_min 2"),
]
rows, cars = [], []
for env, algo, episodes, seeds, features in MATRIX:
    results = []
    for seed in seeds:
        out = subprocess.run([str(BIN), "rl", "bench-env", env, "--algo", algo, "--seed", str(seed),
                              "--episodes", str(episodes), "--out-dir", str(ROOT / "runs" / "rl")],
                             capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
        results.append(json.loads(out))
        print(out, file=sys.stderr)
    scores = [r["greedy_mean_return"] for r in results]
    solved = [r for r in results if r["solved"]]
    to_solve = [r["episodes_to_solve"] for r in solved]
    rows.append((env, algo, features, episodes, len(results), len(solved),
                 statistics.median(to_solve) if to_solve else None, statistics.mean(scores), min(scores), max(scores),
                 results[0]["threshold"], statistics.mean(r["train_s"] for r in results)))
    if env == "car-on-the-hill":
        cars.append((algo, results))
print("| Environment | Algorithm | Features | Episodes | Seeds solved | Median episodes to solve (solved seeds) | Greedy mean return (mean; min … max over seeds) | Threshold | Training time per seed |")
print("|---|---|---|---|---|---|---|---|---|")
for env, algo, feat, ep, n, solved, med, mean, lo, hi, thr, secs in rows:
    med_s = f"{med:.0f}" if med is not None else "—"
    print(f"| {env} | {algo} | {feat} | {ep} | {solved} of {n} | {med_s} | {mean:.1f}; {lo:.1f} … {hi:.1f} | {thr:g} | {secs:.1f} s |")
print()
print("| Car-on-the-hill | Steps from (−0.5, 0), per seed | Discounted return over the 289 start states, per seed | Value iteration's optimum there |")
print("|---|---|---|---|")
for algo, results in cars:
    c = [r["car_on_the_hill"] for r in results]
    steps = ", ".join(str(x["steps_to_top"]) if x["steps_to_top"] is not None else "never" for x in c)
    grid = ", ".join(f"{x['grid_discounted_return']:.3f}" for x in c)
    print(f"| {algo} | {steps} (fewest: {c[0]['optimal_steps_to_top']}) | {grid} | {c[0]['grid_optimal_return']:.3f} |")
