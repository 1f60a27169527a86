#!/usr/bin/env python3
"""5. Speed, side by side with the alternatives, in one run.

For the bundled 3R and UR5 (first three joints), orders 1, 2, 3, 5, 8, 10, 12, the median time
of one call of
  (a) d^p P/dλ^p along a joint series: tracker (Taylor jets), Pinocchio's Jacobian + kinematic
      Hessian (orders <= 2), central finite differences of Pinocchio's forward kinematics,
      Robotics Toolbox's partial_fkine0 tensors contracted by Faà di Bruno (the `bench` extra),
      SymPy (symbolic derivative, lambdified; generation time apart);
  (b) the speed ratios of order p (derivatives included);
then the growth of tracker's time with p, and the batch API at N = 10^3, 10^4, 10^5 poses.
Every alternative is first checked against tracker's derivatives (`check_agreement`).

Then the path geometry: one closest-point query (without and with a guess), one
``derivatives(s, 3)`` and one ``tk.speed_ratios(chain, q0, path, 3)`` called as a user calls it
(no ``s=``), for every path kind on the bundled 3R.

Then tracker beside pink's differential IK (the `bench` extra: pin-pink, daqp) on the same paths
— a 0.5 m-radius circle and a helix, 2.5 m each, on the 3R and the first three joints of UR5 —
each at the step that gives the same largest path error (1e-4, 1e-6, 1e-8 m), the error of both
measured the same way: the distance of the tracked point from its closest point on the path, at
every step. pink's wiring: a position-only FrameTask on the tracked frame (gain 1, no orientation
cost), its target moved along the path at 0.25 m/s and set at s(t + dt) before each step,
``solve_ik(..., solver="daqp")``, ``integrate_inplace(v, dt)``; its dt is found from its measured
error (∝ dt²). tracker's side: ``tk.track`` at order p, error_limit = the accuracy, each step
chosen from the error law (``step=None``, the default), the fastest of orders 4, 6, 8.

Last, steps chosen from the error law beside the best fixed step (``benchmark_steps.py``).

The floor (``--sections floor``): every call as a user makes it — ``tk.speed_ratios`` per path
kind, a ``tk.track`` step (a whole run's time over its steps) per path kind, ``workspace_map``
per pose at N = 10^3 … 10^6 with its peak memory — timed in rounds interleaved with Pinocchio's
Jacobian + kinematic Hessian of the same chain (``computeJointJacobians``,
``computeJointKinematicHessians``, ``getFrameJacobian``, ``getFrameKinematicHessian``: the unit,
2-4 µs), reported as the median and the 10th/90th percentiles of the per-round ratio: on a
shared machine the ratio holds where the microseconds do not. The growth (``--sections
growth``): a track step against the path's length (1 m to 1 km) and a speed-ratio call against
the order (1 to 20) and against the joint count (the planar 2R, the paper's 3R, ur5's six-joint
pose task), with the exponents of log-log fits, and the memory a run holds per step.

    python scripts/benchmark.py            # the full tables (several minutes)
    python scripts/benchmark.py --quick    # few repetitions, tight caps (CI)
    python scripts/benchmark.py --sections geometry pink   # the path tables alone
    python scripts/benchmark.py --readme docs/speed.md     # rewrite the speed page's marked tables
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import os
import time
import timeit
from math import factorial

import numpy as np
import pinocchio as pin

import tracker as tk
from tracker import paper
from tracker.tracking import batch

os.environ.setdefault(
    "TRACKER_COMPILE", "eager"
)  # time the compiled routes, on a cold cache too (tracker.compiling.warm)

ORDERS = (1, 2, 3, 5, 6, 8, 10, 12)  # the orders, and 6 for its 10^4x target
RTB_GROWTH = 7.0  # measured: partial_fkine0 costs ~6-7x more per order for 3 joints
UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]


# -- problems ----------------------------------------------------------------------------


def problems():
    """(name, chain, q0, joint series (12, n), helix through P)."""
    rng = np.random.default_rng(0)
    out = []
    for name, chain, q0 in (
        ("spatial_3r", paper.paper_chain(), paper.paper_q0()),
        ("ur5[:3]", tk.load_chain("ur5", joints=UR5_JOINTS), np.array([0.3, -1.0, 1.4])),
    ):
        series = rng.normal(size=(max(ORDERS), chain.n_joints)) * 0.5
        helix = tk.Helix.from_frenet(chain.position(q0), paper.TANGENT, paper.NORMAL, 0.5, 0.5)
        out.append((name, chain, q0, series, helix))
    return out


def median_time(fn, budget: float) -> float:
    """Median over repeats of the mean time of a call [s]; about ``budget`` seconds in all."""
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-7)
    number = max(1, int(budget / 5 / once / 5))
    return float(np.median(timeit.repeat(fn, number=number, repeat=5))) / number


# -- alternatives ------------------------------------------------------------------------


def pinocchio_route(chain, q0, series, order):
    """d P/dλ = J q', d²P/dλ² = J q'' + H(q', q') from Pinocchio (orders <= 2)."""
    return chain.position_derivatives(q0, series[:order].T, order, method="pinocchio", layout="joint-major")


def fd_weights(order: int):
    half = order // 2 + 3
    h = {1: 1e-3, 2: 1e-3, 3: 0.02}.get(order, 0.04 + 0.01 * (order - 4))
    points = h * np.arange(-half, half + 1)
    vander = np.array([points**j / factorial(j) for j in range(len(points))])
    rhs = np.zeros(len(points))
    rhs[order] = 1.0
    return points, np.linalg.solve(vander, rhs)


def finite_differences(chain, q0, series, order, stencil):
    """Central finite difference of Pinocchio's forward kinematics along q(λ)."""
    points, weights = stencil
    fact = np.array([factorial(i) for i in range(1, order + 1)])
    powers = points[:, None] ** np.arange(1, order + 1) / fact  # (points, order)
    qs = q0 + powers @ series[:order]
    model, data, fid = chain.model, chain.data, chain.frame_id
    total = np.zeros(3)
    for w, q in zip(weights, qs, strict=False):
        pin.framesForwardKinematics(model, data, chain.to_pinocchio(q))
        total += w * data.oMf[fid].translation
    return total


