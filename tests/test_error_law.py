"""The error law: with order-p ratios, the distance of P(q(λ)) from the desired curve grows
like |λ|^(p+1) near the zero position. P is computed by Pinocchio's forward kinematics (not
by the jets the solver used), the distance by the path's own closest-point search."""

import numpy as np
import pytest
from problems import (
    curve_through,
    error_slope,
    paper_chain,
    paper_helix,
    random_frame,
    well_conditioned_pose,
    write_random_chain,
)

import tracker as tk

ORDERS = range(1, 7)
CURVES = ["helix", "varying", "inflection", "line"]
SLOPE_TOL = 0.3  # each case: slope >= p + 1 - SLOPE_TOL
MEDIAN_TOL = 0.1  # over all cases of an order: median slope within p + 1 ± MEDIAN_TOL


def _check_law(cases):
    """cases: list of (p, slope). Each slope is at least p+1 (minus tolerance), never meaningfully
    less: the error is O(λ^(p+1)); the median is p+1: generically the order is exactly p+1."""
    by_order = {}
    for p, slope in cases:
        assert slope >= p + 1 - SLOPE_TOL, f"order {p}: slope {slope:.3f} < {p + 1}"
        assert slope <= p + 3, f"order {p}: slope {slope:.3f} far above {p + 1}"
        by_order.setdefault(p, []).append(slope)
    for p, slopes in by_order.items():
        assert abs(np.median(slopes) - (p + 1)) < MEDIAN_TOL, (p, slopes)


def _cases_for(chain, q0, path, orders=ORDERS, leading=None):
    cases = []
    for p in orders:
        result = tk.speed_ratios(chain, q0, path, p, leading=leading)
        for sign in (1.0, -1.0):
            cases.append((p, error_slope(chain, result, path, sign)))
    return cases


@pytest.mark.lowest
def test_error_law_on_the_papers_example():
    """Paper's 3R and helix, leading joint2: slopes p + 1 for p = 1..6 on both sides of λ = 0."""
    chain = paper_chain()
    cases = _cases_for(chain, np.radians([40, 10, 70]), paper_helix(chain), leading="joint2")
    _check_law(cases)
    for p, slope in cases:
        assert abs(slope - (p + 1)) < 0.1


@pytest.mark.parametrize("seed", range(6))
def test_error_law_on_random_chains_and_curves(tmp_path, seed):
    """Random URDF chains (random offsets, orientations and axes; revolute, continuous and
    prismatic joints) tracking a helix, a curve with κ', κ'' and τ' non-zero, an inflection
    point (κ = 0, κ' ≠ 0) and a straight line, for p = 1..6."""
    rng = np.random.default_rng(100 + seed)
    chain = write_random_chain(tmp_path, rng)
    cases = []
    for kind in CURVES:
        tangent, normal = random_frame(rng)
        q0 = well_conditioned_pose(chain, rng, lambda point, jac: tangent)
        path = curve_through(kind, chain.position(q0), tangent, normal, rng)
        cases += _cases_for(chain, q0, path)
    _check_law(cases)


@pytest.mark.lowest
def test_error_law_on_a_parametric_curve(tmp_path):
    """A curve given in a non-arc-length parameter (ParametricPath), on two random chains."""
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(2):
        chain = write_random_chain(tmp_path, rng)
        tangent, normal = random_frame(rng)
        q0 = well_conditioned_pose(chain, rng, lambda point, jac: tangent)
        path = curve_through("parametric", chain.position(q0), tangent, normal, rng)
        cases += _cases_for(chain, q0, path, orders=range(1, 5))
    _check_law(cases)


@pytest.mark.lowest
@pytest.mark.parametrize(
    "name, joints",
    [("ur5", ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]), ("solo12", ["FL_HAA", "FL_HFE", "FL_KFE"])],
)
def test_error_law_on_example_robot_data_arms(name, joints):
    """UR5 (first three joints, tool0) and one Solo-12 leg (foot), loaded by name."""
    chain = tk.load_chain(name, joints=joints)
    rng = np.random.default_rng(5)
    cases = []
    for kind in ["helix", "varying"]:
        tangent, normal = random_frame(rng)
        q0 = well_conditioned_pose(chain, rng, lambda point, jac: tangent)
        path = curve_through(kind, chain.position(q0), tangent, normal, rng)
        cases += _cases_for(chain, q0, path)
    _check_law(cases)


def _planar_curves(chain, q0, rng):
    """Curves through P in the plane of a planar chain's motion: a circle and a varying-κ curve."""
    jac = chain.jacobian(q0)
    plane_normal = np.cross(jac[:, 0], jac[:, 1])
    plane_normal /= np.linalg.norm(plane_normal)
    tangent = jac @ rng.normal(size=2)
    tangent /= np.linalg.norm(tangent)
    normal = np.cross(plane_normal, tangent)
    point = chain.position(q0)
    kappa = rng.uniform(0.5, 2.0)
    return [
        tk.Circle(point + normal / kappa, 1 / kappa, normal=np.cross(tangent, normal), start=-normal),
        tk.FrenetPath(point, tangent, normal, curvature=[kappa, rng.uniform(-1, 1), rng.uniform(-1, 1)]),
    ]


@pytest.mark.lowest
def test_error_law_on_planar_double_pendulum():
    """example-robot-data's double pendulum (2 joints; P 0.2 m along link2): one ratio per order,
    paths in its plane."""
    chain = tk.load_chain("double_pendulum", frame="link2", offset=(0.0, 0.0, 0.2))
    assert chain.n_joints == 2
    rng = np.random.default_rng(9)
    cases = []
    for _ in range(2):
        q0 = rng.uniform(-2.5, 2.5, 2)
        while abs(np.sin(q0[1])) < 0.3:  # keep away from the straight (singular) elbow
            q0 = rng.uniform(-2.5, 2.5, 2)
        for path in _planar_curves(chain, q0, rng):
            result = tk.speed_ratios(chain, q0, path, 3)
            assert result.ratios.shape == (2, 3) and result.is_exact(1e-9)
            cases += _cases_for(chain, q0, path)
    _check_law(cases)
