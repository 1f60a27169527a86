"""The paths packed into one array (tracker.paths._packed) and the speed ratios in one compiled call
(tracker.tracking._ratios_kernel) against the routes they replace: the paths' own closest() and
derivatives(), and speed_ratios' general route.

They do the same operations on the same kernels, so wherever they answer they must give the
methods' values to the last bit; where they cannot (a FrenetPath that must integrate further, a
curvature law on a jet, a ParametricPath's series past its table) they must say so rather than answer."""

import math

import numpy as np
import pytest
from problems import PAPER_N, PAPER_T, paper_chain, random_frame

import tracker as tk
from tracker.paths import _packed, frenet
from tracker.paths._packed import FALLBACK, OK, packed, packed_closest, packed_derivatives
from tracker.tracking import _ratios_kernel, coordination


def _paths(point, t, n):
    """One path of every kind with compiled geometry through ``point``, bounded and unbounded."""
    b = np.cross(t, n)

    def curve(u):
        return [point[i] + t[i] * u + 0.3 * n[i] * u * u + 0.1 * b[i] * np.sin(u) * u for i in range(3)]

    return {
        "line": tk.Line(point, t),
        "bounded line": tk.Line(point - 0.5 * t, t, length=1.5),
        "circle": tk.Circle(point - 0.4 * n, 0.4, normal=np.cross(t, n), start=n),
        "helix": tk.Helix.from_frenet(point, t, n, 1.3, 0.4),
        "bounded helix": tk.Helix.from_frenet(point, t, n, 1.3, -0.4, turns=1.5),
        "frenet": tk.FrenetPath(point, t, n, [0.8, 0.3, -0.2], [0.4, 0.1]),
        "frenet κ(s) function": tk.FrenetPath(point, t, n, lambda s: 0.7 + 0.2 * np.sin(s), [0.3]),
        "bounded frenet": tk.FrenetPath(point, t, n, [0.5], [0.2], s_range=(-0.5, 1.0)),
        "parametric": tk.ParametricPath(curve, (-0.6, 0.9)),
        "spline": tk.SplinePath(tk.Helix.from_frenet(point, t, n, 1.0, 0.3).positions(np.linspace(-1, 2, 25))),
    }


def _same_closest(path, x, guess):
    """packed_closest's answer beside path.closest's."""
    point = np.empty(3)
    status, s, distance = packed_closest(packed(path), x, math.nan if guess is None else guess, point)
    return status, s, distance, point, path.closest(x, guess)


@pytest.mark.parametrize("seed", [0, 1])
def test_packed_geometry_is_the_methods(seed):
    """Closest points (with and without a guess, near and far from the path) and derivatives of
    orders 0-6 of every packed kind equal the path's methods bit for bit wherever the packed route
    answers, and it answers for the bulk of the queries (a FrenetPath integrating further is the
    only exception)."""
    rng = np.random.default_rng(seed)
    point = rng.normal(size=3)
    t, n = random_frame(rng)
    answered = 0
    for name, path in _paths(point, t, n).items():
        lo, hi = path.s_range
        for k in range(40):
            x = point + rng.normal(size=3) * (0.05 if k % 3 else 0.6)
            guess = None if k % 2 else float(np.clip(rng.uniform(-0.5, 1.0), lo, hi))
            status, s, distance, near, ref = _same_closest(path, x, guess)
            if status == FALLBACK:
                assert "frenet" in name, (name, k)
                continue
            answered += 1
            assert (s, distance) == (ref.s, ref.distance), (name, k)
            np.testing.assert_array_equal(near, ref.point)
            for order in (0, 1, 3, 6):
                if path.max_order is not None and order > path.max_order:
                    continue
                out = np.empty((order + 1, 3))
                if packed_derivatives(packed(path), s, order, out) == OK:
                    np.testing.assert_array_equal(out, path.derivatives(s, order), err_msg=f"{name} order {order}")
                else:  # a jet of the curvature law (orders past LAW_SIZE), a parametric curve past its table
                    assert name in ("frenet κ(s) function", "parametric") and order == 6, (name, order)
    assert answered >= 0.9 * 40 * 10


def test_packed_refuses_what_needs_python():
    """An arc length past what a FrenetPath has integrated, or outside a bounded path, is FALLBACK
    (the method integrates further, or refuses); a FrenetPath packs again once it has integrated
    further, and answers there afterwards."""
    path = tk.FrenetPath([0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5], [0.1])
    far = float(path._breaks[-1]) + 3.0
    out = np.empty((4, 3))
    blob = packed(path)
    assert packed_derivatives(blob, far, 3, out) == FALLBACK
    expected = path.derivatives(far, 3)  # integrates further
    again = packed(path)
    assert again is not blob and again.size > blob.size
    assert packed_derivatives(again, far, 3, out) == OK
    np.testing.assert_array_equal(out, expected)
    line = tk.Line([0, 0, 0], [1, 0, 0], length=1.0)
    assert packed_derivatives(packed(line), 1.5, 2, out) == FALLBACK
    assert packed_derivatives(packed(line), 1.0 + 1e-10, 2, out) == OK  # inside the ends' rounding slack
    assert frenet.LAW_SIZE == _packed.LAW_SIZE


