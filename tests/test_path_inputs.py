"""Bad path input is an InvalidPathError (or the order/parameter error) whose message says what
was wrong — never a numpy traceback, a NaN, or a silently wrong curve."""

import math
import time

import numpy as np
import pytest

import tracker as tk
from tracker.cli.spec import build
from tracker.exceptions import InvalidOrderError, InvalidParameterError, InvalidPathError
from tracker.kinematics.jets import Jet

T, N = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])

_U = np.linspace(0.0, 1.0, 10)
_POINTS = np.c_[_U, np.sin(_U), 0.1 * _U]

BAD = {
    "helix rise nan": (lambda: tk.Helix([0, 0, 0], 0.5, math.nan), "rise"),
    "helix turns 0": (lambda: tk.Helix([0, 0, 0], 0.5, 0.1, turns=0), "turns"),
    "helix turns -1": (lambda: tk.Helix([0, 0, 0], 0.5, 0.1, turns=-1), "turns"),
    "helix turns nan": (lambda: tk.Helix([0, 0, 0], 0.5, 0.1, turns=math.nan), "turns"),
    "line length string": (lambda: tk.Line([0, 0, 0], [1, 0, 0], length="1"), "length"),
    "circle radius string": (lambda: tk.Circle([0, 0, 0], "1"), "radius"),
    "circle radius inf": (lambda: tk.Circle([0, 0, 0], math.inf), "radius"),
    "curvature empty": (lambda: tk.FrenetPath([0, 0, 0], T, N, []), "curvature"),
    "curvature 2-D": (lambda: tk.FrenetPath([0, 0, 0], T, N, [[0.5, 0.1]]), "curvature"),
    "curvature 1e300": (lambda: tk.FrenetPath([0, 0, 0], T, N, [1e300]), "curvature"),
    "helix curvature 1e-300": (lambda: tk.Helix.from_frenet([0, 0, 0], T, N, 1e-300, 0.0), "radius"),
    "helix curvature 1e300": (lambda: tk.Helix.from_frenet([0, 0, 0], T, N, 1e300, 0.0), "radius"),
    "frenet degree 0": (lambda: tk.FrenetPath([0, 0, 0], T, N, [0.5], degree=0), "degree"),
    "parametric math.sin": (lambda: tk.ParametricPath(lambda t: [math.sin(t), t, 0 * t], (0, 2)), "numpy"),
    "parametric float(t)": (lambda: tk.ParametricPath(lambda t: [float(t) ** 2, t, 0 * t], (0, 2)), "numpy"),
    "parametric zero speed": (
        lambda: tk.ParametricPath(lambda t: [(t - 1) ** 3, (t - 1) ** 3, 0 * t], (0, 2)),
        "speed",
    ),
    "parametric nan": (lambda: tk.ParametricPath(lambda t: [np.sqrt(t - 1), t, 0 * t], (0, 2)), "finite"),
    "parametric t_range of three": (lambda: tk.ParametricPath(lambda t: [t, t, t], (0, 1, 2)), "t_range"),
    "parametric returns a string": (lambda: tk.ParametricPath(lambda t: "abc", (0, 1)), "3 numbers"),
    "parametric branches on t": (lambda: tk.ParametricPath(lambda t: [t if t > 0 else -t, t, t], (0, 1)), "<lambda>"),
    "parametric not callable": (lambda: tk.ParametricPath([1, 2, 3], (0, 1)), "callable"),
    "spline complex points": (lambda: tk.SplinePath(_POINTS + 1e-3j), "complex numbers"),
    "spline string points": (lambda: tk.SplinePath(_POINTS.astype(str)), "strings"),
    "spline points at 1e300": (lambda: tk.SplinePath(_POINTS * 1e300), r"within ±1e\+150 m"),
    "line complex direction": (lambda: tk.Line([0, 0, 0], [1 + 1j, 0, 0]), "complex numbers"),
    "helix boolean center": (lambda: tk.Helix([True, False, True], 0.5, 0.1), "booleans"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_path_input_is_an_invalid_path_error(case):
    make, word = BAD[case]
    with pytest.raises(InvalidPathError, match=word):
        make()


@pytest.mark.parametrize(
    "path",
    [
        tk.Helix([0, 0, 0], 0.5, 0.1),
        tk.Circle([0, 0, 0], 0.5),
        tk.Line([0, 0, 0], [1, 0, 0]),
        tk.FrenetPath([0, 0, 0], T, N, [0.5]),
    ],
)
def test_every_path_method_checks_s_and_order(path):
    for s in (math.nan, math.inf, "1", None):
        with pytest.raises(InvalidParameterError, match="arc length"):
            path.derivatives(s, 2)
    for order in (-1, 1.5, "2", True):
        with pytest.raises(InvalidOrderError):
            path.derivatives(0.0, order)
    with pytest.raises(InvalidParameterError):
        path.closest([0.5, 0, 0], s_guess=math.nan)
    with pytest.raises(InvalidPathError):
        path.closest([0.5, math.nan, 0])


@pytest.mark.parametrize("path", [tk.Helix([0, 0, 0], 0.5, 0.1), tk.Circle([0, 0, 0], 0.5)])
def test_high_orders_on_helix_and_circle(path):
    """Order 64 and beyond (past the old quarter-turn table): R^(k+4) = ω⁴ R^(k) for k ≥ 2."""
    d = path.derivatives(0.3, 80)
    assert np.all(np.isfinite(d))
    np.testing.assert_allclose(d[70], path.omega**4 * d[66], rtol=1e-10, atol=1e-300)


def test_a_tiny_circle_refuses_the_orders_that_overflow():
    circle = tk.Circle([0, 0, 0], 1e-5)
    assert np.all(np.isfinite(circle.derivatives(0.0, circle.max_order)))
    with pytest.raises(InvalidOrderError, match="overflow"):
        circle.derivatives(0.0, circle.max_order + 1)


def _plain(t):
    """The plain number a jet stands for (what a function leaking its argument to math.* reads)."""
    return t.c[0] if isinstance(t, Jet) else t


@pytest.mark.parametrize("t_range", [(0.0, 2000.0), (-3000.0, 0.0), (1e6, 1e6 + 2000.0), (1e9, 1e9 + 10.0)])
def test_a_curve_far_along_its_parameter_follows_its_jet(t_range):
    """The derivative check is scale-aware: x = 0.3 cos t over [0, 2000] (the check once compared
    -0.228768 with a central difference's -0.228752 over t ± 0.02, and refused it as reading only a
    plain number) and at arguments up to 1e9, where the argument's rounding ε|t| dominates the
    difference quotient, is accepted; a term read as a plain number is still refused there, down
    to a 1e-4 share of the derivative (and wholly at 1e9)."""
    lo = t_range[0]

    def helix(t):
        return [0.3 * np.cos(t), 0.3 * np.sin(t), 0.01 * (t - lo)]

    tk.ParametricPath(helix, t_range)
    leak = 1e-4 if t_range[0] < 1e9 else 0.3

    def leaking(t):
        return [0.3 * np.cos(t) + leak * math.sin(_plain(t)), 0.3 * np.sin(t), 0.01 * (t - lo)]

    with pytest.raises(InvalidPathError, match="reads only a plain number"):
        tk.ParametricPath(leaking, t_range)


def test_the_spec_of_the_probe_far_along_t_is_accepted():
    spec = {"kind": "parametric", "x": "0.3*cos(t)", "y": "0.3*sin(t)", "z": "0.01*t", "t": [0, 2000]}
    path = build(spec, np.zeros(3))
    assert path.t_range == (0.0, 2000.0)


def test_a_fast_frenet_law_follows_its_jet():
    """κ(s) = 1 + 0.5 sin(1e4 s): a central difference over s ± 1e-5 is off by 17 of its 5e3 by
    truncation (the check once refused it); the step follows the series' own scale. A term read
    as a plain number, 2e-3 of the derivative, is refused."""
    path = tk.FrenetPath([0, 0, 0], T, N, curvature=lambda s: 1 + 0.5 * np.sin(1e4 * s))
    assert path.frenet(0.0)[2] == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(InvalidPathError, match="reads only a plain number"):
        tk.FrenetPath([0, 0, 0], T, N, curvature=lambda s: 1 + 0.5 * np.sin(1e4 * s) + 1e-3 * math.sin(1e4 * _plain(s)))


def test_the_follow_tolerance_is_rounding_and_truncation():
    """The tolerance of the derivative check, for a series c_k at t and steps a, b: two values'
    roundings FOLLOW_ROUNDINGS ε (|f| + max |f| + |t| |f'|) over |a - b|, the jet's own, and the
    last term |c_K| h^(K-1); the prediction is the series' quotient (exact for a polynomial)."""
    from tracker.paths import userfunc

    eps = np.finfo(float).eps
    rows = np.array([[2.0, 3.0, 0.0, 0.5]])  # f(t + τ) = 2 + 3 τ + 0.5 τ³
    t, h = 1000.0, 1e-3
    prediction, tolerance = userfunc.follow_tolerance(rows, t, h, -h)
    assert prediction[0] == pytest.approx(3.0 + 0.5 * h * h, rel=1e-15)
    slope = 3.0 + 3 * 0.5 * h * h
    values = userfunc.FOLLOW_ROUNDINGS * eps * (2.0 + 2.0 + t * slope)
    jet = userfunc.FOLLOW_ROUNDINGS * eps * 3.0
    assert tolerance[0] == pytest.approx(2 * values / (2 * h) + jet + 0.5 * h * h, rel=1e-12)


def test_a_tight_frenet_curve_integrates_only_what_is_asked():
    """κ = 1e4 /m steps ~2e-4 m: the curve is integrated INITIAL_KNOTS knots each way when built
    (it once integrated 20,000 knots, 18 s, towards ±5 m and then refused arc lengths nobody
    asked for), further on demand; a bounded range or an arc length the knots left cannot reach is
    refused at once, naming the step."""
    from tracker.paths import frenet

    started = time.perf_counter()
    path = tk.FrenetPath([0, 0, 0], T, N, curvature=[1e4])
    assert len(path._knots) == 2 * frenet.INITIAL_KNOTS + 1
    assert np.linalg.norm(path.derivatives(0.01, 2)[2]) == pytest.approx(1e4, rel=1e-9)
    assert path.closest(path.position(0.02)).distance < 1e-12
    with pytest.raises(InvalidParameterError, match=r"beyond what a FrenetPath integrates .* steps of about 0.00019"):
        path.derivatives(10.0, 2)
    with pytest.raises(InvalidParameterError, match="beyond what a FrenetPath integrates"):
        tk.FrenetPath([0, 0, 0], T, N, curvature=[1e4], s_range=(0.0, 10.0))
    assert time.perf_counter() - started < 10.0


def test_points_far_out_are_not_said_to_coincide():
    """Points at 1e300 overflowed their chords (inf <= 1e-12 inf) and were reported as coinciding:
    they are refused for their size; distinct points at 1e140 m fit."""
    with pytest.raises(InvalidPathError) as caught:
        tk.SplinePath(_POINTS * 1e300)
    assert "coincide" not in str(caught.value)
    assert tk.SplinePath(_POINTS * 1e140).s_range[1] > 1e140


BOUNDED = {
    "line": lambda: tk.Line([0, 0, 0], [1, 0, 0], length=1.0),
    "helix": lambda: tk.Helix([0, 0, 0], 0.5, 0.1, turns=1.0),
    "frenet": lambda: tk.FrenetPath([0, 0, 0], T, N, [0.5], s_range=(-1.0, 1.0)),
    "spline": lambda: tk.SplinePath(_POINTS),
    "parametric": lambda: tk.ParametricPath(lambda t: [t, t * t, 0 * t], (0.0, 1.0)),
}


@pytest.mark.parametrize("kind", sorted(BOUNDED))
def test_a_bounded_path_refuses_arc_lengths_outside_its_range(kind):
    """Every bounded path refuses s beyond its ends in the same words and error class — a bounded
    Line, Helix(turns=...) and FrenetPath(s_range=...) extrapolated silently, where splines and
    parametric curves refused — in derivatives, position and positions; its ends themselves (to
    rounding) are inside."""
    path = BOUNDED[kind]()
    lo, hi = path.s_range
    for s in (lo - 1e-3, hi + 1e-3 * (1 + hi)):
        for call in (lambda: path.derivatives(s, 2), lambda: path.position(s), lambda: path.positions([lo, s])):
            with pytest.raises(InvalidParameterError, match="is outside the path's arc length range"):
                call()
    for s in (lo, hi, hi * (1 + 1e-12)):
        assert np.all(np.isfinite(path.derivatives(s, 2)))
    assert path.positions(np.linspace(lo, hi, 5)).shape == (5, 3)
