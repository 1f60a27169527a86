"""Desired paths: arc-length derivatives and closest points, by independent routes."""

import numpy as np
import pytest
from problems import random_frame

import tracker as tk
from tracker.paths import frenet_derivatives


def _fd_derivative(path, s, k, h=1e-3):
    """Central finite difference of the (k-1)-th analytic derivative."""
    return (path.derivatives(s + h, k - 1)[k - 1] - path.derivatives(s - h, k - 1)[k - 1]) / (2 * h)


@pytest.mark.parametrize("seed", range(5))
def test_helix_derivatives_and_invariants(seed):
    """Helix: R^(k) equals the finite difference of R^(k-1); |R'| = 1; |R''| = κ; the helix of
    Helix.from_frenet passes through the point with the given T and N, κ and τ."""
    rng = np.random.default_rng(seed)
    t, n = random_frame(rng)
    kappa, tau = rng.uniform(0.2, 2), rng.uniform(-1, 1)
    point = rng.normal(size=3)
    helix = tk.Helix.from_frenet(point, t, n, kappa, tau)
    d = helix.derivatives(0.0, 3)
    np.testing.assert_allclose(d[0], point, atol=1e-12)
    np.testing.assert_allclose(d[1], t, atol=1e-12)
    np.testing.assert_allclose(d[2], kappa * n, atol=1e-12)
    assert helix.curvature == pytest.approx(kappa) and helix.torsion == pytest.approx(tau)
    b = np.cross(t, n)
    np.testing.assert_allclose(d[3], -(kappa**2) * t + kappa * tau * b, atol=1e-12)  # Frenet-Serret
    for s in rng.uniform(-3, 3, 4):
        for k in (1, 2, 3, 4):
            np.testing.assert_allclose(helix.derivatives(s, k)[k], _fd_derivative(helix, s, k), atol=1e-5)


def test_frenet_recursion_with_constant_curvature_is_the_helix():
    """frenet_derivatives with constant κ, τ equals the helix's analytic derivatives to order 12."""
    rng = np.random.default_rng(1)
    t, n = random_frame(rng)
    helix = tk.Helix.from_frenet(np.zeros(3), t, n, 0.7, -0.4)
    np.testing.assert_allclose(frenet_derivatives(t, n, [0.7], [-0.4], 12), helix.derivatives(0.0, 12)[1:], atol=1e-12)


@pytest.mark.lowest
def test_parametric_path_is_unit_speed_in_arc_length():
    """ParametricPath: d/ds has |R'| = 1, R'·R'' = 0, and R'·R''' = -|R''|² at random s, and its
    curvature matches the closed form of the parametric curve."""

    def curve(t):
        return [t, t * t, 0.3 * t**3]

    path = tk.ParametricPath(curve, (-1.0, 1.0))
    rng = np.random.default_rng(3)
    for s in rng.uniform(0.2, path.s_range[1] - 0.2, 5):
        d = path.derivatives(s, 3)
        assert np.linalg.norm(d[1]) == pytest.approx(1.0, abs=1e-12)
        assert d[1] @ d[2] == pytest.approx(0.0, abs=1e-12)
        assert d[1] @ d[3] == pytest.approx(-(d[2] @ d[2]), abs=1e-10)
        t = path.parameter(s)
        xd, xdd = np.array([1, 2 * t, 0.9 * t * t]), np.array([0, 2, 1.8 * t])
        kappa = np.linalg.norm(np.cross(xd, xdd)) / np.linalg.norm(xd) ** 3
        assert np.linalg.norm(d[2]) == pytest.approx(kappa, rel=1e-10)
        assert path.arc_length(t) == pytest.approx(s, abs=1e-12)


