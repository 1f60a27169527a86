"""Tracking steps in compiled code: :meth:`tracker.tracking.track.Tracker._step` (the corrective path's
coefficients, the solve of order p + 1, the step's plan, then the measure-and-halve loop on the
path's closest point) and :func:`tracker.tracking.track.track`'s loop around it (the end of the path, a
stall), for as many steps as asked, in one call.

They are the same operations as the Python route, in the same order, on the same kernels
(:func:`tracker.tracking.correction.corrective_coefficients`, :func:`tracker.tracking._solve_kernels.solve_pose`,
:func:`tracker.tracking.stepping.plan`, :mod:`tracker.paths._packed`), so that both give the same run
to the last bit (tests/test_track_kernel.py). Where the Python route would say something — a
Stop (a dwell, the edge of the workspace, a joint limit, a fixed step that misses, a step that
cannot keep the limit), a singular pose or a 2-joint chain, a path that needs Python (a
FrenetPath integrating further, a ParametricPath's series past its table) — the kernel returns FALLBACK before
touching that step, and the caller makes it by the Python route.

``state`` (float64, :data:`STATE_SIZE`) carries the tracker between calls: its leading joint,
the last step's arc length and |λ| (NaN: None), its settings, the pose's P and closest point,
the run's last 64 advances, and the sum of the made steps' retries (RETRIES, added to). Each
step made writes one row of ``rows`` (:func:`row_offsets`).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import _jacobian, position
from ..paths._packed import OK, packed_closest, packed_derivatives
from . import _fast_solve, _solve_kernels
from ._ratios_kernel import TOLS, chain_parts
from ._solve_kernels import _certified_volume, _lead_scores, _prepare, _solve, _workspace, keep_or_switch
from .correction import corrective_coefficients
from .stepping import PLANNED, joints_at, plan, predicted_error, series_at

SAME_AS = _solve  # the kernel solve_pose_into repeats, bit for bit, with fewer products (tracker.tracking._fast_solve)

# state slots
(
    LEAD, FIXED, LAST_ARC, LAST_LAM, REJOIN, CORRECT_AT, LIMIT, STEP, MAX_STEP, DIRECTION, ORDER, END, NEAR_S,
    NEAR_D, NEAR_P, POINT, SAFETY, TARGET, DECAY_STEPS, MIN_DECAY, MAX_RETRIES, STALL_STEPS, STALL_SHARE,
    STALL_GROWTH, RUN, LONGEST, ADVANCES, RETRIES,
) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 17, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31)  # fmt: skip
RING = 64  # the advances kept (track's deque)
RING_AT = 32
STATE_SIZE = RING_AT + RING

COUNT, END_OF_PATH, STALLED, FALLBACK, STALL_CHECK = 0, 1, 2, 3, 4  # run_steps' outcome


@njit
def row_offsets(n, p):
    """Offsets of a step's row: the new pose q (n), P (3), s, distance, lead, λ, largest ratio,
    retries, finishing, predicted error, the closest point (3), then the order-(p+1) solve at the
    step's start: a (n, p+2), σ (p+2), residuals (p+1), J (3, n), T (3), condition, certificate;
    last, the row's width."""
    sizes = (n, 3, 1, 1, 1, 1, 1, 1, 1, 1, 3, n * (p + 2), p + 2, p + 1, 3 * n, 3, 1, 1)
    out = np.empty(len(sizes) + 1, dtype=np.int64)
    at = 0
    for i in range(len(sizes)):
        out[i] = at
        at += sizes[i]
    out[len(sizes)] = at
    return out


# row_offsets' entries
R_Q, R_POINT, R_S, R_DIST, R_LEAD, R_LAM, R_MAXR, R_RETRIES, R_FIN, R_PRED, R_NEAR = range(11)
R_A, R_SIGMA, R_RES, R_JAC, R_TAN, R_COND, R_CERT, R_WIDTH = range(11, 19)


@njit
def _decay_length(state, distance):
    if not math.isnan(state[REJOIN]):
        return state[REJOIN]
    last = 0.0 if math.isnan(state[LAST_ARC]) else state[LAST_ARC]
    return max(state[DECAY_STEPS] * last, state[MIN_DECAY] * distance)


