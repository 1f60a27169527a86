"""Every path kind with compiled geometry as one float64 array, and its closest point and
derivatives as compiled functions of that array: what a compiled loop needs of a path (the
speed ratios in one call, a tracking step in one call, :mod:`tracker.tracking._ratios_kernel`).

A Python call into compiled code costs ~0.2 µs for each array it is handed; a path held as a
dozen arrays (a FrenetPath's knots, breaks, tables, samples, laws) would cost more to hand over
than its arithmetic. :func:`packed` lays them end to end behind a header of offsets:

* Line, Circle, Helix: their ``kernel_form`` as it is (:func:`._kernels.analytic_closest`);
* FrenetPath: header, breaks, knots, the knots' tables of R, T, N, B, the series of κ and τ at
  each knot, which knots' series stand in for functions κ(s), τ(s), the samples, and the
  polynomial coefficients of κ and τ given as derivatives;
* SplinePath and a tabled ParametricPath: header, the arc-length map (the Chebyshev tables of
  s(t), t(s) and |x'(t)|), x(t) as a piecewise power series, the samples.

The functions here do what the classes' methods do, operation for operation, on the same
kernels (:mod:`._kernels`); where a method needs Python — a FrenetPath integrating further, a
curvature law evaluated on a jet, a parametric curve's Taylor series past its table — they return
FALLBACK and the caller takes the method itself. tests/test_packed.py holds them to the methods.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit
from ._kernels import (
    HELIX,
    analytic_closest,
    analytic_derivatives,
    arc_length,
    arc_length_rows,
    frenet_rows,
    locate,
    nearest_sample,
    newton_closest,
    parameter,
    sampled_minima,
    shifted_series,
    taylor_shift,
)

FRENET, SPLINE, PARAMETRIC = 3.0, 4.0, 5.0  # kinds after _kernels.LINE, HELIX
OK, FALLBACK = 0, 1  # status of the packed functions
HEADER = 32
LAW_SIZE = 5  # tracker.paths.frenet.LAW_SIZE (checked equal in the tests)

# header slots of a FrenetPath
_F_DEGREE, _F_KNOTS, _F_SAMPLES, _F_KFN, _F_TFN, _F_KLEN, _F_TLEN, _F_KCONST, _F_TCONST = range(3, 12)
_F_BREAKS, _F_ORIGINS, _F_TABLES, _F_LAWS, _F_LAWOK, _F_SS, _F_SX, _F_KC, _F_TC, _F_GAP = range(12, 22)
# header slots of a re-parameterized path (SplinePath, ParametricPath)
_R_TMIN, _R_TMAX, _R_HALF, _R_PANELS, _R_TABLE_ORDER, _R_PIECES, _R_SIZE, _R_SAMPLES, _R_CHECKS = range(3, 12)
_R_CUM, _R_LEN, _R_TCHEB, _R_SCHEB, _R_VCHEB, _R_BREAKS, _R_ORIGINS, _R_COEFFS, _R_SX, _R_ST, _R_CX = range(12, 23)
_R_TCOLS, _R_SCOLS, _R_VCOLS, _R_GAP = range(23, 27)


# -- packing (Python) ------------------------------------------------------------------------


def _lay_out(header: np.ndarray, slots: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """The header, then each array flattened; slot i of the header holds array i's offset."""
    parts, offset = [header], HEADER
    for slot, array in slots:
        flat = np.ascontiguousarray(array, dtype=np.float64).ravel()
        header[slot] = offset
        parts.append(flat)
        offset += flat.size
    return np.concatenate(parts)


def _pack_frenet(path) -> np.ndarray:
    from .frenet import _Function

    header = np.zeros(HEADER)
    knots = len(path._origins)
    header[0], header[1], header[2] = FRENET, path.s_range[0], path.s_range[1]
    header[_F_DEGREE], header[_F_KNOTS], header[_F_SAMPLES] = path.degree, knots, len(path._samples_s)
    header[_F_GAP] = path._sample_gap
    coefficients = []
    for slot, law in ((0, path._kappa), (1, path._tau)):
        function = isinstance(law, _Function)
        header[_F_KFN + slot] = function
        c = np.zeros(1) if function else law.coefficients
        header[_F_KLEN + slot] = c.size
        header[_F_KCONST + slot] = (not function) and law.constant
        coefficients.append(c)
    return _lay_out(
        header,
        [
            (_F_BREAKS, path._breaks),
            (_F_ORIGINS, path._origins),
            (_F_TABLES, path._pieces),
            (_F_LAWS, path._law_series),
            (_F_LAWOK, path._law_ok.astype(np.float64)),
            (_F_SS, path._samples_s),
            (_F_SX, path._samples_x),
            (_F_KC, coefficients[0]),
            (_F_TC, coefficients[1]),
        ],
    )


