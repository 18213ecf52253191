#!/usr/bin/env python3
"""The output of `controller balance rounds` (one file per seed) as a Markdown table.

    python3 scripts/balance/rounds-table.py runs/balance/seeds/rounds-s*.json

Each file holds a JSON line per round and the summary line last. A row per round: the FQI
run's best 150-episode training window and the episode its window mean first reached 250
steps (from the curve file beside the chosen policy), its greedy policy and its linear fit on the held-out
selection episodes, the feedback the fit settles at, the wall time so far; the chosen candidate
is marked and its standard evaluation (the `--test-episodes`) closes the seed.
"""

import json
import sys
from pathlib import Path


def first_window_at(curve_path, goal=250.0, width=150):
    """The first episode at which the mean of the `width` episodes ending there reached `goal`."""
    try:
        steps = [e["steps"] for e in json.load(open(curve_path))["episodes"]]
    except (OSError, json.JSONDecodeError, KeyError):
        return "?"
    for k in range(width - 1, len(steps)):
        if sum(steps[k - width + 1:k + 1]) / width >= goal:
            return str(k + 1)
    return "never"


def cell(report):
    if report is None:
        return "—"
    return f"{report['mean_steps']:.0f} ({round(report['cap_fraction'] * report['episodes'])}/{report['episodes']})"


def main(paths):
    if not paths:
        sys.exit("usage: rounds-table.py FILE...   (the stdout of `controller balance rounds`)")
    print("| Seed | Round | Best training window | 250-step window at episode | Greedy FQI, held out | Its fit, held out | Fit settles at | Wall so far |")
    print("|---|---|---|---|---|---|---|---|")
    for path in paths:
        try:
            lines = [json.loads(line) for line in open(path) if line.strip()]
        except (OSError, json.JSONDecodeError) as e:
            sys.exit(f"{path}: {e}")
        rounds = [line for line in lines if "round" in line]
        summary = next((line for line in lines if "best_round" in line), None)
        if summary is None:
            sys.exit(f"{path}: no summary line (the run has not finished)")
        out = Path(summary["policy"]).parent
        for r in rounds:
            at_250 = first_window_at(out / f"round{r['round']}" / "fqi.curve.json")
            chosen = r["round"] == summary["best_round"]
            fqi, fit = cell(r["fqi_select"]), cell(r.get("fit_select"))
            if chosen:
                if summary["best_candidate"] == "fit":
                    fit = f"**{fit}**"
                else:
                    fqi = f"**{fqi}**"
            settles = r.get("fit_settles_at")
            print(
                f"| {summary['seed']} | {r['round']} | {r['best_window_mean_steps']:.0f} | {at_250} | {fqi} | {fit} | "
                f"{'—' if settles is None else f'{settles:.2f}'.replace('-', '−')} | {r['total_wall_s'] / 60:.1f} min |"
            )
        test = summary.get("test")
        print(
            f"| {summary['seed']} | chosen: round {summary['best_round']} {summary['best_candidate']} | | | | "
            f"standard evaluation: {cell(test)}, {test['mean_walked_m']:.1f} m | | "
            f"{summary['total_wall_s'] / 60:.1f} min |"
            if test
            else f"| {summary['seed']} | chosen: round {summary['best_round']} | | | | | | |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
