"""Time-optimal timing of a smooth joint path under joint limits, by toppra.

Along a joint path q(s) (:class:`tracker.timing.trajectory.SmoothTrajectory`) the joint rates are
q̇ = q'(s) ṡ and q̈ = q''(s) ṡ² + q'(s) s̈, linear in x = ṡ² and u = s̈ (ẋ = 2u ṡ, i.e. dx/ds = 2u).
Velocity limits |q̇_i| ≤ v_i bound x pointwise, acceleration limits |q̈_i| ≤ a_i and torque
limits |τ_i| ≤ τ̄_i, with

.. math::  \\tau = M(q)\\, q'' x + M(q)\\, q' u + C(q, q')\\, x + g(q)
           = \\mathrm{RNEA}(q, q'\\sqrt x, q'' x + q' u)

(Pinocchio's inverse dynamics, from the URDF's inertias), are linear in (u, x): the fastest
x(s) is a sequence of small linear programs along a grid of s — TOPP-RA (Pham and Pham, 2018),
computed by the ``toppra`` library. Between grid points the acceleration s̈ is constant, so
s(t) is piecewise quadratic (:class:`OptimalSpeed`, a speed law the :mod:`tracker.control.controller`
and :func:`tracker.timing.trajectory.SmoothTrajectory.timed` accept).

**Between grid points.** toppra keeps the limits at its grid points only (velocity and torque
at each point; acceleration, and torque here too, at both ends of each interval with the
interval's s̈). Inside an interval x(s) = ṡ_i² + 2 s̈_i (s − s_i) is linear while q′(s), q″(s)
and the dynamics are not, so q̇, q̈ and τ can overshoot there (by 0.3–1.1 % in acceleration on
ur5, baxter and xarm7, 14–25 % in torque with toppra's default collocation of torque). So the
motion is checked densely after the solve: q̇ = q′ṡ, q̈ = q″x + q′s̈ and τ = RNEA(q, q̇, q̈),
exactly, at :data:`DENSE` + 1 points of every interval (both ends with the interval's own s̈)
and at the knots of q(s) (q''' jumps there, so q̈ and τ have a kink: a maximum that 33 samples
missed by 2.6e-4 on ur5). Where joint j's largest share r_j of its limit L_j is over 1 − SLACK
(toppra's active limits sit at 1 at the grid points), the limit handed to toppra is scaled by
1/(r_j (1 + MARGIN)) and the problem solved again, up to :data:`MAX_RESOLVES` times (one is
usual; the motion is then about 0.1 % slower than toppra's own). The shares of the returned
motion are ``OptimalTiming.shares`` (every one ≤ 1 − SLACK), the scales ``OptimalTiming.margins``.

``toppra`` is optional: install ``tracker[sim]``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import check_finite
from ..exceptions import InvalidParameterError, TimingInfeasibleError
from ..kinematics.chain import Chain
from .speed import SpeedLaw
from .trajectory import SmoothTrajectory, TimedTrajectory

DEFAULT_GRID = 400  # grid points along the path
DENSE = 32  # samples of every grid interval in the check between grid points
MAX_RESOLVES = 8  # solves with tightened limits after the first
MARGIN = 1e-3  # extra tightening of a limit found reached or exceeded between grid points
SLACK = 1e-4  # a motion is accepted with every dense share <= 1 - SLACK (what 33 samples cannot resolve)
InverseDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]  # τ(q, q̇, q̈)

__all__ = ["OptimalSpeed", "OptimalTiming", "TimingInfeasibleError", "optimal_timing"]


def _toppra() -> ModuleType:
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError("toppra not found, try `pip install tracker[sim]`") from e
    return toppra


class OptimalSpeed(SpeedLaw):
    """s(t) with constant s̈ between grid points: from (s_i, ṡ_i), s̈_i = (ṡ_{i+1}² − ṡ_i²)/(2Δs_i),
    t_{i+1} = t_i + 2Δs_i/(ṡ_i + ṡ_{i+1}). At rest before 0 and after the end."""

    def __init__(self, s: np.ndarray, sd: np.ndarray, s0: float = 0.0, direction: float = 1.0):
        self.grid, self.sd = np.asarray(s, dtype=float), np.maximum(np.asarray(sd, dtype=float), 0.0)
        ds = np.diff(self.grid)
        self.sdd = (self.sd[1:] ** 2 - self.sd[:-1] ** 2) / (2.0 * ds)
        self.t = np.concatenate([[0.0], np.cumsum(2.0 * ds / np.maximum(self.sd[:-1] + self.sd[1:], 1e-300))])
        self.s0, self.direction = float(s0), float(direction)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def rates(self, t: float) -> np.ndarray:
        """[s, ṡ, s̈] at time t [m, m/s, m/s²] (s is the path's own arc length); t a finite number [s]."""
        t = check_finite(t, "t", "s")
        if t <= 0.0:
            u, v, a = self.grid[0], self.sd[0], 0.0
        elif t >= self.t[-1]:
            u, v, a = self.grid[-1], self.sd[-1], 0.0
        else:
            i = int(np.searchsorted(self.t, t, side="right") - 1)
            tau = t - self.t[i]
            a = self.sdd[i]
            u, v = self.grid[i] + self.sd[i] * tau + 0.5 * a * tau**2, self.sd[i] + a * tau
        d = self.direction
        return np.array([self.s0 + d * u, d * v, d * a])


@dataclass(frozen=True)
class OptimalTiming:
    """The fastest timing: ``speed`` (an :class:`OptimalSpeed`), its ``duration`` [s], the limits
    kept (``velocity_limits``, ``acceleration_limits``, ``torque_limits`` or None, each (n,)) and
    the ``trajectory`` timed. ``shares`` holds, for "velocity", "acceleration" and "torque", each
    joint's largest |q̇|, |q̈| or |τ| over the dense check as a share of its limit (≤ 1);
    ``margins`` the scales of the limits handed to toppra to keep them between grid points, and
    ``resolves`` how many solves that took after the first."""

    speed: OptimalSpeed
    trajectory: SmoothTrajectory
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    torque_limits: np.ndarray | None
    shares: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)
    resolves: int = 0

    @property
    def duration(self) -> float:
        return self.speed.duration

    def sample(self, times: ArrayLike) -> TimedTrajectory:
        """q, q̇, q̈ at ``times`` (:meth:`SmoothTrajectory.timed` with the optimal speed law)."""
        return self.trajectory.timed(self.speed, times)


