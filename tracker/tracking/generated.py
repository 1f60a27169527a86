"""Generated paths: where the joint series of order p carries P, and over which λ that is
worth drawing.

The speed ratios of order p give the joint path as a truncated Taylor series in the leading
joint λ,

.. math::  q_p(\\lambda) = q_0 + \\sum_{i=1}^{p} q^{(i)} \\lambda^i / i!,

and the *generated path* is :math:`P(q_p(\\lambda))`: it touches the desired path R(s) to order
p at λ = 0 and leaves it like :math:`|\\lambda|^{p+1}`. It is meaningful only

* while it stays near the desired path: its distance from R stays below a tolerance, a few
  percent of the chain's size (:func:`chain_size`), and
* inside the series' radius of convergence ρ, estimated by the root test on the coefficients
  of a longer series (order p + 4, at least 8) at the same pose:
  :math:`\\rho \\approx \\min_{K/2 \\le i \\le K} |a_i|^{-1/i}`, with :math:`a_i` the largest
  joint (or arc-length) coefficient :math:`q^{(i)}/i!` of order i.

:func:`generated_paths` samples each order over that range (or over a λ grid you give, as the
paper's Figs. 2 and 3 do) and reports each point's distance from the desired path.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import check_order
from ..exceptions import InvalidParameterError
from ..kinematics.chain import Chain
from ..paths import Helix, Path
from .coordination import SpeedRatios, speed_ratios

TOLERANCE = 0.03  # [fraction of the chain's size] distance at which a generated path stops
SPAN = 2.0  # [chain sizes] of arc length each way, at most (a path that never leaves stops there)


@dataclass(frozen=True)
class GeneratedPath:
    """One order's generated path: ``points[k] = P(q(lam[k]))`` [m], ``s[k]`` the closest arc
    length on the desired path and ``error[k]`` the distance from it [m]; ``radius`` the
    estimated radius of convergence of the joint series in λ."""

    order: int
    lam: np.ndarray
    points: np.ndarray
    s: np.ndarray
    error: np.ndarray
    ratios: SpeedRatios
    radius: float


def chain_size(chain: Chain, q: ArrayLike | None = None) -> float:
    """A length scale of the chain [m]: the sum of the distances from joint to joint and from
    the last joint to P (an upper bound on the reach from the first joint), at ``q`` (default
    the reference pose). Scales tolerances, markers and the camera."""
    q = chain.reference_coordinates() if q is None else q
    data = chain.model.createData()
    pin.framesForwardKinematics(chain.model, data, chain.to_pinocchio(q))
    points = [data.oMi[i].translation for i in range(1, chain.model.njoints)]
    points.append(data.oMf[chain.frame_id].translation)
    size = float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))
    return size if size > 1e-9 else 1.0


def convergence_radius(result: SpeedRatios) -> float:
    """Root-test estimate of the radius of convergence in λ of the series in ``result``
    (its joint ratios and arc-length rates), from its upper half of orders; inf when those
    coefficients vanish (a polynomial path)."""
    order = result.order
    fact = np.cumprod(np.arange(1, order + 1, dtype=float))
    others = [j for j in range(len(result.joint_names)) if j != result.leading_index]
    coeffs = np.vstack([result.ratios[others], result.arc_length_rates[None, :]]) / fact
    biggest = np.abs(coeffs).max(axis=0)  # (order,)
    first = max(order // 2, 2)
    estimates = [biggest[i - 1] ** (-1.0 / i) for i in range(first, order + 1) if biggest[i - 1] > 1e-300]
    return float(min(estimates)) if estimates else float("inf")


def distances(path: Path, points: np.ndarray, s_guess: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(closest arc length, distance [m]) of each point from ``path``, searched locally from
    ``s_guess`` (vectorized for helices; point by point, each from the previous answer,
    otherwise)."""
    points = np.asarray(points, dtype=float)
    guess = np.asarray(s_guess, dtype=float)
    if isinstance(path, Helix):
        return path.distances(points, guess)
    s, d = np.empty(len(points)), np.empty(len(points))
    for k, point in enumerate(points):
        near = path.closest(point, s_guess=float(guess[k]) if k == 0 else s[k - 1])
        s[k], d[k] = near.s, near.distance
    return s, d


