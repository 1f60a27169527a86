#!/usr/bin/env python3
"""Steps chosen from the error law against the best fixed step, in one run.

For the robots and paths of the test suite and error limits 1e-3, 1e-5 and 1e-7 m, the steps and
wall time `tk.track` needs to cover the path with `step=None` (each step from the error law),
beside the largest fixed step that keeps the limit over the whole path (found by bisection on
log(step): a fixed step that would break the limit stops the run early, with stop reason
"error limit"). Every run's poses are then checked against the limit.

    python scripts/benchmark_steps.py            # the full table (a few minutes)
    python scripts/benchmark_steps.py --quick    # fewer cases
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import tracker as tk
from tracker import paper

os.environ.setdefault(
    "TRACKER_COMPILE", "eager"
)  # time the compiled routes, on a cold cache too (tracker.compiling.warm)


def _ik(chain, target, q):
    for _ in range(60):
        q = q + np.linalg.lstsq(chain.jacobian(q), target - chain.position(q), rcond=None)[0]
    return q


def cases(quick: bool):
    """(robot, path name, chain, q0, path, length [m])."""
    out = []
    chain = paper.paper_chain()
    helix = tk.Helix([1.2, 0.3, 0.4], 0.3, 0.05, axis=[0, 0, 1], start=[1, 0, 0])
    q0 = _ik(chain, helix.position(0.0), np.radians([20, 10, 60]))
    out.append(("spatial_3r", "helix r=0.3", chain, q0, helix, 2 * np.pi / helix.omega))
    q_paper = paper.paper_q0()
    radial = np.array([np.cos(q_paper[0]), np.sin(q_paper[0]), 0.0])
    circle = tk.Circle(chain.position(q_paper) - 0.3 * radial, 0.3, normal=np.cross(radial, [0, 0, 1]), start=radial)
    out.append(("spatial_3r", "circle r=0.3", chain, q_paper, circle, 2 * np.pi * 0.3))
    if not quick:
        point = chain.position(q_paper)
        frenet = tk.FrenetPath(point, paper.TANGENT, paper.NORMAL, curvature=[0.8, 0.5], torsion=[0.3, -0.2])
        out.append(("spatial_3r", "frenet κ'≠0", chain, q_paper, frenet, 0.4))
        from benchmark import peer_problems  # the pink comparison's paths: 0.5 m circle and helix

        for robot, peer, q_peer, paths in peer_problems():
            if robot != "spatial_3r":
                out += [(robot, f"{name} r=0.5", peer, q_peer, path, 2.5) for name, path in paths.items()]
    return out


def run(chain, q0, path, order, step, limit, length):
    t0 = time.perf_counter()
    result = tk.track(chain, q0, path, order, step=step, error_limit=limit, length=length, max_steps=200_000)
    return result, time.perf_counter() - t0


def best_fixed_step(chain, q0, path, order, limit, length, iterations: int = 10):
    """The largest fixed step (bisection on log step) whose run reaches the end of the path."""
    lo, hi = 1e-5, 0.5
    ok = None
    for _ in range(iterations):
        mid = float(np.sqrt(lo * hi))
        result, seconds = run(chain, q0, path, order, mid, limit, length)
        if result.stop_reason == "end of path":
            lo, ok = mid, (mid, result, seconds)
        else:
            hi = mid
    return ok


def steps_table(quick: bool = False) -> str:
    """The table of steps from the error law beside the best fixed step, as text."""
    orders = (1, 3, 6) if not quick else (3,)
    limits = (1e-3, 1e-5, 1e-7) if not quick else (1e-3, 1e-5)
    lines = [
        "steps to cover a path: steps from the error law (adaptive) beside the best fixed step",
        f"  {'robot':<11}{'path':<14}{'p':>2}{'limit':>8}  {'adaptive':>9}{'ms':>9}{'max err':>10}"
        f"  {'best step':>10}{'steps':>8}{'ms':>9}  {'steps ratio':>11}",
    ]
    worst = 0.0
    for robot, name, chain, q0, path, length in cases(quick):
        for order in orders:
            for limit in limits:
                adaptive, seconds = run(chain, q0, path, order, None, limit, length)
                worst = max(worst, adaptive.max_error / limit)
                fixed = best_fixed_step(chain, q0, path, order, limit, length)
                if fixed is None:
                    fixed_text, ratio = f"{'none':>10}{'-':>8}{'-':>9}", "-"
                else:
                    step, result, fixed_seconds = fixed
                    worst = max(worst, result.max_error / limit)
                    fixed_text = f"{step:>10.3g}{result.n_steps:>8}{1e3 * fixed_seconds:>9.1f}"
                    ratio = f"{adaptive.n_steps / result.n_steps:.2f}"
                end = "" if adaptive.stop_reason == "end of path" else f"  ({adaptive.stop_reason})"
                lines.append(
                    f"  {robot:<11}{name:<14}{order:>2}{limit:>8.0e}  {adaptive.n_steps:>9}{1e3 * seconds:>9.1f}"
                    f"{adaptive.max_error:>10.2e}  {fixed_text}  {ratio:>11}{end}"
                )
    lines.append(f"largest error over every run, as a share of its limit: {worst:.3f}")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer robots, orders and limits")
    args = parser.parse_args(argv)
    print(steps_table(args.quick))


if __name__ == "__main__":
    main()