def _pack_reparameterized(path, kind: float, table_order: int) -> np.ndarray:
    breaks, origins, coeffs = path._curve
    header = np.zeros(HEADER)
    header[0], header[1], header[2] = kind, path.s_range[0], path.s_range[1]
    header[_R_TMIN], header[_R_TMAX], header[_R_HALF] = path.t_range[0], path.t_range[1], path._half
    header[_R_PANELS], header[_R_TABLE_ORDER] = path._panels, table_order
    header[_R_PIECES], header[_R_SIZE] = coeffs.shape[0], coeffs.shape[1]
    header[_R_SAMPLES], header[_R_CHECKS] = len(path._sample_t), len(path._check_x)
    header[_R_GAP] = path._sample_gap
    header[_R_TCOLS], header[_R_SCOLS], header[_R_VCOLS] = (
        path._t_cheb.shape[1],
        path._s_cheb.shape[1],
        path._speed_cheb.shape[1],
    )
    return _lay_out(
        header,
        [
            (_R_CUM, path._cumulative),
            (_R_LEN, path._lengths),
            (_R_TCHEB, path._t_cheb),
            (_R_SCHEB, path._s_cheb),
            (_R_VCHEB, path._speed_cheb),
            (_R_BREAKS, breaks),
            (_R_ORIGINS, origins),
            (_R_COEFFS, coeffs),
            (_R_SX, path._sample_x),
            (_R_ST, path._sample_t),
            (_R_CX, path._check_x),
        ],
    )


_PACKERS: dict = {}  # path type → how it is packed, filled on the first call (the classes import this module)


def _packers() -> dict:
    from .analytic import Circle, Helix, Line
    from .frenet import FrenetPath
    from .parametric import TABLE_ORDER, ParametricPath
    from .spline import SplinePath

    def frenet(path):
        cache = path.__dict__.get("_packed_cache")
        if cache is None or cache[0] is not path._breaks:
            cache = (path._breaks, _pack_frenet(path))
            path.__dict__["_packed_cache"] = cache
        return cache[1]

    def once(make):
        def packer(path):
            cache = path.__dict__.get("_packed_cache")
            if cache is None:
                cache = (None, make(path))
                path.__dict__["_packed_cache"] = cache
            return cache[1]

        return packer

    def analytic(path):
        return path.kernel_form

    return {
        Line: analytic,
        Helix: analytic,
        Circle: analytic,
        FrenetPath: frenet,
        SplinePath: once(lambda path: _pack_reparameterized(path, SPLINE, -1)),
        ParametricPath: once(
            lambda path: _pack_reparameterized(path, PARAMETRIC, TABLE_ORDER) if path._tabled else None
        ),
    }


def packed(path) -> np.ndarray | None:
    """``path`` as one array for the compiled functions below, or None for a kind they do not
    cover (a user's own Path subclass, a ParametricPath too rough for its table). Kept on the
    path; a FrenetPath's is made again whenever it has integrated further (new breaks)."""
    if not _PACKERS:
        _PACKERS.update(_packers())
    packer = _PACKERS.get(type(path))
    return None if packer is None else packer(path)


def packed_order(blob: np.ndarray) -> float:
    """The highest derivative order :func:`packed_derivatives` gives for ``blob`` (past it,
    FALLBACK: a jet in Python): a ParametricPath's table order, a FrenetPath's law series
    (LAW_SIZE) where κ or τ is a function; else no bound (inf). A caller with a higher order to
    ask takes the path's methods from the start rather than a FALLBACK at every call."""
    kind = blob[0]
    if kind == FRENET and (blob[_F_KFN] != 0.0 or blob[_F_TFN] != 0.0):
        return float(LAW_SIZE)
    if kind >= SPLINE and blob[_R_TABLE_ORDER] >= 0:
        return float(blob[_R_TABLE_ORDER])
    return math.inf


# -- the arrays back, as views ---------------------------------------------------------------


@njit
def _part(blob, slot, size):
    start = int(blob[slot])
    return blob[start : start + size]


@njit
def _frenet(blob):
    """breaks, knots, tables (knots, degree+1, 12), laws (knots, 2, degree+1), law_ok, samples_s,
    samples_x (N, 3), κ's and τ's coefficients."""
    knots, size = int(blob[_F_KNOTS]), int(blob[_F_DEGREE]) + 1
    samples = int(blob[_F_SAMPLES])
    return (
        _part(blob, _F_BREAKS, knots + 1),
        _part(blob, _F_ORIGINS, knots),
        _part(blob, _F_TABLES, knots * size * 12).reshape((knots, size, 12)),
        _part(blob, _F_LAWS, knots * 2 * size).reshape((knots, 2, size)),
        _part(blob, _F_LAWOK, knots),
        _part(blob, _F_SS, samples),
        _part(blob, _F_SX, samples * 3).reshape((samples, 3)),
        _part(blob, _F_KC, int(blob[_F_KLEN])),
        _part(blob, _F_TC, int(blob[_F_TLEN])),
    )


