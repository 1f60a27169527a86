"""The path families beyond the closed forms — Frenet over any length, a user's parametric curve,
splines through measured points — checked against closed forms, finite differences and scipy."""

import math

import numpy as np
import pytest
from problems import PAPER_Q0, paper_chain, paper_helix, random_frame
from scipy.integrate import quad

import tracker as tk
from tracker.cli import spec
from tracker.exceptions import InvalidOrderError
from tracker.paths import SplinePath


def _fd(path, s, k, h=1e-4):
    """Central difference of the (k-1)-th derivative."""
    return (path.derivatives(s + h, k - 1)[k - 1] - path.derivatives(s - h, k - 1)[k - 1]) / (2 * h)


@pytest.mark.lowest
@pytest.mark.parametrize("seed", range(3))
def test_frenet_path_is_the_closed_form_helix_over_several_turns(seed):
    """Constant κ, τ integrated by the Frenet-Serret equations: position within 1e-9 m and
    derivatives to order 6 within 1e-9 of Helix.from_frenet's closed form, over ±3 turns."""
    rng = np.random.default_rng(seed)
    t, n = random_frame(rng)
    kappa, tau = rng.uniform(0.3, 2.0), rng.uniform(-1.0, 1.0)
    point = rng.normal(size=3)
    helix = tk.Helix.from_frenet(point, t, n, kappa, tau)
    path = tk.FrenetPath(point, t, n, [kappa], [tau])
    turn = 2 * np.pi / helix.omega
    for s in np.linspace(-3 * turn, 3 * turn, 37):
        np.testing.assert_allclose(path.position(s), helix.position(s), atol=1e-9)
        np.testing.assert_allclose(path.derivatives(s, 6), helix.derivatives(s, 6), atol=1e-9)


def test_frenet_path_with_varying_curvature_far_from_its_start():
    """κ(s) = κ0 + κ1 s + κ2 s²/2, τ(s) = τ0 + τ1 s: at s = ±2.5 m (beyond the old 1/κ cut) the
    curve's own curvature |R' × R''| and torsion (R' × R'')·R'''/|R' × R''|² equal κ(s), τ(s), and
    each derivative is the finite difference of the one below."""
    rng = np.random.default_rng(5)
    t, n = random_frame(rng)
    k0, k1, k2, t0, t1 = 0.8, -0.1, 0.05, 0.4, 0.1
    path = tk.FrenetPath(np.zeros(3), t, n, [k0, k1, k2], [t0, t1])
    for s in (-2.5, 1.3, 2.5):
        d = path.derivatives(s, 4)
        cross = np.cross(d[1], d[2])
        assert np.linalg.norm(d[1]) == pytest.approx(1.0, abs=1e-12)
        assert np.linalg.norm(cross) == pytest.approx(k0 + k1 * s + k2 * s * s / 2, abs=1e-10)
        assert cross @ d[3] / (cross @ cross) == pytest.approx(t0 + t1 * s, abs=1e-9)
        for k in (1, 2, 3, 4):
            np.testing.assert_allclose(d[k], _fd(path, s, k), atol=1e-6)


def test_frenet_path_with_curvature_as_a_function():
    """κ(s) and τ(s) given as numpy functions: the curve's curvature and torsion follow them."""
    rng = np.random.default_rng(6)
    t, n = random_frame(rng)
    path = tk.FrenetPath(np.zeros(3), t, n, lambda s: 0.6 + 0.2 * np.sin(s), lambda s: 0.3 * np.cos(2 * s))
    for s in (-1.7, 0.4, 3.1):
        d = path.derivatives(s, 3)
        cross = np.cross(d[1], d[2])
        assert np.linalg.norm(cross) == pytest.approx(0.6 + 0.2 * math.sin(s), abs=1e-10)
        assert cross @ d[3] / (cross @ cross) == pytest.approx(0.3 * math.cos(2 * s), abs=1e-9)
        np.testing.assert_allclose(d[3], _fd(path, s, 3), atol=1e-6)


def test_frenet_closest_point_far_along():
    """The closest point of a point near the FrenetPath 4 m along is found without a guess."""
    rng = np.random.default_rng(7)
    t, n = random_frame(rng)
    path = tk.FrenetPath(np.zeros(3), t, n, [0.5, 0.02], [0.2])
    target = path.position(4.0) + 0.01 * np.cross(t, n)
    near = path.closest(target, s_guess=3.9)
    assert near.s == pytest.approx(4.0, abs=1e-2)
    assert abs(path.derivatives(near.s, 1)[1] @ (target - near.point)) < 1e-9


def test_parametric_arc_length_table_matches_quadrature():
    """The arc-length map built once equals scipy's adaptive quadrature of |x'(t)|, and t(s)
    inverts it."""
    path = tk.ParametricPath(lambda t: [np.cos(t), np.sin(2 * t), 0.2 * t * t], (0.0, 3.0))
    for t in (0.1, 1.234, 2.9):
        exact = quad(
            lambda u: math.sqrt(math.sin(u) ** 2 + 4 * math.cos(2 * u) ** 2 + 0.16 * u * u),
            0.0,
            t,
            limit=200,
            epsabs=1e-13,
            epsrel=1e-13,
        )[0]
        assert path.arc_length(t) == pytest.approx(exact, abs=1e-11)
        assert path.parameter(exact) == pytest.approx(t, abs=1e-11)


