"""Why a run stops, said truly: a fixed step too long for the limit is "error limit" (and the CLI
exits 1), "unreachable" only where P cannot go on."""

import pytest
from problems import PAPER_Q0, SPATIAL_3R, paper_chain, paper_helix
from test_promise import assert_promise

import tracker as tk
from tracker import cli

README_HELIX = "helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"


# -- a fixed step too long for the limit ------------------------------------------------------


@pytest.mark.parametrize("step", [0.5, 3.0, 5.0, 10.0])
def test_a_fixed_step_too_long_stops_with_error_limit(step):
    """The README's helix (1 m of it, the 3R leaves its reach at s ≈ 0.53 m) with a fixed step of
    0.5-10 rad: the first step would break the 1 mm limit, steps from the error law go on from
    there, so the run stops before it with "error limit", kept_limit False and a warning (steps of
    3-10 landed P where its closest point was behind it, and were called unreachable)."""
    chain = paper_chain()
    run = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=step, error_limit=1e-3, length=1.0)
    assert run.stop_reason == "error limit" and not run.kept_limit, run.summary()
    assert run.n_steps == 0 and run.errors.max() <= 1e-3
    assert f"the fixed step {step:g} would" in run.message and "steps from the error law go on" in run.message
    assert run.warnings == [run.message]


@pytest.mark.parametrize("step", [0.02, 0.05])
def test_a_fixed_step_at_the_edge_of_the_workspace_is_unreachable(step):
    """Where steps from the error law cannot go on either — the README's helix leaving the 3R's
    reach at s ≈ 0.53 m — a fixed step still stops as unreachable, there, not as "error limit"."""
    chain = paper_chain()
    helix = paper_helix(chain)
    run = tk.track(chain, PAPER_Q0, helix, 3, step=step, error_limit=1e-3, length=5.0)
    assert run.stop_reason == "unreachable" and run.kept_limit, run.summary()
    assert 0.52 < run.arc_length < 0.54
    assert_promise(chain, helix, run)


def test_the_cli_exits_1_for_a_fixed_step_too_long(capsys):
    """`tracker track --step 5` on the README's helix prints the "error limit" stop and exits 1;
    the same run with steps from the error law exits 0."""
    args = ["track", str(SPATIAL_3R), "--q0", "40", "10", "70", "--degrees", "--path", README_HELIX]
    args += ["--order", "3", "--length", "0.5", "--quiet"]
    assert cli.main([*args, "--step", "5"]) == 1
    out, err = capsys.readouterr()
    assert "stopped: error limit" in out and "tracker: error: the fixed step 5 would" in err
    assert cli.main(args) == 0
    assert "stopped: end of path" in capsys.readouterr().out
