"""The leading joint and the rank, in length-scaled units (tracker.tracking.leading), against numpy's SVD
and solve as independent routes."""

import numpy as np
import pytest
from problems import SPATIAL_3R, write_random_chain

import tracker as tk
from tracker.tracking.leading import (
    DEAD_COLUMN_RTOL,
    SINGULAR_RTOL,
    SWITCH_SHARE,
    choose_leading,
    jacobian_rank,
    joint_rates,
    keep_or_switch,
    lead_scores,
)


@pytest.mark.parametrize("seed", range(30))
def test_rank_equals_the_svd_rank(seed):
    """Random 3×3 and 3×2 matrices, some with a column scaled towards zero or made dependent:
    the rank (certificate, then SVD) equals the count of singular values above the tolerance."""
    rng = np.random.default_rng(seed)
    n = 3 if seed % 3 else 2
    jac = rng.normal(size=(3, n))
    kind = seed % 4
    if kind == 1:
        jac[:, 0] *= 10.0 ** rng.uniform(-20, -4)  # a (nearly) vanishing column
    elif kind == 2:
        jac[:, -1] = jac[:, 0] * rng.normal() + 10.0 ** rng.uniform(-20, -4) * rng.normal(size=3)
    sv = np.linalg.svd(jac, compute_uv=False)
    assert jacobian_rank(jac) == int(np.sum(sv > SINGULAR_RTOL * sv[0]))
    batch = np.stack([jac, rng.normal(size=(3, n))])
    assert jacobian_rank(batch).tolist() == [jacobian_rank(jac), n]


def test_prismatic_columns_are_compared_in_length_scales(tmp_path):
    """A chain with a prismatic joint: its column (m/m) is compared to the revolute ones (m/rad)
    after scaling by the chain's length scale, so the rank does not depend on the unit of
    length: the same chain built 1000× smaller has the same rank and leading joint."""
    rng = np.random.default_rng(4)
    chain = write_random_chain(tmp_path, rng, kinds=["revolute", "prismatic", "revolute"])
    q = rng.uniform(-1, 1, 3)
    jac, t = chain.jacobian(q), rng.normal(size=3)
    t /= np.linalg.norm(t)
    small = jac.copy()
    small[:, [0, 2]] /= 1000.0  # every length 1000x smaller: revolute columns shrink, prismatic ones do not
    scale = chain.joint_scale
    small_scale = scale.copy()
    small_scale[1] /= 1000.0
    assert chain.length_scale > 0 and scale[1] == chain.length_scale and scale[0] == scale[2] == 1.0
    assert jacobian_rank(jac, scale) == jacobian_rank(small, small_scale) == 3
    assert choose_leading(jac, t, scale) == choose_leading(small, t, small_scale)


@pytest.mark.parametrize("seed", range(10))
def test_scores_are_proportional_to_the_joint_rates_at_regular_poses(seed):
    """At a regular pose, |det [J_others, -T]| = |q̇_j| |det J| (Cramer) with q̇ = J⁻¹T from
    numpy's solve: the best leading joint is the fastest one, and its first-order ratios are ≤ 1."""
    rng = np.random.default_rng(seed)
    jac, t = rng.normal(size=(3, 3)), rng.normal(size=3)
    t /= np.linalg.norm(t)
    rates = np.linalg.solve(jac, t)
    np.testing.assert_allclose(lead_scores(jac, t), np.abs(rates) * abs(np.linalg.det(jac)), rtol=1e-10)
    np.testing.assert_allclose(joint_rates(jac, t), rates, rtol=1e-10)
    best = int(choose_leading(jac, t))
    assert best == int(np.argmax(np.abs(rates)))
    assert np.all(np.abs(rates / rates[best]) <= 1 + 1e-12)


