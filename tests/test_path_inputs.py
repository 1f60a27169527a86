"""Bad path input is an InvalidPathError (or the order/parameter error) whose message says what
was wrong — never a numpy traceback, a NaN, or a silently wrong curve."""

import math

import numpy as np
import pytest

import tracker as tk
from tracker.exceptions import InvalidOrderError, InvalidParameterError, InvalidPathError

T, N = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])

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
