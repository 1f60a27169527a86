#!/usr/bin/env python3
"""7. Every example-robot-data robot through the command line: which ones work, listed.

For each robot that example-robot-data ships with a URDF, a 3-joint chain is chosen (2 joints when
the robot has no 3-joint chain), then `tracker inspect`, `tracker ratios`, `tracker track` and
`tracker view --html` run on it as a user runs them (one process each, timed), and a table —
robot, chain, frame, pass/fail, times, page size — is written as Markdown.

    python scripts/robots_table.py                          # every robot -> docs/robots.md (~15 min)
    python scripts/robots_table.py --robots ur5 go1 --out robots.md

The chain: among the non-redundant regional chains `tracker inspect` lists, those whose joints
follow one another on a branch of the kinematic tree (a shoulder-elbow triple, a hip-knee leg)
are preferred, and of them, over a dozen start poses (the middle of each joint's limits and
seeded random poses in the middle half of them), the chain and pose whose Jacobian's singular
value ratio σ_min/σ_max (length-scaled) is nearest 1: the tracked point moves alike in every
direction, far from a singular pose. The path: a circle through P in the plane of the Jacobian's
two best directions, of radius a fifth of the chain's length scale, tracked for half a turn at
order 3 (order 1 for 2-joint chains, whose paths must stay on the surface they reach).
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE.parent / "docs" / "robots.md"
COMMANDS = ("inspect", "ratios", "track", "view")
PAGE_LIMIT_MB = 20.0  # issue 19: a page of at most 20 MB ...
PAGE_LIMIT_S = 15.0  # ... written in at most 15 s


@dataclass
class Row:
    robot: str
    joints: list[str] = field(default_factory=list)
    frame: str = ""
    q0: list[float] = field(default_factory=list)
    spec: str = ""
    length: float = 0.0
    order: int = 3
    status: dict = field(default_factory=dict)  # command -> "ok" | "short" | "fail"
    seconds: dict = field(default_factory=dict)  # command -> wall time [s]
    page_mb: float | None = None
    note: str = ""

    @property
    def passed(self) -> bool:
        return bool(self.status) and all(self.status.get(c) == "ok" for c in COMMANDS)


POSES = 12  # candidate start poses per chain: the middle of the limits and seeded random ones


def start_poses(chain) -> np.ndarray:
    """(POSES, n) candidate start poses: the middle of each joint's limits, then seeded random
    poses in the middle half of them. A joint without finite limits of at most a turn (UR's ±2π:
    its middle, 0, is a stretched arm) is taken around 0.5 rad (or m) instead, ±π/4."""
    lo, hi = np.asarray(chain.lower_limits), np.asarray(chain.upper_limits)
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi - lo <= 2 * np.pi)
    with np.errstate(invalid="ignore"):
        middle = np.where(bounded, 0.5 * (lo + hi), np.clip(0.5, lo, hi))
        half = np.where(bounded, 0.25 * (hi - lo), np.pi / 4)
    spread = np.random.default_rng(0).uniform(-1.0, 1.0, size=(POSES - 1, chain.n_joints))
    return np.clip(np.vstack([middle, middle + spread * half]), lo, hi)


def _consecutive(model, joints) -> bool:
    ids = [model.getJointId(j) for j in joints]
    return all(model.parents[b] == a for a, b in itertools.pairwise(ids))


def choose_chain(robot: str, row: Row) -> None:
    """Fill ``row`` with the chain, pose and path for ``robot`` (module docstring), or its note."""
    import pinocchio as pin

    import tracker as tk
    from tracker.kinematics.inspection import regional_chains
    from tracker.kinematics.loading import resolve_source

    _, urdf, _ = resolve_source(robot)
    model = pin.buildModelFromUrdf(urdf)
    chains = regional_chains(model, 3) or regional_chains(model, 2)
    if not chains:
        movable = [model.names[i] for i in range(1, model.njoints) if model.joints[i].nv == 1]
        row.note = (
            "no movable joint: nothing to track"
            if not movable
            else "inspect lists no chain: no 3 (or 2) joints move an end frame with full rank (a tip on the "
            "last joint's axis needs --offset)"
        )
        return
    consecutive = [c for c in chains if _consecutive(model, c[0])]
    best = None
    for joints, frame in consecutive or chains:
        try:
            chain = tk.load_chain(robot, joints=list(joints), frame=frame)
        except tk.TrackerError:
            continue
        for q0 in start_poses(chain):
            sv = np.linalg.svd(chain.jacobian(q0) * chain.joint_scale, compute_uv=False)
            score = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0  # 1: P moves alike in every direction
            if best is None or score > best[0]:
                best = (score, chain, q0)
    if best is None:
        row.note = "no listed chain loads"
        return
    _, chain, q0 = best
    u = np.linalg.svd(chain.jacobian(q0) * chain.joint_scale)[0]
    radius = 0.2 * chain.length_scale
    vec = lambda v: ",".join(repr(float(x)) for x in v)  # noqa: E731 (every digit: a 2-joint chain's tangent stays in its plane)
    row.joints, row.frame, row.q0 = chain.joint_names, chain.frame_name, [float(x) for x in q0]
    row.spec = f"circle tangent={vec(u[:, 0])} normal={vec(u[:, 1])} curvature={1 / radius!r}"
    row.length = float(np.pi * radius)
    row.order = 3 if chain.n_joints == 3 else 1


def _run(argv: list[str], timeout: float) -> tuple[int, float, str]:
    start = time.perf_counter()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "tracker.cli", *argv], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return -1, time.perf_counter() - start, f"timed out after {timeout:g} s"
    last = (done.stderr.strip().splitlines() or [""])[-1]
    return done.returncode, time.perf_counter() - start, last


def run_robot(robot: str, timeout: float, folder: Path) -> Row:
    import tracker as tk

    row = Row(robot)
    try:
        choose_chain(robot, row)
    except (tk.TrackerError, ValueError, RuntimeError) as e:
        row.note = f"no chain: {' '.join(str(e).split())[:120]}"
    code, row.seconds["inspect"], said = _run(["inspect", robot], timeout)
    row.status["inspect"] = "ok" if code == 0 else "fail"
    if code != 0:
        row.note = row.note or f"inspect: {said[:120]}"
    if not row.joints:
        return row
    chain_args = ["--joints", *row.joints, "--frame", row.frame, "--q0", *map(str, row.q0), "--path", row.spec]
    chain_args += ["--order", str(row.order)]
    page = folder / f"{robot}.html"
    runs = {
        "ratios": ["ratios", robot, *chain_args],
        "track": ["track", robot, *chain_args, "--length", f"{row.length:.6g}", "--quiet"],
        "view": ["view", robot, *chain_args, "--length", f"{row.length:.6g}", "--quiet", "--html", str(page)],
    }
    for command, argv in runs.items():
        code, row.seconds[command], said = _run(argv, timeout)
        row.status[command] = {0: "ok", 3: "short"}.get(code, "fail")
        if code != 0 and not row.note:
            row.note = f"{command}: {said.removeprefix('tracker: ')[:140]}"
    if page.exists():
        row.page_mb = page.stat().st_size / 1e6
        page.unlink()
    return row


def markdown(rows: list[Row], seconds: float, load: str) -> str:
    from importlib.metadata import version

    import pinocchio as pin

    import tracker

    passed = sum(r.passed for r in rows)
    views = [r for r in rows if "view" in r.seconds and r.status.get("view") != "fail"]
    slowest = max(views, key=lambda r: r.seconds["view"], default=None)
    largest = max((r for r in views if r.page_mb is not None), key=lambda r: r.page_mb, default=None)
    lines = [
        "# Robots that work",
        "",
        "Every robot example-robot-data ships with a URDF, through the command line as a user runs it",
        "(`python scripts/robots_table.py`, one process per command, wall times including the start of",
        "Python). The chain, start pose and path are chosen automatically (the script's docstring says",
        "how): a circle through the tracked point, half a turn, order 3 (order 1 for 2-joint chains).",
        "**pass**: all four commands exit 0; **short**: `track`/`view` exited 3, the run stopped short",
        "of the length asked (a joint limit, an unreachable point), its page still written.",
        "",
        f"{passed} of {len(rows)} robots pass. Slowest page: "
        + (f"{slowest.robot}, {slowest.seconds['view']:.1f} s" if slowest else "-")
        + "; largest: "
        + (f"{largest.robot}, {largest.page_mb:.1f} MB" if largest else "-")
        + f" (targets: {PAGE_LIMIT_S:g} s, {PAGE_LIMIT_MB:g} MB).",
        "",
        f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores ({platform.machine()}, Python "
        f"{platform.python_version()}), tracker {tracker.__version__}, pin {pin.__version__}, "
        f"example-robot-data {version('example-robot-data')}; {seconds / 60:.0f} min in all; load average "
        f"{load} (other work shares the machine: times vary by tens of percent).",
        "",
        "| robot | chain | frame | result | inspect | ratios | track | view [s] | page [MB] | note |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        result = "pass" if r.passed else ("short" if "short" in r.status.values() and "fail" not in r.status.values()
                                          else "fail")  # fmt: skip
        cells = [
            r.robot,
            ", ".join(r.joints) or "-",
            r.frame or "-",
            f"**{result}**" if result == "pass" else result,
        ]
        for command in COMMANDS:
            if command in r.seconds:
                mark = "" if r.status[command] == "ok" else f" ({r.status[command]})"
                cells.append(f"{r.seconds[command]:.1f}{mark}")
            else:
                cells.append("-")
        cells.append("-" if r.page_mb is None else f"{r.page_mb:.1f}")
        cells.append(r.note.replace("|", "/"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", help="example-robot-data names (default: every one with a URDF)")
    parser.add_argument("--out", default=str(DEFAULT_OUT), help=f"Markdown file (default {DEFAULT_OUT})")
    parser.add_argument("--timeout", type=float, default=300.0, help="per command [s] (default 300)")
    args = parser.parse_args(argv)

    from tracker.kinematics.loading import _example_robot_names

    robots = args.robots or _example_robot_names()
    unknown = sorted(set(robots) - set(_example_robot_names()))
    if unknown:
        parser.error(f"not example-robot-data robots with a URDF: {unknown}")
    start, rows = time.perf_counter(), []
    load = " ".join(f"{x:.1f}" for x in os.getloadavg()) + " at the start"
    with tempfile.TemporaryDirectory() as folder:
        for i, robot in enumerate(robots, 1):
            row = run_robot(robot, args.timeout, Path(folder))
            rows.append(row)
            times = " ".join(f"{c} {row.seconds[c]:.1f}s" for c in COMMANDS if c in row.seconds)
            print(f"[{i}/{len(robots)}] {robot}: {'pass' if row.passed else 'FAIL'} {times} {row.note}", flush=True)
    load += ", " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + " at the end"
    Path(args.out).write_text(markdown(rows, time.perf_counter() - start, load))
    print(f"wrote {args.out}: {sum(r.passed for r in rows)} of {len(rows)} pass")


if __name__ == "__main__":
    main()