@pytest.mark.lowest
@pytest.mark.parametrize("kind", ["line", "circle", "helix", "parametric", "spline", "frenet"])
def test_closest_point_beats_dense_sampling(kind):
    """The closest point is a true nearest point: no sample of a dense grid is nearer, and the
    offset to it is perpendicular to the tangent."""
    rng = np.random.default_rng(4)
    paths = {
        "line": tk.Line([0.1, 0.2, 0.3], [1, 1, 0], length=3.0),
        "circle": tk.Circle([0, 0, 0], 0.8, normal=[0, 1, 1]),
        "helix": tk.Helix([0, 0, 0], 0.5, 0.1, turns=3),
        "parametric": tk.ParametricPath(lambda t: [np.cos(t), np.sin(2 * t), 0.2 * t], (0.0, 3.0)),
        "spline": tk.SplinePath(np.array([[np.cos(t), np.sin(2 * t), 0.2 * t] for t in np.linspace(0, 3, 25)])),
        "frenet": tk.FrenetPath([0, 0, 0], [1, 0, 0], [0, 1, 0], [0.8, 0.3], [0.5], s_range=(-4.0, 4.0)),
    }
    path = paths[kind]
    lo, hi = path.s_range if np.isfinite(path.s_range[1]) else (-10.0, 10.0)
    grid = np.linspace(lo, hi, 4000)
    samples = path.positions(grid)
    for _ in range(5):
        x = samples[rng.integers(len(grid))] + rng.normal(scale=0.1, size=3)
        near = path.closest(x)
        assert near.distance <= np.linalg.norm(samples - x, axis=1).min() + 1e-12
        np.testing.assert_allclose(near.point, path.position(near.s), atol=1e-9)
        if lo + 1e-6 < near.s < hi - 1e-6:
            assert abs(path.derivatives(near.s, 1)[1] @ (x - near.point)) < 1e-8


@pytest.mark.parametrize("seed", range(6))
def test_helix_closest_point_without_guess_is_global(seed):
    """Unbounded helices from tight to steep (rise/radius 0.01 … 10): the closest point found from
    the angle/height rule is no farther than any sample of a dense grid over five turns about the
    point's height, and its offset is perpendicular to the tangent."""
    rng = np.random.default_rng(10 + seed)
    t, n = random_frame(rng)
    radius = rng.uniform(0.2, 1.0)
    helix = tk.Helix(
        rng.normal(size=3), radius, radius * 10 ** rng.uniform(-2, 1) * rng.choice([-1, 1]), axis=t, start=n
    )
    turn = 2 * np.pi / helix.omega
    for _ in range(10):
        x = helix.position(rng.uniform(-3, 3) * turn) + rng.normal(scale=radius, size=3)
        near = helix.closest(x)
        grid = near.s + np.linspace(-2.5 * turn, 2.5 * turn, 20001)
        assert near.distance <= np.linalg.norm(helix.positions(grid) - x, axis=1).min() + 1e-12
        assert abs(helix.derivatives(near.s, 1)[1] @ (x - near.point)) < 1e-9


def _long_helix_paths():
    curve = tk.ParametricPath(lambda t: np.array([np.cos(t), np.sin(t), 0.01 * t]), (0.0, 500.0))
    tangent = np.array([0.0, 1.0, 0.01]) / np.sqrt(1.0001)
    frenet = tk.FrenetPath(
        [1, 0, 0], tangent, [-1, 0, 0], curvature=(1.0 / 1.0001,), torsion=(0.01 / 1.0001,), s_range=(0.0, 500.0)
    )
    return [("parametric, 80 turns", curve), ("frenet, 80 turns", frenet)]


@pytest.mark.parametrize("name", ["parametric, 80 turns", "frenet, 80 turns"])
def test_closest_without_a_guess_finds_the_nearest_turn_of_a_long_helix(name):
    """A helix of 80 turns 6 cm apart, as a user's curve (on 64 panels, more than a turn each) and as
    a Frenet law: the closest point of points near it, without a guess, is the nearest one a
    dense search finds. It was a turn off for 9 of 30 points (the sampled distances ranked the
    turns wrongly, and the parametric table could not resolve a turn a panel)."""
    path = dict(_long_helix_paths())[name]
    helix = tk.Helix([0, 0, 0], 1.0, 0.01, start=(1, 0, 0))  # the same curve, in closed form
    rng = np.random.default_rng(5)
    for _ in range(30):
        s0 = rng.uniform(0.0, 499.0)
        x = helix.position(s0) + rng.normal(0.0, 3e-3, 3)
        found = path.closest(x)
        dense = np.linspace(max(0.0, s0 - 0.5), s0 + 0.5, 20001)
        nearest = np.linalg.norm(helix.positions(dense) - x, axis=1).min()
        assert found.distance <= nearest + 1e-7
