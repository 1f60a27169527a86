"""Warm-started closest points and the compiled path kernels, by independent routes: the closed
form of the helix, scipy's own spline evaluation, the Python Frenet-Serret recursion, numpy's
polynomials, and dense sampling."""

import numpy as np
import pytest
from problems import random_frame
from scipy.interpolate import splev

import tracker as tk
from tracker.paths import SplinePath, _kernels, frenet_derivatives

# a tight coil: κ = 1, τ = 0.05 1/m, radius ≈ 1 m, its turns 2π h ≈ 0.31 m apart along the axis
KAPPA, TAU = 1.0, 0.05
TURN = 2 * np.pi / np.hypot(KAPPA, TAU)  # [m] of arc length per turn
PITCH = 2 * np.pi * TAU / (KAPPA**2 + TAU**2)  # [m] between turns


def _coil_frenet(s_range=None):
    t, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    return tk.FrenetPath(np.zeros(3), t, n, [KAPPA], [TAU], s_range=s_range), tk.Helix.from_frenet(
        np.zeros(3), t, n, KAPPA, TAU
    )


def _dense_closest(path, x, lo, hi, count=200001):
    """The nearest of many samples of the path: an upper bound on the true distance, within the
    sampling step of it in s."""
    s = np.linspace(lo, hi, count)
    d = np.linalg.norm(path.positions(s) - x, axis=1)
    k = int(np.argmin(d))
    return s[k], d[k]


@pytest.mark.parametrize("turns_off", [1, -1, 2])
def test_frenet_guess_a_whole_turn_off_falls_back_to_the_search(turns_off):
    """On a coil whose turns come within 0.31 m, a guess one or two turns off the answer: Newton
    from it converges to the neighbouring turn (a local minimum ≥ 0.3 m away); the closest point
    is nevertheless the one on the right turn, as the closed-form helix and the unguessed search
    give it."""
    frenet, helix = _coil_frenet()
    rng = np.random.default_rng(7)
    for s_true in rng.uniform(-2.0, 2.0, 4):
        x = helix.position(s_true) + 1e-3 * rng.normal(size=3)
        expected = helix.closest(x, s_guess=s_true)
        assert expected.distance < 3e-3 and abs(expected.s - s_true) < 3e-3
        wrong = frenet._newton(x, s_true + turns_off * TURN, -np.inf, np.inf)  # the warm Newton alone
        assert wrong.distance > 0.5 * PITCH  # the guess is in another basin
        near = frenet.closest(x, s_guess=s_true + turns_off * TURN)
        assert near.s == pytest.approx(expected.s, abs=1e-9)
        assert near.distance == pytest.approx(expected.distance, abs=1e-10)
        np.testing.assert_allclose(near.point, expected.point, atol=1e-10)
        unguessed = frenet.closest(x)
        assert unguessed.s == pytest.approx(expected.s, abs=1e-9)
        from_helix = helix.closest(x, s_guess=s_true + turns_off * TURN)  # the helix falls back too
        assert from_helix.s == pytest.approx(expected.s, abs=1e-9)


def test_frenet_near_guess_is_the_closed_form_helix():
    """From guesses within a few cm, FrenetPath's closest point equals the closed-form helix's:
    same s, point and distance (to 1e-10 m), and the unguessed answer agrees."""
    rng = np.random.default_rng(3)
    t, n = random_frame(rng)
    frenet = tk.FrenetPath(rng.normal(size=3), t, n, [0.8], [-0.3])
    helix = tk.Helix.from_frenet(frenet.point, t, n, 0.8, -0.3)
    for s_true in rng.uniform(-4.0, 4.0, 8):
        x = helix.position(s_true) + 0.02 * rng.normal(size=3)
        expected = helix.closest(x, s_guess=s_true)
        for guess in (s_true, s_true + 0.03, s_true - 0.05):
            near = frenet.closest(x, s_guess=guess)
            assert near.s == pytest.approx(expected.s, abs=1e-9)
            assert near.distance == pytest.approx(expected.distance, abs=1e-10)
        assert frenet.closest(x).s == pytest.approx(expected.s, abs=1e-9)


def test_frenet_guess_beyond_what_is_integrated():
    """A guess 40 m along an unbounded FrenetPath (integrated ±5 m at first) reaches the point there:
    the integration extends on demand, and the answer is the closed-form helix's."""
    frenet, helix = _coil_frenet()
    x = helix.position(40.0) + np.array([0.0, 0.0, 1e-3])
    near = frenet.closest(x, s_guess=39.9)
    expected = helix.closest(x, s_guess=40.0)
    assert near.s == pytest.approx(expected.s, abs=1e-9)
    assert near.distance == pytest.approx(expected.distance, abs=1e-9)


def test_bounded_frenet_guess_outside_its_range_is_clamped_and_checked():
    """On a bounded coil, a guess outside s_range starts at its end; a point nearest to an end is
    found there, no nearer than dense sampling finds."""
    frenet, _ = _coil_frenet(s_range=(0.0, 10.0))
    x = np.array([3.0, -2.0, 0.5])
    s_dense, d_dense = _dense_closest(frenet, x, 0.0, 10.0)
    for guess in (-3.0, 5.0, 14.0):
        near = frenet.closest(x, s_guess=guess)
        assert 0.0 <= near.s <= 10.0
        assert near.distance <= d_dense + 1e-12
        assert near.s == pytest.approx(s_dense, abs=1e-3)


def _coil_points(count=81, turns=3.0):
    theta = np.linspace(0.0, 2 * np.pi * turns, count)
    return np.column_stack([np.cos(theta), np.sin(theta), 0.05 * theta])  # turns 0.31 m apart


