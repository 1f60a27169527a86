"""track_pose keeps its promise: every returned pose within error_limit [m] of the position path
and angle_limit [rad] of the orientation there, checked with Pinocchio's forward kinematics, a
dense search of the path and the SE(3) log; the stop reasons; the correction of both errors."""

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import helix_pose_path, pose_chain, regular_pose
from scipy.optimize import brentq

import tracker as tk
from tracker.exceptions import InvalidOrderError, OrientationNotOnPathError, PointNotOnPathError
from tracker.pose import ConstantOrientation, PosePath, TurningOrientation, track_pose
from tracker.tracking.result import STOP_REASONS


def independent_errors(pchain, pose_path, result, grid=2e-4):
    """(position, angle) errors of every returned pose, measured without the tracker: Pinocchio's
    placement of q, the nearest of a dense grid of the path's arc lengths (every `grid` m over the
    run's span and 5 cm either side, within the path) refined by bracketing the root of
    (C(s) − x)·C′(s) between its neighbours, and the angular part of log6(M_d(s*)⁻¹ M)."""
    lo = max(pose_path.s_range[0], float(result.s.min()) - 0.05)
    hi = min(pose_path.s_range[1], float(result.s.max()) + 0.05)
    ss = np.arange(lo, hi + grid, grid).clip(lo, hi)
    samples = np.array([pose_path.position(s) for s in ss])
    out = []
    for q in result.q:
        placement = pchain.pinocchio_placement(q)
        x = placement.translation
        i = int(np.argmin(np.linalg.norm(samples - x, axis=1)))
        a, b = ss[max(i - 1, 0)], ss[min(i + 1, len(ss) - 1)]

        def slope(s, x=x):
            d = pose_path.derivatives(s, 1)
            return float((d[0] - x) @ d[1])

        s_star = brentq(slope, a, b, xtol=1e-15) if slope(a) * slope(b) < 0 else float(ss[i])
        desired = pin.SE3(pose_path.rotation(s_star), pose_path.position(s_star))
        angle = float(np.linalg.norm(pin.log6(desired.inverse() * placement).angular))
        out.append((float(np.linalg.norm(pose_path.position(s_star) - x)), angle))
    return np.array(out)


CASES = [("ur5", "frenet", 3), ("kinova", "frenet", 4), ("panda", "keys", 2), ("xarm7", "turn", 3), ("ur10", "keys", 1)]


def _case(name, law, seed):
    pchain = pose_chain(name)
    rng = np.random.default_rng(seed)
    q0 = regular_pose(pchain, rng, min_ratio=3e-2)
    if law == "turn":
        point, rotation = pchain.placement(q0)
        direction = rng.normal(size=3)
        return pchain, q0, PosePath(tk.Line(point, direction), TurningOrientation(rotation, rng.normal(size=3) * 2.0))
    return pchain, q0, helix_pose_path(pchain, q0, rng, curvature=4.0, torsion=2.0, law=law)


@pytest.mark.parametrize(("name", "law", "order"), CASES)
def test_every_returned_pose_keeps_both_limits(name, law, order):
    """Random cases (five robots, three orientation laws, orders 1-4): every returned pose is
    within both limits by the independent measurement, which agrees with the run's own errors; the
    run goes the whole length or says why; steps were chosen from the error law (few retries)."""
    error_limit, angle_limit = 1e-5, 1e-4
    reached = 0
    for seed in (1, 2):
        pchain, q0, pose_path = _case(name, law, seed)
        result = track_pose(pchain, q0, pose_path, order, error_limit=error_limit, angle_limit=angle_limit, length=0.15)
        assert result.stop_reason in STOP_REASONS
        assert result.stop_reason == "end of path" or result.message
        measured = independent_errors(pchain, pose_path, result)
        assert np.all(measured[:, 0] <= error_limit * (1 + 1e-6) + 1e-12)
        assert np.all(measured[:, 1] <= angle_limit * (1 + 1e-6) + 1e-12)
        assert np.abs(measured[:, 0] - result.errors).max() < 1e-9
        assert np.abs(measured[:, 1] - result.angle_errors).max() < 1e-9
        assert result.kept_limit
        if result.stop_reason == "end of path":
            reached += 1
            assert result.retries <= len(result.lambdas)
    assert reached >= 1


def test_a_higher_order_takes_fewer_steps():
    """Steps come from the error law |λ|^(p+1): at the same limits order 4 needs fewer steps than
    order 2, which needs fewer than order 1."""
    pchain, q0, pose_path = _case("ur5", "frenet", 1)
    counts = [
        track_pose(pchain, q0, pose_path, p, error_limit=1e-6, angle_limit=1e-5, length=0.1).n_steps for p in (1, 2, 4)
    ]
    assert counts[0] > counts[1] > counts[2], counts