@njit
def _curve(blob):
    """x(t) as a piecewise power series: breaks, origins, coefficients (pieces, K+1, 3)."""
    pieces, size = int(blob[_R_PIECES]), int(blob[_R_SIZE])
    return (
        _part(blob, _R_BREAKS, pieces + 1),
        _part(blob, _R_ORIGINS, pieces),
        _part(blob, _R_COEFFS, pieces * size * 3).reshape((pieces, size, 3)),
    )


@njit
def _arc_map(blob):
    """cumulative, lengths, t(s), s(t) and speed Chebyshev tables (panels, terms)."""
    panels = int(blob[_R_PANELS])
    tc, sc, vc = int(blob[_R_TCOLS]), int(blob[_R_SCOLS]), int(blob[_R_VCOLS])
    return (
        _part(blob, _R_CUM, panels + 1),
        _part(blob, _R_LEN, panels),
        _part(blob, _R_TCHEB, panels * tc).reshape((panels, tc)),
        _part(blob, _R_SCHEB, panels * sc).reshape((panels, sc)),
        _part(blob, _R_VCHEB, panels * vc).reshape((panels, vc)),
    )


# -- derivatives -----------------------------------------------------------------------------


@njit
def in_range(lo, hi, s):
    """Path._check_in_range's test: s in [lo, hi] to 1e-9 of the ends' size."""
    if lo == -math.inf and hi == math.inf:
        return True
    size = 0.0
    if math.isfinite(lo):
        size = abs(lo)
    if math.isfinite(hi):
        size = max(size, abs(hi)) if math.isfinite(lo) else abs(hi)
    slack = 1e-9 * (1.0 + size)
    return lo - slack <= s <= hi + slack


@njit
def _law_series(blob, which, coefficients, laws, i, delta, s, size, use_table, out):
    """FrenetPath._law_at / _Polynomial.series into out (size,); False where a jet is needed."""
    if blob[_F_KFN + which] != 0.0:
        if not use_table:
            return False
        taylor_shift(laws[i, which], delta, size, out)
        return True
    out[:] = 0.0
    if blob[_F_KCONST + which] != 0.0:
        out[0] = coefficients[0]
    else:
        taylor_shift(coefficients, s, size, out)
    return True


@njit
def packed_derivatives(blob, s, order, out):
    """R, R', …, R^(order) at arc length s into out (≥ order+1, 3), as ``path.derivatives`` (its
    range check included): OK, or FALLBACK where the path's method is needed (s outside it or
    past what a FrenetPath has integrated, a jet of a curvature law or of a parametric curve)."""
    kind = blob[0]
    if not in_range(blob[1], blob[2], s):
        return FALLBACK
    if kind <= HELIX:
        analytic_derivatives(blob, s, order, out)
        return OK
    if kind == FRENET:
        breaks, origins, tables, laws, law_ok, _ss, _sx, kc, tc = _frenet(blob)
        if not breaks[0] <= s <= breaks[-1]:
            return FALLBACK
        i = locate(breaks, s)
        size = max(order, 1)
        delta = s - origins[i]
        use_table = size <= LAW_SIZE and law_ok[i] != 0.0
        kappa, tau = np.empty(size), np.empty(size)
        if not _law_series(blob, 0, kc, laws, i, delta, s, size, use_table, kappa):
            return FALLBACK
        if not _law_series(blob, 1, tc, laws, i, delta, s, size, use_table, tau):
            return FALLBACK
        frenet_rows(tables[i], delta, kappa, tau, order, out)
        return OK
    limit = blob[_R_TABLE_ORDER]
    if limit >= 0 and order > limit:
        return FALLBACK
    cumulative, lengths, t_cheb, s_cheb, v_cheb = _arc_map(blob)
    t = parameter(s, blob[_R_TMIN], blob[_R_TMAX], blob[_R_HALF], cumulative, lengths, t_cheb, s_cheb, v_cheb)
    breaks, origins, coeffs = _curve(blob)
    i = locate(breaks, t)
    x = np.empty((3, order + 1))
    shifted_series(coeffs, i, t - origins[i], order + 1, x)
    arc_length_rows(x, order, out)
    return OK


# -- closest points --------------------------------------------------------------------------