def integer_partitions(p: int, largest: int | None = None):
    largest = p if largest is None else largest
    if p == 0:
        yield ()
        return
    for first in range(min(p, largest), 0, -1):
        for rest in integer_partitions(p - first, first):
            yield (first, *rest)


def faa_di_bruno(tensors, series, order):
    """d^p P/dλ^p from the partial-derivative tensors D_k (3, n, ..., n) of P(q):
    Σ over integer partitions (b_1..b_k) of p of p!/(Π b_i! Π m_j!) D_k[q^(b_1), ..., q^(b_k)]."""
    total = np.zeros(3)
    for blocks in integer_partitions(order):
        coeff = factorial(order)
        for b in blocks:
            coeff /= factorial(b)
        for b in set(blocks):
            coeff /= factorial(blocks.count(b))
        t = tensors[len(blocks)]
        for b in blocks:
            t = t @ series[b - 1]
        total += coeff * t
    return total


class RoboticsToolbox:
    """Robotics Toolbox for Python: the chain rebuilt as an ETS robot from Pinocchio's joint
    placements (no downloads), derivatives from jacob0 / hessian0 / partial_fkine0."""

    def __init__(self, chain):
        import roboticstoolbox as rtb
        from spatialmath import SE3

        ets = rtb.ETS()
        for j, joint in enumerate(chain.joints):
            ets *= rtb.ET.SE3(SE3(chain.model.jointPlacements[j + 1].homogeneous, check=False))
            axis = np.abs(joint.axis)
            k = int(np.argmax(axis))
            if axis[k] < 1 - 1e-12 or joint.kind != "revolute":
                raise ValueError("only axis-aligned revolute joints are rebuilt")
            ets *= [rtb.ET.Rx, rtb.ET.Ry, rtb.ET.Rz][k](flip=bool(joint.axis[k] < 0))
        ets *= rtb.ET.SE3(SE3(chain.model.frames[chain.frame_id].placement.homogeneous, check=False))
        self.robot = rtb.Robot(ets)

    def tensors(self, q, order):
        """D_k (3, n, ..., n) for k = 1..order; RTB's tensors are right only at non-decreasing
        index tuples: every entry is copied from its sorted index."""
        n = len(q)
        out = {1: np.asarray(self.robot.jacob0(q))[:3]}
        if order >= 2:
            h = np.asarray(self.robot.hessian0(q))  # (n, 6, n): h[j, :, k] = ∂J[:, k]/∂q_j
            out[2] = np.transpose(h[:, :3, :], (1, 2, 0))
        for k in range(3, order + 1):
            raw = np.asarray(self.robot.partial_fkine0(q, k))  # (n, ..., n, 6, n)
            raw = np.moveaxis(raw, -2, 0)[:3]  # (3, n, ..., n)
            fixed = np.empty_like(raw)
            for idx in itertools.product(range(n), repeat=k):
                fixed[(slice(None), *idx)] = raw[(slice(None), *tuple(sorted(idx)))]
            out[k] = fixed
        return out

    def derivative(self, q0, series, order):
        return faa_di_bruno(self.tensors(q0, order), series, order)


class SymbolicChain:
    """SymPy: P(q(λ)) built from Pinocchio's placements and Rodrigues' formula, with
    q_j(λ) = q0_j + Σ_k c_jk λ^k/k!, differentiated p times in λ at 0, then lambdified."""

    def __init__(self, chain):
        import sympy as sp

        self.sp = sp
        self.chain = chain
        n = chain.n_joints
        self.lam = sp.Symbol("lam")
        self.q0 = sp.symbols(f"q0_0:{n}")
        self.c = [[sp.Symbol(f"c_{j}_{k}") for k in range(1, max(ORDERS) + 1)] for j in range(n)]

    def generate(self, order):
        sp = self.sp
        chain, lam = self.chain, self.lam
        h = sp.eye(4)
        for j, joint in enumerate(chain.joints):
            qj = self.q0[j] + sum(self.c[j][k - 1] * lam**k / factorial(k) for k in range(1, order + 1))
            w = sp.Matrix(joint.axis)
            skew = sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
            rot = sp.eye(3) + sp.sin(qj) * skew + (1 - sp.cos(qj)) * skew * skew
            step = sp.eye(4)
            step[:3, :3] = rot
            h = h * sp.Matrix(chain.model.jointPlacements[j + 1].homogeneous) * step
        tip = sp.Matrix(chain.model.frames[chain.frame_id].placement.homogeneous) * sp.Matrix([0, 0, 0, 1])
        point = (h * tip)[:3, 0]
        deriv = [sp.diff(point[i], lam, order).subs(lam, 0) for i in range(3)]
        args = list(self.q0) + [self.c[j][k] for j in range(chain.n_joints) for k in range(order)]
        fn = sp.lambdify(args, deriv, "numpy")
        return lambda q0, series: np.array(fn(*q0, *series[:order].T.ravel()), dtype=float)


def check_agreement(problem, orders=(1, 2, 3, 5), tools=("pinocchio", "fd", "sympy", "rtb"), sympy_orders=(1, 2, 3)):
    """Largest relative difference from tracker's d^p P/dλ^p for each available alternative:
    {(tool, order): difference}; tools that are not installed are left out."""
    _, chain, q0, series, _ = problem
    out = {}
    alternatives = {}
    if "rtb" in tools:
        with contextlib.suppress(ImportError):
            alternatives["rtb"] = RoboticsToolbox(chain)
    if "sympy" in tools:
        with contextlib.suppress(ImportError):
            alternatives["sympy"] = SymbolicChain(chain)
    for p in orders:
        ours = chain.position_derivatives(q0, series[:p].T, p, layout="joint-major")[-1]
        scale = max(1.0, np.abs(ours).max())
        if "pinocchio" in tools and p <= 2:
            out[("pinocchio", p)] = np.abs(pinocchio_route(chain, q0, series, p)[-1] - ours).max() / scale
        if "fd" in tools:
            out[("fd", p)] = np.abs(finite_differences(chain, q0, series, p, fd_weights(p)) - ours).max() / scale
        if "rtb" in alternatives and p <= 5:
            out[("rtb", p)] = np.abs(alternatives["rtb"].derivative(q0, series, p) - ours).max() / scale
        if "sympy" in alternatives and p in sympy_orders:
            fn = alternatives["sympy"].generate(p)
            out[("sympy", p)] = np.abs(fn(q0, series) - ours).max() / scale
    return out