@pytest.mark.parametrize("kind", ["spline", "parametric"])
def test_reparameterized_guess_a_whole_turn_off_falls_back(kind):
    """SplinePath and ParametricPath on a coil with turns 0.31 m apart: a guess a turn off still
    gives the nearest point (dense sampling's, to its step), not the neighbouring turn's."""
    if kind == "spline":
        path = SplinePath(_coil_points())
    else:
        path = tk.ParametricPath(lambda u: [np.cos(u), np.sin(u), 0.05 * u], (0.0, 6 * np.pi))
    turn = path.s_range[1] / 3
    rng = np.random.default_rng(11)
    for s_true in rng.uniform(0.3 * turn, 1.7 * turn, 3):
        x = path.position(s_true) + np.array([0.0, 0.0, 2e-3])
        s_dense, d_dense = _dense_closest(path, x, *path.s_range, count=40001)
        for guess in (s_true + turn, s_true - turn if s_true > turn else s_true + 1.5 * turn):
            near = path.closest(x, s_guess=guess)
            assert near.distance <= d_dense + 1e-12
            assert near.s == pytest.approx(s_dense, abs=2e-3)
            assert near.distance < 3e-3


def test_spline_closest_point_is_on_scipys_spline():
    """SplinePath's closest point lies on the spline as scipy evaluates it (splev at its
    parameter) and is a critical point of the distance there (R'(s)·(R - X) = 0)."""
    pts = _coil_points(41, 1.5)
    path = SplinePath(pts)
    tck = _scipy_spline(pts, 5)
    rng = np.random.default_rng(5)
    for s in rng.uniform(0.5, path.s_range[1] - 0.5, 5):
        x = path.position(s) + 0.01 * rng.normal(size=3)
        near = path.closest(x, s_guess=s)
        np.testing.assert_allclose(near.point, np.array(splev(path.parameter(near.s), tck)), atol=1e-12)
        d = path.derivatives(near.s, 1)
        assert abs(d[1] @ (d[0] - x)) < 1e-10


@pytest.mark.parametrize("seed", range(3))
def test_frenet_recursion_equals_the_closed_forms(seed):
    """The Frenet-Serret recursion (frenet_derivatives, on the compiled frenet_rows) with polynomial
    κ(s), τ(s) equals the closed forms R' = T, R'' = κN, R''' = −κ²T + κ'N + κτB,
    R'''' = −3κκ'T + (κ'' − κ³ − κτ²)N + (2κ'τ + κτ')B."""
    rng = np.random.default_rng(seed)
    t, n = random_frame(rng)
    b = np.cross(t, n)
    (k0, k1, k2), (t0, t1) = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 2)
    got = frenet_derivatives(t, n, [k0, k1, k2], [t0, t1], 4)
    expected = [
        t,
        k0 * n,
        -(k0**2) * t + k1 * n + k0 * t0 * b,
        -3 * k0 * k1 * t + (k2 - k0**3 - k0 * t0**2) * n + (2 * k1 * t0 + k0 * t1) * b,
    ]
    np.testing.assert_allclose(got, np.array(expected), atol=1e-14)


def test_taylor_shift_equals_numpy_polynomial_derivatives():
    """taylor_shift's b_j equals p^(j)(s)/j! from numpy's polynomial derivatives."""
    rng = np.random.default_rng(2)
    c = rng.normal(size=7)
    for s in (-1.3, 0.0, 0.7):
        out = np.empty(9)
        _kernels.taylor_shift(c, s, 9, out)
        p = np.polynomial.Polynomial(c)
        expected = [p.deriv(j)(s) / np.prod(np.arange(1, j + 1)) for j in range(9)]
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)


def _scipy_spline(pts, degree):
    """scipy's own fit of the same spline (chord-length parameter, through every point)."""
    from scipy.interpolate import splprep

    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chords)]) / np.sum(chords)
    tck, _ = splprep(pts.T, u=u, k=degree, s=0.0)
    return tck


@pytest.mark.parametrize("degree", [3, 5])
def test_spline_taylor_coefficients_equal_scipys_derivatives(degree):
    """SplinePath.taylor at random u (and at a knot) equals scipy's splev derivatives there,
    divided by m!, and is zero past the degree."""
    pts = _coil_points(31, 1.0)
    path = SplinePath(pts, degree=degree)
    tck = _scipy_spline(pts, degree)
    rng = np.random.default_rng(4)
    for u in [*rng.uniform(0.0, 1.0, 6), float(tck[0][degree + 3])]:
        c = path.taylor(float(u), degree + 1)
        expected = np.array([splev(u, tck, der=m) for m in range(degree + 1)]).T
        expected /= [np.prod(np.arange(1, m + 1)) for m in range(degree + 1)]
        np.testing.assert_allclose(c[:, : degree + 1], expected, rtol=1e-9, atol=1e-10)
        assert np.all(c[:, degree + 1] == 0.0)


def test_parametric_closest_point_lies_on_the_curve():
    """ParametricPath's closest point is the user's function at its parameter (to 1e-12 m), with
    R'·(R - X) = 0, found from a guess on the knots' series alone."""

    def curve(u):
        return [u, np.sin(u), 0.2 * u * u]

    path = tk.ParametricPath(curve, (-2.0, 2.0))
    rng = np.random.default_rng(9)
    for s in rng.uniform(0.5, path.s_range[1] - 0.5, 5):
        x = path.position(s) + 0.05 * rng.normal(size=3)
        near = path.closest(x, s_guess=s + 0.01)
        np.testing.assert_allclose(near.point, curve(path.parameter(near.s)), atol=1e-12)
        d = path.derivatives(near.s, 1)
        assert abs(d[1] @ (d[0] - x)) < 1e-10
