"""A 2-joint chain through the compiled routes: the same numbers as the general route, and the
same refusal where its three equations in two unknowns stop holding (a path leaving the plane
of a planar chain).

The general route is :func:`tracker.tracking.coordination.solve_local` (rank by SVD where
needed, the residual check of :func:`~tracker.tracking.coordination.speed_ratios_of`); the
compiled ones are ``speed_ratios``' one call and ``track``'s compiled steps."""

from __future__ import annotations

import numpy as np
import pytest
from problems import TRACK_FIELDS, both_routes, in_plane_paths, off_plane_paths, planar_chain, regular_pose

import tracker as tk
from tracker.exceptions import PathNotTrackableError
from tracker.tracking import coordination
from tracker.tracking import track as track_module


def general(chain, q0, path, order):
    """The general route: the closest point, the derivatives, solve_local (its checks)."""
    s = path.closest(chain.position(q0)).s
    return coordination.solve_local(chain, q0, path.derivatives(s, order), order, None, s)


@pytest.fixture
def no_general_route(monkeypatch):
    """speed_ratios may not fall back to the general route (the compiled call must finish)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the general route was taken")

    monkeypatch.setattr(coordination, "_speed_ratios_general", refuse)


def test_a_planar_2r_s_speed_ratios_are_one_compiled_call_equal_to_the_general_route(tmp_path, no_general_route):
    rng = np.random.default_rng(20)
    compared = 0
    for i in range(6):
        chain = planar_chain(tmp_path, rng, i)
        for _ in range(3):
            q0, normal, point = regular_pose(chain, rng)
            for name, path in in_plane_paths(point, normal, rng).items():
                order = int(rng.integers(1, 7))
                got = tk.speed_ratios(chain, q0, path, order)
                want = general(chain, q0, path, order)
                assert want.warning is None and want.rank == 2, name
                assert (got.leading, got.rank, got.warning, got.order) == (want.leading, 2, None, order)
                scale = max(1.0, np.abs(want.ratios).max(), np.abs(want.arc_length_rates).max())
                np.testing.assert_allclose(got.ratios, want.ratios, rtol=0, atol=1e-12 * scale, err_msg=name)
                np.testing.assert_allclose(got.arc_length_rates, want.arc_length_rates, rtol=0, atol=1e-12 * scale)
                np.testing.assert_allclose(got.residuals, want.residuals, rtol=0, atol=1e-12 * scale)
                assert got.s == pytest.approx(want.s, abs=1e-12) and got.condition == pytest.approx(want.condition)
                assert got.matched_order == order
                compared += 1
    assert compared == 54


def test_a_path_leaving_the_plane_is_refused_as_the_general_route_refuses_it(tmp_path):
    rng = np.random.default_rng(21)
    for i in range(4):
        chain = planar_chain(tmp_path, rng, i)
        q0, normal, point = regular_pose(chain, rng)
        for name, path in off_plane_paths(point, normal, rng).items():
            leaves = 2 if name == "tilted circle" else 3
            tk.speed_ratios(chain, q0, path, leaves - 1)  # matched below the order where it leaves: no error
            with pytest.raises(PathNotTrackableError) as want:
                general(chain, q0, path, leaves + 1)
            with pytest.raises(PathNotTrackableError) as got:
                tk.speed_ratios(chain, q0, path, leaves + 1)
            assert str(got.value) == str(want.value), name
            assert f"leaves it at order {leaves}" in str(got.value), name


def test_a_planar_2r_is_tracked_by_the_compiled_steps_as_by_the_python_route(tmp_path, monkeypatch):
    rng = np.random.default_rng(22)
    for i in range(3):
        chain = planar_chain(tmp_path, rng, i)
        q0, normal, point = regular_pose(chain, rng)
        for name, path in in_plane_paths(point, normal, rng).items():
            compiled, python, counts = both_routes(monkeypatch, chain, q0, path, 4, error_limit=1e-6, length=0.2)
            assert compiled.n_steps > 3 and counts["compiled"] >= compiled.n_steps - 1, name
            for field in TRACK_FIELDS:
                a, b = getattr(compiled, field), getattr(python, field)
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f"{name}: {field}")
            assert (compiled.stop_reason, compiled.message) == (python.stop_reason, python.message)


def test_a_track_leaving_the_plane_is_refused_by_the_compiled_steps_as_by_the_python_route(tmp_path, monkeypatch):
    rng = np.random.default_rng(23)
    chain = planar_chain(tmp_path, rng, 0)
    q0, normal, point = regular_pose(chain, rng)
    for name, path in off_plane_paths(point, normal, rng).items():
        outcomes = []
        for compiled in (True, False):
            monkeypatch.setattr(track_module, "COMPILED_STEPS", compiled)
            with pytest.raises(PathNotTrackableError) as caught:
                tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.2)
            outcomes.append(str(caught.value))
        assert outcomes[0] == outcomes[1], name
