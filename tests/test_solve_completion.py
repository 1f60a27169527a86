"""The order-by-order solve completes each order's coefficient by the terms its new a_m enters
(tracker.kinematics._kernels._complete) instead of making the coefficient again whole: checked
here against the coefficient made again whole (_coefficient on the solved a), and the solve with
the chain's product plan (tracker.tracking._fast_solve.solve) against the reference solve, bit for
bit, on random multilinear forms with revolute and prismatic joints, 2 to 4 joints, orders 1-12."""

import numpy as np
import pytest

from tracker.kinematics import _kernels as kinematic_kernels
from tracker.tracking import _fast_solve, _solve_kernels


def _problem(rng, n):
    order = int(rng.integers(1, 13))
    tensor = rng.normal(size=(3, 3**n)) * (rng.random((3, 3**n)) < 0.4)  # sparse, as a real chain's form
    prismatic = rng.random(n) < 0.3
    q0 = rng.uniform(-3.0, 3.0, n)
    taylor = rng.normal(size=(order + 1, 3))
    lead = int(rng.integers(n))
    mat = rng.normal(size=(3, n))
    return order, tensor, prismatic, q0, taylor, lead, mat, np.linalg.pinv(mat)


def _solve(route, order, tensor, prismatic, q0, taylor, lead, mat, pinv, *plan):
    n, size = len(q0), order + 1
    a, sigma, residuals = np.zeros((n, size)), np.zeros(size), np.zeros(order)
    scratch = _solve_kernels._workspace(n, size)
    route(tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, *scratch, *plan)
    return a, sigma, residuals, scratch


@pytest.mark.parametrize("n", [2, 3, 4])
def test_a_completed_coefficient_is_the_coefficient_made_again_whole(n):
    """After the solve, every series that later orders read — the joints' cos/sin and basis
    series, the partial products w_0 … w_{n-2} — equals the one made whole from the solved joint
    coefficients, order by order, to rounding (1e-13 of the order's largest value)."""
    rng = np.random.default_rng(n)
    for _ in range(60):
        problem = _problem(rng, n)
        order, tensor, prismatic, q0 = problem[:4]
        a, _sigma, _residuals, (cs, u, w, _p, *_rest) = _solve(_solve_kernels._solve, *problem)
        size = order + 1
        cs_whole, u_whole = np.zeros((n, size, 2)), np.zeros((n, 3, size))
        w_whole, p_whole = np.zeros((n, 3**n, size)), np.zeros((3, size))
        kinematic_kernels._start(tensor, prismatic, q0, np.zeros((n, size)), cs_whole, u_whole, w_whole, p_whole, n)
        for m in range(1, size):
            kinematic_kernels._coefficient(tensor, prismatic, a, cs_whole, u_whole, w_whole, p_whole, m, n)
        revolute = ~prismatic
        pairs = [(u, u_whole), (cs[revolute], cs_whole[revolute])]
        pairs += [(w[j, : 3 ** (j + 1)], w_whole[j, : 3 ** (j + 1)]) for j in range(n - 1)]
        for got, whole in pairs:
            scale = np.maximum(1.0, np.abs(whole).max(axis=tuple(range(whole.ndim - 1)), initial=0.0))  # per order
            assert np.all(np.abs(got - whole) <= 1e-13 * scale), (n, order, np.abs(got - whole).max())


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_planned_solve_is_the_reference_solve_bit_for_bit(n):
    """_fast_solve.solve (the partial products the form never reads left out, copies copied, the
    completion on the needed products only) gives the reference solve's a, σ and residuals to
    the last bit."""
    rng = np.random.default_rng(10 + n)
    for _ in range(60):
        problem = _problem(rng, n)
        tensor, prismatic = problem[1:3]
        reference = _solve(_solve_kernels._solve, *problem)
        q0 = problem[3]
        basis = np.zeros((n, 3))  # the joints' bases at q0, as the Jacobian leaves them for the solve
        kinematic_kernels._jacobian(tensor, prismatic, q0, np.zeros((3, n)), basis, np.zeros((n, 3)))
        planned = _solve(_fast_solve.solve, *problem, basis, _fast_solve.product_plan(tensor, prismatic, n))
        for got, expected in zip(planned[:3], reference[:3], strict=True):
            np.testing.assert_array_equal(got, expected)
