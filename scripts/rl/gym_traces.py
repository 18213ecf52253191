#!/usr/bin/env python3
"""Records reference traces from Gymnasium's classic-control environments, for the Rust
equivalence test (controller/tests/rl_envs.rs). Run outside CI; the output is committed.

  pip install gymnasium==1.4.0
  python3 scripts/rl/gym_traces.py > controller/tests/data/gym_traces.json

For each environment and seed: the internal state after reset, then a fixed pseudo-random
action sequence with each step's internal state (f64), reward, terminated and truncated.
Besides those short traces:
- "mountaincar-last-step": a policy-driven MountainCar episode that reaches the goal exactly on
  its 200th (last allowed) step, where Gymnasium reports terminated and truncated both true;
- "cartpole-long": a 500-step CartPole episode held up by a fixed linear policy, recorded
  twice: from the reset state, and from that state with its pole angle moved by one ulp. The
  second run's distance from the first, step by step, shows how far rounding alone carries a
  long episode, and so why the Rust replay is held to bit-for-bit equality.
"""
import json
import sys

import gymnasium as gym
import numpy as np

ENVS = {"mountaincar": "MountainCar-v0", "cartpole": "CartPole-v1", "acrobot": "Acrobot-v1"}
STEPS = {"mountaincar": 250, "cartpole": 60, "acrobot": 250}


def record(env, name, seed, choose, steps):
    trace = {"env": name, "seed": seed, "initial": [float(v) for v in env.unwrapped.state], "steps": []}
    for k in range(steps):
        a = choose(k, env.unwrapped.state)
        _, r, term, trunc, _ = env.step(a)
        trace["steps"].append({"action": int(a), "state": [float(v) for v in env.unwrapped.state],
                               "reward": float(r), "terminated": bool(term), "truncated": bool(trunc)})
        if term or trunc:
            break
    return trace


out = {"gymnasium": gym.__version__, "numpy": np.__version__, "traces": []}
for name, gid in ENVS.items():
    for seed in range(4):
        env = gym.make(gid)
        env.reset(seed=seed)
        actions_rng = np.random.default_rng(1000 + seed)
        out["traces"].append(record(env, name, seed,
                                    lambda k, s: int(actions_rng.integers(env.action_space.n)), STEPS[name]))

# Idle for 84 steps, then push along the velocity: from seed 2 the car reaches the goal on
# step 200 exactly (found by a search over seeds and idle times).
env = gym.make("MountainCar-v0")
env.reset(seed=2)
last = record(env, "mountaincar", 2, lambda k, s: 1 if k < 84 else (2 if s[1] >= 0 else 0), 200)
assert last["steps"][-1]["terminated"] and last["steps"][-1]["truncated"], "not a last-step termination"
last["name"] = "mountaincar-last-step"
out["traces"].append(last)


def balance(k, s):
    x, x_dot, theta, theta_dot = s
    return 1 if theta + 0.3 * theta_dot + 0.01 * x + 0.05 * x_dot > 0 else 0


env = gym.make("CartPole-v1")
env.reset(seed=5)
long = record(env, "cartpole", 5, balance, 500)
assert len(long["steps"]) == 500, f"the policy fell after {len(long['steps'])} steps"
long["name"] = "cartpole-long"
# The same actions from a state one ulp away in the pole angle.
env.reset(seed=5)
state = np.array(long["initial"])
state[2] = np.nextafter(state[2], np.inf)
env.unwrapped.state = state
actions = [s["action"] for s in long["steps"]]
twin = record(env, "cartpole", 5, lambda k, s: actions[k], 500)
long["ulp_twin_distance"] = [max(abs(a - b) for a, b in zip(p["state"], q["state"]))
                             for p, q in zip(long["steps"], twin["steps"])]
out["traces"].append(long)
json.dump(out, sys.stdout, indent=None)
print()
