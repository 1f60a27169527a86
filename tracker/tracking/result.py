"""The result of a tracked run: poses, errors, the series used at each step, why it stopped."""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import Any, Literal

import numpy as np

from ..exceptions import InvalidParameterError, RunFileError
from ..files import atomic_write


class StopReason(str, Enum):
    """Why a tracked run stopped (:attr:`TrackResult.stop_reason`). A ``str``, so that it prints,
    compares and is saved as its words: ``run.stop_reason == "end of path"`` holds, and a run file
    written before the enum loads back with the same member."""

    END_OF_PATH = "end of path"  # the length asked, or the end of a bounded path, was reached
    JOINT_LIMIT = "joint limit"  # the next step would take a joint past its limit
    UNREACHABLE = "unreachable"  # P cannot advance: the edge of the workspace, a dwell, a singular pose
    ERROR_LIMIT = "error limit"  # a (fixed) step would break the error limit; steps from the error law go on
    MAX_STEPS = "max steps"  # max_steps steps were made
    INTERRUPTED = "interrupted"  # Ctrl-C

    def __str__(self) -> str:
        return self.value


#: the stop reasons' words, in :class:`StopReason`'s order (members: equal to their words)
STOP_REASONS: tuple[StopReason, ...] = tuple(StopReason)
_ARRAYS = ("q", "points", "s", "errors", "leading", "lambdas", "ratios", "arc_length_rates", "max_ratios")
_META = ("joint_names", "order", "step", "error_limit", "stop_reason", "message", "retries", "warnings")
#: every array a saved run holds (:meth:`TrackResult.save`)
RUN_KEYS = _ARRAYS + _META
_SAVED_BY = "a run saved by `tracker track --out` or TrackResult.save"


def _extra_fields(cls: type) -> tuple[str, ...]:
    """The fields a subclass of :class:`TrackResult` adds (saved and loaded with the others)."""
    base = {f.name for f in fields(TrackResult)}
    return tuple(f.name for f in fields(cls) if f.name not in base)


