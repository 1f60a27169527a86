"""Truncated Taylor arithmetic.

A *series* is an array whose last axis holds normalized Taylor coefficients,

.. math::  x(\\lambda) = \\sum_{k=0}^{K} x_k \\lambda^k, \\qquad x_k = x^{(k)}(0) / k!,

so that ``x[..., k] * factorial(k)`` is the k-th derivative. Leading axes are batch axes.
Every operation below is the exact truncation of the corresponding operation on power
series; each costs O(K²) (Cauchy products and their recurrences), never the n^K partial
tensors of a symbolic or tensor-based route.

:class:`Jet` wraps one scalar series so that a user's own curve ``f(t)``, written with
Python operators and numpy functions (``np.sin``, ``np.exp``, ...), can be evaluated on a
series and so differentiated to any order (used by :class:`tracker.paths.ParametricPath`).
"""

from __future__ import annotations

from functools import lru_cache
from math import factorial
from typing import Any, ClassVar, NoReturn

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import JetOperationError


@lru_cache(maxsize=64)
def _factorials(count: int) -> np.ndarray:
    out = np.array([float(factorial(k)) for k in range(count)])
    out.flags.writeable = False
    return out


def factorials(count: int) -> np.ndarray:
    """``[0!, 1!, ..., (count-1)!]`` as floats (a cached, read-only array)."""
    return _factorials(int(count))


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cauchy product :math:`c_m = \\sum_{i=0}^{m} a_i b_{m-i}`, truncated to the common length."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    size = min(a.shape[-1], b.shape[-1])
    a, b = a[..., :size], b[..., :size]
    out = np.zeros(np.broadcast_shapes(a.shape, b.shape))
    for i in range(size):
        out[..., i:] += a[..., i : i + 1] * b[..., : size - i]
    return out


def div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quotient c = a / b from :math:`b_0 c_k = a_k - \\sum_{j=1}^{k} b_j c_{k-j}`, truncated to
    the common length."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    size = min(a.shape[-1], b.shape[-1])
    a, b = np.broadcast_arrays(a[..., :size], b[..., :size])
    out = np.zeros(a.shape)
    for k in range(a.shape[-1]):
        acc = a[..., k] - np.sum(b[..., 1 : k + 1] * out[..., k - 1 :: -1][..., :k], axis=-1)
        out[..., k] = acc / b[..., 0]
    return out


