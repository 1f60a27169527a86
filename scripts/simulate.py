#!/usr/bin/env python3
"""6. The controller in a physics simulator: tracker's online step beside pink's differential IK.

    python scripts/simulate.py                      # every scenario, with and without noise
    python scripts/simulate.py --quick              # the 3R's regular circle only, 1 s
    python scripts/simulate.py --html sim.html      # also the simulated motion as a Meshcat page

MuJoCo integrates the robot (1 kHz, RK4); every cycle each policy gets the measured joints
(σ = 1e-4 rad of Gaussian noise in the noisy rows, the same seed for every policy) and returns
(q_d, q̇_d, q̈_d); the torque is Pinocchio's RNEA(q_d, q̇_d, q̈_d) + Kp (q_d − q_m) + Kd (q̇_d − q̇).
The policies (their wiring is printed beside the table):

  tracker        Controller: q_d from the speed-ratio step taken at the measured pose along the
                 path that rejoins R at s(t + dt); q̇_d, q̈_d the path's own rates at q_d.
  tracker/step   the same q_d and q̈_d, with q̇_d = (q_d − q_m)/dt (pink's velocity wiring).
  pink           pink FrameTask at R(s(t + dt)), v = solve_ik(...), q_d = q_m + v dt, q̇_d = v,
                 q̈_d = (v − v_prev)/dt.

Columns: the largest distance of the simulated point from the path over the run and after the
speed ramp (t ≥ 1 s), the largest torque and torque change between cycles, the policy's median
time per call, and the max error relative to pink's in the same row group.
"""

from __future__ import annotations

import argparse
import time
import timeit
from dataclasses import dataclass

import numpy as np

import tracker as tk
from tracker.controller import Controller, RampedSpeed
from tracker.optimal import optimal_timing
from tracker.simulation import PinkPolicy, Simulation, StepVelocity, inertia_scaled_gains
from tracker.trajectory import smooth

ROBOT = "robots/spatial_3r.urdf"
UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
RAMP = 1.0  # [s] the speed law's ramp from rest


@dataclass
class Scenario:
    name: str
    chain: tk.Chain
    path: tk.Path
    q_start: np.ndarray
    law: object  # a speed law: RampedSpeed or toppra's OptimalSpeed
    duration: float
    gains: tuple
    note: str


def straight_elbow():
    return np.radians([40.0, 10.0, 0.0])  # joint3 = 0: the 3R's Jacobian has rank 2