def test_kinds_without_packing():
    """A user's own Path subclass is not packed (its methods are what it is)."""

    class Mine(tk.Line):
        pass

    assert packed(Mine([0, 0, 0], [1, 0, 0])) is None
    assert packed(tk.Line([0, 0, 0], [1, 0, 0])) is not None


def _general(chain, q0, path, order, s=None, leading=None):
    lead = -1 if leading is None else chain.joint_index(leading)
    return coordination._speed_ratios_general(chain, q0, path, order, leading, s, 1e-6, lead)


def _assert_same_ratios(a, b):
    assert (a.s, a.leading, a.condition, a.rank, a.warning) == (b.s, b.leading, b.condition, b.rank, b.warning)
    np.testing.assert_array_equal(a.ratios, b.ratios)
    np.testing.assert_array_equal(a.arc_length_rates, b.arc_length_rates)
    np.testing.assert_array_equal(a.residuals, b.residuals)
    np.testing.assert_array_equal(a.q0, b.q0)


@pytest.mark.parametrize("order", [1, 3, 8])
def test_speed_ratios_compiled_call_is_the_general_route(order, monkeypatch):
    """tk.speed_ratios on every packed kind, with and without s= and a named leading joint, equals
    the general route's SpeedRatios field for field, and is made by the compiled call (REGULAR)
    except where a curvature law needs a jet."""
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    point = chain.position(q0)
    taken = []
    original = _ratios_kernel.speed_ratios_path

    def spy(*args):
        out = original(*args)
        taken.append(out[0])
        return out

    monkeypatch.setattr(_ratios_kernel, "speed_ratios_path", spy)
    for name, path in _paths(point, PAPER_T, PAPER_N).items():
        if path.max_order is not None and order > path.max_order:
            continue
        s = path.closest(point).s
        for kwargs in ({}, {"s": s}, {"leading": "joint2"}):
            taken.clear()
            a = tk.speed_ratios(chain, q0, path, order, **kwargs)
            _assert_same_ratios(a, _general(chain, q0, path, order, **kwargs))
            jet = name == "frenet κ(s) function" and order > _packed.LAW_SIZE  # its law's series by a jet
            assert taken[-1] == (_ratios_kernel.GENERAL if jet else _ratios_kernel.REGULAR), (name, kwargs)
            q0[0] += 0.0  # the caller's array, unchanged by the call
    assert taken


def test_speed_ratios_compiled_call_refers_what_it_cannot_say():
    """A pose outside its limits, NaN, off the path, or singular is answered by the general route's
    own errors and warnings, whatever the compiled call saw; a read-only or strided q0 is copied by
    check_q, not handed to the kernel (which is compiled for writeable contiguous arrays)."""
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    path = tk.Helix.from_frenet(chain.position(q0), PAPER_T, PAPER_N, 0.5, 0.5)
    with pytest.raises(tk.JointLimitError):
        tk.speed_ratios(chain, np.array([20.0, 0.3, 0.5]), path, 3)
    with pytest.raises(tk.InvalidConfigurationError):
        tk.speed_ratios(chain, np.array([np.nan, 0.3, 0.5]), path, 3)
    with pytest.raises(tk.PointNotOnPathError):
        tk.speed_ratios(chain, q0 + 0.01, path, 3)
    frozen = q0.copy()
    frozen.flags.writeable = False
    _assert_same_ratios(tk.speed_ratios(chain, frozen, path, 3), tk.speed_ratios(chain, q0, path, 3))
    strided = np.repeat(q0, 2)[::2]
    _assert_same_ratios(tk.speed_ratios(chain, strided, path, 3), tk.speed_ratios(chain, q0, path, 3))
    with pytest.raises(tk.JointSelectionError):
        tk.speed_ratios(chain, q0, path, 3, leading="nope")


def test_the_newton_steps_second_derivatives_are_local_derivatives_bit_for_bit():
    """tracker.paths._kernels.second_derivatives (x, x', x'' of a piece's series in nine registers,
    what every Newton step of a closest point reads) is local_derivatives(…, 2, 0, …) to the last
    bit, sign of zero included, on series of degree 0 to 24 whose sizes span 1e-5 to 1e5, at
    offsets including 0."""
    from tracker.paths._kernels import local_derivatives, second_derivatives

    rng = np.random.default_rng(3)
    for degree in (0, 1, 2, 3, 8, 24):
        for trial in range(300):
            coeffs = rng.normal(size=(4, degree + 1, 12)) * 10.0 ** rng.uniform(-5, 5)
            coeffs[rng.random(coeffs.shape) < 0.1] = 0.0
            delta = 0.0 if trial % 13 == 0 else rng.uniform(-0.4, 0.4)
            expected, got = np.empty((3, 3)), np.empty((3, 3))
            local_derivatives(coeffs, 2, delta, 2, 0, expected)
            second_derivatives(coeffs, 2, delta, got)
            np.testing.assert_array_equal(got, expected)
            assert np.array_equal(np.signbit(got), np.signbit(expected))
