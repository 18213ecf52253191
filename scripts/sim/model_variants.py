#!/usr/bin/env python3
"""The model-file decisions of docs/decisions.md §33, measured: variants of config/hoap2/hoap2.xml
walked open loop by sim-walk in both engines, at physics steps of 1, 2 and 4 ms.

  eval "$(scripts/setup-mujoco.sh)"
  cargo build --release -p sim-backend --features mujoco --bins
  python3 scripts/sim/model_variants.py [--runs 20] [--engines rapier,mujoco] [--variants A,B,C,D]

Variants, each adding to the one before (each is written out in full, whatever the shipped
file holds now):
  A  no joint armature or damping, Webots' near-singular waist inertia (the first file);
  B  joint armature 0.005 kg m^2 and damping 0.05 N m s/rad on every joint (a geared servo's
     reflected rotor inertia and friction);
  C  B with a box estimate of the waist inertia (hoap2-model.md §6.1): the shipped file;
  D  C with only the sole pads able to touch the floor.
Prints one JSON line per measurement (sim-walk's summary) and a Markdown table at the end.
"""
import argparse
import json
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = (ROOT / "config" / "hoap2" / "hoap2.xml").read_text()
OUT = ROOT / "target" / "model-variants"
WALK = ROOT / "target" / "release" / "sim-walk"


WEBOTS_WAIST = 'fullinertia="0.000016 0.000345 0.000330 0.000005 0.000071 -0.000001"'
BOX_WAIST = 'fullinertia="0.00101 0.00033 0.00081 0 0 0"'


def variant(name, text):
    servo = ("0.05", "0.005") if name in "BCD" else ("0", "0")
    text, n = re.subn(r'<joint type="hinge" damping="[^"]*" armature="[^"]*"/>',
                      f'<joint type="hinge" damping="{servo[0]}" armature="{servo[1]}"/>', text)
    assert n == 1, "the default joint line moved"
    waist = BOX_WAIST if name in "CD" else WEBOTS_WAIST
    text, n = re.subn(r'(<body name="waist".*?<inertial [^>]*?)fullinertia="[^"]*"', rf'\1{waist}', text, flags=re.S)
    assert n == 1, "the waist inertial moved"
    if name == "D":
        text = text.replace('<geom type="box" contype="1" conaffinity="0"', '<geom type="box" contype="0" conaffinity="0"')
        text = text.replace('<default class="sole">\n      <geom rgba="0.2 0.2 0.2 1"/>',
                            '<default class="sole">\n      <geom contype="1" rgba="0.2 0.2 0.2 1"/>')
    return text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--engines", default="rapier,mujoco")
    ap.add_argument("--variants", default="A,B,C,D")
    ap.add_argument("--steps", default="1,2,4")
    ap.add_argument("--speeds", default="1.0,1.5")
    a = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    rows = []
    for v in a.variants.split(","):
        path = OUT / f"hoap2-{v}.xml"
        path.write_text(variant(v, SRC))
        for engine in a.engines.split(","):
            for step in a.steps.split(","):
                for speed in a.speeds.split(","):
                    out = subprocess.run([str(WALK), "--engine", engine, "--model-file", str(path), "--speed", speed,
                                          "--step-ms", step, "--runs", str(a.runs)],
                                         capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
                    r = json.loads(out)
                    r["variant"] = v
                    print(json.dumps(r), flush=True)
                    rows.append(r)
    print("| Variant | Engine | Step (ms) | Speed | Complete | Mean time to fall or end (s) | Mean travel (m) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['variant']} | {r['engine']} | {r['step_ms']:g} | {r['speed']:.0%} | {r['completed']}/{r['runs']} | "
              f"{r['mean_duration_s']:.2f} | {r['mean_walked_m']:.2f} |")


if __name__ == "__main__":
    main()
