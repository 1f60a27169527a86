"""Speed laws: the clock that says where along the path the robot should be, s(t), and how fast.

A :class:`SpeedLaw` gives [s, ṡ, s̈] at time t; :class:`RampedSpeed` is the usual one (from rest
to a speed, C¹ in ṡ); any function s(t) written with Python arithmetic and numpy functions is
one too (:func:`as_speed_law` differentiates it on a Taylor jet), and
:class:`tracker.timing.optimal.OptimalSpeed` is the time-optimal law within the robot's limits. The
controller (:mod:`tracker.control.controller`), the simulator (:mod:`tracker.control.simulation`) and optimal
timing all take one; this module knows nothing of them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..checks import MAX_ORDER
from ..exceptions import InvalidParameterError, SpeedLawError
from ..kinematics.jets import Jet, factorials

__all__ = ["RampedSpeed", "SpeedLaw", "as_speed_law"]


class SpeedLaw:
    """A clock for the path: ``rates(t)`` → [s, ṡ, s̈] at time t [m, m/s, m/s²], and
    ``series(t, order)`` → the normalized coefficients c_k = s⁽ᵏ⁾(t)/k! of s(t + δ) = Σ c_k δᵏ,
    k = 0 … order (what timing needs past s̈), up to ``max_order``."""

    max_order = 2  # the highest time derivative a law gives (rates only, unless series is written)

    def rates(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def series(self, t: float, order: int) -> np.ndarray:
        if order > self.max_order:
            raise SpeedLawError(
                f"{type(self).__name__} gives s(t) and its first {self.max_order} time derivatives; order {order} "
                f"needs more: lower the order, or pass a function s(t) (differentiated on a Taylor jet)"
            )
        return _finite(np.asarray(self.rates(float(t)), dtype=float)[: order + 1] / factorials(order + 1), t, order)

    def __call__(self, t: float) -> float:
        return float(self.rates(t)[0])


def _finite(coefficients: np.ndarray, t: float, order: int) -> np.ndarray:
    if coefficients.shape != (order + 1,) or not np.all(np.isfinite(coefficients)):
        raise SpeedLawError(
            f"the speed law s(t) and its first {order} time derivatives must be finite at t = {t:g} s, got "
            f"{np.asarray(coefficients).tolist()}"
        )
    return coefficients


class RampedSpeed(SpeedLaw):
    """From rest to ``speed`` [m/s] over ``ramp_time`` [s], then constant:

    .. math::  \\dot s(t) = v\\,\\tfrac12\\big(1 - \\cos(\\pi t/T_0)\\big) \\ (t < T_0), \\qquad
               s(t) = s_0 + \\tfrac v2\\big(t - \\tfrac{T_0}{\\pi}\\sin(\\pi t/T_0)\\big),

    then s(t) = s_0 + v (t − T_0/2): C¹ in ṡ, so the command starts without a jerk in force. Times
    before 0 are at rest at s_0. A constant speed from t = 0 would ask for an infinite acceleration."""

    def __init__(self, speed: float, ramp_time: float = 1.0, s0: float = 0.0):
        try:
            self.speed, self.ramp_time, self.s0 = float(speed), float(ramp_time), float(s0)
        except (TypeError, ValueError) as e:
            raise InvalidParameterError(
                f"speed [m/s], ramp_time [s] and s0 [m] must be numbers, got {speed!r}, {ramp_time!r}, {s0!r}"
            ) from e
        if not (np.isfinite(self.speed) and np.isfinite(self.s0)):
            raise InvalidParameterError(f"speed and s0 must be finite, got {speed!r}, {s0!r}")
        if not (np.isfinite(self.ramp_time) and self.ramp_time > 0):
            raise InvalidParameterError(f"ramp_time must be a finite time > 0 [s], got {ramp_time!r}")

    def rates(self, t: float) -> np.ndarray:
        v, t0 = self.speed, self.ramp_time
        if t <= 0:
            return np.array([self.s0, 0.0, 0.0])
        if t < t0:
            w = np.pi / t0
            return np.array(
                [
                    self.s0 + 0.5 * v * (t - np.sin(w * t) / w),
                    0.5 * v * (1 - np.cos(w * t)),
                    0.5 * v * w * np.sin(w * t),
                ]
            )
        return np.array([self.s0 + v * (t - 0.5 * t0), v, 0.0])

    max_order = MAX_ORDER

    def series(self, t: float, order: int) -> np.ndarray:
        """On the ramp, s⁽ᵐ⁾(t) = −(v/2) w^(m−1) cos(w t + (m−1)π/2) for m ≥ 2 (w = π/T_0); off it,
        the derivatives past ṡ vanish."""
        t = float(t)
        out = np.zeros(order + 1)
        out[: min(order, 2) + 1] = self.rates(t)[: order + 1]
        if 0.0 < t < self.ramp_time:
            w = np.pi / self.ramp_time
            for m in range(3, order + 1):
                out[m] = -0.5 * self.speed * w ** (m - 1) * np.cos(w * t + (m - 1) * np.pi / 2)
        return _finite(out / factorials(order + 1), t, order)


class _JetSpeedLaw(SpeedLaw):
    """A function s(t) as a law: its rates and series from one evaluation on a Taylor jet."""

    max_order = MAX_ORDER

    def __init__(self, function: Callable):
        self.function = function

    def series(self, t: float, order: int) -> np.ndarray:
        with np.errstate(all="ignore"):  # checked finite below
            value = self.function(Jet.variable(float(t), order))
        if isinstance(value, Jet):
            return _finite(np.asarray(value.c, dtype=float), t, order)
        out = np.zeros(order + 1)
        try:
            out[0] = float(value)
        except (TypeError, ValueError) as e:
            raise SpeedLawError(f"the speed law s(t) must return a number [m], got {value!r:.80} at t = {t:g}") from e
        return _finite(out, t, order)

    def rates(self, t: float) -> np.ndarray:
        value = self.function(Jet.variable(float(t), 2))
        if isinstance(value, Jet):
            return value.c * factorials(3)
        return np.array([float(value), 0.0, 0.0])


def as_speed_law(law: SpeedLaw | Callable[[Jet], Jet]) -> SpeedLaw:
    """A :class:`SpeedLaw` as is, or a function s(t) written with Python arithmetic and numpy
    functions (as :func:`tracker.timing.timed.constant_speed`), differentiated on a Taylor jet."""
    if isinstance(law, SpeedLaw):
        return law
    if callable(law):
        return _JetSpeedLaw(law)
    raise InvalidParameterError(
        f"speed_law must be a SpeedLaw (e.g. RampedSpeed(0.25)) or a function s(t) [m], got {law!r}"
    )
