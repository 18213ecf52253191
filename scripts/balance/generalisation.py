#!/usr/bin/env python3
"""The generalisation table of issue 10: the shipped policy against no feedback, perturbed.

    python3 scripts/balance/generalisation.py --engine mujoco --episodes 20   # about 15 minutes
    python3 scripts/balance/generalisation.py --engine rapier --episodes 10   # about 3 hours

Each row runs `controller balance eval` twice on the same seeds (0 .. episodes − 1), once with
the shipped policy (or `--policy FILE`) and once with `--no-feedback` (unless `--no-baseline`), under one perturbation on top of the standard
evaluation (gyro noise 0.005 rad/s per sample and one lateral push of up to 5 N for 0.1 s,
5 to 20 s in, unless the row says otherwise), at 150% with 1 ms physics unless the row says
otherwise. The hand-mass rows go up until the policy keeps fewer than half its episodes at the
cap. Prints one JSON line per run and then the table in Markdown.

The controller binary must be built with the engine asked for (`--features mujoco` for MuJoCo,
and `eval "$(scripts/setup-mujoco.sh)"` run first, for its library).
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent

ROWS = [
    ("nominal: 150%, 1 ms, push ≤ 5 N", []),
    ("100% speed", ["--speed", "1.0"]),
    ("8 ms physics", ["--physics-ms", "8"]),
    ("no push", ["--push-n", "0"]),
    ("push ≤ 10 N (≤ 1 N·s)", ["--push-n", "10"]),
    ("push ≤ 20 N (≤ 2 N·s)", ["--push-n", "20"]),
    ("push ≤ 40 N (≤ 4 N·s)", ["--push-n", "40"]),
    ("ground −2° (right side up)", ["--ground-roll-deg=-2"]),
    ("ground −1°", ["--ground-roll-deg=-1"]),
    ("ground +1° (right side down)", ["--ground-roll-deg", "1"]),
    ("ground +2°", ["--ground-roll-deg", "2"]),
    ("gyro bias 0.01 rad/s", ["--gyro-bias", "0.01"]),
    ("gyro bias 0.05 rad/s", ["--gyro-bias", "0.05"]),
    ("gyro noise 0.02 rad/s", ["--gyro-noise", "0.02"]),
    ("gyro noise 0.05 rad/s", ["--gyro-noise", "0.05"]),
    ("speed 100% → 150% at 20 s", ["--start-speed", "1.0", "--speed", "1.5", "--switch-at-s", "20"]),
]
HAND_MASSES_KG = [0.1, 0.2, 0.4, 0.8, 1.6]


def evaluate(args, extra, feedback):
    if feedback is None:
        return None
    cmd = [str(args.controller), "balance", "eval", "--engine", args.engine,
           "--episodes", str(args.episodes), "--seed", str(args.seed)] + extra
    if args.policy:
        cmd += ["--policy", str(args.policy)]
    if args.velocity and feedback:
        cmd += ["--velocity", args.velocity]
    if not feedback:
        cmd.append("--no-feedback")
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    print(json.dumps({"cmd": " ".join(cmd[1:]), **summary}), flush=True)
    return summary


def cell(s):
    if s is None:
        return "—"
    return f"{s['mean_steps']:.0f} ({round(s['cap_fraction'] * s['episodes'])}/{s['episodes']})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="mujoco", choices=["rapier", "mujoco"])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", type=Path, default=ROOT / "target" / "release" / "controller")
    ap.add_argument("--policy", type=Path, help="the policy file (default: the shipped one)")
    ap.add_argument("--no-baseline", action="store_true", help="leave out the no-feedback runs")
    ap.add_argument("--velocity", choices=["truth", "estimated"],
                    help="the lateral velocity a four-value policy reads (default: the one it was made on)")
    args = ap.parse_args()
    baseline = None if args.no_baseline else False

    table = []
    for name, extra in ROWS:
        table.append((name, evaluate(args, extra, True), evaluate(args, extra, baseline)))
    for kg in HAND_MASSES_KG:
        extra = ["--hand-mass-kg", str(kg)]
        policy = evaluate(args, extra, True)
        table.append((f"left hand +{kg} kg", policy, evaluate(args, extra, baseline)))
        if policy["cap_fraction"] < 0.5:
            break

    print(f"\n{args.engine}, {args.episodes} episodes per cell, seeds {args.seed}..{args.seed + args.episodes - 1}; "
          "mean agent steps of 64 ms (cap 2500), episodes at the cap in brackets\n")
    print(f"| Perturbation | {args.policy or 'Shipped policy'} | No feedback |")
    print("|---|---|---|")
    for name, policy, none in table:
        print(f"| {name} | {cell(policy)} | {cell(none)} |")


if __name__ == "__main__":
    main()