def test_the_correction_brings_both_errors_down():
    """Started off the path by half of each limit, with a fixed short step (its own errors far
    below the offsets), the frame rejoins the path in position and angle at the rate of the
    correction law, ρ = exp(−Δ/ℓ) = e^(−1/2) a step for the decay length ℓ = two steps' arc."""
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = pchain.placement(q0)
    error_limit, angle_limit = 1e-4, 1e-3
    shift = np.cross([0.0, 0.0, 1.0], [1.0, 0.2, 0.1])
    shift *= 0.5 * error_limit / np.linalg.norm(shift)
    tilt = pin.exp3(np.array([0.3, -0.2, 0.5]) / np.linalg.norm([0.3, -0.2, 0.5]) * 0.5 * angle_limit)
    pose_path = PosePath(tk.Line(point + shift, [1.0, 0.2, 0.1]), TurningOrientation(tilt @ rotation, [0.0, 1.0, 0.5]))
    result = track_pose(
        pchain, q0, pose_path, 4, step=0.02, error_limit=error_limit, angle_limit=angle_limit, length=0.1
    )
    assert result.stop_reason == "end of path" and result.kept_limit
    assert result.errors[0] == pytest.approx(0.5 * error_limit, rel=1e-3)
    assert result.angle_errors[0] == pytest.approx(0.5 * angle_limit, rel=1e-3)
    for errors in (result.errors, result.angle_errors):
        rates = errors[3:10] / errors[2:9]
        assert np.all(np.abs(rates - np.exp(-0.5)) < 0.03), rates
        assert errors[12:].max() < 0.01 * errors[0]


def test_stop_reasons_each_with_every_pose_kept():
    """A fixed step too long: "error limit" before the breach; a joint driven into its limit:
    "joint limit"; a line out of reach: "unreachable"; max_steps: "max steps". Every pose kept."""
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, _ = pchain.placement(q0)
    constant = PosePath(tk.Line(point, [0.2, 1.0, 0.1]), ConstantOrientation())

    fixed = track_pose(pchain, q0, constant, 2, step=0.3, error_limit=1e-6, angle_limit=1e-5, length=0.2)
    assert fixed.stop_reason == "error limit" and "fixed step" in fixed.message and fixed.kept_limit

    near_limit = q0.copy()
    near_limit[0] = pchain.upper_limits[0] - 0.02
    p1, r1 = pchain.placement(near_limit)
    jac = pchain.jacobian(near_limit)
    v = jac @ np.array([1.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    turning = PosePath(tk.Line(p1, v[:3]), TurningOrientation(r1, v[3:] / np.linalg.norm(v[:3])))
    limited = track_pose(pchain, near_limit, turning, 3, error_limit=1e-5, angle_limit=1e-4, length=0.5)
    assert limited.stop_reason == "joint limit" and "shoulder_pan_joint" in limited.message and limited.kept_limit

    away = PosePath(tk.Line(point, point / np.linalg.norm(point)), ConstantOrientation())
    out = track_pose(pchain, q0, away, 3, error_limit=1e-5, angle_limit=1e-4, length=3.0)
    assert out.stop_reason == "unreachable" and out.kept_limit
    assert 0.1 < out.arc_length < 1.5

    few = track_pose(pchain, q0, constant, 2, error_limit=1e-5, angle_limit=1e-4, length=0.2, max_steps=3)
    assert few.stop_reason == "max steps" and len(few.q) == 4


def test_bad_starts_and_orders_are_refused():
    """A start off the path in position or in angle beyond the limits, and an order above the pose
    path's smoothness (key orientations are C²), are refused with what is valid."""
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = pchain.placement(q0)
    off = PosePath(tk.Line(point + np.array([0.0, 0.0, 1e-3]), [1, 0, 0]), ConstantOrientation(rotation))
    with pytest.raises(PointNotOnPathError):
        track_pose(pchain, q0, off, 2, error_limit=1e-5, angle_limit=1e-4, length=0.1)
    turned = PosePath(tk.Line(point, [1, 0, 0]), ConstantOrientation(pin.exp3(np.array([0, 0, 1e-2])) @ rotation))
    with pytest.raises(OrientationNotOnPathError, match="angle_limit"):
        track_pose(pchain, q0, turned, 2, error_limit=1e-5, angle_limit=1e-4, length=0.1)
    _, q, keys = _case("ur5", "keys", 1)
    with pytest.raises(InvalidOrderError, match="order <= 2"):
        track_pose(pchain, q, keys, 3, length=0.1)