@dataclass
class TrackResult:
    """A tracked joint path. Arrays have one row per pose (``steps + 1``) or per step.

    Per pose: ``q`` joint coordinates, ``points`` P [m], ``s`` arc length of P's closest point
    on the desired path [m], ``errors`` the distance from P to the desired path [m] (every one
    ≤ ``error_limit``). Per step: ``leading`` (index of the leading joint), ``lambdas`` (signed
    step of the leading joint [rad or m]), ``ratios`` (n, order) and ``arc_length_rates``
    (order,) of the series used, ``max_ratios`` the largest first-order speed ratio in
    length-scaled units (see :mod:`tracker.tracking.leading`). ``step`` is the fixed step, or None when
    the steps were chosen from the error law; ``retries`` counts the halvings of the run's kept
    steps: each time a step from the error law was measured over the limit (or not ahead along
    the path) and halved (a step halved 3 times counts 3; 0 when every predicted step kept the
    limit as it was). ``stop_reason`` is a :class:`StopReason` (its words, given as a ``str``, are
    made the member; ``""`` for a result no run has set); ``message`` says more.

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
    stop_reason: StopReason | Literal[""] = ""
    message: str = ""
    warnings: list[str] = field(default_factory=list)
    retries: int = 0
    chain: Any = field(default=None, repr=False, compare=False)
    path: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.stop_reason = stop_reason_of(self.stop_reason)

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
        return self.stop_reason != StopReason.ERROR_LIMIT

    def summary(self) -> str:
        mode = "adaptive steps" if self.step is None else f"fixed step {self.step:g}"
        return (
            f"{self.n_steps} steps ({mode}), arc length {self.arc_length:.4g} m, max error "
            f"{self.max_error:.3g} m (limit {self.error_limit:g} m), stopped: {self.stop_reason}"
            + (f" ({self.message})" if self.message else "")
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write to a .npz file atomically (:func:`tracker.files.atomic_write`): a temporary file in
        the same folder, then a rename, so an interrupted write never leaves a half-written file,
        and never replaces a folder or a device."""
        arrays: dict[str, Any] = {k: getattr(self, k) for k in _ARRAYS}
        meta: dict[str, Any] = {
            "joint_names": np.array(self.joint_names),
            "order": self.order,
            "step": np.nan if self.step is None else self.step,
            "error_limit": self.error_limit,
            "stop_reason": str(self.stop_reason),  # its words: the file loads without the enum's pickle
            "message": self.message,
            "retries": self.retries,
            "warnings": np.array(self.warnings, dtype=str),
        }
        extras = {k: getattr(self, k) for k in _extra_fields(type(self))}  # a subclass's: a pose run's angles
        atomic_write(path, lambda handle: np.savez(handle, **arrays, **meta, **extras), "run file")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TrackResult:
        """A run saved by :meth:`save`. A file that is missing, not a zip of arrays, truncated, or
        without the arrays a run holds (:data:`RUN_KEYS`, and a subclass's own fields: a
        :class:`tracker.pose.PoseTrackResult`'s rotations, angle errors and angle limit), or whose
        arrays do not fit together, is a :class:`RunFileError` saying which."""
        try:
            name = os.fspath(path)
        except TypeError:
            name = None
        if not isinstance(name, str):
            raise RunFileError(f"a run file name must be text (str or pathlib.Path), got {type(path).__name__}")
        if not os.path.isfile(name):
            what = "is not a regular file" if os.path.exists(name) else "no such file"
            raise RunFileError(f"run file {name}: {what}; give {_SAVED_BY}", name)
        try:
            data = np.load(name, allow_pickle=False)
            if not hasattr(data, "files"):  # a single .npy array
                raise RunFileError(f"run file {name} holds one array, not a run: give {_SAVED_BY}", name)
            with data:
                return cls._from_arrays(name, data)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, IndexError, TypeError) as e:
            raise RunFileError(
                f"run file {name} is not {_SAVED_BY} (or it is damaged): {type(e).__name__}: {str(e)[:200]}", name
            ) from e

    @classmethod
    def _from_arrays(cls, name: str, data: np.lib.npyio.NpzFile) -> TrackResult:
        missing = [k for k in RUN_KEYS if k not in data.files]
        if missing:
            raise RunFileError(
                f"run file {name} is not a tracked run: it lacks {missing} (a run holds {list(RUN_KEYS)}; give "
                f"{_SAVED_BY})",
                name,
            )
        extras = _extra_fields(cls)
        lacking = [k for k in extras if k not in data.files]
        if lacking:
            raise RunFileError(
                f"run file {name} lacks {lacking}: it is not a {cls.__name__} (saved by its own save, e.g. a pose "
                "run of `tracker track` with six joints)",
                name,
            )
        step = float(data["step"])
        try:
            reason = stop_reason_of(str(data["stop_reason"]))
        except InvalidParameterError as e:
            raise RunFileError(f"run file {name}: {e}", name) from e
        run = cls(
            joint_names=[str(n) for n in data["joint_names"]],
            order=int(data["order"]),
            step=None if np.isnan(step) else step,
            error_limit=float(data["error_limit"]),
            **{k: data[k] for k in _ARRAYS},
            stop_reason=reason,
            message=str(data["message"]),
            warnings=[str(w) for w in data["warnings"]],
            retries=int(data["retries"]),
            **{k: data[k].item() if data[k].ndim == 0 else data[k] for k in extras},
        )
        poses, n = len(run.q), len(run.joint_names)
        shapes = {
            "q": (run.q.shape, (poses, n)),
            "points": (run.points.shape, (poses, 3)),
            "s": (run.s.shape, (poses,)),
            "errors": (run.errors.shape, (poses,)),
            "lambdas": (run.lambdas.shape, (poses - 1,)),
            "leading": (run.leading.shape, (poses - 1,)),
        }
        for k in extras:  # a subclass's arrays: one row per pose
            value = getattr(run, k)
            if np.ndim(value) >= 1 and len(value) != poses:
                shapes[k] = (np.shape(value), (poses, *np.shape(value)[1:]))
        wrong = {k: got for k, (got, want) in shapes.items() if got != want}
        if run.q.ndim != 2 or poses < 1 or wrong:
            raise RunFileError(
                f"run file {name}: its arrays do not fit together ({wrong or {'q': run.q.shape}}; a run of {n} "
                f"joints and k steps has q ({poses}, {n}), points ({poses}, 3), s and errors ({poses},), "
                "lambdas and leading (k,) = (poses - 1,))",
                name,
            )
        return run


def stop_reason_of(reason: object) -> StopReason | Literal[""]:
    """``reason`` as a :class:`StopReason`: a member, or its words (a run file's, a caller's
    ``dataclasses.replace(run, stop_reason="error limit")``); ``""`` stays ``""`` (no run set it).
    Other words are an :class:`InvalidParameterError` listing the valid ones."""
    if isinstance(reason, StopReason):
        return reason
    if reason == "":
        return ""
    try:
        return StopReason(reason)
    except ValueError:
        raise InvalidParameterError(
            f"stop_reason must be one of {[r.value for r in StopReason]} (or '' where no run set it), "
            f"got {reason!r:.80}",
            "stop_reason",
            reason,
        ) from None