def sincos(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine of a series.

    From :math:`s' = a' c` and :math:`c' = -a' s`:
    :math:`k s_k = \\sum_{j=1}^{k} j a_j c_{k-j}`, :math:`k c_k = -\\sum_{j=1}^{k} j a_j s_{k-j}`.
    """
    a = np.asarray(a, dtype=float)
    s = np.zeros(a.shape)
    c = np.zeros(a.shape)
    s[..., 0] = np.sin(a[..., 0])
    c[..., 0] = np.cos(a[..., 0])
    for k in range(1, a.shape[-1]):
        ja = a[..., 1 : k + 1] * np.arange(1, k + 1)
        s[..., k] = np.sum(ja * c[..., k - 1 :: -1][..., :k], axis=-1) / k
        c[..., k] = -np.sum(ja * s[..., k - 1 :: -1][..., :k], axis=-1) / k
    return s, c


def exp(a: np.ndarray) -> np.ndarray:
    """Exponential, from :math:`e' = a' e`: :math:`k e_k = \\sum_{j=1}^{k} j a_j e_{k-j}`."""
    a = np.asarray(a, dtype=float)
    e = np.zeros(a.shape)
    e[..., 0] = np.exp(a[..., 0])
    for k in range(1, a.shape[-1]):
        ja = a[..., 1 : k + 1] * np.arange(1, k + 1)
        e[..., k] = np.sum(ja * e[..., k - 1 :: -1][..., :k], axis=-1) / k
    return e


def log(a: np.ndarray) -> np.ndarray:
    """Natural logarithm, from :math:`a l' = a'`."""
    a = np.asarray(a, dtype=float)
    out = np.zeros(a.shape)
    out[..., 0] = np.log(a[..., 0])
    for k in range(1, a.shape[-1]):
        j = np.arange(1, k)
        acc = a[..., k] - np.sum(j * out[..., 1:k] * a[..., k - 1 : 0 : -1], axis=-1) / k
        out[..., k] = acc / a[..., 0]
    return out


def power(a: np.ndarray, r: float) -> np.ndarray:
    """Real power y = a^r (a_0 > 0 unless r is a whole number), from :math:`a y' = r a' y`:

    .. math::  y_k = \\frac{1}{k a_0} \\sum_{j=1}^{k} \\big((r+1) j - k\\big) a_j y_{k-j}.
    """
    a = np.asarray(a, dtype=float)
    if float(r).is_integer() and 0 <= r < 2.0**63:  # by squaring: O(log r) products, any a_0
        out = np.zeros(a.shape)
        out[..., 0] = 1.0
        base, k = a, int(r)
        with np.errstate(over="ignore", invalid="ignore"):  # a huge power overflows to inf, as floats do
            while k:
                if k & 1:
                    out = mul(out, base)
                k >>= 1
                if k:
                    base = mul(base, base)
        return out
    out = np.zeros(a.shape)
    out[..., 0] = a[..., 0] ** r
    for k in range(1, a.shape[-1]):
        j = np.arange(1, k + 1)
        acc = np.sum(((r + 1) * j - k) * a[..., 1 : k + 1] * out[..., k - 1 :: -1][..., :k], axis=-1)
        out[..., k] = acc / (k * a[..., 0])
    return out


def derivative(a: np.ndarray) -> np.ndarray:
    """d/dλ of a series; the last coefficient becomes unknown and is returned as 0."""
    a = np.asarray(a, dtype=float)
    out = np.zeros(a.shape)
    out[..., :-1] = a[..., 1:] * np.arange(1, a.shape[-1])
    return out


def integral(a: np.ndarray) -> np.ndarray:
    """∫_0^λ of a series (constant 0), truncated to the same length."""
    a = np.asarray(a, dtype=float)
    out = np.zeros(a.shape)
    out[..., 1:] = a[..., :-1] / np.arange(1, a.shape[-1])
    return out


def compose(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """f(g(λ)) for a series g with g_0 = 0; f's coefficients are in the variable g.

    ``f`` has shape ``(K+1, ...)``-free layout ``(..., K+1)`` broadcast against ``g``; Horner's
    scheme :math:`f_0 + g(f_1 + g(f_2 + \\dots))`, O(K³).
    """
    f = np.asarray(f, dtype=float)
    g = np.asarray(g, dtype=float)
    size = min(f.shape[-1], g.shape[-1])
    out = np.zeros((*np.broadcast_shapes(f.shape[:-1], g.shape[:-1]), size))
    for k in range(size - 1, -1, -1):
        out = mul(out, g[..., :size]) if k < size - 1 else out
        out[..., 0] += f[..., k]
    return out


def reverse(a: np.ndarray) -> np.ndarray:
    """Series reversion: b with a(b(σ)) = σ, for a scalar series with a_0 = 0, a_1 ≠ 0.

    Coefficient by coefficient: the σ^m coefficient of a∘b is a_1 b_m plus terms in
    b_1..b_{m-1}, so b_m = -(that known part)/a_1.
    """
    a = np.asarray(a, dtype=float)
    size = a.shape[-1]
    b = np.zeros(a.shape)
    if size > 1:
        b[..., 1] = 1.0 / a[..., 1]
    for m in range(2, size):
        known = compose(a[..., : m + 1], b[..., : m + 1])[..., m]
        b[..., m] = -known / a[..., 1]
    return b


class Jet:
    """A truncated Taylor series of one scalar variable, with arithmetic and numpy ufuncs.

    ``Jet.variable(t0, order)`` is the series t0 + τ; evaluating a function written with
    ``+ - * / **`` and ``np.sin``, ``np.cos``, ``np.tan``, ``np.exp``, ``np.log``, ``np.sqrt``
    on it yields the normalized Taylor coefficients of the function at t0.

    Every use that would keep the value and drop the derivatives raises
    :class:`JetOperationError` instead of giving a silently constant result: ``float(jet)``
    (and so ``math.sin(jet)``), ``int``, comparisons (``t > 0``, ``t == 0``), truth tests
    (``if t``, ``t if ... else ...``), and numpy functions other than those above.
    """

    __array_priority__ = 1000

    def __init__(self, coefficients: ArrayLike) -> None:
        self.c = np.asarray(coefficients, dtype=float)

    @classmethod
    def variable(cls, t0: float, order: int) -> Jet:
        c = np.zeros(order + 1)
        c[0] = t0
        if order >= 1:
            c[1] = 1.0
        return cls(c)

    def _lift(self, other: Jet | float) -> Jet:
        if isinstance(other, Jet):
            return other
        c = np.zeros(self.c.shape)
        c[0] = float(other)
        return Jet(c)

    def __add__(self, other: Jet | float) -> Jet:
        return Jet(self.c + self._lift(other).c)

    __radd__ = __add__

    def __sub__(self, other: Jet | float) -> Jet:
        return Jet(self.c - self._lift(other).c)

    def __rsub__(self, other: Jet | float) -> Jet:
        return Jet(self._lift(other).c - self.c)

    def __neg__(self) -> Jet:
        return Jet(-self.c)

    def __pos__(self) -> Jet:
        return self

    def __mul__(self, other: Jet | float) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c * float(other))
        return Jet(mul(self.c, other.c))

    __rmul__ = __mul__

    def __truediv__(self, other: Jet | float) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c / float(other))
        return Jet(div(self.c, other.c))

    def __rtruediv__(self, other: Jet | float) -> Jet:
        return Jet(div(self._lift(other).c, self.c))

    def __pow__(self, r: Jet | float) -> Jet:
        if isinstance(r, Jet):
            return Jet(exp(mul(r.c, log(self.c))))
        return Jet(power(self.c, float(r)))

    def __rpow__(self, base: float) -> Jet:
        return Jet(exp(self.c * np.log(float(base))))

    def _refuse(self, what: str) -> NoReturn:
        raise JetOperationError(
            f"{what} on a Taylor jet would keep its value and drop its derivatives; write the function with "
            f"+ - * / ** and numpy functions ({', '.join(f'np.{n}' for n in self.SUPPORTED)}) instead of math.* "
            "functions, float(), comparisons or branches"
        )

    def __float__(self) -> NoReturn:
        self._refuse("float() (also called by math.sin, math.exp, ...)")

    def __int__(self) -> NoReturn:
        self._refuse("int()")

    def __index__(self) -> NoReturn:
        self._refuse("use as an index")

    def __complex__(self) -> NoReturn:
        self._refuse("complex()")

    def __bool__(self) -> NoReturn:
        self._refuse("a truth test (if/and/or/while)")

    def __lt__(self, other: object) -> NoReturn:
        self._refuse("a comparison (<)")

    def __le__(self, other: object) -> NoReturn:
        self._refuse("a comparison (<=)")

    def __gt__(self, other: object) -> NoReturn:
        self._refuse("a comparison (>)")

    def __ge__(self, other: object) -> NoReturn:
        self._refuse("a comparison (>=)")

    def __eq__(self, other: object) -> NoReturn:
        self._refuse("a comparison (==)")

    def __ne__(self, other: object) -> NoReturn:
        self._refuse("a comparison (!=)")

    __hash__ = object.__hash__

    def __round__(self, ndigits: int | None = None) -> NoReturn:
        self._refuse("round()")

    def __abs__(self) -> NoReturn:
        self._refuse("abs()")

    _UFUNCS: ClassVar[dict] = {
        "sin": lambda c: sincos(c)[0],
        "cos": lambda c: sincos(c)[1],
        "tan": lambda c: div(*sincos(c)),
        "exp": exp,
        "log": log,
        "sqrt": lambda c: power(c, 0.5),
        "negative": lambda c: -c,
        "square": lambda c: mul(c, c),
        "positive": lambda c: c,
    }
    SUPPORTED = ("sin", "cos", "tan", "exp", "log", "sqrt")

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Jet:
        if method != "__call__" or kwargs:
            self._refuse(
                f"np.{ufunc.__name__}.{method}"
                if method != "__call__"
                else f"np.{ufunc.__name__} with keyword arguments {sorted(kwargs)}"
            )
        if ufunc.nin == 1 and ufunc.__name__ in self._UFUNCS:
            return Jet(self._UFUNCS[ufunc.__name__](inputs[0].c))
        binary = {
            "add": "__add__",
            "subtract": "__sub__",
            "multiply": "__mul__",
            "true_divide": "__truediv__",
            "divide": "__truediv__",
            "power": "__pow__",
        }
        if ufunc.nin == 2 and ufunc.__name__ in binary:
            x, y = inputs
            if isinstance(x, Jet):
                return getattr(x, binary[ufunc.__name__])(y)
            return getattr(Jet(np.zeros(y.c.shape)) + x, binary[ufunc.__name__])(y)
        self._refuse(f"np.{ufunc.__name__} (not one of the functions a jet carries)")

    def __repr__(self) -> str:
        return f"Jet({self.c.tolist()})"
