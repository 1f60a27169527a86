"""speed_ratios_batch's compiled parallel solve (tracker.tracking._ratios_kernel.batch_solve) against the
general route it stands in for on regular poses (tracker.tracking.coordination.solve_coefficients on every
pose, the Jacobian's rank by tracker.tracking.leading.jacobian_rank): the same numbers, bit for bit, on
regular, singular and dwell poses mixed in one batch, shared and per-pose geometry."""

import numpy as np
import pytest
from problems import PAPER_N, PAPER_T, paper_chain

from tracker.kinematics.jets import factorials
from tracker.paths import frenet_derivatives
from tracker.tracking import batch
from tracker.tracking.coordination import jacobian_rank, solve_coefficients


def _general(chain, q0, derivs, order, lead):
    taylor = np.ascontiguousarray(derivs[:, : order + 1] / factorials(order + 1)[:, None])
    taylor[:, 1] /= np.linalg.norm(taylor[:, 1], axis=-1, keepdims=True)
    jac = chain.kinematics.jacobian(q0)
    a, sigma, residuals, condition, lead = solve_coefficients(chain, q0, taylor, lead, order, jac)
    fact = factorials(order + 1)
    return a[:, :, 1:] * fact[1:], sigma[:, 1:] * fact[1:], residuals * fact[1:], condition, lead, jacobian_rank(jac)


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("order", [1, 3, 7])
def test_batch_kernel_is_the_general_route(shared, order):
    chain = paper_chain()
    rng = np.random.default_rng(order)
    q0 = rng.uniform(-2.0, 2.0, (400, 3))
    q0[::7, 1] = 0.0  # singular poses of the 3R mixed in (rank not certified: the general route)
    q0[::11, 2] = 0.0
    frenet = np.vstack([np.zeros(3), frenet_derivatives(PAPER_T, PAPER_N, [0.5], [0.5], order)])
    derivs = np.broadcast_to(frenet, (len(q0), order + 1, 3))
    if not shared:
        derivs = derivs + rng.normal(size=derivs.shape) * 0.1
    for leading in (None, "joint2"):
        out = batch.speed_ratios_batch(chain, q0, frenet if shared else derivs, order, leading)
        lead = np.full(len(q0), -1 if leading is None else 1)
        ratios, rates, residuals, condition, leads, rank = _general(chain, q0, np.asarray(derivs), order, lead)
        np.testing.assert_array_equal(out.ratios, ratios)
        np.testing.assert_array_equal(out.arc_length_rates, rates)
        np.testing.assert_array_equal(out.residuals, residuals)
        np.testing.assert_array_equal(out.condition, condition)
        np.testing.assert_array_equal(out.leading, leads)
        np.testing.assert_array_equal(out.rank, rank)
        assert (rank < 3).any() and (rank == 3).mean() > 0.7  # both routes were taken


def test_ratios_that_overflow_are_named_pose_by_pose():
    """Poses whose ratios overflow (R'' and R''' scaled by 1e200: the order-3 ratios grow like
    their products, past 1e308) are refused by an InvalidConfigurationError naming exactly those
    poses, whether one pose or every pose overflows; the other poses' geometry alone passes."""
    from tracker.exceptions import InvalidConfigurationError

    chain = paper_chain()
    rng = np.random.default_rng(5)
    q0 = rng.uniform(-1.5, 1.5, (12, 3)) + np.radians([20.0, 35.0, 70.0])
    rows = np.vstack([np.zeros(3), frenet_derivatives(PAPER_T, PAPER_N, [0.5], [0.2], 3)])  # row 0 unused
    derivs = np.broadcast_to(rows, (12, 4, 3)).copy()
    batch.speed_ratios_batch(chain, q0, derivs, 3)  # finite everywhere
    for bad in ([7], [2, 9], list(range(12))):
        wild = derivs.copy()
        wild[bad, 2] *= 1e200
        wild[bad, 3] *= 1e200
        with pytest.raises(InvalidConfigurationError) as caught:
            batch.speed_ratios_batch(chain, q0, wild, 3)
        assert f"at poses {bad[:10]}" in str(caught.value), (bad, str(caught.value))


@pytest.mark.parametrize(
    "kinds", [("revolute", "prismatic", "revolute"), ("prismatic", "revolute", "continuous"), "planar"]
)
def test_batch_kernel_is_the_general_route_on_other_chains(tmp_path, kinds):
    """The same, bit for bit, on random chains with a prismatic joint (whose basis the solve takes
    from the Jacobian's, (1, q, 0), with no cos or sin) and on a random planar 2R (its tangents in
    its plane of motion: regular poses), orders 1 to 6, the leading joint chosen per pose."""
    from problems import planar_chain, write_random_chain

    rng = np.random.default_rng(len(kinds))
    if kinds == "planar":
        chain = planar_chain(tmp_path, rng, 0)
        columns = chain.kinematics.jacobian(np.zeros((1, 2)))[0]  # they span the plane P moves in
        across = np.cross(columns[:, 0], columns[:, 1])
        tangent = np.cross(across, rng.normal(size=3))
        normal = np.cross(tangent, across)  # in the plane too
        geometry = tangent / np.linalg.norm(tangent), normal / np.linalg.norm(normal), 0.8, 0.0
    else:
        chain = write_random_chain(tmp_path, rng, kinds=list(kinds))
        geometry = PAPER_T, PAPER_N, 0.5, 0.3
    n = chain.n_joints
    q0 = rng.uniform(-2.0, 2.0, (300, n))
    for order in (1, 3, 6):
        t, normal, kappa, tau = geometry
        frenet = np.vstack([np.zeros(3), frenet_derivatives(t, normal, [kappa], [tau], order)])
        derivs = np.broadcast_to(frenet, (len(q0), order + 1, 3))
        out = batch.speed_ratios_batch(chain, q0, frenet, order)
        ratios, rates, residuals, condition, leads, rank = _general(
            chain, q0, np.asarray(derivs), order, -np.ones(len(q0), int)
        )
        for got, expected in zip(
            (out.ratios, out.arc_length_rates, out.residuals, out.condition, out.leading, out.rank),
            (ratios, rates, residuals, condition, leads, rank),
            strict=True,
        ):
            np.testing.assert_array_equal(got, expected)
        assert np.isfinite(out.condition).mean() > 0.8, (kinds, order)  # mostly regular poses: the compiled route
