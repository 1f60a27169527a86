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

    python scripts/benchmark.py            # the full table (a few minutes)
    python scripts/benchmark.py --quick    # few repetitions, tight caps (CI)
"""

from __future__ import annotations

import argparse
import itertools
import time
import timeit
import tracemalloc
from math import factorial

import numpy as np
import pinocchio as pin

import tracker as tk
from tracker import batch, paper

ORDERS = (1, 2, 3, 5, 6, 8, 10, 12)  # the orders, and 6 for its 10^4x target
RTB_GROWTH = 7.0  # measured: partial_fkine0 costs ~6-7x more per order for 3 joints
UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]


# -- problems ----------------------------------------------------------------------------

def problems():
    """(name, chain, q0, joint series (12, n), helix through P)."""
    rng = np.random.default_rng(0)
    out = []
    for name, chain, q0 in (("spatial_3r", paper.paper_chain(), paper.paper_q0()),
                            ("ur5[:3]", tk.load_chain("ur5", joints=UR5_JOINTS), np.array([0.3, -1.0, 1.4]))):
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
    for w, q in zip(weights, qs):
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
            yield (first,) + rest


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
                fixed[(slice(None),) + idx] = raw[(slice(None),) + tuple(sorted(idx))]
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
        try:
            alternatives["rtb"] = RoboticsToolbox(chain)
        except ImportError:
            pass
    if "sympy" in tools:
        try:
            alternatives["sympy"] = SymbolicChain(chain)
        except ImportError:
            pass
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
            row["tracker"] = median_time(lambda: chain.position_derivatives(q0, series[:p].T, p, layout="joint-major"),
                                         budget)
            row["ratios"] = median_time(lambda: tk.speed_ratios(chain, q0, helix, p, s=0.0), budget)
            row["pinocchio"] = (median_time(lambda: pinocchio_route(chain, q0, series, p), budget) if p <= 2 else None)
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
                row["rtb"] = once if once > budget else median_time(lambda: rtb_robot.derivative(q0, series, p),
                                                                    budget)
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
        tracemalloc.start()
        batch.workspace_map(chain, q, paper.TANGENT, paper.NORMAL, 0.5, 0.5, order=3)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        out.append({"poses": n, "us_per_pose": elapsed / n * 1e6, "peak_mb": peak / 1e6})
    return out


def table(rows) -> str:
    head = (f"{'robot':<11}{'p':>3}  {'tracker':>9}{'ratios':>9}{'pin J+H':>9}{'FD':>9}{'RTB':>11}{'SymPy':>9}"
            f"{'SymPy gen':>11}   {'FD/trk':>8}{'RTB/trk':>9}{'Sym/trk':>9}")
    lines = ["d^p P/dλ^p and speed ratios of order p: median µs per call (e3: ms)", head]
    for r in rows:
        def ratio(key):
            v = r[key]
            return f"{v / r['tracker']:9.0f}" if isinstance(v, float) else f"{'-':>9}"
        lines.append(f"{r['robot']:<11}{r['order']:>3}  {fmt(r['tracker']):>9}{fmt(r['ratios']):>9}"
                     f"{fmt(r['pinocchio']):>9}{fmt(r['fd']):>9}{fmt(r['rtb']):>11}{fmt(r['sympy']):>9}"
                     f"{fmt(r['sympy_gen']):>11}   {ratio('fd'):>8}{ratio('rtb')}{ratio('sympy')}")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="few repetitions and tight caps (CI)")
    args = parser.parse_args(argv)
    for problem in problems():
        diffs = check_agreement(problem, orders=(1, 2, 3) if args.quick else (1, 2, 3, 5))
        worst = max(diffs.values())
        print(f"agreement on {problem[0]}: {len(diffs)} checks, largest relative difference {worst:.1e}")
        if worst > 1e-5:
            raise SystemExit(f"an alternative disagrees with tracker: {diffs}")
    rows = run(quick=args.quick)
    print()
    print(table(rows))
    for robot in ("spatial_3r", "ur5[:3]"):
        print(f"growth of tracker's time with the order on {robot}: speed ratios ~ p^{growth(rows, robot):.2f}, "
              f"derivatives ~ p^{growth(rows, robot, 'tracker'):.2f}")
    print("\nbatch speed ratios (order 3, bundled 3R, workspace_map):")
    for b in batch_rows(quick=args.quick):
        print(f"  N = {b['poses']:>6}: {b['us_per_pose']:.2f} µs per pose, peak memory {b['peak_mb']:.1f} MB")


if __name__ == "__main__":
    main()