@njit
def _budget(state, distance):
    """Tracker.budget."""
    limit = state[LIMIT]
    rho = 1.0
    last = state[LAST_ARC]
    if not math.isnan(last) and last != 0.0 and distance > 0:
        rho = math.exp(-last / _decay_length(state, distance))
    return max(min(state[SAFETY] * limit, state[TARGET] * limit - rho * distance), 0.02 * limit)


@njit
def _stalled(state, scale):
    """track's _stalled on the ring of advances."""
    count = int(state[ADVANCES])
    steps = int(state[STALL_STEPS])
    if count < steps + 1:
        return False
    kept = min(count, RING)
    ring = state[RING_AT : RING_AT + kept]  # oldest first
    least = math.inf
    for k in range(kept - steps, kept - 1):
        least = min(least, ring[k])
    if ring[kept - 1] > state[STALL_GROWTH] * least:
        return False
    top = ring[0]
    for k in range(1, kept):
        top = max(top, ring[k])
    floor = state[STALL_SHARE] * min(top, scale)
    for k in range(kept - steps, kept):  # noqa: SIM110 (numba compiles no all() of a generator)
        if not ring[k] < floor:
            return False
    return True


@njit
def _path_scale(blob, s, order):
    """Tracker.path_scale, or NaN where the path's method is needed."""
    derivatives = np.empty((order + 2, 3))
    if packed_derivatives(blob, s, order + 1, derivatives) != OK:
        return math.nan
    scale = math.inf
    for j in range(2, order + 2):
        size = math.sqrt(derivatives[j, 0] ** 2 + derivatives[j, 1] ** 2 + derivatives[j, 2] ** 2)
        if size > 0:
            scale = min(scale, size ** (-1.0 / (j - 1)))
    return scale


@njit
def workspace(n, p):
    """The scratch arrays of the steps of order p (the solve is of order p + 1), made once per
    call of :func:`run_steps` and not for each step (an allocation costs about what 100
    multiply-adds do; a step made ~40): the path's derivatives, the offset, the new closest point,
    joint bases, then :func:`solve_pose_into`'s."""
    size = p + 2
    return (
        np.empty((p + 2, 3)), np.empty(3), np.empty(3), np.empty((n, 3)),
        np.zeros((3, n)), np.zeros(n), np.zeros((n, size)), np.zeros(size), np.zeros(size - 1), np.zeros((n, 3)),
        np.zeros((n, 3)), np.empty((3, n)), np.zeros((3, n)), np.zeros((n, 3)), np.ones(n), np.empty(3),
        _workspace(n, size),
    )  # fmt: skip


@njit
def solve_pose_into(tensor, prismatic, scale, q0, taylor, fixed, current, switch_share, order, rtols, work, products):
    """:func:`tracker.tracking._solve_kernels.solve_pose`, the same operations on the same kernels, into the
    scratch arrays of :func:`workspace` (each of which the kernels overwrite before they read it);
    its results are views of them, valid until the next call."""
    _d, _o, _nn, _u, jac, scores, a, sigma, residuals, u, du, c, mat, pinv, column_scale, tangent, solve = work
    n = q0.shape[0]
    _jacobian(tensor, prismatic, q0, jac, u, du)
    certified = _certified_volume(jac, n, scale)
    norm = np.sqrt(taylor[1, 0] ** 2 + taylor[1, 1] ** 2 + taylor[1, 2] ** 2)
    for r in range(3):
        tangent[r] = taylor[1, r] / norm
    lead = fixed
    if certified <= rtols[0]:
        return False, jac, certified, tangent, lead, a, sigma, residuals, np.inf
    best, decided = _lead_scores(jac, tangent, scale, rtols[1], rtols[2], scores, c)
    if lead < 0:
        if not decided:
            return False, jac, certified, tangent, lead, a, sigma, residuals, np.inf
        lead = keep_or_switch(scores, current, best, switch_share)
    regular, condition = _prepare(jac, taylor[1], lead, scale, rtols[3], mat, pinv, column_scale)
    if not regular:
        return False, jac, certified, tangent, lead, a, sigma, residuals, np.inf
    cs, ub, w, p, powers, rhs, x = solve
    # _solve's numbers, with the products of the chain's plan (tracker.tracking._fast_solve)
    _fast_solve.solve(
        tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, ub, w, p, powers, rhs, x, u,
        products,
    )  # fmt: skip
    return True, jac, certified, tangent, lead, a, sigma, residuals, condition