# -- the run -----------------------------------------------------------------------------


def fmt(seconds) -> str:
    if seconds is None:
        return "n/a"
    if isinstance(seconds, str):
        return seconds
    return f"{seconds * 1e6:.1f}" if seconds < 1e-2 else f"{seconds * 1e3:.0f}e3"


def run(quick: bool = False, rtb_cap: float = 60.0, sympy_cap: float = 30.0) -> list[dict]:
    """All rows of the table, one dict per (robot, order)."""
    budget = 0.02 if quick else 0.4
    rtb_cap = 2.0 if quick else rtb_cap
    sympy_cap = 3.0 if quick else sympy_cap
    rows = []
    for problem in problems():
        name, chain, q0, series, helix = problem
        try:
            rtb_robot = RoboticsToolbox(chain)
        except ImportError:
            rtb_robot = "not installed"
        try:
            symbolic = SymbolicChain(chain)
        except ImportError:
            symbolic = "not installed"
        rtb_last, sympy_over = None, None
        for p in ORDERS:
            row = {"robot": name, "order": p}
            row["tracker"] = median_time(
                lambda: chain.position_derivatives(q0, series[:p].T, p, layout="joint-major"), budget
            )
            row["ratios"] = median_time(lambda: tk.speed_ratios(chain, q0, helix, p), budget)
            row["pinocchio"] = median_time(lambda: pinocchio_route(chain, q0, series, p), budget) if p <= 2 else None
            stencil = fd_weights(p)
            row["fd"] = median_time(lambda: finite_differences(chain, q0, series, p, stencil), budget)
            if isinstance(rtb_robot, str):
                row["rtb"] = rtb_robot
            elif rtb_last and rtb_last[1] * RTB_GROWTH ** (p - rtb_last[0]) > rtb_cap:
                # its tensors cost ~7x more per order: predicted past the cap, not run
                row["rtb"] = f"> {rtb_cap:g} s"
            else:
                t0 = time.perf_counter()
                rtb_robot.derivative(q0, series, p)
                once = time.perf_counter() - t0
                row["rtb"] = once if once > budget else median_time(lambda: rtb_robot.derivative(q0, series, p), budget)
                rtb_last = (p, row["rtb"])
            if isinstance(symbolic, str):
                row["sympy"] = row["sympy_gen"] = symbolic
            elif sympy_over:
                row["sympy"] = row["sympy_gen"] = f"> {sympy_over:g} s"
            else:
                t0 = time.perf_counter()
                fn = symbolic.generate(p)
                row["sympy_gen"] = time.perf_counter() - t0
                row["sympy"] = median_time(lambda: fn(q0, series), budget)
                if row["sympy_gen"] > sympy_cap / 3:
                    sympy_over = sympy_cap / 3
            rows.append(row)
    return rows


def growth(rows, robot: str, key: str = "ratios") -> float:
    """Exponent b of time ≈ a·p^b for tracker over the orders (log-log fit)."""
    sel = [r for r in rows if r["robot"] == robot]
    return float(np.polyfit(np.log([r["order"] for r in sel]), np.log([r[key] for r in sel]), 1)[0])


def batch_rows(quick: bool = False) -> list[dict]:
    chain = paper.paper_chain()
    rng = np.random.default_rng(1)
    out = []
    sizes = (1000, 10000) if quick else (1000, 10000, 100000)
    for n in sizes:
        q = rng.uniform(-2, 2, (n, 3))
        batch.workspace_map(chain, q[:10], paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            batch.workspace_map(chain, q, paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3)
            times.append(time.perf_counter() - t0)
        elapsed = float(np.median(times))
        peak = batch_peak_mb(n, quick) * 1e6  # numba's arrays too: tracemalloc sees only numpy's
        out.append({"poses": n, "us_per_pose": elapsed / n * 1e6, "peak_mb": peak / 1e6})
    return out


def aligned(header: list[str], body: list[list[str]], left: int = 1) -> list[str]:
    """Columns as wide as their widest entry, two spaces apart; the first ``left`` columns
    left-aligned, the others right-aligned (whatever the entries: numbers or "not installed")."""
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]

    def line(row):
        cells = [c.ljust(w) if i < left else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths, strict=False))]
        return "  ".join(cells).rstrip()

    return [line(header)] + [line(row) for row in body]


def table(rows) -> str:
    header = [
        "robot",
        "p",
        "tracker",
        "ratios",
        "pin J+H",
        "FD",
        "RTB",
        "SymPy",
        "SymPy gen",
        "FD/trk",
        "RTB/trk",
        "Sym/trk",
    ]
    body = []
    for r in rows:

        def ratio(key):
            v = r[key]
            return f"{v / r['tracker']:.0f}" if isinstance(v, float) else "-"

        body.append(
            [
                r["robot"],
                str(r["order"]),
                fmt(r["tracker"]),
                fmt(r["ratios"]),
                fmt(r["pinocchio"]),
                fmt(r["fd"]),
                fmt(r["rtb"]),
                fmt(r["sympy"]),
                fmt(r["sympy_gen"]),
                ratio("fd"),
                ratio("rtb"),
                ratio("sympy"),
            ]
        )
    title = "d^p P/dλ^p and speed ratios of order p (as a user calls them, no s=): median µs per call (e3: ms)"
    return "\n".join([title, *aligned(header, body, left=1)])