def _sample(
    chain: Chain, path: Path, result: SpeedRatios, lam: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points = chain.kinematics.positions(result.joint_positions(lam))
    s, err = distances(path, points, result.arc_length(lam))
    return points, s, err


def _reach(chain: Chain, path: Path, result: SpeedRatios, lam_max: float, tol: float, samples: int) -> float:
    """The largest |λ| ≤ lam_max (signed like lam_max) before the path leaves by ``tol``."""
    lam = np.linspace(0.0, lam_max, samples)
    _, _, err = _sample(chain, path, result, lam)
    out = np.flatnonzero(err > tol)
    return float(lam[-1]) if out.size == 0 else float(lam[max(out[0] - 1, 1)])


def generated_paths(
    chain: Chain,
    q0: ArrayLike,
    path: Path,
    orders: Sequence[int] = (1, 2, 3),
    leading: str | int | None = None,
    lam: ArrayLike | None = None,
    tolerance: float | None = None,
    samples: int = 400,
    ratios: Callable[[int, str | int | None], SpeedRatios] | None = None,
) -> dict[int, GeneratedPath]:
    """The generated path of each order in ``orders``, as :class:`GeneratedPath` by order.

    With ``lam`` (an array of λ [rad or m]) every order is sampled there. Without it, each
    order is drawn from λ = 0 each way until it leaves the desired path by ``tolerance`` [m]
    (default 3 % of :func:`chain_size`), stays within the series' radius of convergence
    (:func:`convergence_radius`) and within 2 chain sizes of arc length, then sampled at
    ``samples`` evenly spaced λ over that range (smooth at any zoom the camera frames).
    All orders use the leading joint of order 1 (``leading`` when given). ``ratios(order,
    leading)`` gives the speed ratios of an order (default :func:`tracker.speed_ratios` on
    ``path``; a six-joint chain's pose ratios, :func:`tracker.pose.pose_speed_ratios`, draw where
    its joint series carries P).
    """
    orders = sorted({check_order(p) for p in orders})
    if not orders:
        raise InvalidParameterError("orders must name at least one order >= 1, got none")
    if int(samples) < 8:
        raise InvalidParameterError(f"samples must be at least 8, got {samples!r}")
    q0 = chain.check_q(q0, "q0")
    if ratios is None:

        def ratios(order: int, leading: str | int | None) -> SpeedRatios:
            return speed_ratios(chain, q0, path, order, leading=leading)

    first = ratios(1, leading)
    leading = first.leading
    out = {}
    if lam is not None:
        lam = np.ravel(np.asarray(lam, dtype=float))
        if lam.size == 0 or not np.all(np.isfinite(lam)):
            raise InvalidParameterError(f"lam must be finite numbers [rad or m], got {lam!r}")
        for p in orders:
            result = ratios(p, leading)
            points, s, err = _sample(chain, path, result, lam)
            out[p] = GeneratedPath(p, lam, points, s, err, result, np.inf)
        return out

    size = chain_size(chain, q0)
    tol = TOLERANCE * size if tolerance is None else float(tolerance)
    if not np.isfinite(tol) or tol <= 0:
        raise InvalidParameterError(f"tolerance must be a positive distance [m], got {tolerance!r}")
    long = ratios(max(orders[-1] + 4, 8), leading)
    radius = convergence_radius(long)
    rate = max(abs(first.arc_length_rates[0]), 1e-9)  # ds/dλ at λ = 0
    lam_max = min(0.95 * radius, SPAN * size / rate)
    for p in orders:
        result = ratios(p, leading)
        lo = _reach(chain, path, result, -lam_max, tol, samples)
        hi = _reach(chain, path, result, lam_max, tol, samples)
        lam_p = np.linspace(lo, hi, samples)
        points, s, err = _sample(chain, path, result, lam_p)
        out[p] = GeneratedPath(p, lam_p, points, s, err, result, radius)
    return out