@njit
def _step(tensor, prismatic, scale, lower, upper, constants, blob, state, q, row, at, work, products):
    """One step from pose q (P and the closest point in ``state``) into ``row``; False (nothing
    written, nothing changed) where the Python route must make it."""
    n = q.shape[0]
    p = int(state[ORDER])
    direction = state[DIRECTION]
    near_s, distance = state[NEAR_S], state[NEAR_D]
    limit = state[LIMIT]
    derivatives, offset, near_new, u = work[0], work[1], work[2], work[3]
    if packed_derivatives(blob, near_s, p + 1, derivatives) != OK:
        return False
    for r in range(3):
        offset[r] = state[POINT + r] - state[NEAR_P + r]
    first = math.isnan(state[LAST_ARC]) and math.isnan(state[REJOIN])
    if first or distance <= max(state[CORRECT_AT] * limit, 1e-12 * limit):
        taylor = corrective_coefficients(derivatives, offset * 0.0, 1.0, direction)
    else:
        taylor = corrective_coefficients(derivatives, offset, _decay_length(state, distance), direction)
    lead_now = int(state[LEAD])
    fixed = lead_now if state[FIXED] != 0.0 and lead_now >= 0 else -1
    rtols = (constants[0], constants[1], constants[2], constants[3])
    solved, jac, certified, tangent, lead, a_next, sigma_next, residuals, condition = solve_pose_into(
        tensor, prismatic, scale, q, taylor, fixed, lead_now, constants[4], p + 1, rtols, work, products
    )
    if not solved or not math.isfinite(condition):
        return False
    if not _solve_kernels.equations_hold(a_next, sigma_next, residuals, constants[TOLS:], p + 1):  # 2 joints: off-plane
        return False
    last_lam = 0.0 if math.isnan(state[LAST_LAM]) else state[LAST_LAM]
    end = state[END]
    plan_status, lam, finishing, max_ratio, coefficients, q_new, progress, point_new = plan(
        a_next, sigma_next, residuals, jac, tangent, lead, scale, state[MAX_STEP], last_lam,
        _budget(state, distance), state[STEP], abs(end - near_s), lower, upper, tensor, prismatic,
    )  # fmt: skip
    if plan_status != PLANNED:
        return False
    a, sigma = a_next[:, : p + 1], sigma_next[: p + 1]
    lo, hi = blob[1], blob[2]
    retries = 0
    while True:
        s_guess = near_s + direction * progress
        closest, s_new, d_new = packed_closest(blob, point_new, min(max(s_guess, lo), hi), near_new)
        if closest != OK:
            return False
        advanced = direction * (s_new - near_s) > 0
        if d_new <= limit and advanced:
            break
        if state[STEP] > 0.0 or retries >= state[MAX_RETRIES]:
            return False  # a fixed step that missed, or no step keeps the limit: the Python route's Stop
        lam *= 0.5
        finishing = False
        retries += 1
        q_new = joints_at(a, lam)
        progress = series_at(sigma, lam)
        position(tensor, prismatic, q_new, u, point_new)
    if not finishing:
        state[LAST_ARC], state[LAST_LAM] = abs(progress), abs(lam)
    if state[FIXED] == 0.0 or lead_now < 0:
        state[LEAD] = lead
    row[at[R_Q] : at[R_Q] + n] = q_new
    row[at[R_POINT] : at[R_POINT] + 3] = point_new
    row[at[R_S]], row[at[R_DIST]], row[at[R_LEAD]], row[at[R_LAM]] = s_new, d_new, lead, lam
    row[at[R_MAXR]], row[at[R_RETRIES]], row[at[R_FIN]] = max_ratio, retries, finishing
    row[at[R_PRED]] = predicted_error(coefficients, lam)
    row[at[R_NEAR] : at[R_NEAR] + 3] = near_new
    row[at[R_A] : at[R_A] + n * (p + 2)] = a_next.ravel()
    row[at[R_SIGMA] : at[R_SIGMA] + p + 2] = sigma_next
    row[at[R_RES] : at[R_RES] + p + 1] = residuals
    row[at[R_JAC] : at[R_JAC] + 3 * n] = jac.ravel()
    row[at[R_TAN] : at[R_TAN] + 3] = tangent
    row[at[R_COND]], row[at[R_CERT]] = condition, certified
    return True


