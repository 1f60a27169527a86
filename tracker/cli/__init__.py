"""The ``tracker`` command line.

- :mod:`.commands` — the commands (inspect, ratios, track, view, demo, reproduce) and
  :func:`main` (the ``tracker`` command: ``tracker.cli:main``); :mod:`.pose` — their six-joint half;
- :mod:`.spec` — the path SPEC (a small text form, or JSON), with :mod:`.expressions` (the safe
  expression language of the ``parametric`` kind);
- :mod:`.warm_up` — ``python -m tracker.cli.warm_up``: the background compile of the kernels.
"""

from .commands import main

__all__ = ["main"]
