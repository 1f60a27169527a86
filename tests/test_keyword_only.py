"""track's and track_pose's limits and step are given by name: the old positional calls, whose
floats were easy to swap (``track(chain, q, path, 3, 1e-3)`` ran fixed steps of 1e-3 rad), raise
a TypeError instead of running with another meaning."""

import inspect

import numpy as np
import pytest
from pose_problems import pose_chain
from problems import PAPER_Q0, paper_chain, paper_helix

import tracker as tk
from tracker.pose import ConstantOrientation, PosePath, track_pose


@pytest.mark.parametrize("function", [tk.track, track_pose], ids=["track", "track_pose"])
def test_limits_and_step_are_keyword_only(function):
    """Only (chain, start pose, path, order) are positional; error_limit, step (and angle_limit)
    are keyword-only, with their defaults as before (1e-3 m, None: steps from the error law)."""
    parameters = inspect.signature(function).parameters
    positional = [
        name
        for name, p in parameters.items()
        if p.kind in (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    ]
    assert positional[-1] == "order" and len(positional) == 4
    for name in ("error_limit", "step") + (("angle_limit",) if function is track_pose else ()):
        assert parameters[name].kind is inspect.Parameter.KEYWORD_ONLY, name
    assert parameters["error_limit"].default == 1e-3 and parameters["step"].default is None


def test_the_old_positional_calls_raise_a_type_error():
    """track(chain, q, path, 3, 1e-3) — meant as the error limit, taken as a fixed step — and the
    old full form track(chain, q, path, 3, 0.02, 1e-3) both raise TypeError before any step."""
    chain = paper_chain()
    helix = paper_helix(chain)
    with pytest.raises(TypeError, match="positional"):
        tk.track(chain, PAPER_Q0, helix, 3, 1e-3, length=0.05)
    with pytest.raises(TypeError, match="positional"):
        tk.track(chain, PAPER_Q0, helix, 3, 0.02, 1e-3, length=0.05)
    named = tk.track(chain, PAPER_Q0, helix, 3, error_limit=1e-3, length=0.05)
    assert named.step is None and named.error_limit == 1e-3 and named.stop_reason == "end of path"


def test_track_pose_old_positional_call_raises_a_type_error():
    """track_pose(pchain, q, pose_path, 2, 1e-5) no longer takes 1e-5 as a fixed step."""
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, _ = pchain.placement(q0)
    constant = PosePath(tk.Line(point, [0.2, 1.0, 0.1]), ConstantOrientation())
    with pytest.raises(TypeError, match="positional"):
        track_pose(pchain, q0, constant, 2, 1e-5, length=0.01)
    with pytest.raises(TypeError, match="positional"):
        track_pose(pchain, q0, constant, 2, None, 1e-5, 1e-4, length=0.01)
