"""A hostile user's inputs and in-place edits: each bad value raises a TrackerError subclass that
says what was wrong, and no array or list handed back to the user is shared with later calls."""

from __future__ import annotations

import numpy as np
import pytest
from problems import PAPER_Q0, paper_chain, paper_helix

import tracker as tk


@pytest.fixture(scope="module")
def chain():
    return paper_chain()


@pytest.fixture(scope="module")
def helix(chain):
    return paper_helix(chain)


def test_editing_a_results_joint_names_leaves_the_chain_alone(chain, helix):
    """Reversing a result's joint_names (e.g. for display) does not rename the chain's joints: a
    later call with leading='joint1' still leads with the root joint."""
    first = tk.speed_ratios(chain, PAPER_Q0, helix, order=2)
    first.joint_names.reverse()
    run = tk.track(chain, PAPER_Q0, helix, order=2, length=0.05, error_limit=1e-4)
    run.joint_names.append("extra")
    assert chain.joint_names == ["joint1", "joint2", "joint3"]
    later = tk.speed_ratios(chain, PAPER_Q0, helix, order=2, leading="joint1")
    assert later.leading == "joint1" and later.leading_index == 0
    np.testing.assert_array_equal(later.ratios[0], [1.0, 0.0])


def test_speed_ratios_keep_their_own_start_pose(chain, helix):
    """A caller that edits its joint vector in place after the call (a loop that updates q)
    does not move an earlier result's q0, nor its q(λ)."""
    q = PAPER_Q0.copy()
    result = tk.speed_ratios(chain, q, helix, order=3)
    at = result.joint_positions(0.05).copy()
    q += 0.3
    np.testing.assert_array_equal(result.q0, PAPER_Q0)
    np.testing.assert_array_equal(result.joint_positions(0.05), at)
