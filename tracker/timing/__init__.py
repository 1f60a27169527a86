"""Timing: the joint path of a run is the same at every speed; a speed law gives it a clock.

- :mod:`.speed` — the one speed-law type (:class:`SpeedLaw`, :class:`RampedSpeed`);
- :mod:`.trajectory` — one smooth C² joint curve through a run's poses, kept on the path
  (:mod:`.onpath`: the sampled bound of its distance);
- :mod:`.timed` — a run timed by a speed law; :mod:`.optimal` — time-optimal timing (toppra).

Their public names are importable from here: ``from tracker import timing``, then
``timing.timed_trajectory(run, timing.constant_speed(0.2), times)``.
"""

from .optimal import OptimalSpeed, OptimalTiming, optimal_timing
from .speed import RampedSpeed, SpeedLaw, as_speed_law
from .timed import constant_speed, ratios_from_time_derivatives, time_derivatives, timed_trajectory
from .trajectory import SmoothTrajectory, TimedTrajectory, smooth

__all__ = [
    "OptimalSpeed",
    "OptimalTiming",
    "RampedSpeed",
    "SmoothTrajectory",
    "SpeedLaw",
    "TimedTrajectory",
    "as_speed_law",
    "constant_speed",
    "optimal_timing",
    "ratios_from_time_derivatives",
    "smooth",
    "time_derivatives",
    "timed_trajectory",
]