# -- path geometry, as a user calls it ---------------------------------------------------


def geometry_paths(chain, q0) -> dict:
    """One path of each kind through P at the start pose (the paper's frame, κ = τ = 1/2 where
    the kind has them)."""
    from tracker.paths import SplinePath

    point = chain.position(q0)
    t, n = paper.TANGENT, paper.NORMAL
    helix = tk.Helix.from_frenet(point, t, n, 0.5, 0.5)
    flat = tk.Helix.from_frenet(point, t, n, 0.5, 0.0)
    b = np.cross(t, n)

    def curve(u):  # the helix in the parameter u = θ/2 (not arc length)
        c, s = np.cos(2 * u), np.sin(2 * u)
        return [
            point[i]
            + (1 - c) * helix.radius * n[i]
            + s * helix.radius * (t[i] - b[i]) / np.sqrt(2)
            + 2 * u * helix.rise * (t[i] + b[i]) / np.sqrt(2)
            for i in range(3)
        ]

    return {
        "Line": tk.Line(point, t),
        "Circle": tk.Circle(flat.center, flat.radius, normal=flat.axis, start=flat.e1),
        "Helix": helix,
        "FrenetPath": tk.FrenetPath(point, t, n, [0.5], [0.5]),
        "FrenetPath κ(s)": tk.FrenetPath(point, t, n, [0.5, 0.1, 0.02], [0.5, -0.1]),
        "ParametricPath": tk.ParametricPath(curve, (-0.5, 1.5)),
        "SplinePath": SplinePath(helix.positions(np.linspace(-1.0, 3.0, 41))),
    }


def geometry_rows(quick: bool = False) -> list[dict]:
    """µs per call of closest (no guess / a guess 1 mm off), derivatives(s, 3) and speed_ratios
    at order 3 without s=, for each path kind on the bundled 3R."""
    budget = 0.02 if quick else 0.3
    chain, q0 = paper.paper_chain(), paper.paper_q0()
    point = chain.position(q0)
    rows = []
    for name, path in geometry_paths(chain, q0).items():
        s = path.closest(point).s
        row = {"path": name}
        row["closest"] = median_time(lambda: path.closest(point), budget)
        row["guess"] = median_time(lambda: path.closest(point, s_guess=s + 1e-3), budget)
        row["derivatives"] = median_time(lambda: path.derivatives(s, 3), budget)
        row["ratios"] = median_time(lambda: tk.speed_ratios(chain, q0, path, 3), budget)
        rows.append(row)
    return rows


def geometry_table(rows) -> str:
    header = ["path kind", "closest", "closest(s_guess)", "derivatives(s, 3)", "speed_ratios(order 3)"]
    body = [[r["path"], fmt(r["closest"]), fmt(r["guess"]), fmt(r["derivatives"]), fmt(r["ratios"])] for r in rows]
    return "\n".join(
        ["path geometry on the bundled 3R, as a user calls it (no s=): median µs per call", *aligned(header, body)]
    )


# -- beside pink's differential IK -------------------------------------------------------

PEER_SPEED = 0.25  # [m/s] of pink's target along the path
PEER_LENGTH = 2.5  # [m] of path tracked
ACCURACIES = (1e-4, 1e-6, 1e-8)  # [m] largest path error


def peer_problems():
    """(robot, chain, q0, {path name: path}): a 0.5 m-radius circle and a helix (radius 0.5 m,
    pitch 0.31 m) through P, tangent to joint 1's motion, their normal tilted 30° from the inward
    horizontal towards joint 1's axis: both chains track 2.5 m of each."""
    import pinocchio as pin

    out = []
    for name, chain, q0 in (
        ("spatial_3r", paper.paper_chain(), paper.paper_q0()),
        ("ur5[:3]", tk.load_chain("ur5", joints=UR5_JOINTS), np.array([0.3, -1.0, 1.4])),
    ):
        point = chain.position(q0)
        pin.forwardKinematics(chain.model, chain.data, chain.to_pinocchio(q0))
        placement = chain.data.oMi[1]
        axis = placement.rotation @ chain.joints[0].axis
        rel = point - placement.translation
        radial = rel - (rel @ axis) * axis
        radial /= np.linalg.norm(radial)
        tangent = np.cross(axis, radial)
        beta = math.radians(30.0)
        normal = -math.cos(beta) * radial + math.sin(beta) * axis
        out.append(
            (
                name,
                chain,
                q0,
                {
                    "circle": tk.Helix.from_frenet(point, tangent, normal, 2.0, 0.0),
                    "helix": tk.Helix.from_frenet(point, tangent, normal, 1.98, 0.2),
                },
            )
        )
    return out


def path_errors(path, points, s_start: float) -> np.ndarray:
    """Distance of each point from its closest point on the path, each searched from the last."""
    out, s = np.empty(len(points)), s_start
    for i, p in enumerate(points):
        near = path.closest(p, s_guess=s)
        out[i], s = near.distance, near.s
    return out


def pink_run(chain, q0, path, dt: float) -> dict:
    """pink's differential IK along PEER_LENGTH of path at PEER_SPEED; the loop alone is timed."""
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask

    model = chain.model
    frame = model.frames[chain.frame_id].name
    s0 = path.closest(chain.position(q0)).s
    steps = max(1, math.ceil(PEER_LENGTH / PEER_SPEED / dt))
    dt = PEER_LENGTH / PEER_SPEED / steps
    conf = pink.Configuration(model, model.createData(), chain.to_pinocchio(q0))
    task = FrameTask(frame, position_cost=1.0, orientation_cost=0.0, gain=1.0)
    rotation = np.eye(3)
    qs = np.empty((steps, model.nq))
    t0 = time.perf_counter()
    for k in range(1, steps + 1):
        task.set_target(pin.SE3(rotation, path.position(s0 + PEER_SPEED * dt * k)))
        v = pink.solve_ik(conf, [task], dt, solver="daqp")
        conf.integrate_inplace(v, dt)
        qs[k - 1] = conf.q
    elapsed = time.perf_counter() - t0
    data = model.createData()
    points = []
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        points.append(data.oMf[chain.frame_id].translation.copy())
    error = float(np.max(path_errors(path, np.array(points), s0)))
    return {"dt": dt, "steps": steps, "seconds": elapsed, "error": error}


