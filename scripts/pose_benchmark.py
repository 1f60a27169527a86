#!/usr/bin/env python3
"""6. Full pose beside the alternatives: tracker, pink's FrameTask and a Cartesian-path baseline.

On UR5 (all six joints, frame tool0) and Kinova Jaco j2s6s200 (six joints, its end effector), two
pose paths through the frame's start pose:

* ``helix`` — a helix (curvature 4, torsion 2 [1/m]) with the tool's z axis along the path's
  normal and its −y axis along the tangent (FrenetOrientation), 0.3 m of it;
* ``line`` — a straight line with the tool turning about a fixed axis at 2 rad/m
  (TurningOrientation), 0.2 m of it.

Each method is run at the largest step that keeps the pose within ``--error-limit`` [m] and
``--angle-limit`` [rad] (1e-6 m, 1e-5 rad), and the table gives its steps, total time [ms] and
the largest deviations, all measured the same way: the motion between consecutive returned poses
is sampled densely (``SAMPLES`` points an interval), the frame placed by Pinocchio's forward
kinematics, its distance to the closest point of the path (searched from the previous sample's)
and the geodesic angle |log3(R_d(s*)ᵀ R)| to the path's orientation there. What "the motion
between poses" is differs by method and is what each one commands:

* **tracker** — ``track_pose`` at order p (the fastest of ORDERS that keeps both limits),
  error_limit and angle_limit given, steps from the error law; between poses the joints follow
  the step's own series q_k(λ) (the run's ratios: what timed_trajectory plays);
* **pink** — ``FrameTask(frame, position_cost=1, orientation_cost=1, gain=1)``, its target the
  path's pose at s(t + dt) (the path walked at SPEED_SHARE of the speed at which a joint would
  reach its velocity limit, from dq/ds along tracker's run), ``solve_ik(..., solver="daqp")``,
  ``integrate_inplace(v, dt)``: between steps the joints move linearly (v constant over dt).
  Its dt is searched from the measured deviation (∝ dt²);
* **Cartesian path** (the way MoveIt's ``computeCartesianPath`` works, written on Pinocchio since
  MoveIt is not installable here): waypoint poses every ``max_step`` [m] of the path, IK at each
  from the last solution by Pinocchio's CLIK (Newton on log6 of the frame's placement error,
  damped least squares, to 1e-12), then MoveIt's relative joint-jump check (a step longer than
  JUMP_THRESHOLD × the mean cuts the path: "done" is the fraction kept); between waypoints the
  joints move linearly. Its max_step is searched as pink's dt.

The peers' target poses (pink's targets, the waypoints) are computed before their clocks start;
tracker's time includes its own path evaluation. The time is the best of ``--repeats`` runs.

    python scripts/pose_benchmark.py            # both robots, both paths (a few minutes)
    python scripts/pose_benchmark.py --quick    # UR5 alone, shorter searches (CI)
    python scripts/pose_benchmark.py --json out.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import time

import numpy as np
import pinocchio as pin

import tracker as tk
from tracker.pose import FrenetOrientation, PosePath, TurningOrientation, load_pose_chain, so3, track_pose

os.environ.setdefault(
    "TRACKER_COMPILE", "eager"
)  # time the compiled routes, on a cold cache too (tracker.compiling.warm)

ROBOTS = {  # name: (load_pose_chain's keyword arguments, start pose)
    "ur5": ({}, [0.3, -1.0, 1.2, -0.5, 1.0, 0.4]),
    "kinova": ({"frame": "j2s6s200_end_effector"}, [0.2, 2.9, 1.3, -2.1, 1.4, 0.6]),
}
ORDERS = (4, 6, 8)
SPACING = 2e-4  # [m] of path between the measured points of the motion between returned poses,
MIN_SAMPLES = 4  # and at least this many points an interval (its end included)
SPEED_SHARE = 0.5  # pink's target walks the path at this share of the speed at which a joint would
# reach its velocity limit (faster, pink's velocity limits hold it back: UR5's helix at 0.25 m/s
# needs 3.9 rad/s of a wrist joint, over its 3.15 rad/s, and pink stays 7.7e-4 m off whatever dt)
MAX_PEER_STEPS = 40_000  # a peer's run longer than this is not tried
JUMP_THRESHOLD = 10.0  # MoveIt's relative jump threshold (a step over this many times the mean)
CLIK_TOL = 1e-12  # |log6| of the IK's placement error
CLIK_ITERATIONS = 50
COLUMNS = ("robot", "path", "method", "step", "steps", "ms", "µs/step", "max m", "max rad", "within", "done", "× trk")


# -- problems ---------------------------------------------------------------------------------------
def problems(robots):
    """(robot, pchain, q0, {path name: (pose path, length [m])})."""
    out = []
    for robot in robots:
        kwargs, q0 = ROBOTS[robot]
        pchain = load_pose_chain(robot, **kwargs)
        q0 = np.array(q0, dtype=float)
        point, rotation = pchain.placement(q0)
        # the tool's z axis along the normal, its −y axis along the tangent: R = [T N B] offset
        helix = tk.Helix.from_frenet(point, -rotation[:, 1], rotation[:, 2], curvature=4.0, torsion=2.0)
        frame = FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
        helix_path = PosePath(helix, FrenetOrientation(frame.T @ rotation))
        direction = rotation[:, 1] + 0.5 * rotation[:, 0]
        line = tk.Line(point, direction)
        turn = 2.0 * np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])  # [rad/m]
        line_path = PosePath(line, TurningOrientation(rotation, turn))
        out.append((robot, pchain, q0, {"helix": (helix_path, 0.3), "line": (line_path, 0.2)}))
    return out


# -- the measurement, the same for every method --------------------------------------------------
def desired_rotation(pose_path, s: float) -> np.ndarray:
    """R_d(s) by closed forms, apart from tracker's series: the Frenet frame from the helix's R′
    and R″ (T = R′, N = R″/|R″|, B = T × N) times the offset; a turn Exp((s − s_0) ω) R_0 by
    Pinocchio's exp3."""
    law = pose_path.orientation
    if isinstance(law, FrenetOrientation):
        d = pose_path.path.derivatives(s, 2)
        t, n = d[1] / np.linalg.norm(d[1]), d[2] / np.linalg.norm(d[2])
        return np.column_stack([t, n, np.cross(t, n)]) @ law.offset
    if isinstance(law, TurningOrientation):
        return pin.exp3((s - law.s0) * law.rate) @ law.rotation0
    return pose_path.rotation(s)  # pragma: no cover - the two laws above are the benchmark's


