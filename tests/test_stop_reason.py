"""Stop reasons are a ``str`` enum (:class:`tracker.StopReason`): every run says a member, a member
is equal to its words and prints as them, and saved runs (npz, and the words written as JSON) load
back with an equal member, so comparisons with plain strings keep working."""

import dataclasses
import json

import numpy as np
import pytest
from pose_problems import pose_chain
from problems import PAPER_Q0, paper_chain, paper_helix

import tracker as tk
from tracker.exceptions import InvalidParameterError, RunFileError
from tracker.pose import ConstantOrientation, PosePath, track_pose
from tracker.tracking.result import STOP_REASONS, StopReason

# the words each stop reason had as a bare string, before the enum: saved runs hold these
WORDS = ("end of path", "joint limit", "unreachable", "error limit", "max steps", "interrupted")


@pytest.fixture(scope="module")
def short_run():
    chain = paper_chain()
    return tk.track(chain, PAPER_Q0, paper_helix(chain), 2, error_limit=1e-3, length=0.05)


def test_the_members_are_the_words_of_before():
    """StopReason's values are exactly the six stop reasons' words, in STOP_REASONS' order; each
    member is a str equal to its words, prints and formats as them (not "StopReason.END_OF_PATH",
    which str() of a str-mixin Enum gives by default), and is found from them."""
    assert tuple(r.value for r in StopReason) == WORDS
    assert STOP_REASONS == WORDS and all(isinstance(r, StopReason) for r in STOP_REASONS)
    for reason, words in zip(StopReason, WORDS, strict=True):
        assert isinstance(reason, str) and reason == words and words == reason
        assert str(reason) == words and f"{reason}" == words and f"{reason:>12}" == f"{words:>12}"
        assert StopReason(words) is reason
    assert tk.StopReason is StopReason and "StopReason" in tk.__all__


def test_a_run_says_a_member_equal_to_its_words(short_run):
    """track's stop_reason is the StopReason member, equal to the plain string and in the summary."""
    assert short_run.stop_reason is StopReason.END_OF_PATH
    assert short_run.stop_reason == "end of path" and short_run.stop_reason in ("end of path", "error limit")
    assert short_run.summary().endswith("stopped: end of path")


def test_every_stop_of_max_steps_and_fixed_steps_is_a_member():
    """The other stops track makes (max steps; a fixed step too long: error limit) are members too."""
    chain = paper_chain()
    few = tk.track(chain, PAPER_Q0, paper_helix(chain), 2, error_limit=1e-3, length=0.5, max_steps=2)
    assert few.stop_reason is StopReason.MAX_STEPS and few.n_steps == 2
    long = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=5.0, error_limit=1e-3, length=1.0)
    assert long.stop_reason is StopReason.ERROR_LIMIT and not long.kept_limit


def test_npz_round_trip_gives_an_equal_member(tmp_path, short_run):
    """A saved run holds the plain words (a unicode array, loadable without pickle, as before the
    enum) and loads back with the same member, equal to the plain string."""
    target = tmp_path / "run.npz"
    short_run.save(target)
    with np.load(target, allow_pickle=False) as data:
        stored = data["stop_reason"]
        assert stored.dtype.kind == "U" and str(stored) == "end of path"
    back = tk.TrackResult.load(target)
    assert back.stop_reason is StopReason.END_OF_PATH and back.stop_reason == short_run.stop_reason
    assert back.stop_reason == "end of path"


def test_a_run_file_written_with_plain_words_loads_as_a_member(tmp_path, short_run):
    """A run file whose stop_reason array was written from a plain str (as every file saved before
    the enum) loads with the member of those words; unknown words are a RunFileError naming them."""
    target = tmp_path / "run.npz"
    short_run.save(target)
    with np.load(target, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["stop_reason"] = np.array("joint limit")
    old = tmp_path / "old.npz"
    np.savez(old, **arrays)
    assert tk.TrackResult.load(old).stop_reason is StopReason.JOINT_LIMIT

    arrays["stop_reason"] = np.array("ran out of coffee")
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(RunFileError, match="ran out of coffee"):
        tk.TrackResult.load(bad)


def test_json_round_trip(short_run):
    """json writes a member as its words (a str), and the words read back give the same member."""
    text = json.dumps({"stop_reason": short_run.stop_reason})
    assert text == '{"stop_reason": "end of path"}'
    assert StopReason(json.loads(text)["stop_reason"]) is short_run.stop_reason


def test_plain_words_given_to_a_result_become_the_member(short_run):
    """dataclasses.replace(run, stop_reason="error limit") gives the member (so kept_limit sees it);
    "" stays "" (a result no run has set); other words are refused with the valid ones listed."""
    replaced = dataclasses.replace(short_run, stop_reason="error limit")
    assert replaced.stop_reason is StopReason.ERROR_LIMIT and not replaced.kept_limit
    assert dataclasses.replace(short_run, stop_reason="").stop_reason == ""
    with pytest.raises(InvalidParameterError, match="end of path") as info:
        dataclasses.replace(short_run, stop_reason="done")
    assert info.value.name == "stop_reason" and info.value.value == "done"


def test_track_pose_says_members_too():
    """track_pose's stops are the same members (here max steps, then the end of a short line)."""
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, _ = pchain.placement(q0)
    constant = PosePath(tk.Line(point, [0.2, 1.0, 0.1]), ConstantOrientation())
    few = track_pose(pchain, q0, constant, 2, error_limit=1e-5, angle_limit=1e-4, length=0.2, max_steps=3)
    assert few.stop_reason is StopReason.MAX_STEPS and few.stop_reason == "max steps"
    done = track_pose(pchain, q0, constant, 2, error_limit=1e-4, angle_limit=1e-3, length=0.01)
    assert done.stop_reason is StopReason.END_OF_PATH