def pink_at(chain, q0, path, accuracy: float, runs: int = 5) -> dict:
    """The largest dt whose run stays within ``accuracy``: from the measured error ∝ dt², a few
    corrected runs."""
    dt, best = 0.02, None
    for _ in range(runs):
        run = pink_run(chain, q0, path, dt)
        if run["error"] <= accuracy and (best is None or run["dt"] > best["dt"]):
            best = run
        ratio = math.sqrt(accuracy / max(run["error"], 1e-300))
        if best is not None and 0.9 < ratio <= 1.0 / 0.97:
            break
        dt = run["dt"] * min(max(ratio * 0.97, 0.05), 4.0)
    return best or run


def tracker_run(chain, q0, path, order: int, accuracy: float, step: float | None = None) -> dict:
    """One run of tk.track (steps from the error law unless ``step`` [rad of the leading joint]
    is given), error_limit = the accuracy; its error measured as pink's."""
    t0 = time.perf_counter()
    run = tk.track(chain, q0, path, order, step=step, error_limit=accuracy, length=PEER_LENGTH)
    elapsed = time.perf_counter() - t0
    done = run.stop_reason == "end of path"
    error = float(np.max(path_errors(path, run.points, run.s[0])))
    return {"step": step, "steps": len(run.points) - 1, "seconds": elapsed, "error": error, "done": done}


def tracker_at(chain, q0, path, order: int, accuracy: float, repeats: int = 3) -> dict:
    """tracker within ``accuracy``: ``tk.track(..., error_limit=accuracy)`` as a user calls it,
    each step chosen from the error law; the reported time is the best of ``repeats`` runs."""
    runs = [tracker_run(chain, q0, path, order, accuracy) for _ in range(repeats)]
    return min(runs, key=lambda r: r["seconds"])


def pink_rows(quick: bool = False) -> list[dict] | str:
    """One row per (robot, path, accuracy): tracker's best order and pink, side by side."""
    try:
        import daqp  # noqa: F401
        import pink  # noqa: F401
    except ImportError:
        return "pink not installed (try `pip install tracker[bench]`): the comparison is left out"
    accuracies = ACCURACIES[:2] if quick else ACCURACIES
    orders = (6,) if quick else (4, 6, 8)
    problems_ = peer_problems()[:1] if quick else peer_problems()
    rows = []
    for robot, chain, q0, paths in problems_:
        for name, path in paths.items():
            for accuracy in accuracies:
                runs = [dict(tracker_at(chain, q0, path, p, accuracy, 1 if quick else 3), order=p) for p in orders]
                fine = [r for r in runs if r["done"] and r["error"] <= accuracy] or runs
                ours = min(fine, key=lambda r: r["seconds"])
                rows.append(
                    {
                        "robot": robot,
                        "path": name,
                        "accuracy": accuracy,
                        "tracker": ours,
                        "pink": pink_at(chain, q0, path, accuracy, 3 if quick else 5),
                    }
                )
    return rows


def pink_table(rows) -> str:
    if isinstance(rows, str):
        return rows
    header = [
        "",
        "path",
        "accuracy",
        "trk p",
        "trk steps",
        "trk µs/step",
        "trk ms",
        "trk error",
        "pink dt",
        "pink steps",
        "pink µs/step",
        "pink ms",
        "pink error",
        "pink/trk time",
    ]
    body = []
    for r in rows:
        a, b = r["tracker"], r["pink"]
        body.append(
            [
                "",
                f"{r['robot']} {r['path']}",
                f"{r['accuracy']:.0e}",
                str(a["order"]),
                str(a["steps"]),
                f"{a['seconds'] / max(a['steps'], 1) * 1e6:.0f}",
                f"{a['seconds'] * 1e3:.2f}",
                f"{a['error']:.1e}",
                f"{b['dt']:.2e}",
                str(b["steps"]),
                f"{b['seconds'] / b['steps'] * 1e6:.0f}",
                f"{b['seconds'] * 1e3:.1f}",
                f"{b['error']:.1e}",
                f"{b['seconds'] / a['seconds']:.1f}",
            ]
        )
    title = (
        f"tracker (tk.track, steps from the error law) beside pink (FrameTask + daqp, target at "
        f"{PEER_SPEED} m/s), {PEER_LENGTH} m of each path, at equal largest path error"
    )
    return "\n".join([title, *aligned(header, body, left=2)])


# -- the floor: each call beside Pinocchio's Jacobian + Hessian, in the same run -------------


def pinocchio_jh(chain, q0):
    """One call of Pinocchio's Jacobian and kinematic Hessian of the tracked frame (the unit of
    the floor's ratios)."""
    model, data, frame = chain.model, chain.data, chain.frame_id
    pq = chain.to_pinocchio(q0)
    world = pin.LOCAL_WORLD_ALIGNED

    def call():
        pin.computeJointJacobians(model, data, pq)
        pin.computeJointKinematicHessians(model, data, pq)
        pin.getFrameJacobian(model, data, frame, world)
        pin.getFrameKinematicHessian(model, data, frame, world)

    return call