class Deviation:
    """Largest distance [m] and angle [rad] from the pose path of the frame at Pinocchio
    configurations, each closest point searched from the last."""

    def __init__(self, pchain, pose_path, s0: float):
        self.model, self.frame_id = pchain.chain.model, pchain.chain.frame_id
        self.data = self.model.createData()
        self.path, self.s = pose_path, s0
        self.distance = self.angle = 0.0
        self.count = 0

    def add(self, config) -> float:
        """Measure the frame at one configuration; returns its closest point's arc length."""
        pin.framesForwardKinematics(self.model, self.data, config)
        placement = self.data.oMf[self.frame_id]
        near = self.path.closest(placement.translation.copy(), s_guess=self.s)
        s = min(max(near.s, self.path.s_range[0]), self.path.s_range[1])
        distance = float(np.linalg.norm(self.path.position(s) - placement.translation))
        self.s = s
        self.count += 1
        self.distance = max(self.distance, distance)
        self.angle = max(self.angle, so3.angle_between(desired_rotation(self.path, s), placement.rotation))
        return s

    def interval(self, motion, s_start: float) -> None:
        """Measure ``motion(t)`` (a configuration for t in [0, 1]) at t > 0, every SPACING of the
        path it spans (from the end's closest point), at least MIN_SAMPLES points."""
        end = motion(1.0)
        model, data = self.model, self.data
        pin.framesForwardKinematics(model, data, end)
        span = abs(self.path.closest(data.oMf[self.frame_id].translation.copy(), s_guess=s_start).s - s_start)
        count = max(MIN_SAMPLES, math.ceil(span / SPACING))
        for t in np.linspace(0.0, 1.0, count + 1)[1:]:
            self.add(motion(float(t)))


