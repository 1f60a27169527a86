"""Series tabled at knots (a ParametricPath's x(t), a FrenetPath's κ(s) and τ(s) given as
functions) against jets evaluated at each point (the exact route they replace per call)."""

import numpy as np
import pytest
from problems import random_frame

import tracker as tk
from tracker.paths import frenet, parametric
from tracker.paths.arclength import arc_length_derivatives, power_coefficients
from tracker.paths.userfunc import jet_values

CURVES = {
    "trig": (lambda t: [np.cos(2 * t), np.sin(2 * t), 0.4 * t], (-0.5, 1.5)),
    "fast trig": (lambda t: [np.cos(40 * t), np.sin(40 * t), t], (0.0, 3.0)),
    # a pole at t = ±0.2i: the series' radius of convergence is 0.2 at t = 0
    "runge": (lambda t: [t, 1 / (1 + 25 * t * t), 0.1 * t], (-1.0, 1.0)),
    # a branch point 0.02 from the end of the range
    "log": (lambda t: [t, np.log(t + 1.02), 0.2 * t * t], (-1.0, 1.0)),
}


@pytest.mark.parametrize("name", CURVES)
def test_tabled_taylor_coefficients_equal_a_jet_at_t(name):
    """At random t, the shifted series of the nearest knot equal the jet's coefficients, order by
    order up to TABLE_ORDER (as vectors, to 1e-12 of their size plus 1e-14 of the curve's scale);
    above TABLE_ORDER the jet itself is used."""
    function, t_range = CURVES[name]
    path = tk.ParametricPath(function, t_range)
    assert path._tabled
    rng = np.random.default_rng(1)
    order = parametric.TABLE_ORDER
    for t in rng.uniform(*t_range, 40):
        table = path.taylor(float(t), order)
        exact = jet_values(function, float(t), order, 3)
        size = np.linalg.norm(exact, axis=0)
        scale = np.max(np.abs(exact[:, 0])) + 1.0
        assert np.all(np.linalg.norm(table - exact, axis=0) <= 1e-12 * size + 1e-14 * scale)
    np.testing.assert_array_equal(path.taylor(0.3, order + 2), jet_values(function, 0.3, order + 2, 3))


@pytest.mark.parametrize("name", ["trig", "runge"])
def test_arc_length_derivatives_from_the_table_equal_the_jet_route(name):
    """derivatives(s, 8) from the table equal the series reversion of a jet at t(s), each order's
    vector to 1e-12 of its size (the reversion itself moves by ~5e-14 when t moves by 1e-15)."""
    function, t_range = CURVES[name]
    path = tk.ParametricPath(function, t_range)
    for s in np.linspace(0.05, path.s_range[1] - 0.05, 7):
        exact = arc_length_derivatives(jet_values(function, path.parameter(s), 8, 3), 8)
        error = np.linalg.norm(path.derivatives(s, 8) - exact, axis=1)
        assert np.all(error <= 1e-12 * np.linalg.norm(exact, axis=1))


@pytest.mark.parametrize("name", CURVES)
def test_closest_points_on_the_table_lie_on_the_users_curve(name):
    """The table is the curve: a tabled path's closest point to random points near and far is the
    user's function at its parameter, called on the number t, to 1e-13 of the curve's size, and
    stationary (R'·(R − X) = 0 to 1e-10 of |R − X|), with no call of the function after the build."""
    function, t_range = CURVES[name]
    path = tk.ParametricPath(function, t_range)
    calls = []

    def counted(t):
        calls.append(t)
        return function(t)

    path.function = counted
    rng = np.random.default_rng(7)
    size = max(np.linalg.norm(path.position(s)) for s in np.linspace(*path.s_range, 50))
    for s in rng.uniform(*path.s_range, 30):
        x = path.position(s) + rng.normal(size=3) * rng.choice([1e-4, 0.02, 0.3])
        near = path.closest(x, s_guess=float(s) if rng.uniform() < 0.5 else None)
        assert not calls
        np.testing.assert_allclose(near.point, function(path.parameter(near.s)), rtol=0, atol=1e-13 * size)
        d = path.derivatives(near.s, 1)
        lo, hi = path.s_range
        if lo + 1e-9 < near.s < hi - 1e-9:  # an end may be the closest point without being stationary
            assert abs(d[1] @ (d[0] - x)) <= 1e-10 * max(near.distance, 1e-3)