def _batch_seconds(fn, number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def beside(fn, reference, rounds: int = 15, budget: float = 0.3, per_call: int = 1) -> dict:
    """``fn`` timed in ``rounds`` rounds interleaved with ``reference`` (the same wall time each):
    the median, 10th and 90th percentile of its time per call [s] (a call doing ``per_call``
    units is divided by them) and of its ratio to the reference in the same round."""
    fn()
    reference()
    once = max(_batch_seconds(fn, 1), 1e-7)
    number = max(1, int(budget / rounds / 2 / once))
    ref_number = max(1, int(budget / rounds / 2 / max(_batch_seconds(reference, 50), 1e-8)))
    times, ratios = [], []
    for _ in range(rounds):
        ref = _batch_seconds(reference, ref_number)
        t = _batch_seconds(fn, number) / per_call
        times.append(t)
        ratios.append(t / ref)
    p10, p50, p90 = np.percentile(times, [10, 50, 90])
    r10, r50, r90 = np.percentile(ratios, [10, 50, 90])
    return {"us": p50 * 1e6, "us_p10": p10 * 1e6, "us_p90": p90 * 1e6, "ratio": r50, "p10": r10, "p90": r90}


def floor_tracks(chain, q0):
    """A 0.5 m circle, a helix, a FrenetPath (κ' ≠ 0) and a spline through P (the pink peers' frame)."""
    paths = peer_problems()[0][3] if chain.n_joints == 3 and chain.source == paper.paper_chain().source else None
    point = chain.position(q0)
    helix = paths["helix"] if paths else tk.Helix.from_frenet(point, paper.TANGENT, paper.NORMAL, 1.98, 0.2)
    s = helix.closest(point).s
    tangent, normal, kappa = helix.frenet(s)
    return {
        "Circle": paths["circle"] if paths else tk.Circle(point - 0.5 * normal, 0.5, normal=np.cross(tangent, normal)),
        "Helix": helix,
        "FrenetPath κ(s)": tk.FrenetPath(point, tangent, normal, [kappa, 0.05], [helix.torsion]),
        "SplinePath": tk.SplinePath(helix.positions(s + np.linspace(0.0, 3.0, 40))),
    }


def floor_rows(quick: bool = False) -> dict:
    """The floor: speed_ratios per path kind, a track step per path kind, the batch per pose."""
    rounds, budget = (5, 0.05) if quick else (15, 0.6)
    chain, q0 = paper.paper_chain(), paper.paper_q0()
    reference = pinocchio_jh(chain, q0)
    out = {"ratios": [], "track": [], "batch": []}
    for name, path in geometry_paths(chain, q0).items():
        row = beside(lambda: tk.speed_ratios(chain, q0, path, 3), reference, rounds, budget)
        out["ratios"].append({"what": name, **row})
    for name, path in floor_tracks(chain, q0).items():
        for order in (4,) if quick else (4, 8):
            kwargs = {"error_limit": 1e-6, "length": 2.5}
            if name == "SplinePath":
                order, kwargs = min(order, 4), {"error_limit": 1e-6}
            run = tk.track(chain, q0, path, order, **kwargs)
            row = beside(lambda: tk.track(chain, q0, path, order, **kwargs), reference, rounds, budget, run.n_steps)
            out["track"].append({"what": f"{name}, p = {order}, {run.n_steps} steps ({run.stop_reason})", **row})
            if name == "SplinePath":
                break
    for size in (1000, 10000) if quick else (1000, 10000, 100000, 1000000):
        q = np.random.default_rng(1).uniform(-2, 2, (size, 3))
        row = beside(
            lambda: batch.workspace_map(chain, q, paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3),
            reference, 3 if size >= 100000 else rounds, budget * (4 if size >= 100000 else 1), size,
        )  # fmt: skip
        peak = batch_peak_mb(size, quick)
        out["batch"].append({"what": f"N = {size}", **row, "peak_mb": peak, "bytes_per_pose": peak * 1e6 / size})
    return out


def batch_peak_mb(size: int, quick: bool) -> float:
    """The peak resident memory [MB] that workspace_map(N poses, order 3) adds to a process that
    has imported and compiled everything (numpy's arrays and the compiled kernels' alike:
    tracemalloc sees only numpy's): Linux's high-water mark VmHWM, reset just before the call
    (/proc/self/clear_refs), less the resident size VmRSS then. NaN where /proc says nothing."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from tracker import paper\n"
        "from tracker.tracking import batch\n"
        "def status(key):\n"
        "    for line in open('/proc/self/status'):\n"
        "        if line.startswith(key):\n"
        "            return int(line.split()[1]) / 1e3\n"
        "chain = paper.paper_chain()\n"
        f"q = np.random.default_rng(1).uniform(-2, 2, ({size}, 3))\n"
        "batch.workspace_map(chain, q[:10], paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3)\n"
        "open('/proc/self/clear_refs', 'w').write('5')\n"
        "before = status('VmRSS:')\n"
        "batch.workspace_map(chain, q, paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3)\n"
        "print(status('VmHWM:') - before)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    return float(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else math.nan


def floor_table(rows: dict) -> str:
    header = ["call (bundled 3R)", "µs", "p10-p90 µs", "× pin J+H", "p10-p90"]

    def body(kind, extra=None):
        lines = []
        for r in rows[kind]:
            line = [
                r["what"],
                f"{r['us']:.2f}" if r["us"] < 10 else f"{r['us']:.1f}",
                f"{r['us_p10']:.3g}-{r['us_p90']:.3g}",
                f"{r['ratio']:.2f}",
                f"{r['p10']:.2f}-{r['p90']:.2f}",
            ]
            if extra:
                line.extend(extra(r))
            lines.append(line)
        return lines

    parts = ["speed_ratios(chain, q0, path, 3) as a user calls it (no s=), per path kind:"]
    parts += aligned(header, body("ratios"))
    parts += ["", "a track step: tk.track(chain, q0, path, p, error_limit=1e-6, length=2.5) over its steps:"]
    parts += aligned(["path", *header[1:]], body("track"))
    parts += ["", "workspace_map (order 3) per pose, every core; the peak memory the call adds (its high-water mark):"]
    parts += aligned(
        ["poses", *header[1:], "peak MB", "bytes/pose"],
        body("batch", lambda r: [f"{r['peak_mb']:.1f}", f"{r['bytes_per_pose']:.0f}"]),
    )
    return "\n".join(parts)


# -- growth ------------------------------------------------------------------------------------


def fitted_exponent(xs, ys) -> float:
    """b of y ≈ a·x^b (a least-squares line in log-log)."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def growth_rows(quick: bool = False) -> dict:
    """A track step against the length tracked (a 0.5 m circle, 1 m to 1 km: 318 turns), on the
    Circle and on a FrenetPath of the same curvature; a speed-ratio call against the order."""
    rounds, budget = (3, 0.05) if quick else (7, 0.5)
    chain, q0 = paper.paper_chain(), paper.paper_q0()
    reference = pinocchio_jh(chain, q0)
    tracks = floor_tracks(chain, q0)
    lengths = (1.0, 10.0, 100.0) if quick else (1.0, 10.0, 100.0, 1000.0)
    out = {"length": [], "order": []}
    circle = tracks["Circle"]
    point = chain.position(q0)
    s = circle.closest(point).s
    tangent, normal, kappa = circle.frenet(s)
    for name in ("Circle", "FrenetPath"):
        for length in lengths:
            # the circle, and the same circle as a FrenetPath (fresh each time: integrated as it is tracked)
            path = circle if name == "Circle" else tk.FrenetPath(point, tangent, normal, [kappa], [0.0])
            t0 = time.perf_counter()
            run = tk.track(chain, q0, path, 6, error_limit=1e-6, length=length, max_steps=10**7)
            seconds = time.perf_counter() - t0
            held = sum(getattr(run, k).nbytes for k in ("q", "points", "s", "errors", "leading", "lambdas"))
            held += sum(getattr(run, k).nbytes for k in ("ratios", "arc_length_rates", "max_ratios"))
            timed = beside(
                lambda: tk.track(chain, q0, path, 6, error_limit=1e-6, length=length, max_steps=10**7),
                reference, rounds if length <= 10 else 1, budget, run.n_steps,
            )  # fmt: skip
            out["length"].append(
                {
                    "path": name, "length": length, "steps": run.n_steps, "stop": run.stop_reason, "us": timed["us"],
                    "ratio": timed["ratio"], "bytes_per_step": held / max(run.n_steps, 1), "first": seconds,
                }
            )  # fmt: skip
    helix = geometry_paths(chain, q0)["Helix"]
    for order in (1, 2, 3, 5, 8, 12, 16, 20):
        timed = beside(lambda: tk.speed_ratios(chain, q0, helix, order), reference, rounds, budget)
        out["order"].append({"order": order, **timed})
    out["joints"] = joint_rows(quick)
    return out


def joint_problems():
    """A regular pose and a path each of 2, 3 and 6 joints: the bundled planar 2R on a circle in
    its plane, the paper's 3R on its helix, and ur5 holding its tool at a fixed angle to a helix
    (the README's six-joint example), with the call and the step that each is tracked by."""
    planar = tk.load_chain("planar_2r")
    q2 = np.array([0.4, 1.1])
    jac = planar.jacobian(q2)
    normal = np.cross(jac[:, 0], jac[:, 1])
    reach = np.linalg.norm(jac[:, 0])
    circle = tk.Circle(
        planar.position(q2) + 0.3 * reach * jac[:, 1] / np.linalg.norm(jac[:, 1]),
        0.3 * reach,
        normal=normal / np.linalg.norm(normal),
    )
    chain, q3 = paper.paper_chain(), paper.paper_q0()
    arm = tk.load_pose_chain("ur5")
    q6 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = arm.placement(q6)
    helix = tk.Helix.from_frenet(point, [-1, 0, 0], [0, 0.6, 0.8], curvature=4.0, torsion=2.0)
    frame = tk.FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
    seam = tk.PosePath(helix, tk.FrenetOrientation(frame.T @ rotation))
    return [
        ("planar 2R, circle", planar, q2, circle, tk.speed_ratios, tk.track, {"length": np.pi * 0.3 * reach}),
        ("paper 3R, helix", chain, q3, paper.paper_helix(chain), tk.speed_ratios, tk.track, {"length": 0.5}),
        ("ur5, pose helix", arm, q6, seam, tk.pose_speed_ratios, tk.track_pose, {"length": 0.3, "angle_limit": 1e-5}),
    ]


def joint_rows(quick: bool = False) -> list[dict]:
    """speed_ratios (pose_speed_ratios for six joints) at order 4 and a step of a run at error
    limit 1e-6 m (half the 2R's circle, 0.5 m of the helix, the README's 0.3 m pose seam) against
    the joint count, each beside Pinocchio's J+H of that chain."""
    rounds, budget = (3, 0.05) if quick else (7, 0.5)
    out = []
    for name, chain, q0, path, ratios, track, limits in joint_problems():
        base = getattr(chain, "chain", chain)  # a PoseChain's Chain: its Pinocchio model
        reference = pinocchio_jh(base, q0)
        call = beside(lambda: ratios(chain, q0, path, 4), reference, rounds, budget)
        run = track(chain, q0, path, 4, error_limit=1e-6, **limits)
        step = beside(
            lambda: track(chain, q0, path, 4, error_limit=1e-6, **limits),
            reference, rounds, budget, run.n_steps,
        )  # fmt: skip
        out.append({"name": name, "n": base.n_joints, "call": call, "step": step, "steps": run.n_steps})
    return out


def growth_table(rows: dict) -> str:
    lines = ["a track step (order 6, error_limit 1e-6 m) against the length tracked:"]
    body = [
        [
            r["path"], f"{r['length']:g}", str(r["steps"]), r["stop"], f"{r['us']:.1f}", f"{r['ratio']:.2f}",
            f"{r['bytes_per_step']:.0f}",
        ]
        for r in rows["length"]
    ]  # fmt: skip
    lines += aligned(["path", "m", "steps", "stop", "µs/step", "× pin J+H", "bytes held/step"], body)
    for name in dict.fromkeys(r["path"] for r in rows["length"]):
        sel = [r for r in rows["length"] if r["path"] == name and r["steps"] > 0]
        lines.append(
            f"  {name}: µs per step ~ length^{fitted_exponent([r['length'] for r in sel], [r['us'] for r in sel]):.2f}"
            f", steps ~ length^{fitted_exponent([r['length'] for r in sel], [r['steps'] for r in sel]):.2f}"
        )
    lines += ["", "speed_ratios(chain, q0, helix, p) against the order p:"]
    body = [
        [str(r["order"]), f"{r['us']:.1f}", f"{r['ratio']:.2f}", f"{r['p10']:.2f}-{r['p90']:.2f}"]
        for r in rows["order"]
    ]
    lines += aligned(["p", "µs", "× pin J+H", "p10-p90"], body)
    orders = [r["order"] for r in rows["order"]]
    lines.append(
        f"  µs per call ~ p^{fitted_exponent(orders, [r['us'] for r in rows['order']]):.2f} over p = 1-20, "
        f"~ p^{fitted_exponent(orders[-4:], [r['us'] for r in rows['order']][-4:]):.2f} over p = 8-20"
    )
    if rows.get("joints"):
        lines += ["", "against the joint count (order 4; a step of a run at error_limit 1e-6 m):"]
        body = [
            [
                r["name"], str(r["n"]), f"{r['call']['us']:.1f}", f"{r['call']['ratio']:.2f}", str(r["steps"]),
                f"{r['step']['us']:.1f}", f"{r['step']['ratio']:.2f}",
            ]
            for r in rows["joints"]
        ]  # fmt: skip
        lines += aligned(["chain, path", "joints", "ratios µs", "× pin J+H", "steps", "µs/step", "× pin J+H"], body)
        ns = [r["n"] for r in rows["joints"]]
        lines.append(
            f"  ratios µs ~ n^{fitted_exponent(ns, [r['call']['us'] for r in rows['joints']]):.2f}, "
            f"µs/step ~ n^{fitted_exponent(ns, [r['step']['us'] for r in rows['joints']]):.2f} "
            f"(n = {', '.join(map(str, ns))}; six joints solve the 6×6 pose system, fewer the point's)"
        )
    return "\n".join(lines)


# -- the speed page's tables (docs/speed.md), regenerated ----------------------------------------

README_BLOCKS = ("engine", "geometry", "floor", "growth", "pink", "steps")


def rewrite_readme(text: str, blocks: dict) -> str:
    """``text`` with the code block between ``<!-- benchmark:NAME -->`` and
    ``<!-- /benchmark:NAME -->`` replaced by ``blocks[NAME]`` for each name given; a marker
    missing from the text is an error (nothing is rewritten silently elsewhere)."""
    for name, body in blocks.items():
        start, end = f"<!-- benchmark:{name} -->", f"<!-- /benchmark:{name} -->"
        if text.count(start) != 1 or text.count(end) != 1 or text.index(start) > text.index(end):
            raise ValueError(f"the file has no single {start} ... {end} block")
        head, rest = text.split(start)
        _, tail = rest.split(end)
        text = f"{head}{start}\n```\n{body.rstrip()}\n```\n{end}{tail}"
    return text


SECTIONS = ("engine", "geometry", "floor", "growth", "pink", "steps")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="few repetitions and tight caps (CI)")
    parser.add_argument(
        "--sections",
        nargs="+",
        choices=SECTIONS,
        default=None,
        help="the parts to run: engine (derivatives, ratios, batch), geometry (path kinds), floor (each call "
        "beside Pinocchio's J+H), growth (against length and order), pink (tracking beside pink), steps "
        "(adaptive against fixed steps); default all (with --readme: the speed page's tables)",
    )
    parser.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the <!-- benchmark:NAME --> blocks of FILE (docs/speed.md) with the tables just measured",
    )
    args = parser.parse_args(argv)
    sections = args.sections or (list(README_BLOCKS) if args.readme else list(SECTIONS))
    blocks = {}
    if "engine" in sections:
        lines = []
        for problem in problems():
            diffs = check_agreement(problem, orders=(1, 2, 3) if args.quick else (1, 2, 3, 5))
            worst = max(diffs.values())
            lines.append(f"agreement on {problem[0]}: {len(diffs)} checks, largest relative difference {worst:.1e}")
            if worst > 1e-5:
                raise SystemExit(f"an alternative disagrees with tracker: {diffs}")
        rows = run(quick=args.quick)
        lines += ["", table(rows)]
        for robot in ("spatial_3r", "ur5[:3]"):
            lines.append(
                f"growth of tracker's time with the order on {robot}: speed ratios ~ p^{growth(rows, robot):.2f}, "
                f"derivatives ~ p^{growth(rows, robot, 'tracker'):.2f}"
            )
        lines.append("\nbatch speed ratios (order 3, bundled 3R, workspace_map):")
        for b in batch_rows(quick=args.quick):
            lines.append(
                f"  N = {b['poses']:>6}: {b['us_per_pose']:.2f} µs per pose, peak memory {b['peak_mb']:.1f} MB"
            )
        blocks["engine"] = "\n".join(lines)
    if "geometry" in sections:
        blocks["geometry"] = geometry_table(geometry_rows(quick=args.quick))
    if "floor" in sections:
        blocks["floor"] = floor_table(floor_rows(quick=args.quick))
    if "growth" in sections:
        blocks["growth"] = growth_table(growth_rows(quick=args.quick))
    if "pink" in sections:
        blocks["pink"] = pink_table(pink_rows(quick=args.quick))
    if "steps" in sections:
        import benchmark_steps  # scripts/ is on the path when this file runs as a script

        blocks["steps"] = benchmark_steps.steps_table(args.quick)
    for text in blocks.values():
        print(text)
        print()
    if args.readme:
        from pathlib import Path

        readme = Path(args.readme)
        wanted = {name: text for name, text in blocks.items() if name in README_BLOCKS}
        readme.write_text(rewrite_readme(readme.read_text(), wanted))
        print(f"rewrote {', '.join(wanted)} in {readme}")


if __name__ == "__main__":
    main()