def joint_linear_deviation(pchain, pose_path, s0, configs) -> Deviation:
    """Deviation of joint-linear motion between consecutive configurations (pin.interpolate)."""
    out = Deviation(pchain, pose_path, s0)
    s = out.add(configs[0])
    model = pchain.chain.model
    for a, b in itertools.pairwise(configs):
        out.interval(lambda t, a=a, b=b: pin.interpolate(model, a, b, t), s)
        s = out.s
    return out


def series_deviation(pchain, pose_path, run) -> Deviation:
    """Deviation of a tracker run along each step's own joint series q_k(λ), λ from 0 to λ_k."""
    out = Deviation(pchain, pose_path, float(run.s[0]))
    chain = pchain.chain
    s = out.add(chain.to_pinocchio(run.q[0]))
    for k, lam in enumerate(run.lambdas):
        rates = run.ratios[k]  # (n, p): d^m q/dλ^m
        powers = np.arange(1, rates.shape[1] + 1)
        fact = np.array([math.factorial(m) for m in powers], dtype=float)

        def motion(t, k=k, lam=lam, rates=rates, powers=powers, fact=fact):
            return chain.to_pinocchio(run.q[k] + rates @ ((lam * t) ** powers / fact))

        out.interval(motion, s)
        s = out.s
    return out


# -- tracker ----------------------------------------------------------------------------------------
def tracker_row(pchain, q0, pose_path, length, limits, repeats):
    """track_pose at each of ORDERS; the fastest run that reaches the end within both limits, and
    that run."""
    found = []
    for order in ORDERS:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run = track_pose(pchain, q0, pose_path, order, error_limit=limits[0], angle_limit=limits[1], length=length)
            times.append(time.perf_counter() - t0)
        deviation = series_deviation(pchain, pose_path, run)
        row = {
            "method": "tracker",
            "step": f"p={order}",
            "steps": run.n_steps,
            "seconds": min(times),
            "distance": deviation.distance,
            "angle": deviation.angle,
            "done": run.arc_length / length,
            "note": run.stop_reason,
            "run": run,
        }
        found.append((not (run.stop_reason == "end of path" and _within(row, limits)), row["seconds"], order, row))
    return min(found)[3]


# -- pink -------------------------------------------------------------------------------------------
def peer_speed(pchain, run) -> float:
    """[m/s] SPEED_SHARE of the path speed at which the fastest joint of tracker's run (|dq/ds| at
    its poses, from its first-order ratios) would reach its velocity limit."""
    dq_ds = np.abs(run.ratios[:, :, 0] / run.arc_length_rates[:, :1]).max(axis=0)
    return SPEED_SHARE * float(np.min(pchain.chain.model.velocityLimit / np.maximum(dq_ds, 1e-12)))


