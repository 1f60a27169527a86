"""The time-based baseline: resolved-rate tracking by Jacobian inversion.

With the same number of steps as a geometric run, resolved-rate control moves the joints by
Δq_k = J⁺(q_k) (R(s_{k+1}) − P(q_k)) towards the next point of the desired path (full
position feedback, ``feedback=1``: one Newton step of inverse kinematics per point), or by
Δq_k = J⁺(q_k) R'(s_k) Δs (``feedback=0``: the open-loop rate, integrated by Euler). At a
singular pose J⁺ keeps only the feasible component of the commanded motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..kinematics.chain import Chain
from ..paths import Path


@dataclass(frozen=True)
class BaselineResult:
    """Poses ``q``, points, the arc length aimed at and the distance from the path [m]."""

    q: np.ndarray
    points: np.ndarray
    s: np.ndarray
    errors: np.ndarray

    @property
    def max_error(self) -> float:
        return float(np.max(self.errors))


def resolved_rate(
    chain: Chain, q_start: ArrayLike, path: Path, n_steps: int, length: float, feedback: float = 1.0, direction: int = 1
) -> BaselineResult:
    """Resolved-rate tracking of ``length`` [m] of ``path`` in ``n_steps`` equal arc-length steps."""
    q = chain.check_q(q_start, "q_start")
    s0 = path.closest(chain.position(q)).s
    ds = direction * float(length) / int(n_steps)
    qs, points, ss, errors = [q], [chain.position(q)], [s0], [0.0]
    for k in range(int(n_steps)):
        s_k, s_next = s0 + k * ds, s0 + (k + 1) * ds
        point = points[-1]
        tangent = path.derivatives(s_k, 1)[1]
        command = tangent * ds + feedback * (path.position(s_next) - point - tangent * ds)
        q = q + np.linalg.pinv(chain.jacobian(q)) @ command
        point = chain.position(q)
        qs.append(q)
        points.append(point)
        ss.append(s_next)
        errors.append(path.closest(point, s_guess=s_next).distance)
    return BaselineResult(np.array(qs), np.array(points), np.array(ss), np.array(errors))
