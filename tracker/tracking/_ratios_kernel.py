"""The speed ratios of one pose in one compiled call, after the argument checks: the pose's
own checks (finite, inside the limits), P, the closest point, the path's derivatives, then
:func:`tracker.tracking._solve_kernels.speed_ratios_pose` (the Jacobian, its rank certificate, the leading
joint, every order's solve) — what :func:`tracker.tracking.coordination.speed_ratios` does in Python
around its kernels, so that a call costs about one crossing into compiled code.

Its inputs are few arrays (each array a Python call hands over costs ~0.2 µs): the chain's
``kernel_form``, the path packed (:func:`tracker.paths._packed.packed`) and the constants of
the solve (:data:`tracker.tracking.coordination._CONSTANTS`: the tolerances, then 0!, 1!, …). What it
cannot finish — a pose outside its limits, a path that needs Python, a singular or near-singular
pose, a dwell — it hands back by status, and the caller takes the general route, which says why.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import _jacobian, position
from ..paths._packed import OK, packed_closest, packed_derivatives
from . import _fast_solve
from ._solve_kernels import SOLVED, _certified_volume, _lead_scores, _prepare, _solve, _workspace, speed_ratios_pose

# the kernels the calls below repeat, bit for bit, with fewer products (tracker.tracking._fast_solve)
SAME_AS = (speed_ratios_pose, _solve)
REGULAR, BAD_Q, GENERAL = 0, 1, 2  # status of speed_ratios_path
TOLS = 8  # constants: 5 tolerances of speed_ratios_pose, near-singular, near-dwell, spare; then i!


@njit
def chain_parts(form):
    """n, C (3, 3^n), prismatic (n,), D (n,), lower, upper limits and their tolerance."""
    n = int(form[0])
    width = 3**n
    start = 2 + 3 * width
    tensor = form[2:start].reshape((3, width))
    prismatic = form[start : start + n] != 0.0
    scale = form[start + n : start + 2 * n]
    lower = form[start + 2 * n : start + 3 * n]
    upper = form[start + 3 * n : start + 4 * n]
    return n, tensor, prismatic, scale, lower, upper, form[1]


@njit
def inside_limits(q, lower, upper, tolerance):
    """Chain.check_q(q, within_limits=True)'s test on a float64 array: finite, each joint inside
    [lower - tolerance, upper + tolerance]."""
    for j in range(q.shape[0]):
        v = q[j]
        if not (math.isfinite(v) and lower[j] - tolerance <= v <= upper[j] + tolerance):
            return False
    return True


@njit
def speed_ratios_path(form, constants, blob, q0, s_given, order, lead, out):
    """tracker.tracking.coordination.speed_ratios after its type checks, in one call.

    ``s_given`` NaN: s is the closest point of P; ``lead`` ≥ 0 the leading joint, -1 the best,
    -2 a name the chain does not have (refused by the general route). Returns (status, s,
    distance |R(s) − P|, lead, condition) and fills ``out`` (n + 2, order): ratios, arc-length
    rates, residuals. REGULAR: a regular 3-joint pose with no warning, the result in ``out``;
    BAD_Q: q0 not finite or outside the limits; GENERAL: anything else, left to the general
    route (``out`` then holds nothing to read)."""
    n, tensor, prismatic, scale, lower, upper, tolerance = chain_parts(form)
    if not inside_limits(q0, lower, upper, tolerance):
        return BAD_Q, 0.0, 0.0, lead, math.inf
    point = np.empty(3)
    position(tensor, prismatic, q0, np.empty((n, 3)), point)
    s = s_given
    if math.isnan(s):
        near = np.empty(3)
        status, s, _ = packed_closest(blob, point, math.nan, near)
        if status != OK:
            return GENERAL, s, 0.0, lead, math.inf
    derivatives = np.empty((order + 1, 3))
    if packed_derivatives(blob, s, order, derivatives) != OK:
        return GENERAL, s, 0.0, lead, math.inf
    plan = _fast_solve.product_plan(tensor, prismatic, n)  # speed_ratios_pose's numbers, fewer products
    status, distance, certified, used, condition = _fast_solve.speed_ratios_pose(
        tensor, prismatic, scale, q0, derivatives, point, lead, order, constants[:5],
        constants[TOLS : TOLS + order + 1], plan, out,
    )  # fmt: skip
    regular = status == SOLVED and certified >= constants[5] and condition <= constants[6]
    if regular and lead >= -1:
        return REGULAR, s, distance, used, condition
    return GENERAL, s, distance, used, condition


@numba.njit(cache=True, parallel=True)
def batch_solve(tensor, prismatic, scale, q0, taylor, lead, order, constants, fact, blocks):
    """tracker.tracking.batch.speed_ratios_batch's solve for N poses across every core (numba's prange):
    for each pose the Jacobian, its rank certificate (unscaled, as the batch's rank), the leading
    joint where ``lead`` is -1 (its scores in scaled units), the coordination matrix and every
    order's solve — :func:`tracker.tracking.coordination.solve_coefficients` for a regular pose, in the
    same operations. ``taylor`` (M, order+1, 3) with M = N, or 1 shared by every pose.

    Returns ratios (N, n, order) and arc-length rates (N, order) scaled by ``fact`` (i!),
    residuals (N, order) likewise, the condition (N,), the leading joint (N,) and ``general``
    (N,): the poses left to the general route (rank not certified, no leading joint decided, a
    dwell), whose rows are zero."""
    batch, n = q0.shape
    size = order + 1
    ratios = np.zeros((batch, n, order))
    rates = np.zeros((batch, order))
    residuals_out = np.zeros((batch, order))
    condition = np.full(batch, np.inf)
    lead_out = lead.copy()
    general = np.zeros(batch, dtype=np.bool_)
    shared = taylor.shape[0] == 1
    # ``blocks`` of poses (a few per thread), each with its scratch arrays: an allocation per pose
    # costs more than the pose's arithmetic when the threads share the allocator
    blocks = max(1, min(batch, blocks))
    plan = _fast_solve.product_plan(tensor, prismatic, n)  # _solve's numbers with fewer products, shared
    for block in numba.prange(blocks):
        ones = np.ones(n)
        jac = np.zeros((3, n))
        u3, du3 = np.zeros((n, 3)), np.zeros((n, 3))
        scores, c = np.zeros(n), np.empty((3, n))
        mat, pinv, column_scale = np.zeros((3, n)), np.zeros((n, 3)), np.ones(n)
        a, sigma, residuals = np.zeros((n, size)), np.zeros(size), np.zeros(order)
        cs, u, w, p, powers, rhs, x = _workspace(n, size)
        for b in range(block * batch // blocks, (block + 1) * batch // blocks):
            _jacobian(tensor, prismatic, q0[b], jac, u3, du3)
            if not _certified_volume(jac, n, ones) > constants[0]:
                general[b] = True
                continue
            path = taylor[0] if shared else taylor[b]
            chosen = lead[b]
            if chosen < 0:
                best, decided = _lead_scores(jac, path[1], scale, constants[1], constants[2], scores, c)
                if not decided:
                    general[b] = True
                    continue
                chosen = best
            regular, cond = _prepare(jac, path[1], chosen, scale, constants[3], mat, pinv, column_scale)
            if not regular:
                general[b] = True
                continue
            _fast_solve.solve(
                tensor, prismatic, q0[b], path, chosen, pinv, mat, order, a, sigma, residuals, cs, u, w, p, powers,
                rhs, x, u3, plan,
            )  # fmt: skip
            for i in range(order):
                f = fact[i + 1]
                for j in range(n):
                    ratios[b, j, i] = a[j, i + 1] * f
                rates[b, i] = sigma[i + 1] * f
                residuals_out[b, i] = residuals[i] * f
            condition[b] = cond
            lead_out[b] = chosen
    return ratios, rates, residuals_out, condition, lead_out, general