def pink_run(pchain, q0, pose_path, length, dt, speed):
    import pink
    from pink.tasks import FrameTask

    chain = pchain.chain
    model = chain.model
    frame = model.frames[chain.frame_id].name
    s0 = pose_path.closest(pchain.placement(q0)[0]).s
    steps = min(max(1, math.ceil(length / speed / dt)), MAX_PEER_STEPS)
    dt = length / speed / steps
    targets = [
        pin.SE3(pose_path.rotation(s0 + length * k / steps), pose_path.position(s0 + length * k / steps))
        for k in range(1, steps + 1)
    ]
    conf = pink.Configuration(model, model.createData(), chain.to_pinocchio(q0))
    task = FrameTask(frame, position_cost=1.0, orientation_cost=1.0, gain=1.0)
    configs = np.empty((steps + 1, model.nq))
    configs[0] = conf.q
    t0 = time.perf_counter()
    for k, target in enumerate(targets, start=1):
        task.set_target(target)
        v = pink.solve_ik(conf, [task], dt, solver="daqp")
        conf.integrate_inplace(v, dt)
        configs[k] = conf.q
    seconds = time.perf_counter() - t0
    deviation = joint_linear_deviation(pchain, pose_path, s0, configs)
    return {
        "method": "pink",
        "step": f"{speed * dt * 1e3:.3g}mm",
        "steps": steps,
        "seconds": seconds,
        "distance": deviation.distance,
        "angle": deviation.angle,
        "done": 1.0,
        "size": dt,
        "speed": speed,
    }


# -- the Cartesian-path baseline (MoveIt's computeCartesianPath, on Pinocchio) -----------------------
def clik(model, data, frame_id, config, target: pin.SE3):
    """Pinocchio's CLIK from ``config`` to the frame placement ``target``: Newton steps on the
    local error log6(M⁻¹ M_target), damped least squares (1e-12). Returns (config, converged)."""
    for _ in range(CLIK_ITERATIONS):
        pin.framesForwardKinematics(model, data, config)
        error_placement = data.oMf[frame_id].actInv(target)
        err = pin.log6(error_placement).vector
        if np.linalg.norm(err) < CLIK_TOL:
            return config, True
        jac = pin.computeFrameJacobian(model, data, config, frame_id, pin.LOCAL)
        jac = pin.Jlog6(error_placement) @ jac
        v = jac.T @ np.linalg.solve(jac @ jac.T + 1e-12 * np.eye(6), err)
        config = pin.integrate(model, config, v)
    return config, False


def cartesian_run(pchain, q0, pose_path, length, max_step):
    chain = pchain.chain
    model = chain.model
    data = model.createData()
    s0 = pose_path.closest(pchain.placement(q0)[0]).s
    count = min(max(1, math.ceil(length / max_step)), MAX_PEER_STEPS)
    waypoints = [
        pin.SE3(pose_path.rotation(s0 + length * k / count), pose_path.position(s0 + length * k / count))
        for k in range(1, count + 1)
    ]
    configs = [chain.to_pinocchio(q0)]
    t0 = time.perf_counter()
    for target in waypoints:
        config, converged = clik(model, data, chain.frame_id, configs[-1], target)
        if not converged:
            break
        configs.append(config)
    kept = _jump_check(model, configs)
    seconds = time.perf_counter() - t0
    configs = configs[:kept]
    deviation = joint_linear_deviation(pchain, pose_path, s0, np.array(configs))
    return {
        "method": "cartesian",
        "step": f"{length / count * 1e3:.3g}mm",
        "steps": len(configs) - 1,
        "seconds": seconds,
        "distance": deviation.distance,
        "angle": deviation.angle,
        "done": (len(configs) - 1) / count,
        "size": length / count,
    }


def _jump_check(model, configs) -> int:
    """MoveIt's relative joint-space jump test: the configurations kept (a step longer than
    JUMP_THRESHOLD × the mean step cuts the path before it)."""
    if len(configs) < 3:
        return len(configs)
    steps = np.array([np.linalg.norm(pin.difference(model, a, b)) for a, b in itertools.pairwise(configs)])
    limit = JUMP_THRESHOLD * float(np.mean(steps))
    over = np.flatnonzero(steps > limit)
    return int(over[0]) + 1 if over.size else len(configs)


# -- at equal deviation ------------------------------------------------------------------------------
def _within(row, limits) -> bool:
    return row["distance"] <= limits[0] and row["angle"] <= limits[1]