@pytest.mark.lowest
def test_a_curve_too_rough_for_the_table_takes_jets(monkeypatch):
    """With fewer knots allowed than the curve needs, the path takes a jet at every t: its
    coefficients equal the jet's exactly, and closest points still lie on the curve."""
    monkeypatch.setattr(parametric, "MAX_KNOTS", 8)
    function, t_range = CURVES["runge"]
    path = tk.ParametricPath(function, t_range)
    assert not path._tabled
    np.testing.assert_array_equal(path.taylor(0.1, 3), jet_values(function, 0.1, 3, 3))
    x = np.array([0.1, 0.9, 0.05])
    near = path.closest(x)
    np.testing.assert_allclose(near.point, function(path.parameter(near.s)), atol=1e-12)
    d = path.derivatives(near.s, 1)
    assert abs(d[1] @ (d[0] - x)) < 1e-10


def test_frenet_laws_as_functions_from_the_knots_equal_the_closed_form_helix():
    """κ(s), τ(s) given as (constant) functions: derivatives to order 5, from the knots' series of
    the laws, equal the closed-form helix's over several turns; order 8 (a jet at s) too."""
    rng = np.random.default_rng(6)
    t, n = random_frame(rng)
    path = tk.FrenetPath(np.zeros(3), t, n, lambda s: 0.7 + 0 * s, lambda s: -0.4 + 0 * s)
    helix = tk.Helix.from_frenet(np.zeros(3), t, n, 0.7, -0.4)
    assert path._law_ok.all()
    for s in rng.uniform(-15.0, 15.0, 12):
        for order in (3, 5, 8):
            np.testing.assert_allclose(path.derivatives(s, order), helix.derivatives(s, order), atol=1e-9)


def test_frenet_laws_as_functions_from_the_knots_equal_jets_at_s():
    """Varying κ(s), τ(s) as functions: the derivatives from the knots' series of the laws equal
    those from jets of the laws at s (every knot's verdict set False forces the jets), to 1e-13 of
    each order's size."""
    laws = (lambda s: 0.6 + 0.2 * np.sin(1.3 * s), lambda s: 0.1 * np.cos(s) + 0.05 * s)
    t, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    tabled = tk.FrenetPath(np.zeros(3), t, n, *laws)
    jetted = tk.FrenetPath(np.zeros(3), t, n, *laws)
    assert tabled._law_ok.all() and frenet.LAW_SIZE >= 5
    jetted._law_ok[:] = False
    for s in np.linspace(-4.8, 4.8, 25):
        a, b = tabled.derivatives(s, 5), jetted.derivatives(s, 5)
        assert np.all(np.linalg.norm(a - b, axis=1) <= 1e-13 * (1 + np.linalg.norm(b, axis=1)))


@pytest.mark.lowest
@pytest.mark.parametrize("degree", [0, 1, 3, 15])
def test_power_coefficients_keep_their_length(degree):
    """A Chebyshev series of N terms whose top terms are zero (a fit of a low-degree curve on N
    nodes) converts to N power coefficients, equal to numpy's where numpy keeps them: cheb2poly
    trims trailing zeros in numpy 2.4, which broke the parametric table's pieces."""
    rng = np.random.default_rng(degree)
    coefficients = np.zeros(16)
    coefficients[: degree + 1] = rng.normal(size=degree + 1)
    power = power_coefficients(coefficients)
    assert power.shape == (16,)
    u = np.linspace(-1, 1, 9)
    assert np.allclose(np.polynomial.polynomial.polyval(u, power), np.polynomial.chebyshev.chebval(u, coefficients))
    assert np.all(power[degree + 1 :] == 0.0)
