#!/usr/bin/env python3
"""Records reference traces from Gymnasium's classic-control environments, for the Rust
equivalence test (controller/tests/rl_envs.rs). Run outside CI; the output is committed.

  pip install gymnasium
  python3 scripts/rl/gym_traces.py > controller/tests/data/gym_traces.json

For each environment and seed: the internal state after reset, then a fixed pseudo-random
action sequence with each step's internal state (f64), reward, terminated and truncated.
"""
import json
import sys

import gymnasium as gym
import numpy as np

ENVS = {"mountaincar": "MountainCar-v0", "cartpole": "CartPole-v1", "acrobot": "Acrobot-v1"}
STEPS = {"mountaincar": 250, "cartpole": 60, "acrobot": 250}

out = {"gymnasium": gym.__version__, "numpy": np.__version__, "traces": []}
for name, gid in ENVS.items():
    for seed in range(4):
        env = gym.make(gid)
        env.reset(seed=seed)
        actions_rng = np.random.default_rng(1000 + seed)
        trace = {"env": name, "seed": seed, "initial": [float(v) for v in env.unwrapped.state], "steps": []}
        for _ in range(STEPS[name]):
            a = int(actions_rng.integers(env.action_space.n))
            _, r, term, trunc, _ = env.step(a)
            trace["steps"].append({"action": a, "state": [float(v) for v in env.unwrapped.state],
                                   "reward": float(r), "terminated": bool(term), "truncated": bool(trunc)})
            if term or trunc:
                break
        out["traces"].append(trace)
json.dump(out, sys.stdout, indent=None)
print()