def at_limits(run, start: float, limits, tries: int):
    """The run at the largest step size whose deviations stay within both limits: from the
    measured deviation ∝ size², a few corrected runs; the best kept one (or the last)."""
    size, best, row = start, None, None
    for _ in range(tries):
        row = run(size)
        if _within(row, limits) and row["done"] == 1.0 and (best is None or row["size"] > best["size"]):
            best = row
        worst = max(row["distance"] / limits[0], row["angle"] / limits[1], 1e-300)
        ratio = math.sqrt(1.0 / worst)
        if best is not None and 0.9 < ratio <= 1.0 / 0.97:
            break
        size = row["size"] * min(max(ratio * 0.97, 0.25), 4.0)
    return best or row


def rows(quick: bool, limits, repeats: int):
    out = []
    robots = ["ur5"] if quick else list(ROBOTS)
    tries = 4 if quick else 7
    for robot, pchain, q0, paths in problems(robots):
        for name, (pose_path, length) in paths.items():
            ours = tracker_row(pchain, q0, pose_path, length, limits, repeats)
            speed = peer_speed(pchain, ours.pop("run"))
            problem = (pchain, q0, pose_path, length)
            peers = [
                at_limits(lambda dt, p=problem, v=speed: pink_run(*p, dt, v), 1e-3 / speed, limits, tries),
                at_limits(lambda h, p=problem: cartesian_run(*p, h), 2e-3, limits, tries),
            ]
            for peer in peers:  # the time is the best of `repeats` runs at the chosen step
                again = [
                    pink_run(pchain, q0, pose_path, length, peer["size"], speed)
                    if peer["method"] == "pink"
                    else cartesian_run(pchain, q0, pose_path, length, peer["size"])
                    for _ in range(repeats - 1)
                ]
                peer["seconds"] = min([peer["seconds"], *(r["seconds"] for r in again)])
            for row in (ours, *peers):
                row.update(robot=robot, path=name, within=_within(row, limits), ratio=row["seconds"] / ours["seconds"])
                out.append(row)
    return out


def table(rows_, limits) -> str:
    body = [
        [
            r["robot"],
            r["path"],
            r["method"],
            r["step"],
            str(r["steps"]),
            f"{r['seconds'] * 1e3:.2f}",
            f"{r['seconds'] / max(r['steps'], 1) * 1e6:.0f}",
            f"{r['distance']:.2e}",
            f"{r['angle']:.2e}",
            "yes" if r["within"] else "NO",
            f"{r['done']:.0%}",
            f"{r['ratio']:.1f}",
        ]
        for r in rows_
    ]
    widths = [max(len(c), *(len(b[i]) for b in body)) for i, c in enumerate(COLUMNS)]

    def aligned(cells):
        return "  ".join(
            v.ljust(w) if i < 4 else v.rjust(w) for i, (v, w) in enumerate(zip(cells, widths, strict=True))
        )

    title = f"pose tracking at {limits[0]:g} m / {limits[1]:g} rad, deviations measured densely between the poses"
    lines = [title, aligned(COLUMNS), *(aligned(b) for b in body)]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="UR5 alone, shorter searches (CI)")
    parser.add_argument("--error-limit", type=float, default=1e-6, help="[m] (default 1e-6)")
    parser.add_argument("--angle-limit", type=float, default=1e-5, help="[rad] (default 1e-5)")
    parser.add_argument("--repeats", type=int, default=None, help="runs timed for each row (default 5, quick 2)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = parser.parse_args(argv)
    limits = (args.error_limit, args.angle_limit)
    repeats = args.repeats or (2 if args.quick else 5)
    found = rows(args.quick, limits, repeats)
    print(table(found, limits))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"limits": list(limits), "columns": list(COLUMNS), "rows": found}, handle, indent=1)


if __name__ == "__main__":
    main()
