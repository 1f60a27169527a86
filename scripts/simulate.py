#!/usr/bin/env python3
"""6. The controller in a physics simulator: tracker's Controller beside pink's differential IK.

    python scripts/simulate.py                      # every scenario, both peers, the gain sweeps
    python scripts/simulate.py --quick              # the 3R's regular circle at the default gains, 1 s
    python scripts/simulate.py --plot docs/controller_pareto.png   # also the Pareto fronts
    python scripts/simulate.py --pose-only          # the UR5 six-joint pose scenarios alone

MuJoCo integrates the robot (1 kHz, RK4). Every cycle each policy gets the measured joints
(σ = 1e-4 rad of Gaussian noise in the noisy runs, the same seed for every policy) and returns
(q_d, q̇_d, q̈_d); the torque, held over the cycle, is the documented loop

    τ = RNEA(q_d, q̇_d, q̈_d) + Kp (q_d − q_m) + Kd (q̇_d − q̇),

clipped at the actuators' limits in the saturated scenarios. The peers (their wiring is printed):

  tracker  Controller at its defaults, fed q_m and q̇ (tracker.control.controller's module docstring).
  pink     pink FrameTask at R(s(t + dt)), v = solve_ik(...), q_d = q_m + v dt, q̇_d = v,
           q̈_d = (v − v_prev)/dt; task gain 1 (the target's peer), 0.5 and 0.2 in the sweep.

The six-joint pose scenarios (UR5, all six joints driven; the tool along a helix's normal, its −y
axis along the tangent) put tracker's PoseController beside pink's FrameTask with an orientation
cost (position_cost = orientation_cost = 1, the same wiring as above) in one table: the largest
distance [m] of MuJoCo's tool body from the helix and the largest angle [rad] of the simulated
tool (Pinocchio's FK of MuJoCo's joints) from the desired orientation at its closest point,
with and without noise, the largest torque, each policy's time per call (median, p90) and the
commands breaching the URDF's position or velocity limits or the step v_max dt.

Figures of a scenario: the largest distance of the simulated point from the path without noise
and with noise, and the largest joint torque of either run. The target: tracker at its defaults
has, in every scenario, a noise-free error ≤ pink's (gain 1, same PD gains), a noisy error ≤ 1/3
of pink's and a max torque ≤ pink's; and no swept pink setting (task gain × PD gains) beats
tracker's defaults in all three figures at once.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from dataclasses import dataclass, replace

import numpy as np

import tracker as tk
from tracker.control.controller import Controller, RampedSpeed
from tracker.control.simulation import PinkPolicy, Simulation, inertia_scaled_gains
from tracker.pose import FrenetOrientation, PoseController, PosePath, load_pose_chain, optimal_pose_timing, track_pose
from tracker.pose.simulation import CommandRecorder, PinkPosePolicy, pose_errors

os.environ.setdefault(
    "TRACKER_COMPILE", "eager"
)  # time the compiled routes, on a cold cache too (tracker.compiling.warm)

UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
RAMP = 1.0  # [s] the speed law's ramp from rest
NOISE = 1e-4  # [rad]
SEED = 7
PINK_GAINS = (1.0, 0.5, 0.2)
GAIN_SCALES = (0.25, 1.0, 4.0, 16.0)  # Kp × this, Kd × its square root: the 3R's 100 … 6400 N m/rad
TORQUE_3R = 40.0  # [N m] the 3R's actuators in the saturated scenarios (its paths need ~20)


@dataclass(frozen=True)
class Scenario:
    name: str
    chain: tk.Chain
    path: tk.Path
    q_start: np.ndarray
    law: object
    duration: float
    gains: tuple  # (kp, kd) at the default scale
    note: str
    mass_scale: float = 1.0
    push: tuple | None = None
    torque_limits: object = None


def scenarios(quick: bool = False) -> list[Scenario]:
    chain = tk.load_chain("spatial_3r")
    q0 = np.radians([40.0, 10.0, 70.0])
    p0 = chain.position(q0)
    circle = tk.Circle(p0 + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    gains = (400.0, 40.0)
    regular = Scenario(
        "3R regular", chain, circle, q0, RampedSpeed(0.25, RAMP), 1.0 if quick else 2.0, gains,
        "circle r = 0.5 m through q = (40, 10, 70) deg, 0.25 m/s",
    )  # fmt: skip
    if quick:
        return [regular]
    straight = np.radians([40.0, 10.0, 0.0])  # joint3 = 0: the 3R's Jacobian has rank 2
    p_s = chain.position(straight)
    normal = np.array([-np.sin(straight[0]), np.cos(straight[0]), 0.0])
    touching = tk.Circle(0.6 * p_s, 1.0, normal=normal, start=p_s / np.linalg.norm(p_s))
    back = tk.track(chain, straight, touching, 3, error_limit=1e-6, length=0.25, direction=-1)
    helix = tk.Helix.from_frenet(p0, np.array([0, 1, 1]) / np.sqrt(2), [-1, 0, 0], curvature=0.5, torsion=0.5)
    ur5 = tk.load_chain("ur5", joints=UR5_JOINTS)
    q_u = np.array([0.3, -1.0, 1.2])
    p_u = ur5.position(q_u)
    base = [
        regular,
        Scenario(
            "3R straight elbow", chain, touching, back.q[-1], RampedSpeed(0.25, RAMP, s0=back.s[-1]), 2.0, gains,
            "circle r = 1 m touching the workspace sphere at the straight elbow, reached at t = 1.5 s",
        ),
        Scenario(
            "3R helix", chain, helix, q0, RampedSpeed(0.2, RAMP), 2.0, gains,
            "the paper's helix (kappa = tau = 0.5) from the paper's pose, 0.2 m/s",
        ),
        Scenario(
            "ur5[:3] regular", ur5, tk.Circle(p_u + np.array([0.0, 0.0, -0.1]), 0.1, normal=(1, 0, 0),
                                              start=(0, 0, 1)),
            q_u, RampedSpeed(0.1, RAMP), 2.0, inertia_scaled_gains(ur5, q_u, 20.0, 1.0),
            "circle r = 0.1 m, 0.1 m/s; wrist held by the PD; gains w = 20 rad/s, zeta = 1 per joint",
        ),
        replace(regular, name="3R +20% mass", mass_scale=1.2,
                note="the regular circle, every simulated link 20 % heavier than the controller's model"),
        replace(regular, name="3R push", push=(1.2, 0.1, (0.0, 40.0, 0.0)),
                note="the regular circle, 40 N on the last link for 0.1 s at t = 1.2 s"),
    ]  # fmt: skip
    saturated = []
    for s in base:
        limits = "urdf" if s.chain is ur5 else TORQUE_3R
        where = "the URDF's effort limits" if limits == "urdf" else f"{TORQUE_3R:g} N m"
        saturated.append(replace(s, name=s.name + ", sat.", torque_limits=limits, note=f"as above, torques at {where}"))
    return base + saturated


UR5_POSE_START = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
POSE_LIMITS = (1e-4, 1e-3)  # [m], [rad]: the PoseController's error_limit and angle_limit


@dataclass(frozen=True)
class PoseScenario:
    name: str
    pchain: object
    pose_path: PosePath
    q_start: np.ndarray
    law: object
    duration: float
    gains: tuple
    note: str
    mass_scale: float = 1.0
    torque_limits: object = None


def pose_scenarios(quick: bool = False) -> list[PoseScenario]:
    """UR5, all six joints: the tool along the normal of a helix (κ = 4, τ = 2 1/m) through its
    start pose, its −y axis along the tangent, 0.1 m/s after a 1 s ramp."""
    arm = load_pose_chain("ur5")
    q0 = UR5_POSE_START
    point, rotation = arm.placement(q0)
    helix = tk.Helix.from_frenet(point, -rotation[:, 1], rotation[:, 2], curvature=4.0, torsion=2.0)
    frame = FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
    seam = PosePath(helix, FrenetOrientation(frame.T @ rotation))
    gains = inertia_scaled_gains(arm.chain, q0, 20.0, 1.0)
    base = PoseScenario(
        "ur5 pose helix", arm, seam, q0, RampedSpeed(0.1, RAMP), 1.0 if quick else 2.5, gains,
        "helix kappa = 4, tau = 2 1/m, tool z along the normal; 0.1 m/s; gains w = 20 rad/s, zeta = 1 per joint",
    )  # fmt: skip
    if quick:
        return [base]
    return [
        base,
        replace(base, name="ur5 pose +20% mass", mass_scale=1.2, note="as above, every simulated link 20 % heavier"),
        replace(
            base, name="ur5 pose, sat.", torque_limits="urdf", note="as above, torques at the URDF's effort limits"
        ),
        optimal_scenario(base),
    ]


OPTIMAL_ACCELERATION = 4.0  # [rad/s²] every joint's limit in the optimal timing


def optimal_scenario(base: PoseScenario) -> PoseScenario:
    """The helix's first 0.25 m at toppra's fastest timing of its pose run (order 4, 1e-5 m,
    1e-4 rad; the URDF's velocity limits, 4 rad/s² per joint), the curve checked in both bounds."""
    run = track_pose(base.pchain, base.q_start, base.pose_path, 4, error_limit=1e-5, angle_limit=1e-4, length=0.25)
    optimal = optimal_pose_timing(run, OPTIMAL_ACCELERATION)
    return replace(
        base, name="ur5 pose optimal", law=optimal.speed, duration=round(optimal.duration + 0.3, 3),
        note=f"the first 0.25 m at toppra's fastest timing ({optimal.duration:.3f} s; URDF velocity limits, "
        f"{OPTIMAL_ACCELERATION:g} rad/s^2), then at rest; the timed curve within {optimal.check.distance:.2g} m "
        f"and {optimal.check.angle:.2g} rad of the path",
    )  # fmt: skip


def pose_figures(scenario: PoseScenario, make_policy, velocity: bool) -> dict:
    """Position and angle errors with and without noise, max torque, cost per call, breaches."""
    sim = Simulation(
        scenario.pchain.chain, 1e-3, *scenario.gains, mass_scale=scenario.mass_scale,
        torque_limits=scenario.torque_limits,
    )  # fmt: skip
    out, costs, breaches, messages = {}, [], 0, []
    for label, noise in (("", 0.0), ("noisy ", NOISE)):
        recorder = CommandRecorder(make_policy())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = sim.run(
                scenario.q_start, scenario.pose_path.path, recorder, scenario.duration, noise=noise, seed=SEED,
                velocity=velocity,
            )  # fmt: skip
        errors = pose_errors(scenario.pchain, scenario.pose_path, result, recorder)
        out[label + "error"], out[label + "angle"] = errors.max_error, errors.max_angle_error
        out[label + "torque"] = result.max_torque
        costs.append(result.call_us)
        breaches += errors.total_breaches
        out["wiring"], out["fk gap"] = result.wiring, max(out.get("fk gap", 0.0), errors.fk_gap)
        if result.message:
            messages.append(f"{label or 'noise-free '}{result.message}")
    us = np.concatenate(costs)[10:]  # the first cycles load the kernels' caches
    out["median"], out["p90"] = np.percentile(us, [50, 90])
    out["breaches"], out["message"] = breaches, "; ".join(messages)
    return out


def pose_command_cost(cycles: int = 1000) -> list[str]:
    """The time of one PoseController.command and one pink FrameTask step (position and
    orientation) on UR5's helix [µs], both in the same loop, one after the other each cycle, from
    the same ideal-servo pose (tracker's): their ratio holds on a machine whose load varies."""
    scenario = pose_scenarios(quick=True)[0]
    error_limit, angle_limit = POSE_LIMITS
    controller = PoseController(scenario.pchain, scenario.pose_path, 3, error_limit, angle_limit, scenario.law)
    pink = PinkPosePolicy(scenario.pchain, scenario.pose_path, scenario.law)
    dt, q, qd = 1e-3, scenario.q_start.copy(), np.zeros(6)
    times = {"tracker": [], "pink": []}
    for k in range(cycles):
        start = time.perf_counter()
        cmd = controller.command(q, k * dt, dt, qd_measured=qd)
        times["tracker"].append(time.perf_counter() - start)
        start = time.perf_counter()
        pink.command(q, k * dt, dt)
        times["pink"].append(time.perf_counter() - start)
        q, qd = cmd.q, cmd.qd
    lines = []
    for name, label in (("tracker", "tracker PoseController.command"), ("pink", "pink FrameTask step")):
        us = np.array(times[name][cycles // 10 :]) * 1e6
        p10, p50, p90, p99 = np.percentile(us, [10, 50, 90, 99])
        lines.append(f"  {label:<31} median {p50:7.1f} µs  p10 {p10:7.1f}  p90 {p90:7.1f}  p99 {p99:7.1f}")
    return lines


def pose_table(quick: bool = False) -> list[str]:
    """One table: each pose scenario, tracker's PoseController and pink's FrameTask (module docstring)."""
    head = (
        f"{'scenario':<20} {'peer':<8} {'error [m]':>9} {'angle [rad]':>11} {'noisy [m]':>9} {'noisy [rad]':>11} "
        f"{'max tau':>8} {'µs median':>9} {'µs p90':>7} {'breaches':>8}"
    )
    lines = [head, "-" * len(head)]
    wirings = {}
    for scenario in pose_scenarios(quick):
        error_limit, angle_limit = POSE_LIMITS
        peers = (
            ("tracker", lambda s=scenario: PoseController(s.pchain, s.pose_path, 3, error_limit, angle_limit, s.law),
             True),
            ("pink", lambda s=scenario: PinkPosePolicy(s.pchain, s.pose_path, s.law), False),
        )  # fmt: skip
        for name, make, velocity in peers:
            r = pose_figures(scenario, make, velocity)
            wirings[name] = r["wiring"]
            torque = max(r["torque"], r["noisy torque"])
            extra = f"  ({r['message']})" if r["message"] else ""
            lines.append(
                f"{scenario.name:<20} {name:<8} {r['error']:>9.2e} {r['angle']:>11.2e} {r['noisy error']:>9.2e} "
                f"{r['noisy angle']:>11.2e} {torque:>8.3g} {r['median']:>9.0f} {r['p90']:>7.0f} {r['breaches']:>8d}"
                f"{extra}"
            )
    lines.append("")
    lines.append("pose scenarios:")
    lines.extend(f"  {s.name}: {s.note}" for s in pose_scenarios(quick))
    lines.append(f"  tracker: error_limit {POSE_LIMITS[0]:g} m, angle_limit {POSE_LIMITS[1]:g} rad, order 3")
    lines.extend(f"  {name}: {wiring}" for name, wiring in wirings.items())
    return lines


def scaled(gains: tuple, scale: float) -> tuple:
    kp, kd = gains
    return (np.asarray(kp) * scale, np.asarray(kd) * np.sqrt(scale))


def figures(scenario: Scenario, gains: tuple, make_policy, velocity: bool) -> dict:
    """Noise-free error, noisy error [m] and the largest torque of either run [N m]."""
    sim = Simulation(scenario.chain, 1e-3, *gains, mass_scale=scenario.mass_scale, torque_limits=scenario.torque_limits)
    out, messages = {}, []
    for label, noise in (("error", 0.0), ("noisy", NOISE)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # singular-pose warnings of the straight elbow, every cycle
            result = sim.run(
                scenario.q_start, scenario.path, make_policy(), scenario.duration,
                noise=noise, seed=SEED, velocity=velocity, push=scenario.push,
            )  # fmt: skip
        out[label] = result.max_error
        out[label + " torque"] = result.max_torque
        out["wiring"] = result.wiring
        if result.message:
            messages.append(f"{label}: {result.message}")
    out["torque"] = max(out["error torque"], out["noisy torque"])
    out["message"] = "; ".join(messages)
    return out


def tracker_policy(scenario: Scenario, order: int):
    return lambda: Controller(scenario.chain, scenario.path, order, 0.05, scenario.law)


def pink_policy(scenario: Scenario, gain: float):
    return lambda: PinkPolicy(scenario.chain, scenario.path, scenario.law, gain=gain)


def dominates(a: dict, b: dict) -> bool:
    """a is at least as good as b in all three figures and better in one."""
    keys = ("error", "noisy", "torque")
    return all(a[k] <= b[k] for k in keys) and any(a[k] < b[k] for k in keys)


def command_cost(order: int, cycles: int = 2000) -> list[str]:
    """The time of one Controller.command and one pink step on the 3R mid-run, each cycle timed
    [µs, median and percentiles]: each policy in a loop of its own (a control loop runs one), then
    both in the same loop, one after the other each cycle (each finds the caches the other left)."""
    chain = tk.load_chain("spatial_3r")
    q0 = np.radians([40.0, 10.0, 70.0])
    circle = tk.Circle(chain.position(q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    law = RampedSpeed(0.25, RAMP)
    dt = 1e-3

    def loop(policies) -> list[list[float]]:
        controller = Controller(chain, circle, order, 0.05, law) if "tracker" in policies else None
        pink = PinkPolicy(chain, circle, law) if "pink" in policies else None
        q, qd, times = q0.copy(), np.zeros(3), {name: [] for name in policies}
        for k in range(cycles):
            t = k * dt
            if controller is not None:
                start = time.perf_counter()
                cmd = controller.command(q, t, dt, qd_measured=qd)
                times["tracker"].append(time.perf_counter() - start)
                q_next = cmd.q
            if pink is not None:
                start = time.perf_counter()
                q_pink = pink.command(q, t, dt)[0]
                times["pink"].append(time.perf_counter() - start)
                q_next = q_next if controller is not None else q_pink
            qd, q = (q_next - q) / dt, q_next
        return times

    lines = []
    runs = (("alone", loop(("tracker",)) | loop(("pink",))), ("the same loop", loop(("tracker", "pink"))))
    for where, times in runs:
        for name, label in (("tracker", "tracker Controller.command"), ("pink", "pink step (solve_ik)")):
            us = np.array(times[name][cycles // 4 :]) * 1e6
            p10, p50, p90, p99 = np.percentile(us, [10, 50, 90, 99])
            lines.append(
                f"  {label:<28} {where:<14} median {p50:6.1f} µs  p10 {p10:6.1f}  p90 {p90:6.1f}  p99 {p99:6.1f}"
            )
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--order", type=int, default=3, help="order of tracker's speed ratios")
    parser.add_argument("--quick", action="store_true", help="the 3R's regular circle at the default gains, 1 s")
    parser.add_argument("--plot", help="write the Pareto fronts of every scenario to this PNG")
    parser.add_argument("--no-sweep", action="store_true", help="every scenario at the default gains only")
    parser.add_argument("--pose-only", action="store_true", help="the UR5 six-joint pose scenarios alone")
    args = parser.parse_args(argv)

    if args.pose_only:
        print("cost per cycle on UR5's pose helix (order 3, both in the same loop, no simulator):")
        print("\n".join(pose_command_cost(300 if args.quick else 1000)))
        print("UR5, all six joints, a pose path (1 kHz, the loop above; noise sigma = 1e-4 rad):")
        print("\n".join(pose_table(args.quick)))
        return

    print(f"cost per cycle on the bundled 3R (order {args.order}, circle at 0.25 m/s, 1 kHz):")
    print("\n".join(command_cost(args.order, 300 if args.quick else 2000)))
    print()
    head = (
        f"{'scenario':<26} {'peer':<10} {'error [m]':>10} {'noisy [m]':>10} {'max tau':>8}   "
        f"{'err/pink':>8} {'noisy/pink':>10} {'tau/pink':>8}  target"
    )
    print("at the default PD gains (pink: task gain 1)")
    print(head)
    print("-" * len(head))
    sweep_off = args.quick or args.no_sweep
    scales = (1.0,) if sweep_off else GAIN_SCALES
    gains_pink = (1.0,) if sweep_off else PINK_GAINS
    sweep, wirings, notes, met, dominated = {}, {}, [], [], []
    for scenario in scenarios(args.quick):
        notes.append(f"  {scenario.name}: {scenario.note}")
        for scale in scales:
            gains = scaled(scenario.gains, scale)
            sweep[(scenario.name, "tracker", scale)] = figures(
                scenario, gains, tracker_policy(scenario, args.order), True
            )
            for g in gains_pink:
                sweep[(scenario.name, f"pink {g:g}", scale)] = figures(scenario, gains, pink_policy(scenario, g), False)
        ours, pink = sweep[(scenario.name, "tracker", 1.0)], sweep[(scenario.name, "pink 1", 1.0)]
        wirings["tracker"], wirings["pink"] = ours["wiring"], pink["wiring"]
        ok = ours["error"] <= pink["error"] and ours["noisy"] <= pink["noisy"] / 3 and ours["torque"] <= pink["torque"]
        met.append(ok)
        beaten_by = [k for k, v in sweep.items() if k[0] == scenario.name and k[1] != "tracker" and dominates(v, ours)]
        dominated.extend(beaten_by)
        for name, r in (("tracker", ours), ("pink", pink)):
            ratios = (
                f"{ours['error'] / pink['error']:>8.3g} {ours['noisy'] / pink['noisy']:>10.3g} "
                f"{ours['torque'] / pink['torque']:>8.3g}  {'met' if ok else 'MISSED'}"
                if name == "tracker"
                else ""
            )
            extra = f"  ({r['message']})" if r["message"] else ""
            print(
                f"{scenario.name:<26} {name:<10} {r['error']:>10.2e} {r['noisy']:>10.2e} {r['torque']:>8.3g}   "
                f"{ratios}{extra}"
            )
    print()
    print(f"target met in {sum(met)} of {len(met)} scenarios")
    if not sweep_off:
        print(
            f"swept pink settings (task gain {', '.join(f'{g:g}' for g in PINK_GAINS)} × PD gains × "
            f"{', '.join(f'{s:g}' for s in GAIN_SCALES)}) that beat tracker's defaults in all three figures: "
            + (", ".join(f"{n} {p} ×{s:g}" for n, p, s in dominated) if dominated else "none")
        )
        print()
        print("the sweep (PD gains × scale; error, noisy error [m], max torque [N m]):")
        for (name, peer, scale), r in sweep.items():
            print(f"  {name:<26} {peer:<9} ×{scale:<5g} {r['error']:.2e} {r['noisy']:.2e} {r['torque']:8.3g}")
    print()
    print("cost per cycle on UR5's pose helix (order 3, both in the same loop, no simulator):")
    print("\n".join(pose_command_cost(300 if args.quick else 1000)))
    print("UR5, all six joints, a pose path (1 kHz, the same loop; noise sigma = 1e-4 rad):")
    print("\n".join(pose_table(args.quick)))
    print()
    print("scenarios:")
    print("\n".join(notes))
    print("wiring (torque = RNEA(q_d, qd_d, qdd_d) + Kp (q_d - q_m) + Kd (qd_d - qd); 3R: Kp = 400, Kd = 40):")
    for name, wiring in wirings.items():
        print(f"  {name}: {wiring}")
    if args.plot:
        print(f"wrote {plot(sweep, args.plot)}")


def plot(sweep: dict, path: str) -> str:
    """Each scenario's noise-free against noisy error for every swept setting, the torque as the
    marker's size, and each peer's Pareto front (the settings no other of the same peer beats)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(k[0] for k in sweep))
    columns = 4
    rows = -(-len(names) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.6 * rows), squeeze=False)
    colours = {"tracker": "tab:blue", "pink 1": "tab:orange", "pink 0.5": "tab:red", "pink 0.2": "tab:purple"}
    for ax, name in zip(axes.ravel(), names, strict=False):
        for peer, colour in colours.items():
            points = [(v, s) for (n, p, s), v in sweep.items() if n == name and p == peer]
            if not points:
                continue
            x = np.array([v["noisy"] for v, _ in points])
            y = np.array([v["error"] for v, _ in points])
            size = 12 + 30 * np.log10(1 + np.array([v["torque"] for v, _ in points]))
            ax.scatter(x, y, s=size, color=colour, alpha=0.7, label=peer)
            front = [i for i, (v, _) in enumerate(points) if not any(dominates(w, v) for w, _ in points)]
            order = sorted(front, key=lambda i: x[i])
            ax.plot(x[order], y[order], color=colour, lw=1)
            if peer == "tracker":
                default = next(i for i, (_, s) in enumerate(points) if s == 1.0)
                ax.scatter([x[default]], [y[default]], s=140, facecolors="none", edgecolors="k", lw=1.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("noisy error [m]")
        ax.set_ylabel("noise-free error [m]")
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle("tracker (blue; circled: defaults) and pink over PD gains x0.25 to x16; marker size: max torque")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
