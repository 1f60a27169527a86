"""``leading`` takes a joint's name or its index (``str | int | None``) wherever it is a parameter:
the index gives the same answer as the name, and an index outside the chain is refused."""

import numpy as np
import pytest
from problems import PAPER_Q0, PAPER_T, paper_chain, paper_helix

import tracker as tk
from tracker.exceptions import JointSelectionError
from tracker.tracking.batch import speed_ratios_batch, workspace_map


@pytest.fixture(scope="module")
def chain():
    return paper_chain()


def test_speed_ratios_by_index_equal_by_name(chain):
    """speed_ratios(..., leading=1) is the answer of leading="joint2" (the paper's; the default is joint3)."""
    helix = paper_helix(chain)
    by_name = tk.speed_ratios(chain, PAPER_Q0, helix, 3, leading="joint2")
    by_index = tk.speed_ratios(chain, PAPER_Q0, helix, 3, leading=1)
    assert by_index.leading == by_name.leading == "joint2"
    np.testing.assert_array_equal(by_index.ratios, by_name.ratios)
    default = tk.speed_ratios(chain, PAPER_Q0, helix, 3)
    assert default.leading != "joint2"


def test_track_by_index_equals_by_name(chain):
    """A run led by joint index 1 throughout is the run led by "joint2"."""
    helix = paper_helix(chain)
    kwargs = dict(error_limit=1e-4, length=0.05, fixed_leading=True)
    by_name = tk.track(chain, PAPER_Q0, helix, 2, leading="joint2", **kwargs)
    by_index = tk.track(chain, PAPER_Q0, helix, 2, leading=1, **kwargs)
    assert set(by_index.leading.tolist()) == {1} and by_index.n_steps > 0
    np.testing.assert_array_equal(by_index.q, by_name.q)


def test_batch_takes_one_index_for_every_pose(chain):
    """speed_ratios_batch and workspace_map take one index for every pose, as one name."""
    q0 = np.stack([PAPER_Q0, PAPER_Q0 + 0.1, PAPER_Q0 - 0.1])
    by_name = workspace_map(chain, q0, PAPER_T, order=2, leading="joint1")
    by_index = workspace_map(chain, q0, PAPER_T, order=2, leading=0)
    assert by_index.leading.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(by_index.ratios, by_name.ratios)
    derivatives = np.zeros((3, 3))
    derivatives[1] = PAPER_T
    single = speed_ratios_batch(chain, q0, derivatives, 2, 1)
    assert single.leading.tolist() == [1, 1, 1]


@pytest.mark.parametrize("bad", [3, -1, True])
def test_an_index_outside_the_chain_is_refused(chain, bad):
    """Index 3 of a 3-joint chain, -1, or a bool is a JointSelectionError, not a silent choice."""
    with pytest.raises(JointSelectionError):
        tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 2, leading=bad)
    with pytest.raises(JointSelectionError):
        workspace_map(chain, PAPER_Q0[None], PAPER_T, order=2, leading=bad)
