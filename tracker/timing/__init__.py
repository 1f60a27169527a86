"""Timing: the joint path of a run is the same at every speed; a speed law gives it a clock.

- :mod:`.speed` — the one speed-law type (:class:`SpeedLaw`, :class:`RampedSpeed`);
- :mod:`.trajectory` — one smooth C² joint curve through a run's poses, kept on the path
  (:mod:`.onpath`: the sampled bound of its distance);
- :mod:`.timed` — a run timed by a speed law; :mod:`.optimal` — time-optimal timing (toppra).
"""