def scenarios(quick: bool) -> list[Scenario]:
    chain = tk.load_chain(ROBOT)
    q0 = np.radians([40.0, 10.0, 70.0])
    p0 = chain.position(q0)
    circle = tk.Circle(p0 + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    out = [
        Scenario(
            "3R regular",
            chain,
            circle,
            q0,
            RampedSpeed(0.25, RAMP),
            1.0 if quick else 2.0,
            (400.0, 40.0),
            "circle r = 0.5 m through q = (40, 10, 70) deg, 0.25 m/s",
        )
    ]
    if quick:
        return out
    # from the straight elbow along a tangent half outside the Jacobian's range (the paper's case)
    q_s = straight_elbow()
    p_s, jac = chain.position(q_s), chain.jacobian(q_s)
    tangent = -p_s / np.linalg.norm(p_s) + jac[:, 0] / np.linalg.norm(jac[:, 0])
    line = tk.Line(p_s, tangent / np.linalg.norm(tangent), length=0.5)
    out.append(
        Scenario(
            "3R singular start",
            chain,
            line,
            q_s,
            RampedSpeed(0.25, RAMP),
            1.5,
            (400.0, 40.0),
            "line from the straight elbow, tangent 45 deg off the reachable directions, 0.25 m/s",
        )
    )
    # through the straight elbow: a circle inside the workspace sphere touching it there
    n = np.array([-np.sin(q_s[0]), np.cos(q_s[0]), 0.0])
    touching = tk.Circle(0.6 * p_s, 1.0, normal=n, start=p_s / np.linalg.norm(p_s))
    back = tk.track(chain, q_s, touching, 3, None, 1e-6, length=0.25, direction=-1)
    out.append(
        Scenario(
            "3R through singular",
            chain,
            touching,
            back.q[-1],
            RampedSpeed(0.25, RAMP, s0=back.s[-1]),
            2.0,
            (400.0, 40.0),
            "circle r = 1 m touching the workspace sphere at the straight elbow, reached at t = 1.5 s",
        )
    )
    # the same circle at the fastest speed law within 2 rad/s (the URDF's) and 2 rad/s² (toppra)
    run = tk.track(chain, q0, circle, 3, None, 1e-4, length=1.0)
    optimal = optimal_timing(chain, smooth(run, chain, circle), 2.0)
    out.append(
        Scenario(
            "3R regular, optimal",
            chain,
            circle,
            q0,
            optimal.speed,
            optimal.duration + 0.1,
            (400.0, 40.0),
            f"the same circle, 1 m in {optimal.duration:.3f} s: toppra's fastest law within the URDF's "
            "2 rad/s and 2 rad/s²",
        )
    )
    ur5 = tk.load_chain("ur5", joints=UR5_JOINTS)
    q_u = np.array([0.3, -1.0, 1.2])
    p_u = ur5.position(q_u)
    out.append(
        Scenario(
            "ur5[:3] regular",
            ur5,
            tk.Circle(p_u + np.array([0.0, 0.0, -0.1]), 0.1, normal=(1, 0, 0), start=(0, 0, 1)),
            q_u,
            RampedSpeed(0.1, RAMP),
            2.0,
            inertia_scaled_gains(ur5, q_u, 20.0, 1.0),
            "circle r = 0.1 m, 0.1 m/s; wrist held by the PD; gains w = 20 rad/s, zeta = 1 per joint",
        )
    )
    return out


def policies(scenario: Scenario, order: int) -> list[tuple[str, object]]:
    chain, path, law = scenario.chain, scenario.path, scenario.law
    return [
        ("tracker", Controller(chain, path, order, 0.05, law)),
        ("tracker/step", StepVelocity(Controller(chain, path, order, 0.05, law))),
        ("pink", PinkPolicy(chain, path, law)),
    ]


def benchmark(order_list) -> list[str]:
    """Time of one Controller.command on the 3R mid-run (after 1.5 s of a kinematic loop): the
    median wall time and the least CPU time of this thread (the machine may be shared)."""
    chain = tk.load_chain(ROBOT)
    q0 = np.radians([40.0, 10.0, 70.0])
    circle = tk.Circle(chain.position(q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    lines = []
    for order in order_list:
        controller = Controller(chain, circle, order, 0.05, RampedSpeed(0.25, RAMP))
        q, dt = q0.copy(), 1e-3
        for k in range(1500):
            q = controller.command(q, k * dt, dt).q
        t = 1500 * dt
        wall = timeit.repeat(lambda: controller.command(q, t, dt), number=200, repeat=7)
        cpu = timeit.repeat(lambda: controller.command(q, t, dt), number=200, repeat=7, timer=time.thread_time)
        lines.append(
            f"  order {order}: {np.median(wall) / 200 * 1e6:6.1f} µs per call (median wall time), "
            f"{min(cpu) / 200 * 1e6:6.1f} µs of CPU"
        )
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--order", type=int, default=3, help="order of tracker's speed ratios")
    parser.add_argument("--noise", type=float, default=1e-4, help="[rad] sensor noise of the noisy rows")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="the 3R's regular circle only, 1 s")
    parser.add_argument("--html", help="write the simulated motion of the first scenario (tracker) as a Meshcat page")
    args = parser.parse_args(argv)

    print("Controller.command on the bundled 3R (circle, 0.25 m/s), a 1 kHz loop needs <= 1000 µs, target 200 µs:")
    print("\n".join(benchmark([args.order] if args.quick else [2, 3, 4])))
    head = (
        f"{'scenario':<20} {'noise':>6} {'policy':<13} {'max err [m]':>11} {'t>=1s [m]':>10} {'max tau':>8} "
        f"{'d tau':>8} {'µs/call':>7} {'vs pink':>8}"
    )
    print()
    print(head)
    print("-" * len(head))
    wirings, notes, first = {}, [], None
    for scenario in scenarios(args.quick):
        notes.append(f"  {scenario.name}: {scenario.note}")
        sim = Simulation(scenario.chain, 1e-3, *scenario.gains)
        for noise in (0.0, args.noise):
            rows = []
            for name, policy in policies(scenario, args.order):
                result = sim.run(
                    policy,
                    scenario.path,
                    scenario.q_start,
                    scenario.duration,
                    noise=noise,
                    seed=args.seed,
                    name=name,
                    velocity=name != "pink",
                )
                wirings[name] = result.wiring
                rows.append((name, result))
                if first is None and name == "tracker":
                    first = (scenario, result)
            pink = dict(rows)["pink"].max_error
            for name, r in rows:
                lost = f"  ({r.message})" if r.message else ""
                after = r.max_error_after(RAMP) if r.times[-1] >= RAMP else float("nan")
                print(
                    f"{scenario.name:<20} {noise:>6.0e} {name:<13} {r.max_error:>11.2e} {after:>10.2e} "
                    f"{r.max_torque:>8.3g} {r.torque_step():>8.3g} {np.median(r.call_us):>7.0f} "
                    f"{r.max_error / pink:>8.3g}{lost}"
                )
        print()
    print("scenarios:")
    print("\n".join(notes))
    print("wiring (torque = RNEA(q_d, qd_d, qdd_d) + Kp (q_d - q_m) + Kd (qd_d - qd); 3R: Kp = 400, Kd = 40):")
    for name, wiring in wirings.items():
        print(f"  {name}: {wiring}")
    if args.html and first is not None:
        from tracker import view

        scenario, result = first
        scene = view.open_scene(scenario.chain, result.q[0])
        s = np.linspace(result.s.min(), result.s.max(), 400)
        scene.add_path("desired", scenario.path.positions(s), view.DESIRED_COLOR)
        scene.add_path("simulated", result.points[::10], 0x808080, size=view.POINT_SIZE * 0.5)
        scene.animate(result.q)
        print(f"wrote {scene.save_html(args.html)}")


if __name__ == "__main__":
    main()
