"""Tracking: speed ratios and the runs built from them.

- :mod:`.coordination` — the speed ratios of any order (one linear solve per order), with
  :mod:`.leading` (the leading joint and the Jacobian's rank) and :mod:`._solve_kernels`,
  :mod:`._ratios_kernel` (the compiled solve, one call per pose);
- :mod:`.track` — a whole path, one step at a time within the error limit, with
  :mod:`.stepping` (the step from the error law), :mod:`.correction` (the corrective path) and
  :mod:`._track_kernel` (the compiled loop); :mod:`.result` — what a run returns and saves;
- :mod:`.batch` — ratios for many poses at once; :mod:`.generated` — where a joint series carries
  P; :mod:`.baseline` — the time-based resolved-rate baseline.

A step rule goes in :mod:`.stepping`, a new task beside :mod:`tracker.pose`.
"""
