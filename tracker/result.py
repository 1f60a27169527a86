"""The result of a tracked run: poses, errors, the series used at each step, why it stopped."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .files import atomic_write

STOP_REASONS = ("end of path", "joint limit", "unreachable", "error limit", "max steps", "interrupted")
_ARRAYS = ("q", "points", "s", "errors", "leading", "lambdas", "ratios", "arc_length_rates", "max_ratios")


@dataclass
class TrackResult:
    """A tracked joint path. Arrays have one row per pose (``steps + 1``) or per step.

    Per pose: ``q`` joint coordinates, ``points`` P [m], ``s`` arc length of P's closest point
    on the desired path [m], ``errors`` the distance from P to the desired path [m] (every one
    ≤ ``error_limit``). Per step: ``leading`` (index of the leading joint), ``lambdas`` (signed
    step of the leading joint [rad or m]), ``ratios`` (n, order) and ``arc_length_rates``
    (order,) of the series used, ``max_ratios`` the largest first-order speed ratio in
    length-scaled units (see :mod:`tracker.leading`). ``step`` is the fixed step, or None when
    the steps were chosen from the error law; ``retries`` counts the steps measured over the
    limit and shrunk. ``stop_reason`` is one of :data:`STOP_REASONS`; ``message`` says more.

    ``chain`` and ``path`` are the chain and desired path the run was tracked with (set by
    :func:`tracker.track`): what smoothing and timing check their curves against. They are not
    saved: a loaded run has None, and smoothing or timing it asks for them.
    """

    joint_names: list[str]
    order: int
    step: float | None
    error_limit: float
    q: np.ndarray
    points: np.ndarray
    s: np.ndarray
    errors: np.ndarray
    leading: np.ndarray
    lambdas: np.ndarray
    ratios: np.ndarray
    arc_length_rates: np.ndarray
    max_ratios: np.ndarray
    stop_reason: str = ""
    message: str = ""
    warnings: list[str] = field(default_factory=list)
    retries: int = 0
    chain: Any = field(default=None, repr=False, compare=False)
    path: Any = field(default=None, repr=False, compare=False)

    @property
    def n_steps(self) -> int:
        return len(self.lambdas)

    @property
    def arc_length(self) -> float:
        """Arc length covered along the desired path [m]."""
        return float(abs(self.s[-1] - self.s[0]))

    @property
    def max_error(self) -> float:
        return float(np.max(self.errors))

    @property
    def leading_names(self) -> list[str]:
        return [self.joint_names[i] for i in self.leading]

    @property
    def kept_limit(self) -> bool:
        """True unless the run stopped because a step would have broken the error limit."""
        return self.stop_reason != "error limit"

    def summary(self) -> str:
        mode = "adaptive steps" if self.step is None else f"fixed step {self.step:g}"
        return (
            f"{self.n_steps} steps ({mode}), arc length {self.arc_length:.4g} m, max error "
            f"{self.max_error:.3g} m (limit {self.error_limit:g} m), stopped: {self.stop_reason}"
            + (f" ({self.message})" if self.message else "")
        )

    def save(self, path) -> None:
        """Write to a .npz file atomically (:func:`tracker.files.atomic_write`): a temporary file in
        the same folder, then a rename, so an interrupted write never leaves a half-written file,
        and never replaces a folder or a device."""
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        meta = {
            "joint_names": np.array(self.joint_names),
            "order": self.order,
            "step": np.nan if self.step is None else self.step,
            "error_limit": self.error_limit,
            "stop_reason": self.stop_reason,
            "message": self.message,
            "retries": self.retries,
            "warnings": np.array(self.warnings, dtype=str),
        }
        atomic_write(path, lambda handle: np.savez(handle, **arrays, **meta), "run file")

    @classmethod
    def load(cls, path) -> TrackResult:
        with np.load(path, allow_pickle=False) as data:
            step = float(data["step"])
            return cls(
                joint_names=[str(n) for n in data["joint_names"]],
                order=int(data["order"]),
                step=None if np.isnan(step) else step,
                error_limit=float(data["error_limit"]),
                **{k: data[k] for k in _ARRAYS},
                stop_reason=str(data["stop_reason"]),
                message=str(data["message"]),
                warnings=[str(w) for w in data["warnings"]],
                retries=int(data["retries"]),
            )