@njit
def run_steps(form, constants, blob, state, q, count, rows):
    """Up to ``count`` steps from pose q (updated in place; P and its closest point in
    ``state``), one row each; with state[RUN] also track's checks after each (the end of the
    path, a stall). Returns (steps
    made, outcome): COUNT (all made), END_OF_PATH, STALLED, FALLBACK (the next step is the
    Python route's) or STALL_CHECK (the last step's stall test needs the path's method). Each row
    is laid out by :func:`row_offsets`."""
    n, tensor, prismatic, scale, lower, upper, _tolerance = chain_parts(form)
    at = row_offsets(n, int(state[ORDER]))
    p = int(state[ORDER])
    direction = state[DIRECTION]
    work = workspace(n, p)
    products = _fast_solve.product_plan(tensor, prismatic, n)
    for k in range(count):
        row = rows[k]
        if not _step(tensor, prismatic, scale, lower, upper, constants, blob, state, q, row, at, work, products):
            return k, FALLBACK
        s_new = row[at[R_S]]
        advance = abs(s_new - state[NEAR_S])
        state[RETRIES] += row[at[R_RETRIES]]  # the run's halvings, summed (whole numbers: exact)
        q[:] = row[at[R_Q] : at[R_Q] + n]
        for r in range(3):
            state[POINT + r] = row[at[R_POINT] + r]
            state[NEAR_P + r] = row[at[R_NEAR] + r]
        state[NEAR_S], state[NEAR_D] = s_new, row[at[R_DIST]]
        if state[RUN] == 0.0:
            continue
        kept = int(min(state[ADVANCES], RING))
        if kept == RING:  # the deque's maxlen: the oldest falls out
            state[RING_AT : RING_AT + RING - 1] = state[RING_AT + 1 : RING_AT + RING].copy()
            state[RING_AT + RING - 1] = advance
        else:
            state[RING_AT + kept] = advance
        state[ADVANCES] += 1
        state[LONGEST] = max(state[LONGEST], advance)
        if row[at[R_FIN]] != 0.0 or (s_new - state[END]) * direction >= -1e-12:
            return k + 1, END_OF_PATH
        if advance < state[STALL_SHARE] * state[LONGEST] and _stalled(state, math.inf):
            scale_here = _path_scale(blob, s_new, p)
            if math.isnan(scale_here):
                return k + 1, STALL_CHECK
            if _stalled(state, scale_here):
                return k + 1, STALLED
    return count, COUNT


@njit
def unpack_rows(rows, at, fact, pose, step, q, points, s, errors, leading, lambdas, max_ratios, ratios, rates):
    """The rows of :func:`run_steps` into a run's arrays, from pose ``pose`` and step ``step`` on:
    per row the pose (q, P, s, distance) and the step (leading joint, λ, largest ratio, the ratios
    a_{j,i} i! and the arc-length rates σ_i i! of orders i = 1..p, ``fact`` = (1!, …, p!)) —
    what slicing the rows and multiplying by ``fact`` in numpy gives, the same products, in one
    call instead of a dozen numpy calls."""
    n = q.shape[1]
    p = fact.shape[0]
    a_at, sigma_at = at[R_A], at[R_SIGMA]
    for k in range(rows.shape[0]):
        row = rows[k]
        i, t = pose + k, step + k
        for j in range(n):
            q[i, j] = row[at[R_Q] + j]
        for c in range(3):
            points[i, c] = row[at[R_POINT] + c]
        s[i], errors[i] = row[at[R_S]], row[at[R_DIST]]
        leading[t] = int(row[at[R_LEAD]])
        lambdas[t], max_ratios[t] = row[at[R_LAM]], row[at[R_MAXR]]
        for j in range(n):
            for m in range(p):
                ratios[t, j, m] = row[a_at + j * (p + 2) + m + 1] * fact[m]
        for m in range(p):
            rates[t, m] = row[sigma_at + 1 + m] * fact[m]