def _limits(value: object, name: str, n: int, unit: str) -> np.ndarray:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be one number or {n} numbers [{unit}], got {value!r}") from e
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise InvalidParameterError(f"{name} must be finite and > 0 [{unit}], got {value!r}")
    return arr


class _ToppraPath:
    """The smooth path in its progress u = d (s − s0) ∈ [0, L], as toppra's geometric path."""

    def __init__(self, trajectory: SmoothTrajectory):
        self.trajectory = trajectory
        self.length = trajectory.length

    def __call__(self, u: ArrayLike, order: int = 0) -> np.ndarray:
        tr = self.trajectory
        scalar = np.isscalar(u)
        s = tr.s0 + tr.direction * np.atleast_1d(np.asarray(u, dtype=float))
        out = tr.derivatives(s, order)[order] * tr.direction**order
        return out[0] if scalar else out

    @property
    def dof(self) -> int:
        return self.trajectory.n_joints

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    @property
    def waypoints(self) -> None:
        return None

    def eval(self, u: ArrayLike) -> np.ndarray:
        return self(u, 0)

    def evald(self, u: ArrayLike) -> np.ndarray:
        return self(u, 1)

    def evaldd(self, u: ArrayLike) -> np.ndarray:
        return self(u, 2)


def optimal_timing(
    chain: Chain,
    trajectory: SmoothTrajectory,
    acceleration_limits: ArrayLike,
    *,
    velocity_limits: ArrayLike | None = None,
    torque_limits: ArrayLike | str | None = None,
    grid: int = DEFAULT_GRID,
    start_speed: float = 0.0,
    end_speed: float = 0.0,
) -> OptimalTiming:
    """The fastest speed law along ``trajectory`` (module docstring), within every limit at every
    point of the path, between toppra's grid points too.

    ``acceleration_limits`` [rad/s²] (one number or one per joint); ``velocity_limits`` [rad/s]
    default to the URDF's; ``torque_limits`` [N m]: None (no torque limit), "urdf" (the URDF's
    effort limits) or numbers — they need the URDF's inertias (Pinocchio's RNEA, gravity
    included, locked joints at their reference). ``start_speed``/``end_speed`` [m/s] the path
    speed ṡ at the ends (default: from rest to rest); ``grid`` the number of grid points."""
    ta = _toppra()
    if not isinstance(trajectory, SmoothTrajectory):
        raise InvalidParameterError(
            "trajectory must be a SmoothTrajectory (tracker.timing.trajectory.smooth(run)), "
            f"got {type(trajectory).__name__}",
            "trajectory",
            trajectory,
        )
    n = chain.n_joints
    if trajectory.n_joints != n:
        raise InvalidParameterError(
            f"the trajectory has {trajectory.n_joints} joints, the chain {n}: time it with its own chain"
        )
    model = chain.model
    idx_v = [model.joints[i + 1].idx_v for i in range(n)]
    if velocity_limits is None:
        velocity_limits = np.asarray(model.velocityLimit)[idx_v]
    vel = _limits(velocity_limits, "velocity_limits", n, "rad/s")
    acc = _limits(acceleration_limits, "acceleration_limits", n, "rad/s²")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 3:
        raise InvalidParameterError(f"grid must be a whole number >= 3 (grid points along the path), got {grid!r}")
    speeds = []
    for name, v in (("start_speed", start_speed), ("end_speed", end_speed)):
        ok = not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))
        if not (ok and np.isfinite(v) and v >= 0):
            raise InvalidParameterError(
                f"{name} must be a finite path speed >= 0 [m/s] (a number), got {v!r:.80}", name, v
            )
        speeds.append(float(v))
    path = _ToppraPath(trajectory)
    torque, inverse_dynamics = None, None
    if torque_limits is not None:
        if isinstance(torque_limits, str):
            if torque_limits != "urdf":
                raise InvalidParameterError(
                    f"torque_limits must be None, 'urdf' or numbers [N m], got {torque_limits!r}"
                )
            torque_limits = np.asarray(model.effortLimit)[idx_v]
        torque = _limits(torque_limits, "torque_limits", n, "N m")
        if sum(model.inertias[i].mass for i in range(1, model.njoints)) <= 0:
            raise InvalidParameterError("torque_limits need the URDF's inertias; this chain has no mass")
        data = model.createData()

        def inverse_dynamics(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
            return pin.rnea(model, data, chain.to_pinocchio(q), qd, qdd).copy()

    gridpoints = np.linspace(0.0, path.length, int(grid))
    limits = {"velocity": vel, "acceleration": acc}
    if torque is not None:
        limits["torque"] = torque
    margins = {kind: np.ones(n) for kind in limits}
    for resolve in range(MAX_RESOLVES + 1):
        scaled = {kind: limits[kind] * margins[kind] for kind in limits}
        constraints = [
            ta.constraint.JointVelocityConstraint(np.stack([-scaled["velocity"], scaled["velocity"]], axis=1)),
            ta.constraint.JointAccelerationConstraint(
                np.stack([-scaled["acceleration"], scaled["acceleration"]], axis=1)
            ),
        ]
        if torque is not None:
            constraints.append(
                ta.constraint.JointTorqueConstraint(
                    inverse_dynamics,
                    np.stack([-scaled["torque"], scaled["torque"]], axis=1),
                    np.zeros(n),
                    discretization_scheme=ta.constraint.DiscretizationType.Interpolation,
                )
            )
        instance = ta.algorithm.TOPPRA(constraints, path, gridpoints=gridpoints)
        instance.compute_parameterization(speeds[0], speeds[1])
        data_ = instance.problem_data
        if data_.sd_vec is None or not np.all(np.isfinite(data_.sd_vec)):
            raise TimingInfeasibleError(
                f"no speed law keeps the limits along this path (toppra: {data_.return_code}); velocity "
                f"{vel.tolist()} rad/s, acceleration {acc.tolist()} rad/s², torque "
                f"{None if torque is None else torque.tolist()} N m"
                + (
                    " — the torque limits may be below what holding the robot against gravity needs"
                    if torque is not None
                    else ""
                )
                + (
                    f" (handed to toppra {resolve} times tightened, to keep them between its grid points: "
                    f"scales { ({k: np.round(m, 4).tolist() for k, m in margins.items()}) }; a finer grid needs less)"
                    if resolve
                    else ""
                )
            )
        speed = OptimalSpeed(gridpoints, data_.sd_vec, trajectory.s0, trajectory.direction)
        shares = dense_shares(chain, trajectory, speed, limits, inverse_dynamics)
        if all(np.all(shares[kind] <= 1.0 - SLACK) for kind in limits):
            return OptimalTiming(speed, trajectory, vel, acc, torque, shares, margins, resolve)
        for kind in limits:
            over = shares[kind] > 1.0 - SLACK
            margins[kind][over] /= shares[kind][over] * (1.0 + MARGIN)
    worst = {kind: float(shares[kind].max()) for kind in limits}
    raise TimingInfeasibleError(
        f"the fastest motion toppra finds keeps the limits at its {grid} grid points but not between them "
        f"after {MAX_RESOLVES} solves with tightened limits (largest shares of the limits {worst}): use a "
        "finer grid"
    )


def dense_shares(
    chain: Chain,
    trajectory: SmoothTrajectory,
    speed: OptimalSpeed,
    limits: dict,
    inverse_dynamics: InverseDynamics | None = None,
    dense: int = DENSE,
) -> dict:
    """Each joint's largest |q̇|, |q̈| (and |τ|) as a share of its limit, over ``dense`` + 1 points of
    every grid interval, both ends with the interval's own s̈, and at the curve's knots (q''' jumps
    there, so q̈ and τ have a kink): a dict of (n,) (module docstring)."""
    g = speed.grid
    fractions = np.linspace(0.0, 1.0, dense + 1)
    interval = np.repeat(np.arange(len(g) - 1), dense + 1)
    u = np.minimum((g[:-1, None] + np.diff(g)[:, None] * fractions[None, :]).ravel(), g[-1])
    # the curve's knots too: q''' jumps there, so q̈ and τ have a kink, a maximum samples would miss
    knots = np.clip(trajectory.knots, g[0], g[-1])
    interval = np.concatenate([interval, np.clip(np.searchsorted(g, knots, side="right") - 1, 0, len(g) - 2)])
    u = np.concatenate([u, knots])
    sdd = speed.sdd[interval]
    x = np.maximum(speed.sd[interval] ** 2 + 2.0 * sdd * (u - g[interval]), 0.0)
    d = trajectory.derivatives(trajectory.s0 + trajectory.direction * u, 2)
    q, q_u, q_uu = d[0], d[1] * trajectory.direction, d[2]
    qd = q_u * np.sqrt(x)[:, None]
    qdd = q_uu * x[:, None] + q_u * sdd[:, None]
    out = {
        "velocity": np.abs(qd).max(axis=0) / limits["velocity"],
        "acceleration": np.abs(qdd).max(axis=0) / limits["acceleration"],
    }
    if "torque" in limits:
        # limits with "torque" come with their inverse dynamics (optimal_timing passes both): not None here
        tau = np.array([inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd, strict=True)])  # type: ignore[misc]
        out["torque"] = np.abs(tau).max(axis=0) / limits["torque"]
    return out
