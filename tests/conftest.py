"""The suite compiles tracker's whole-call kernels where they are first needed
(``TRACKER_COMPILE=eager``, :mod:`tracker.compiling.warm`): tests that compare the compiled and Python routes,
or count which route made a run, must see the compiled one on a cold cache too. Subprocesses the
tests start inherit it; tests/test_warm.py sets the default, background mode itself."""

import os

os.environ.setdefault("TRACKER_COMPILE", "eager")
