#!/usr/bin/env python3
"""MuJoCo reference runs of config/hoap2/hoap2.xml: the vendor walk, and stepping speed.

A benchmark anchor only (PyPI `mujoco`, never a dependency of the product). It loads the same
MJCF the Rust simulation loads, plays config/hoap2/walk.csv the same way (the crouch settled on
the ground for 1 s, a new target every 8 ms, set-points limited to 5 rad/s, PD servos from the
file: kp 100, kv 2, 9 N·m), and prints one JSON object.

  python3 scripts/mujoco/hoap2_mujoco.py walk --speed 1.0
  python3 scripts/mujoco/hoap2_mujoco.py bench --seconds 10
"""
import argparse
import json
import math
import time
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "config" / "hoap2" / "hoap2.xml"
MOTION = ROOT / "config" / "hoap2" / "walk.csv"
# File columns 2..22 and their pulse signs (NOTICE.md).
FILE_JOINTS = [
    ("rleg_joint_1", 1), ("rleg_joint_2", 1), ("rleg_joint_3", -1), ("rleg_joint_4", 1), ("rleg_joint_5", 1), ("rleg_joint_6", -1),
    ("rarm_joint_1", 1), ("rarm_joint_2", 1), ("rarm_joint_3", -1), ("rarm_joint_4", -1),
    ("lleg_joint_1", 1), ("lleg_joint_2", 1), ("lleg_joint_3", 1), ("lleg_joint_4", -1), ("lleg_joint_5", -1), ("lleg_joint_6", -1),
    ("larm_joint_1", -1), ("larm_joint_2", 1), ("larm_joint_3", -1), ("larm_joint_4", 1),
    ("body_joint_1", 1),
]
MAX_SPEED = 5.0  # rad/s
FALL_TILT = 0.7  # rad, as in sim-backend's default


def load_motion(m):
    rows = []
    for line in MOTION.read_text().splitlines():
        f = line.split(",")
        rows.append([int(x) for x in f[2:23]])
    pulses = np.array(rows, dtype=float)
    act = {m.actuator(i).name: i for i in range(m.nu)}
    traj = np.zeros((len(rows), m.nu))
    for col, (name, sign) in enumerate(FILE_JOINTS):
        traj[:, act[name]] = pulses[:, col] * math.pi / 180.0 / (sign * 209.0)
    return traj  # one row per ms


def qpos_index(m, name):
    return m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]


def start(m, d, pose):
    mujoco.mj_resetData(m, d)
    for i in range(m.nu):
        d.qpos[qpos_index(m, m.actuator(i).name)] = pose[i]
    mujoco.mj_forward(m, d)
    soles = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in ("lleg_sole", "rleg_sole")]
    lowest = min(d.geom_xpos[g][2] - abs(d.geom_xmat[g].reshape(3, 3) @ m.geom_size[g]).max() for g in soles)
    # A box's lowest point: centre minus its half-extents projected on z.
    lowest = min(d.geom_xpos[g][2] - np.abs(d.geom_xmat[g].reshape(3, 3)[2, :]) @ m.geom_size[g] for g in soles)
    d.qpos[2] += 0.0005 - lowest
    d.ctrl[:] = pose
    mujoco.mj_forward(m, d)
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    return d.qpos[0], d.qpos[1]


def fallen(m, d, foot_bodies):
    z = d.xmat[1].reshape(3, 3)[:, 2]
    if math.acos(max(-1.0, min(1.0, z[2]))) > FALL_TILT:
        return "tilt"
    for c in d.contact[: d.ncon]:
        for g in (c.geom1, c.geom2):
            b = m.geom_bodyid[g]
            if b != 0 and b not in foot_bodies and c.dist <= 0.001:
                return "body contact"
    return None


def walk(speed, push_n=0.0, push_at=2.0, seed=0):
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    traj = load_motion(m)
    x0, y0 = start(m, d, traj[0])
    foot_bodies = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("lleg_foot", "rleg_foot")}
    dt = m.opt.timestep
    steps = int(len(traj) / speed)
    setpoint = traj[0].copy()
    target = traj[0].copy()
    fell = None
    k = 0
    for k in range(steps):
        t = k * dt
        if k % 8 == 0:
            x = min(t * speed * 1000.0, len(traj) - 1.0)
            i = int(x)
            j = min(i + 1, len(traj) - 1)
            target = traj[i] + (x - i) * (traj[j] - traj[i])
        setpoint += np.clip(target - setpoint, -MAX_SPEED * dt, MAX_SPEED * dt)
        d.ctrl[:] = setpoint
        d.xfrc_applied[1, 1] = push_n if push_at <= t < push_at + 0.1 else 0.0
        mujoco.mj_step(m, d)
        fell = fallen(m, d, foot_bodies)
        if fell:
            break
    return {"engine": "mujoco", "mujoco": mujoco.__version__, "speed": speed, "walked_m": d.qpos[0] - x0,
            "drift_m": d.qpos[1] - y0, "duration_s": (k + 1) * dt, "fell": fell}


def bench(seconds):
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    traj = load_motion(m)
    start(m, d, traj[0])
    n = int(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    for k in range(n):
        d.ctrl[:] = traj[k % len(traj)]
        mujoco.mj_step(m, d)
    wall = time.perf_counter() - t0
    return {"engine": "mujoco", "mujoco": mujoco.__version__, "steps": n, "steps_per_s": n / wall,
            "realtime_factor": n * m.opt.timestep / wall}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("walk")
    w.add_argument("--speed", type=float, default=1.0)
    w.add_argument("--push-n", type=float, default=0.0)
    b = sub.add_parser("bench")
    b.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    print(json.dumps(walk(a.speed, a.push_n) if a.cmd == "walk" else bench(a.seconds)))
