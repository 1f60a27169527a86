"""Compiled kernels (numba) for path geometry: the per-call work of closest points and
derivatives, which in numpy costs more in call overhead than in arithmetic (a few dozen numbers).

Every curve without a closed form is held, for these kernels, as a **piecewise power series**:
pieces i = 0..P-1 covering ``breaks[i] <= t <= breaks[i+1]``, each a polynomial in the offset
from its own ``origins[i]``,

.. math::  x(t) = \\sum_{j=0}^{K} c_{i,j}\\, (t - o_i)^j,

``coeffs`` of shape (P, K+1, D) with the curve's coordinates in columns 0..2 (a FrenetPath keeps
its frame T, N, B in columns 3..11). A FrenetPath's knots (origin = knot, the piece reaching half
way to each neighbour), a spline's piecewise polynomial (origin = left break) and the Chebyshev
table of a parametric curve (origin = panel centre) are all of this form, so the one safeguarded
Newton below serves them all.

The kernels run as plain Python under ``NUMBA_DISABLE_JIT=1`` (the same code either way); the
tests compare them with the closed forms of the helix and with finite differences.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit

MAX_STARTS = 32  # the most Newton starts a closest point without a guess takes from the samples

# -- piecewise power series ------------------------------------------------------------------


@njit
def locate(breaks, t):
    """The piece i with breaks[i] <= t < breaks[i+1] (clamped to the first and last piece)."""
    lo, hi = 0, breaks.shape[0] - 2
    if t <= breaks[1]:
        return 0
    if t >= breaks[hi]:
        return hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if breaks[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit
def local_derivatives(coeffs, i, delta, order, column, out):
    """out[m, c] = d^m/dt^m of column ``column + c`` (c = 0, 1, 2) of piece i at offset delta,
    m = 0..order (Horner on Σ j!/(j-m)! c_j Δ^(j-m)). The 3 (order + 1) sums run side by side,
    term by term (independent chains, not one after another: the same operations on each)."""
    degree = coeffs.shape[1] - 1
    for m in range(order + 1):
        for c in range(3):
            out[m, c] = 0.0
    for j in range(degree, -1, -1):
        fall = 1.0
        for m in range(min(order, j) + 1):
            if m > 0:
                fall *= j - (m - 1)
            for c in range(3):
                out[m, c] = out[m, c] * delta + fall * coeffs[i, j, column + c]


@njit
def second_derivatives(coeffs, i, delta, out):
    """:func:`local_derivatives` of order 2 and columns 0..2, the same operations in the same order
    on nine numbers held in registers (the Newton steps' x, x', x'': 0.12 → 0.07 µs on degree 24)."""
    degree = coeffs.shape[1] - 1
    x0 = x1 = x2 = d0 = d1 = d2 = e0 = e1 = e2 = 0.0
    for j in range(degree, 1, -1):
        f = 1.0 * j
        g = f * (j - 1)
        c0, c1, c2 = coeffs[i, j, 0], coeffs[i, j, 1], coeffs[i, j, 2]
        x0, x1, x2 = x0 * delta + 1.0 * c0, x1 * delta + 1.0 * c1, x2 * delta + 1.0 * c2
        d0, d1, d2 = d0 * delta + f * c0, d1 * delta + f * c1, d2 * delta + f * c2
        e0, e1, e2 = e0 * delta + g * c0, e1 * delta + g * c1, e2 * delta + g * c2
    for j in range(min(degree, 1), -1, -1):  # the terms of degree 1 and 0: no x'' (x' of degree 0 neither)
        c0, c1, c2 = coeffs[i, j, 0], coeffs[i, j, 1], coeffs[i, j, 2]
        x0, x1, x2 = x0 * delta + 1.0 * c0, x1 * delta + 1.0 * c1, x2 * delta + 1.0 * c2
        if j == 1:
            d0, d1, d2 = d0 * delta + 1.0 * c0, d1 * delta + 1.0 * c1, d2 * delta + 1.0 * c2
    out[0, 0], out[0, 1], out[0, 2] = x0, x1, x2
    out[1, 0], out[1, 1], out[1, 2] = d0, d1, d2
    out[2, 0], out[2, 1], out[2, 2] = e0, e1, e2


@njit
def _squared_distance(coeffs, origins, breaks, x, t, local):
    i = locate(breaks, t)
    second_derivatives(coeffs, i, t - origins[i], local)
    d0, d1, d2 = local[0, 0] - x[0], local[0, 1] - x[1], local[0, 2] - x[2]
    return 0.5 * (d0 * d0 + d1 * d1 + d2 * d2)


@njit
def newton_closest(breaks, origins, coeffs, x, t, lo, hi, point):
    """A local minimum of f(t) = |x(t) - X|²/2 inside [lo, hi], from t.

    Newton's step -f'/f'' with f' = x'·(x - X), f'' = x''·(x - X) + |x'|², a descent step
    (-f') where f'' <= 0, steps halved until f decreases, so it never leaves the basin it starts
    in; it stops when a step below 1e-9 is taken with f'' > 0 (in Newton's quadratic basin the
    error left is ~ step²). Writes x(t) into ``point`` and returns (t, |x(t) - X|)."""
    local = np.empty((3, 3))
    t = min(max(t, lo), hi)
    f = _squared_distance(coeffs, origins, breaks, x, t, local)
    for _ in range(60):
        d0, d1, d2 = local[0, 0] - x[0], local[0, 1] - x[1], local[0, 2] - x[2]
        grad = local[1, 0] * d0 + local[1, 1] * d1 + local[1, 2] * d2
        curv = (
            local[2, 0] * d0
            + local[2, 1] * d1
            + local[2, 2] * d2
            + local[1, 0] * local[1, 0]
            + local[1, 1] * local[1, 1]
            + local[1, 2] * local[1, 2]
        )
        step = -grad / curv if curv > 1e-12 * (1.0 + abs(grad)) else -grad
        new = min(max(t + step, lo), hi)
        if abs(new - t) <= 1e-15 * (1.0 + abs(t)) or (abs(new - t) < 1e-9 and curv > 0.0):
            t = new
            break
        f_new = _squared_distance(coeffs, origins, breaks, x, new, local)
        for _ in range(40):
            if f_new <= f or abs(new - t) <= 1e-15 * (1.0 + abs(t)):
                break
            new = t + 0.5 * (new - t)
            f_new = _squared_distance(coeffs, origins, breaks, x, new, local)
        t, f = new, f_new
    i = locate(breaks, t)
    local_derivatives(coeffs, i, t - origins[i], 0, 0, local)
    point[0], point[1], point[2] = local[0, 0], local[0, 1], local[0, 2]
    d0, d1, d2 = point[0] - x[0], point[1] - x[1], point[2] - x[2]
    return t, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit
def polish_step(breaks, origins, coeffs, x, t, p, lo, hi, point):
    """One Newton step on |x(t) - X|²/2 with x(t) = p exact and x', x'' from the series; returns
    (t_new, done). ``done`` when the step is below 1e-7 (1 + |t|): then ``point`` holds
    p + δ x' + δ²/2 x'' (an error ~ δ times the series' error in x', and δ³), t_new = t + δ.
    A curvature f'' <= 0 (not near a minimum) is done with no step (point = p)."""
    local = np.empty((3, 3))
    i = locate(breaks, t)
    second_derivatives(coeffs, i, t - origins[i], local)
    d0, d1, d2 = p[0] - x[0], p[1] - x[1], p[2] - x[2]
    grad = local[1, 0] * d0 + local[1, 1] * d1 + local[1, 2] * d2
    curv = local[2, 0] * d0 + local[2, 1] * d1 + local[2, 2] * d2
    curv += local[1, 0] * local[1, 0] + local[1, 1] * local[1, 1] + local[1, 2] * local[1, 2]
    if not curv > 0.0:
        for c in range(3):
            point[c] = p[c]
        return t, True
    new = min(max(t - grad / curv, lo), hi)
    delta = new - t
    if abs(delta) <= 1e-7 * (1.0 + abs(t)):
        for c in range(3):
            point[c] = p[c] + delta * (local[1, c] + 0.5 * delta * local[2, c])
        return new, True
    return new, False


@njit
def curve_derivatives(breaks, origins, coeffs, t, order, out):
    """x(t), x'(t), …, x^(order)(t) of columns 0..2, into out (order+1, 3)."""
    i = locate(breaks, t)
    local_derivatives(coeffs, i, t - origins[i], order, 0, out)


@njit
def nearest_sample(samples, x):
    """(index, distance) of the sample (N, 3) nearest to x."""
    best, where = math.inf, 0
    for k in range(samples.shape[0]):
        d0, d1, d2 = samples[k, 0] - x[0], samples[k, 1] - x[1], samples[k, 2] - x[2]
        d = d0 * d0 + d1 * d1 + d2 * d2
        if d < best:
            best, where = d, k
    return where, math.sqrt(best)


@njit
def sample_distances(samples, x, out):
    """out[k] = |samples[k] - x|²."""
    for k in range(samples.shape[0]):
        d0, d1, d2 = samples[k, 0] - x[0], samples[k, 1] - x[1], samples[k, 2] - x[2]
        out[k] = d0 * d0 + d1 * d1 + d2 * d2


@njit
def _no_farther(qa, qb):
    """√qa ≤ √qb as rounded (the distances' own comparison) from their squares: qa ≤ qb decides
    it, and √ rounds two squares apart by more than a relative 2⁻⁵¹ apart too; nearer than that
    (or NaN) the square roots are taken and compared."""
    return qa <= qb or (not qa > qb * (1.0 + 1e-14) and math.sqrt(qa) == math.sqrt(qb))


@njit
def sampled_minima(samples, x, count, ends, slack):
    """Indices of the samples (N, 3) where the distance to x has a local minimum, nearest first:
    the ``count`` nearest, and every other within ``slack`` of the nearest (at most MAX_STARTS in
    all: a coarse sampling ranks minima wrongly by up to half the arc length between samples, so
    with ``slack`` that long the nearest point's basin is among them); the two ends count too when
    ``ends`` (a bounded path), and the nearest sample when there is no other.

    The minima are found on the squared distances (:func:`_no_farther`: the same answers as on
    the distances, ties included), and only the candidates' square roots are taken."""
    n = samples.shape[0]
    squared = np.empty(n)
    sample_distances(samples, x, squared)
    if n < 3:
        return np.argsort(np.sqrt(squared))[:count]
    candidates = np.empty(n, dtype=np.int64)
    size = 0
    for i in range(1, n - 1):
        if _no_farther(squared[i], squared[i - 1]) and _no_farther(squared[i], squared[i + 1]):
            candidates[size] = i
            size += 1
    if ends:
        candidates[size] = 0
        candidates[size + 1] = n - 1
        size += 2
    if size == 0:
        candidates[0] = np.argmin(np.sqrt(squared))
        size = 1
    chosen = candidates[:size]
    dist = np.empty(size)
    for k in range(size):
        dist[k] = math.sqrt(squared[chosen[k]])
    order = np.argsort(dist)
    ranked = chosen[order]
    keep = min(count, size)
    while keep < min(size, MAX_STARTS) and dist[order[keep]] <= dist[order[0]] + slack:
        keep += 1
    return ranked[:keep]


@njit
def taylor_shift(coefficients, s, size, out):
    """Normalized Taylor coefficients at s of the polynomial Σ c_m s^m, the first ``size`` of them
    (zero past its degree): repeated synthetic division, b_j = Σ_{m>=j} C(m, j) c_m s^(m-j)."""
    n = coefficients.shape[0]
    b = coefficients.copy()
    for i in range(min(size, n)):  # pass i leaves b[i] final: the passes past size change no b[j] kept
        for k in range(n - 2, i - 1, -1):
            b[k] += s * b[k + 1]
    for j in range(size):
        out[j] = b[j] if j < n else 0.0


@njit
def shifted_series(coeffs, i, delta, size, out):
    """Normalized Taylor coefficients (3, size) of piece i at offset delta (zero past its
    degree): b_m = Σ_{p>=m} C(p, m) a_p Δ^(p-m), one synthetic division per coordinate."""
    n = coeffs.shape[1]
    b = np.empty((n, 3))
    for j in range(n):
        for c in range(3):
            b[j, c] = coeffs[i, j, c]
    for q in range(min(size, n)):  # pass q leaves b[q] final: the passes past size change no b[j] kept
        for k in range(n - 2, q - 1, -1):
            for c in range(3):  # the coordinates side by side (the same operations on each)
                b[k, c] += delta * b[k + 1, c]
    for c in range(3):
        for j in range(size):
            out[c, j] = b[j, c] if j < n else 0.0


# -- the Frenet-Serret recursion -------------------------------------------------------------


@njit
def frenet_rows(table, delta, kappa, tau, order, out):
    """R, R', …, R^(order) at offset delta from a knot, into out (order+1, 3).

    R and the frame T, N, B come from the knot's series (``table`` (K+1, 12): R, T, N, B), the
    frame re-orthonormalized (Gram-Schmidt); R^{(k)} = α T + β N + γ B with α ← α' − κβ,
    β ← β' + κα − τγ, γ ← γ' + τβ from R' = T (α = 1), on the normalized Taylor series
    ``kappa``, ``tau`` (length >= order) of κ and τ at the point."""
    degree = table.shape[0] - 1
    r0 = r1 = r2 = t0 = t1 = t2 = n0 = n1 = n2 = 0.0
    for j in range(degree, -1, -1):  # the 9 Horner sums R, T, N side by side, in registers (B = T × N)
        row = table[j]
        r0, r1, r2 = r0 * delta + row[0], r1 * delta + row[1], r2 * delta + row[2]
        t0, t1, t2 = t0 * delta + row[3], t1 * delta + row[4], t2 * delta + row[5]
        n0, n1, n2 = n0 * delta + row[6], n1 * delta + row[7], n2 * delta + row[8]
    out[0, 0], out[0, 1], out[0, 2] = r0, r1, r2
    if order == 0:
        return
    norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    t0, t1, t2 = t0 / norm, t1 / norm, t2 / norm
    dot = n0 * t0 + n1 * t1 + n2 * t2
    n0, n1, n2 = n0 - dot * t0, n1 - dot * t1, n2 - dot * t2
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / norm, n1 / norm, n2 / norm
    b0, b1, b2 = t1 * n2 - t2 * n1, t2 * n0 - t0 * n2, t0 * n1 - t1 * n0
    size = order
    work = np.zeros(6 * size)  # one allocation: α, β, γ and their next values
    alpha, beta, gamma = work[:size], work[size : 2 * size], work[2 * size : 3 * size]
    na, nb, ng = work[3 * size : 4 * size], work[4 * size : 5 * size], work[5 * size :]
    alpha[0] = 1.0
    for k in range(1, order + 1):
        if k > 1:
            m = size - k + 1
            for i in range(m):
                ka = kb = tg = tb = 0.0
                for j in range(i + 1):
                    kj, tj = kappa[j], tau[j]
                    ka += kj * alpha[i - j]
                    kb += kj * beta[i - j]
                    tg += tj * gamma[i - j]
                    tb += tj * beta[i - j]
                na[i] = (i + 1) * alpha[i + 1] - kb
                nb[i] = (i + 1) * beta[i + 1] + ka - tg
                ng[i] = (i + 1) * gamma[i + 1] + tb
            for i in range(m):
                alpha[i], beta[i], gamma[i] = na[i], nb[i], ng[i]
        a, b, g = alpha[0], beta[0], gamma[0]
        out[k, 0] = a * t0 + b * n0 + g * b0
        out[k, 1] = a * t1 + b * n1 + g * b1
        out[k, 2] = a * t2 + b * n2 + g * b2


# -- arc length of a curve in another parameter ----------------------------------------------


@njit
def clenshaw(u, c):
    """Σ c_k T_k(u) (Clenshaw's recurrence)."""
    b1 = b2 = 0.0
    u2 = 2.0 * u
    for k in range(c.shape[0] - 1, 0, -1):
        b1, b2 = u2 * b1 - b2 + c[k], b1
    return u * b1 - b2 + c[0]


@njit
def _panel_u(t, t_min, half, panels):
    i = int((t - t_min) / (2.0 * half))
    i = min(max(i, 0), panels - 1)
    return i, (t - (t_min + 2.0 * half * i)) / half - 1.0


@njit
def arc_length(t, t_min, half, cumulative, s_cheb):
    """s(t): the panel's Chebyshev series of ∫|x'| dt, plus the lengths of the panels before."""
    i, u = _panel_u(t, t_min, half, s_cheb.shape[0])
    return cumulative[i] + clenshaw(u, s_cheb[i])


@njit
def parameter(s, t_min, t_max, half, cumulative, lengths, t_cheb, s_cheb, speed_cheb):
    """t(s): the inverse table on the panel of s, then Newton on s(t) - s (ds/dt = |x'|) until it
    has converged, kept inside the bracket it narrows (s(t) increases): where the speed varies
    sharply (a spline's tight turn in its chord parameter) the table alone can be far off, and
    one step left t(s) 3.7e-4 m from the curve's own s(t), so a closest point and the derivatives
    at its arc length described different points."""
    i = locate(cumulative, s)  # the panel with cumulative[i] <= s < cumulative[i+1]
    u = 2.0 * (s - cumulative[i]) / lengths[i] - 1.0
    t = min(max(clenshaw(u, t_cheb[i]), t_min), t_max)
    lo, hi = t_min, t_max
    for _ in range(60):
        j, v = _panel_u(t, t_min, half, lengths.shape[0])
        gap = cumulative[j] + clenshaw(v, s_cheb[j]) - s
        if gap < 0.0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        step = gap / clenshaw(v, speed_cheb[j])
        new = t - step
        if not lo <= new <= hi:  # Newton left the bracket: bisect
            new = 0.5 * (lo + hi)
        if abs(new - t) <= 1e-15 * (1.0 + abs(t)) or hi - lo <= 1e-15 * (1.0 + abs(t)):
            return new
        t = new
    return t


@njit
def arc_length_rows(x, order, out):
    """R, R', …, R^(order) in arc length, into out (order+1, 3), from the normalized Taylor
    coefficients x (3, >= order+1) of a curve in a regular parameter t.

    With v = |x'(t)| and w = 1/v as Taylor series in t (v from v² = x'·x' by the square-root
    recurrence 2 v_0 v_m = a_m - Σ_{j=1}^{m-1} v_j v_{m-j}, and v w = 1), d/ds = w d/dt, so
    R^{(k+1)} = w · d/dt R^{(k)}: one series derivative and one truncated product per order;
    R^{(k)}(s) is the constant term."""
    for c in range(3):
        out[0, c] = x[c, 0]
    if order == 0:
        return
    series = np.zeros((3, order))
    for c in range(3):
        for j in range(order):
            series[c, j] = (j + 1) * x[c, j + 1]
    square = np.zeros(order)
    for m in range(order):
        acc = 0.0
        for j in range(m + 1):
            acc += series[0, j] * series[0, m - j] + series[1, j] * series[1, m - j] + series[2, j] * series[2, m - j]
        square[m] = acc
    v = np.zeros(order)
    w = np.zeros(order)
    v[0] = math.sqrt(square[0])
    w[0] = 1.0 / v[0]
    for m in range(1, order):
        acc = square[m]
        for j in range(1, m):
            acc -= v[j] * v[m - j]
        v[m] = acc / (2.0 * v[0])
        acc = 0.0
        for j in range(1, m + 1):
            acc += v[j] * w[m - j]
        w[m] = -acc * w[0]
    work = np.zeros(order)
    for k in range(1, order + 1):
        size = order - k + 1
        for c in range(3):
            if k > 1:
                for j in range(size):
                    series[c, j] = (j + 1) * series[c, j + 1]
            for i in range(size):
                acc = 0.0
                for j in range(i + 1):
                    acc += w[i - j] * series[c, j]
                work[i] = acc
            for i in range(size):
                series[c, i] = work[i]
            out[k, c] = series[c, 0]


# -- helix -------------------------------------------------------------------------------------

TWO_PI = 2.0 * math.pi
FAR_ANGLE = 2.0**22  # [rad] an angle this large is rounded to ~1e-9 rad


@njit
def _helix_f(r, h, u, v, z, t):
    return (r * math.cos(t) - u) ** 2 + (r * math.sin(t) - v) ** 2 + (h * t - z) ** 2


@njit
def helix_theta_newton(r, h, u, v, z, theta, lo, hi):
    """A local minimum of F(θ) = (r cos θ - u)² + (r sin θ - v)² + (hθ - z)² in [lo, hi], from θ
    (the point X in the helix's frame (e_1, e_2, a) is (u, v, z); radius r, rise h per radian).

    F'/2 = r(u sin θ - v cos θ) + h(hθ - z),  F''/2 = r(u cos θ + v sin θ) + h²: Newton's step,
    a bounded descent step where F'' ≤ 0, halved until F decreases. Returns (θ, F)."""
    theta = min(max(theta, lo), hi)
    f = _helix_f(r, h, u, v, z, theta)
    for _ in range(60):
        ct, st = math.cos(theta), math.sin(theta)
        grad = r * (u * st - v * ct) + h * (h * theta - z)
        curv = r * (u * ct + v * st) + h * h
        if grad == 0.0 and curv <= 0.0:  # X on the axis of a circle: every angle is as near
            return theta, f
        step = -grad / curv if curv > 0.0 else -math.copysign(0.5, grad)
        step = max(-1.0, min(1.0, step))  # within a sixth of a turn: stay in the basin
        new = min(max(theta + step, lo), hi)
        if abs(new - theta) < 1e-9 and curv > 0.0:
            # in Newton's quadratic basin: this step leaves an error ~ step² (below rounding)
            return new, _helix_f(r, h, u, v, z, new)
        f_new = _helix_f(r, h, u, v, z, new)
        while f_new > f and abs(new - theta) > 4e-16 * (1.0 + abs(theta)):
            new = theta + 0.5 * (new - theta)
            f_new = _helix_f(r, h, u, v, z, new)
        if new == theta:
            return theta, f
        theta, f = new, f_new
    return theta, f


@njit
def _middle(lo, hi):
    """A point of the angle range [lo, hi] to search a circle's turn from."""
    if math.isinf(lo):
        return 0.0
    return lo if math.isinf(hi) else 0.5 * (lo + hi)


@njit
def helix_global_theta(r, h, u, v, z, lo, hi):
    """The nearest point's angle and F, without a guess.

    F = r² + ρ² - 2rρ cos(θ - φ) + (hθ - z)²: shifting θ by a turn towards θ_h = z/h keeps the
    cosine and shrinks the square, so the nearest point has |θ - θ_h| < π: within that turn,
    from the angle φ of X (θ_c) and from the height (θ_h); on a bounded helix also from the
    turns next to that one and from the ends."""
    phi = math.atan2(v, u)
    centre = z / h if h != 0.0 else _middle(lo, hi)
    k = round((centre - phi) / TWO_PI)
    starts = np.empty(6)
    starts[0] = phi + TWO_PI * k
    count = 1
    if h != 0.0:
        starts[count] = centre
        count += 1
    if math.isfinite(lo):
        starts[count] = phi + TWO_PI * (k - 1)
        starts[count + 1] = phi + TWO_PI * (k + 1)
        starts[count + 2] = lo
        starts[count + 3] = hi
        count += 4
    theta, f = starts[0], math.inf
    for i in range(count):
        t, ft = helix_theta_newton(r, h, u, v, z, starts[i], lo, hi)
        if ft < f:
            theta, f = t, ft
    return theta, f


@njit
def helix_closest(r, h, u, v, z, guess, lo, hi):
    """(θ, F) of the nearest point: the search of :func:`helix_global_theta` when ``guess`` is
    NaN, else Newton from the guess — and the search after all when a turn nearer the height
    θ_h = z/h lies within the range (the guess was in another turn's basin). A circle's guess past
    FAR_ANGLE is dropped: its rounding (≥ 1e-9 rad) would keep Newton from moving, and no height
    tells the turn apart (a guess of 1e16 m gave a point 0.8 m off); the search answers."""
    if math.isnan(guess) or (h == 0.0 and abs(guess) > FAR_ANGLE):
        return helix_global_theta(r, h, u, v, z, lo, hi)
    theta, f = helix_theta_newton(r, h, u, v, z, guess, lo, hi)
    if h != 0.0:
        centre = z / h
        if abs(theta - centre) > math.pi and lo <= theta - math.copysign(TWO_PI, theta - centre) <= hi:
            other, f_other = helix_global_theta(r, h, u, v, z, lo, hi)
            if f_other < f:
                theta, f = other, f_other
    return theta, f


# -- analytic paths in one array: what a compiled loop needs of a Line or a Helix -----------
# ``form`` = [kind, s_min, s_max, ...]: LINE then point (3), direction (3); HELIX then centre (3),
# e_1 (3), e_2 (3), axis (3), radius, rise, ω (tracker.paths.analytic); the formulas are theirs.
LINE, HELIX = 1.0, 2.0


@njit
def analytic_derivatives(form, s, order, out):
    """R, R', …, R^(order) at arc length s into ``out`` (≥ order+1, 3) (Line._derivatives,
    Helix._derivatives)."""
    if form[0] == LINE:
        for r in range(3):
            out[0, r] = form[3 + r] + s * form[6 + r]
        for k in range(1, order + 1):
            for r in range(3):
                out[k, r] = form[6 + r] if k == 1 else 0.0
        return
    radius, rise, omega = form[15], form[16], form[17]
    theta = omega * s
    c, si = math.cos(theta), math.sin(theta)
    h = rise * theta
    scale = radius
    for r in range(3):
        out[0, r] = form[3 + r] + h * form[12 + r] + scale * c * form[6 + r] + scale * si * form[9 + r]
    v = rise * omega
    for k in range(1, order + 1):
        scale *= omega
        quarter = k & 3
        ck = c if quarter == 0 else (-si if quarter == 1 else (-c if quarter == 2 else si))
        sk = si if quarter == 0 else (c if quarter == 1 else (-si if quarter == 2 else -c))
        a, b = scale * ck, scale * sk
        for r in range(3):
            if k == 1:
                out[k, r] = v * form[12 + r] + a * form[6 + r] + b * form[9 + r]
            else:
                out[k, r] = a * form[6 + r] + b * form[9 + r]


@njit
def analytic_closest(form, x, guess, point):
    """(s, distance) of the point of the path nearest to x, its position into ``point`` (3,):
    Line._closest, Helix._closest (``guess`` NaN: the search without a guess)."""
    lo, hi = form[1], form[2]
    if form[0] == LINE:
        s = 0.0
        for r in range(3):
            s += (x[r] - form[3 + r]) * form[6 + r]
        s = min(max(s, lo), hi)
        for r in range(3):
            point[r] = form[3 + r] + s * form[6 + r]
        return s, math.hypot(math.hypot(point[0] - x[0], point[1] - x[1]), point[2] - x[2])  # no overflow of x²
    rel0, rel1, rel2 = x[0] - form[3], x[1] - form[4], x[2] - form[5]
    u = rel0 * form[6] + rel1 * form[7] + rel2 * form[8]
    v = rel0 * form[9] + rel1 * form[10] + rel2 * form[11]
    z = rel0 * form[12] + rel1 * form[13] + rel2 * form[14]
    w = form[17]
    theta, f = helix_closest(form[15], form[16], u, v, z, guess * w, lo * w, hi * w)
    s = theta / w
    radius, rise = form[15], form[16]
    theta = w * s
    c, si, h = math.cos(theta), math.sin(theta), rise * theta
    for r in range(3):
        point[r] = form[3 + r] + h * form[12 + r] + radius * c * form[6 + r] + radius * si * form[9 + r]
    return s, math.sqrt(max(f, 0.0))
