"""Truncated Taylor arithmetic against the Cauchy integral of the same analytic function."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tracker.kinematics import jets

SAMPLES = 128
Z = np.exp(2j * np.pi * np.arange(SAMPLES) / SAMPLES) * 0.5  # circle |λ| = 1/2


def cauchy(values: np.ndarray, size: int) -> np.ndarray:
    """Taylor coefficients of a function sampled on the circle Z (radius 1/2)."""
    return (np.fft.fft(values) / SAMPLES)[:size].real / 0.5 ** np.arange(size)


def polyval(coeffs: np.ndarray, z: np.ndarray) -> np.ndarray:
    return sum(c * z**k for k, c in enumerate(coeffs))


series = arrays(float, st.integers(2, 10), elements=st.floats(-1.0, 1.0))


@pytest.mark.lowest
@settings(max_examples=60, deadline=None)
@given(series, series)
def test_mul_is_the_truncated_polynomial_product(a, b):
    """mul(a, b) equals numpy's polynomial product truncated to the common length."""
    size = min(len(a), len(b))
    expected = np.polynomial.polynomial.polymul(a[:size], b[:size])[:size]
    np.testing.assert_allclose(jets.mul(a, b), np.pad(expected, (0, size - len(expected))), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(series)
def test_elementary_functions_match_the_cauchy_integral(a):
    """sin, cos, exp, log(2 + ·), (2 + ·)^0.7 of a series equal the Taylor coefficients of the
    composed analytic function, read off by FFT on a circle."""
    size = len(a)
    values = polyval(a, Z)
    s, c = jets.sincos(a)
    np.testing.assert_allclose(s, cauchy(np.sin(values), size), atol=1e-9)
    np.testing.assert_allclose(c, cauchy(np.cos(values), size), atol=1e-9)
    np.testing.assert_allclose(jets.exp(a), cauchy(np.exp(values), size), atol=1e-9)
    shifted = a.copy()
    shifted[0] += 3.0
    np.testing.assert_allclose(jets.log(shifted), cauchy(np.log(values + 3.0), size), atol=1e-9)
    np.testing.assert_allclose(jets.power(shifted, 0.7), cauchy((values + 3.0) ** 0.7, size), atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(series, series)
def test_division_inverts_multiplication(a, b):
    b = b.copy()
    b[0] = 1.5 + abs(b[0])
    """mul(div(a, b), b) = a (truncated to the common length), for b_0 ≠ 0."""
    np.testing.assert_allclose(jets.mul(jets.div(a, b), b), a[: min(len(a), len(b))], atol=1e-10)


@settings(max_examples=60, deadline=None)
@given(series)
def test_reversion_is_the_compositional_inverse(a):
    """compose(a, reverse(a)) = σ for a_0 = 0, a_1 ≠ 0."""
    a = a.copy()
    a[0] = 0.0
    a[1] = 1.0 + abs(a[1])  # |a_1| >= 1 keeps the reversed coefficients O(1) (they grow like (a_2/a_1²)^k)
    identity = np.zeros(len(a))
    identity[1] = 1.0
    np.testing.assert_allclose(jets.compose(a, jets.reverse(a)), identity, atol=1e-9)


def test_jet_evaluates_a_user_function_written_with_numpy():
    """A function written with operators and numpy ufuncs, evaluated on Jet.variable, gives its
    Taylor coefficients (checked by the Cauchy integral of the same function)."""

    def f(t):
        return np.sin(t) * np.exp(t) / (2.0 + np.cos(t)) + np.sqrt(1.0 + t * t) - 3.0 * t**3 + 2.0**t

    t0, order = 0.3, 10
    got = f(jets.Jet.variable(t0, order)).c
    np.testing.assert_allclose(got, cauchy(f(t0 + Z), order + 1), atol=1e-10)
