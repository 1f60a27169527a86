#!/usr/bin/env python3
"""2. Track a helix turn with correction, then time the joint path at two speeds.

python scripts/track_helix.py spatial_3r --order 3 --step 0.005
"""

import argparse

import numpy as np

import tracker as tk
from tracker.timing import timed as timing
from tracker.timing.trajectory import smooth


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "urdf",
        nargs="?",
        default="spatial_3r",
        help="URDF file, bundled robot or example-robot-data name (default: the bundled spatial_3r)",
    )
    parser.add_argument("--joints", nargs="+")
    parser.add_argument("--order", type=int, default=3)
    parser.add_argument(
        "--step",
        type=float,
        default=None,
        help="fixed step [rad] of the leading joint (default: chosen from the error law)",
    )
    parser.add_argument("--error-limit", type=float, default=1e-3, help="[m]")
    parser.add_argument("--turns", type=float, default=1.0)
    parser.add_argument("--out", help="save the run (.npz)")
    args = parser.parse_args(argv)

    chain = tk.load_chain(args.urdf, joints=args.joints)
    # a helix around the vertical through a reachable point in front of the robot
    q_guess = np.radians([20.0, 10.0, 60.0])[: chain.n_joints]
    start = chain.position(q_guess)
    helix = tk.Helix(start - [0.3, 0.0, 0.0], 0.3, 0.05, axis=[0, 0, 1], start=[1, 0, 0])
    run = tk.track(
        chain,
        q_guess,
        helix,
        order=args.order,
        step=args.step,
        error_limit=args.error_limit,
        length=args.turns * 2 * np.pi / helix.omega,
    )
    print(run.summary())
    if run.n_steps == 0:
        return
    trajectory = smooth(run)  # within the error limit of the helix at every s (over its regular stretch)
    if trajectory.trimmed:
        print(f"timed over s = {trajectory.s_range[0]:.4g} .. {trajectory.s_range[1]:.4g} m: {trajectory.trimmed}")
    for speed in (0.1, 0.5):  # [m/s]: the same joint path, two clocks
        times = np.linspace(0, trajectory.length / speed, 5)
        traj = trajectory.timed(timing.constant_speed(speed * trajectory.direction, trajectory.s0), times)
        qd, qdd = np.abs(traj.qd).max(), np.abs(traj.qdd).max()
        print(f"at {speed} m/s: max |q̇| = {qd:.3f} rad/s, max |q̈| = {qdd:.3f} rad/s²")
    if args.out:
        run.save(args.out)
        print(f"saved {args.out}")


if __name__ == "__main__":
    main()