@njit
def _frenet_newton(breaks, origins, tables, x, s, lo, hi, point):
    """FrenetPath._newton where no further integration is needed: (status, s, distance)."""
    s = min(max(s, lo), hi)
    if not breaks[0] <= s <= breaks[-1]:
        return FALLBACK, s, math.inf
    a, b = max(lo, breaks[0]), min(hi, breaks[-1])
    s, distance = newton_closest(breaks, origins, tables, x, s, a, b, point)
    if (s <= a and a > lo) or (s >= b and b < hi):  # the integration's end, not the path's
        return FALLBACK, s, distance
    return OK, s, distance


@njit
def _frenet_closest(blob, x, guess, point):
    breaks, origins, pieces, _laws, _ok, samples_s, samples_x, _kc, _tc = _frenet(blob)
    lo, hi = blob[1], blob[2]
    first = math.nan
    if not math.isnan(guess):
        status, s, distance = _frenet_newton(breaks, origins, pieces, x, guess, lo, hi, point)
        if status != OK:
            return status, s, distance
        _, nearest = nearest_sample(samples_x, x)
        if not nearest < distance * (1.0 - 1e-9) - 1e-12:
            return OK, s, distance
        first = s
    ends = math.isfinite(lo) and math.isfinite(hi)
    chosen = sampled_minima(samples_x, x, 2, ends, blob[_F_GAP])
    starts = np.empty(chosen.shape[0] + 1)
    count = 0
    if not math.isnan(first):
        starts[0] = first
        count = 1
    for k in range(chosen.shape[0]):
        starts[count] = samples_s[chosen[k]]
        count += 1
    best_s, best_d = 0.0, math.inf
    best_p = np.empty(3)
    found = False
    for k in range(count):
        status, s, distance = _frenet_newton(breaks, origins, pieces, x, starts[k], lo, hi, point)
        if status != OK:
            return status, s, distance
        if not found or distance < best_d:
            best_s, best_d, found = s, distance, True
            best_p[:] = point
    point[:] = best_p
    return OK, best_s, best_d


@njit
def _reparameterized_closest(blob, x, guess, point):
    """ReparameterizedPath._closest of a SplinePath or a tabled ParametricPath (whose series are
    the curve: no polish): (OK, s, distance)."""
    t_min, t_max = blob[_R_TMIN], blob[_R_TMAX]
    breaks, origins, pieces = _curve(blob)
    samples = int(blob[_R_SAMPLES])
    sample_x = _part(blob, _R_SX, samples * 3).reshape((samples, 3))
    sample_t = _part(blob, _R_ST, samples)
    best_t, best_d = math.nan, math.inf
    best_p = np.empty(3)
    search = True
    found = False
    if not math.isnan(guess):
        cumulative, lengths, t_cheb, s_cheb, v_cheb = _arc_map(blob)
        clipped = min(max(guess, blob[1]), blob[2])
        start = parameter(clipped, t_min, t_max, blob[_R_HALF], cumulative, lengths, t_cheb, s_cheb, v_cheb)
        best_t, best_d = newton_closest(breaks, origins, pieces, x, start, t_min, t_max, point)
        best_p[:] = point
        found = True
        checks = int(blob[_R_CHECKS])
        _, nearest = nearest_sample(_part(blob, _R_CX, checks * 3).reshape((checks, 3)), x)
        search = nearest < best_d * (1.0 - 1e-9) - 1e-12
    if search:
        chosen = sampled_minima(sample_x, x, 3, True, blob[_R_GAP])
        for k in range(chosen.shape[0]):
            t, d = newton_closest(breaks, origins, pieces, x, sample_t[chosen[k]], t_min, t_max, point)
            if not found or d < best_d:
                best_t, best_d, found = t, d, True
                best_p[:] = point
    point[:] = best_p
    cumulative, _lengths, _tc, s_cheb, _vc = _arc_map(blob)
    return OK, arc_length(best_t, t_min, blob[_R_HALF], cumulative, s_cheb), best_d


@njit
def packed_closest(blob, x, guess, point):
    """The closest point of the path to x, as ``path.closest(x, s_guess)`` (``guess`` NaN: None):
    (status, s, distance) with its position in ``point`` (3,). OK; FALLBACK where the path's
    method is needed (a FrenetPath integrating further)."""
    kind = blob[0]
    if kind <= HELIX:
        s, distance = analytic_closest(blob, x, guess, point)
        return OK, s, distance
    if kind == FRENET:
        return _frenet_closest(blob, x, guess, point)
    return _reparameterized_closest(blob, x, guess, point)


@njit
def packed_closest_derivatives(blob, x, guess, order, point, out):
    """:func:`packed_closest` then :func:`packed_derivatives` at its s (what a caller of both
    would do), for a benchmark or a test in one call: (status, s, distance)."""
    status, s, distance = packed_closest(blob, x, guess, point)
    if status != OK:
        return status, s, distance
    return packed_derivatives(blob, s, order, out), s, distance