def test_a_dead_column_never_leads():
    """A joint whose column vanishes would give a regular coordination matrix (the others and T)
    and all-zero rates; it is never chosen."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        jac, t = rng.normal(size=(3, 3)), rng.normal(size=3)
        dead = int(rng.integers(3))
        jac[:, dead] *= 1e-14
        assert lead_scores(jac, t)[dead] == 0.0
        assert choose_leading(jac, t) != dead


@pytest.mark.parametrize("size", [1e-7, 5e-7])
def test_a_nearly_dead_column_never_leads_where_no_score_counts(size):
    """Where no coordination matrix is regular, the least-squares rates decide, and a column
    shorter than DEAD_COLUMN_RTOL of ‖J̃‖_F is left out there too: here its singular value
    (``size``, above SINGULAR_RTOL) is kept by the least squares, which give it the largest rate
    by far (T_x / size); leading with it would move P by rounding. The columns and T lie in one
    plane, and joints 1 and 2 move P along the same line, so every score is zero."""
    jac = np.array([[size, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.8, 0.5]])
    t = np.array([1e-3, 0.0, 1.0]) / np.hypot(1e-3, 1.0)
    assert size > SINGULAR_RTOL * np.linalg.norm(jac[:, 1:]) and size < DEAD_COLUMN_RTOL * np.linalg.norm(jac)
    assert np.all(lead_scores(jac, t) == 0.0)
    rates = np.abs(joint_rates(jac, t))
    assert np.argmax(rates) == 0 and rates[0] > 1e3 * rates[1]
    assert choose_leading(jac, t) == 1  # the faster of the live joints
    batch = np.stack([jac, jac[:, [1, 0, 2]]])  # in a batch too, the dead one moved to index 1
    np.testing.assert_array_equal(choose_leading(batch, np.stack([t, t])), [1, 0])


def test_a_dead_column_never_leads_where_every_rate_is_zero():
    """T off the range of J (every least-squares rate 0, no score counts): the choice falls on a
    live joint, not on the first index, a dead one."""
    jac = np.array([[1e-9, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.8, 0.5]])
    t = np.array([0.0, 1.0, 0.0])
    assert np.all(joint_rates(jac, t) == 0.0)
    assert choose_leading(jac, t) != 0


def test_hysteresis_keeps_the_leader_until_half_the_best():
    """The leader is kept while its score is at least SWITCH_SHARE of the best one's."""
    scores = np.array([1.0, 0.6, 0.3])
    assert keep_or_switch(scores, 1, 0) == 1
    assert keep_or_switch(scores, 2, 0) == 0
    assert keep_or_switch(scores, None, 0) == 0
    assert keep_or_switch(np.array([1.0, SWITCH_SHARE, 0.0]), 1, 0) == 1


def test_paper_pose_leads_with_the_fastest_joint():
    """At the paper's pose and helix tangent the automatic choice is the joint with the largest
    rate, and speed_ratios with leading=None reports first-order ratios ≤ 1."""
    from problems import PAPER_Q0, PAPER_T, paper_chain, paper_helix

    chain = paper_chain()
    result = tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 2)
    rates = np.linalg.solve(chain.jacobian(PAPER_Q0), PAPER_T)
    assert result.leading == chain.joint_names[int(np.argmax(np.abs(rates)))]
    assert np.abs(result.ratios[:, 0]).max() <= 1 + 1e-12


def test_the_joint_whose_axis_carries_p_never_leads():
    """P on joint1's axis (its Jacobian column vanishes) and a tangent half out of the plane the
    other two columns span: leading with joint1, the coordination matrix [c2, c3, -T] would be
    regular, and its score the largest by far — but joint1 does not move P. The compiled solve
    leaves it out (a score of 0), and speed_ratios leads with another joint."""
    from scipy.optimize import least_squares

    chain = tk.load_chain(SPATIAL_3R)
    q = least_squares(lambda q: chain.jacobian(q)[:, 0], [-1.6574, -2.6071, 1.6473], xtol=1e-15).x
    jac = chain.jacobian(q)
    assert np.linalg.norm(jac[:, 0]) < 1e-8 * np.linalg.norm(jac)
    off = np.cross(jac[:, 1], jac[:, 2])
    tangent = off / np.linalg.norm(off) + jac[:, 1] / np.linalg.norm(jac[:, 1])
    tangent /= np.linalg.norm(tangent)
    assert abs(np.linalg.det(np.c_[jac[:, 1], jac[:, 2], tangent])) > 0.5  # joint1's matrix: regular
    assert lead_scores(jac, tangent)[0] == 0.0 and choose_leading(jac, tangent) != 0
    normal = np.cross(tangent, [0.3, 0.1, 0.9])
    path = tk.Helix.from_frenet(chain.position(q), tangent, normal / np.linalg.norm(normal), 0.5, 0.2)
    assert tk.speed_ratios(chain, q, path, 3).leading != "joint1"
