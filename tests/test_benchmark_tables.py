"""The benchmark's tables stay aligned whatever is installed, and its path error is the closest-point
distance both peers are measured by."""

import importlib.util

import numpy as np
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
