#!/usr/bin/env python3
"""Holds the robot's pose and moves one joint: the smallest useful controller.

    python3 clients/python/examples/hold_and_move.py --port 7200 --joint head_joint_1

It connects as the controller, waits for calibration to end, arms, and then every 8 ms
commands the pose it found with one joint on a sine (amplitude and period from the options),
reading the newest frame between commands. At the end it disarms (the server holds the pose)
and prints how closely the joint followed.
"""

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_client import Connection, Frame, Role, ServerState, clamped, index  # noqa: E402

TICK_S = 0.008


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=7200)
    ap.add_argument("--token", default=None)
    ap.add_argument("--joint", default="head_joint_1", help="the joint to move (a HOAP-2 joint name)")
    ap.add_argument("--amplitude-rad", type=float, default=0.3)
    ap.add_argument("--period-s", type=float, default=2.0)
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    j = index(args.joint)
    if args.period_s <= 0 or args.seconds <= 0:
        sys.exit("--period-s and --seconds must be positive")

    with Connection.open(args.host, args.port, Role.CONTROLLER, args.token) as c:
        frame = c.wait_for(lambda m: isinstance(m, Frame) and m.state != ServerState.CALIBRATING, 10.0)
        pose = clamped(frame.joint_angle_rad)
        c.arm()
        c.wait_state(ServerState.ARMED)
        worst = 0.0
        start = time.monotonic()
        k = 0
        while k * TICK_S < args.seconds:
            target = list(pose)
            target[j] = pose[j] + args.amplitude_rad * math.sin(2 * math.pi * k * TICK_S / args.period_s)
            c.command(clamped(target))
            newest, _, _ = c.drain()
            if newest is not None and k * TICK_S > 0.5:
                worst = max(worst, abs(newest.joint_angle_rad[j] - newest.joint_target_rad[j]))
            k += 1
            time.sleep(max(0.0, start + k * TICK_S - time.monotonic()))
        c.disarm()
        print(f"{args.joint}: {k} commands over {args.seconds} s, worst |measured - target| {worst:.4f} rad")


if __name__ == "__main__":
    main()
