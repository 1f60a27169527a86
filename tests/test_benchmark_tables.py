"""The benchmark's tables stay aligned whatever is installed, and its path error is the closest-point
distance both peers are measured by."""

import importlib.util

import numpy as np
import pytest
from problems import ROOT

import tracker as tk

spec = importlib.util.spec_from_file_location("benchmark", ROOT / "scripts" / "benchmark.py")
benchmark = importlib.util.module_from_spec(spec)
spec.loader.exec_module(benchmark)


def test_columns_align_with_long_entries():
    """'not installed' no longer runs into its neighbours: every column starts at the same place
    on every line, entries separated by at least two spaces."""
    lines = benchmark.aligned(
        ["robot", "p", "FD", "RTB", "SymPy"],
        [["spatial_3r", "1", "69.1", "not installed", "not installed"], ["ur5[:3]", "12", "132.2", "1.5", "> 1 s"]],
    )
    assert "69.1  not installed  not installed" in lines[1]
    ends = {len(line) for line in lines}
    assert len(ends) == 1  # right-aligned last column: every line ends at the same place


def test_path_errors_are_closest_point_distances():
    """Points offset by known normal distances from a circle are measured at those distances."""
    circle = tk.Circle([0, 0, 0], 0.5)
    s = np.linspace(0, 2.5, 11)
    offsets = np.linspace(0, 1e-4, 11)
    points = circle.positions(s) * (1 + offsets / 0.5)[:, None]
    np.testing.assert_allclose(benchmark.path_errors(circle, points, 0.0), offsets, atol=1e-15)


def test_readme_blocks_are_rewritten_in_place():
    """--readme replaces what lies between a block's markers, keeps everything else, and refuses a
    text where a block's markers are missing or doubled (no table is written elsewhere)."""
    text = "intro\n<!-- benchmark:floor -->\n```\nold\n```\n<!-- /benchmark:floor -->\nafter\n"
    out = benchmark.rewrite_readme(text, {"floor": "new table\nsecond line"})
    assert (
        out == "intro\n<!-- benchmark:floor -->\n```\nnew table\nsecond line\n```\n<!-- /benchmark:floor -->\nafter\n"
    )
    assert benchmark.rewrite_readme(out, {"floor": "new table\nsecond line"}) == out
    for broken in (text.replace("<!-- /benchmark:floor -->", ""), text + text):
        with pytest.raises(ValueError, match="benchmark:floor"):
            benchmark.rewrite_readme(broken, {"floor": "x"})


def test_the_readme_has_every_block_the_script_writes():
    """Each table --readme writes has its one pair of markers in the speed page, holding a code block."""
    text = (ROOT / "docs" / "speed.md").read_text()
    for name in benchmark.README_BLOCKS:
        start, end = f"<!-- benchmark:{name} -->", f"<!-- /benchmark:{name} -->"
        assert text.count(start) == text.count(end) == 1, name
        inside = text.split(start)[1].split(end)[0]
        assert inside.strip().startswith("```") and inside.strip().endswith("```"), name


def test_ratios_beside_a_reference_are_per_round(monkeypatch):
    """beside() divides each round's time per call by the reference's in the same round: on a clock
    that a call of the measured function advances by 3 units and the reference's by 1 in even rounds
    and 2 in odd ones, the ratios are 3 and 1.5 (median 3 over 5 rounds, p10 < median)."""
    clock = [0.0]
    rounds = []

    def reference():
        clock[0] += 1.0 if len(rounds) % 2 == 0 else 2.0

    def measured():
        clock[0] += 3.0

    original = benchmark._batch_seconds

    def counting(fn, number):
        out = original(fn, number)
        if fn is measured and number > 1:
            rounds.append(out)
        return out

    monkeypatch.setattr(benchmark.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(benchmark, "_batch_seconds", counting)
    row = benchmark.beside(measured, reference, rounds=5, budget=1e3)
    assert row["ratio"] == 3.0 and row["p10"] < 3.0 and row["us"] == 3e6


def test_the_joint_count_problems_are_tracked_whole_within_their_limits():
    """The growth table's chains of 2, 3 and 6 joints start on their paths and are tracked to the
    end of the length it times, every pose within 1e-6 m (and 1e-5 rad for the pose task)."""
    problems = benchmark.joint_problems()
    assert [getattr(chain, "chain", chain).n_joints for _, chain, *_ in problems] == [2, 3, 6]
    for name, chain, q0, path, ratios, track, limits in problems:
        assert ratios(chain, q0, path, 4).ratios.shape[-1] == 4, name
        run = track(chain, q0, path, 4, error_limit=1e-6, **limits)
        assert run.stop_reason == "end of path" and run.max_error <= 1e-6, (name, run.stop_reason)
        if "angle_limit" in limits:
            assert run.max_angle_error <= limits["angle_limit"], name