@pytest.mark.lowest
def test_parametric_derivatives_against_finite_differences():
    path = tk.ParametricPath(lambda t: [np.cos(t), np.sin(2 * t), 0.2 * t * t], (0.0, 3.0))
    for s in (0.5, 1.7, 3.0):
        for k in (1, 2, 3):
            np.testing.assert_allclose(path.derivatives(s, k)[k], _fd(path, s, k), atol=1e-6)


def _noisy_helix_points(rng, sigma, count=60, length=1.2):
    chain = paper_chain()
    helix = paper_helix(chain)
    s = np.linspace(-0.1, length, count)
    return chain, helix, helix.positions(s) + rng.normal(scale=sigma, size=(count, 3))


@pytest.mark.lowest
def test_spline_through_exact_points_is_the_curve():
    """A quintic spline through 60 exact points of a helix lies within 1e-7 m of it, and its
    derivatives in arc length equal the finite differences of the ones below."""
    _chain, helix, points = _noisy_helix_points(np.random.default_rng(0), 0.0)
    path = SplinePath(points)
    s = np.linspace(0, path.s_range[1], 301)
    samples = path.positions(s)
    _, dist = helix.distances(samples, s - 0.1)
    assert np.max(dist) < 1e-7
    assert path.s_range[1] == pytest.approx(1.3, abs=1e-6)
    for v in (0.3, 0.77, 1.1):
        d = path.derivatives(v, 4)
        assert np.linalg.norm(d[1]) == pytest.approx(1.0, abs=1e-12)
        for k in (1, 2, 3):
            np.testing.assert_allclose(d[k], _fd(path, v, k, 1e-5), atol=1e-4 * max(1, np.abs(d[k]).max()))


def test_spline_orders_past_its_degree_are_refused():
    _, _, points = _noisy_helix_points(np.random.default_rng(0), 0.0)
    path = SplinePath(points, degree=3)
    path.derivatives(0.5, 3)
    with pytest.raises(InvalidOrderError, match=r"degree-3 spline .* track with order <= 2"):
        path.derivatives(0.5, 4)


def test_tracking_a_smoothed_spline_of_noisy_samples_stays_near_the_true_curve():
    """Points of the paper's helix with 20 µm noise, a smoothing quintic spline (smoothing N σ²),
    tracked at order 3 on the 3R: every tracked point is within (the spline's largest distance
    from the true helix) + error_limit of the true helix."""
    sigma, limit = 2e-5, 1e-4
    chain, helix, points = _noisy_helix_points(np.random.default_rng(1), sigma, count=40, length=0.45)
    path = SplinePath(points, degree=5, smoothing=len(points) * sigma**2)
    s = np.linspace(0, path.s_range[1], 2001)
    _, deviation = helix.distances(path.positions(s), s - 0.1)
    assert np.max(deviation) < 5 * sigma  # smoothing keeps it at the noise level
    q0 = PAPER_Q0
    run = tk.track(chain, q0, path, 3, error_limit=limit)
    assert run.points.shape[0] > 5 and run.s[-1] > path.s_range[1] - 1e-6  # several steps, to the end
    _, true_distance = helix.distances(run.points, run.s - 0.1)
    assert np.max(true_distance) <= np.max(deviation) + limit


@pytest.mark.lowest
def test_spline_spec_from_a_csv_file(tmp_path):
    """SPEC ``spline points=FILE.csv degree=4``: the path goes through the file's points."""
    _, _, points = _noisy_helix_points(np.random.default_rng(2), 0.0, count=20)
    csv = tmp_path / "seam.csv"
    np.savetxt(csv, points, delimiter=",", header="x,y,z")
    path = spec.build(f"spline points={csv} degree=4", np.zeros(3))
    assert isinstance(path, SplinePath) and path.degree == 4
    assert path.closest(points[7]).distance < 1e-9
    with pytest.raises(tk.TrackerError, match="does not exist"):
        spec.build(f"spline points={tmp_path / 'missing.csv'}", np.zeros(3))


@pytest.mark.parametrize("order", [1, 2, 3, 5, 8])
def test_arc_length_derivatives_equal_series_reversion(order):
    """R^(k)(s) by d/ds = (1/|x'|) d/dt equals the route by reverting σ(τ) = ∫|x'| dτ and
    composing (tracker.kinematics.jets), for random Taylor coefficients."""
    from tracker.kinematics import jets
    from tracker.paths import arc_length_derivatives

    x = np.random.default_rng(order).normal(size=(3, order + 2))
    velocity = jets.derivative(x)
    sigma = jets.integral(jets.power(np.sum(jets.mul(velocity, velocity), axis=0), 0.5))[: order + 1]
    coeffs = jets.compose(x[:, : order + 1], jets.reverse(sigma))
    coeffs[:, 0] = x[:, 0]
    expected = (coeffs * jets.factorials(order + 1)).T
    np.testing.assert_allclose(
        arc_length_derivatives(x, order), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max()
    )
