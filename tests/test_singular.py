"""Singular poses, beyond the paper: least-squares solutions that still track the geometry."""

import numpy as np
import pytest
from problems import error_slope, paper_chain

import tracker as tk
from tracker.tracking.baseline import resolved_rate

STRAIGHT = np.radians([40.0, 10.0, 0.0])  # the 3R's elbow straight: Jacobian rank 2


def _angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _mixed_tangent(chain):
    """Half radial inwards (not reachable by any joint rate here), half along a feasible rate."""
    point, jac = chain.position(STRAIGHT), chain.jacobian(STRAIGHT)
    radial = -point / np.linalg.norm(point)
    feasible = jac[:, 0] / np.linalg.norm(jac[:, 0])
    t = radial + feasible
    return t / np.linalg.norm(t)


def test_singular_pose_tracks_the_tangent_where_resolved_rate_deviates():
    """At the straight elbow, a tangent half outside the Jacobian's range: the geometric solution
    moves P along T (the path variable dwells, s' = 0, and P'' ∥ T), while resolved-rate control
    only follows the feasible component of the commanded velocity and leaves 45° off."""
    chain = paper_chain()
    t = _mixed_tangent(chain)
    point = chain.position(STRAIGHT)
    line = tk.Line(point, t)
    result = tk.speed_ratios(chain, STRAIGHT, line, 4)
    assert result.singular and "singular pose" in result.warning
    assert abs(result.arc_length_rates[0]) < 1e-12 and result.arc_length_rates[1] > 0
    angles = [_angle(chain.position(result.joint_positions(lam)) - point, t) for lam in (1e-1, 1e-2, 1e-3)]
    assert angles[-1] < 1e-3 and angles == sorted(angles, reverse=True)
    baseline = resolved_rate(chain, STRAIGHT, line, 1, 1e-3, feedback=0.0)
    assert _angle(baseline.points[1] - point, t) == pytest.approx(45.0, abs=0.5)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_singular_pose_reports_the_geometric_order_matched(order):
    """With s' = 0 the arc length grows like λ²: equations matched to order p give contact of
    order ⌊(p+1)/2⌋ - 1 in arc length (1 = tangent). The error law still holds in λ."""
    chain = paper_chain()
    line = tk.Line(chain.position(STRAIGHT), _mixed_tangent(chain))
    result = tk.speed_ratios(chain, STRAIGHT, line, order)
    assert result.matched_order == order
    assert result.geometric_order == (order + 1) // 2 - 1
    assert f"matched to order {result.geometric_order}" in result.warning
    assert error_slope(chain, result, line, rate=1.0) == pytest.approx(order + 1, abs=0.3)


def test_tangent_in_the_range_is_matched_to_first_order():
    """A tangent inside the singular Jacobian's range: the least-squares, minimum-norm solution
    matches the tangent (P' ∥ T); the report says the second-order equation does not hold."""
    chain = paper_chain()
    jac = chain.jacobian(STRAIGHT)
    t = jac[:, 0] / np.linalg.norm(jac[:, 0])
    result = tk.speed_ratios(chain, STRAIGHT, tk.Line(chain.position(STRAIGHT), t), 3)
    d1 = chain.position_derivatives(STRAIGHT, result, 1)[0]
    assert _angle(d1, t) < 1e-9
    assert result.matched_order == 1 and result.geometric_order == 1


def test_tracking_starts_from_a_singular_pose():
    """A run starting at the straight elbow, along the mixed tangent: it moves away along the
    line with a warning in the result and an error far below the limit."""
    chain = paper_chain()
    line = tk.Line(chain.position(STRAIGHT), _mixed_tangent(chain), length=0.3)
    run = tk.track(chain, STRAIGHT, line, 3, step=0.005, error_limit=1e-3)
    assert run.stop_reason == "end of path" and run.max_error < 1e-6
    assert run.warnings and "singular pose" in run.warnings[0]


def test_planar_singular_pose():
    """Planar 2R stretched out (q2 = 0), path radially inwards: tracked by folding the elbow."""
    chain = tk.load_chain(paper_chain().urdf_path.replace("spatial_3r", "planar_2r"))
    q0 = np.array([0.3, 0.0])
    point = chain.position(q0)
    line = tk.Line(point, -point / np.linalg.norm(point), length=0.5)
    run = tk.track(chain, q0, line, 3, step=0.005, error_limit=1e-3)
    assert run.stop_reason == "end of path" and run.max_error < 1e-3
