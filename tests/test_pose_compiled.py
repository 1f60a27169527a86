"""The compiled pose route equals the numpy route it replaces: the orientation laws' series,
Pinocchio's log3, the frame's jets by transform series against the multilinear tensor, the 6×6
solve, and whole runs of track_pose step by step (the same steps, leading joints and poses to
rounding), the compiled step taking the usual steps and the numpy one the rare ones."""

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import ROBOTS, helix_pose_path, pose_chain, regular_pose
from test_pose_track import _case

import tracker as tk
from tracker.exceptions import InvalidPathError
from tracker.pose import (
    ConstantOrientation,
    FrenetOrientation,
    KeyOrientations,
    PosePath,
    PoseTracker,
    TurningOrientation,
    _kernels,
    _series_kernels,
    _step_kernels,
    pose_speed_ratios,
    ratios,
    track_pose,
)


def _laws(rng):
    r0 = pin.exp3(rng.normal(size=3))
    keys = [r0]
    for _ in range(3):
        keys.append(keys[-1] @ pin.exp3(rng.normal(size=3) * 0.4))
    return [
        ConstantOrientation(r0),
        TurningOrientation(r0, rng.normal(size=3), s0=0.05),
        FrenetOrientation(pin.exp3(rng.normal(size=3))),
        KeyOrientations([-0.3, 0.1, 0.35, 0.6], keys),
    ]


def test_law_series_are_the_numpy_laws():
    """Each orientation law's compiled series R_d(s + h), orders 0-6, at arc lengths inside and at
    the ends of the keys, on a helix and a line, equals the numpy law's to 1e-13."""
    rng = np.random.default_rng(5)
    helix = tk.Helix.from_frenet([0.1, 0.2, 0.3], [1, 0, 0], [0, 0.6, 0.8], curvature=4.0, torsion=2.0)
    line = tk.Line([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    checked = 0
    for law in _laws(rng):
        form = _series_kernels.law_form(law)
        for path in (helix, line):
            if isinstance(law, FrenetOrientation) and path is line:
                continue
            for s in (-0.3, 0.0, 0.1, 0.2345, 0.6):
                for order in range(7):
                    out = np.zeros((3, 3, order + 1))
                    assert _series_kernels.law_series(form, path.kernel_form, s, order, out) == _series_kernels.LAW_OK
                    assert np.abs(out - law.series(path, s, order)).max() < 1e-13
                    checked += 1
    assert checked == 7 * 5 * (2 + 2 + 1 + 2)


def test_law_series_leave_what_the_numpy_law_refuses_to_it():
    """Where the numpy law raises (a Frenet frame on a straight line, s outside the keys) the compiled
    series says LAW_REFUSED, so the step falls back and the user reads the numpy route's words."""
    rng = np.random.default_rng(6)
    line = tk.Line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    frenet, keys = _laws(rng)[2], _laws(rng)[3]
    out = np.zeros((3, 3, 3))
    assert _series_kernels.law_series(_series_kernels.law_form(frenet), line.kernel_form, 0.1, 2, out) == 1
    with pytest.raises(InvalidPathError, match="curved path"):
        frenet.series(line, 0.1, 2)
    assert _series_kernels.law_series(_series_kernels.law_form(keys), line.kernel_form, 0.7, 2, out) == 1


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 3e-6, 1e-4, 2e-3, 0.5, 2.0, np.pi - 1e-4, np.pi - 1e-9, np.pi])
def test_log3_is_pinocchios(angle):
    """The compiled log3 is Pinocchio's (renormalization, the expansions near 0 and π) on rotations
    about random axes, slightly off orthonormal as computed rotations are: equal to 1e-15."""
    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    for _ in range(5):
        axis = rng.normal(size=3)
        rotation = pin.exp3(axis / np.linalg.norm(axis) * angle) + rng.normal(size=(3, 3)) * 1e-14
        out = np.zeros(3)
        _series_kernels.log3(rotation, out)
        assert np.abs(out - pin.log3(rotation)).max() < 1e-15 * max(1.0, angle)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_transform_series_are_the_multilinear_jets(name):
    """The frame's jets by products of the joints' transform series equal the multilinear tensor's
    (position and rotation, orders 0-6, along random joint series), and so do the placement and the
    world-aligned Jacobian; the Jacobian is Pinocchio's."""
    pchain = pose_chain(name)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = regular_pose(pchain, rng)
        series = rng.normal(size=(2, 6, 7))
        series[:, :, 0] = q
        p_ref, r_ref = _kernels.pose_series(pchain.tensor, pchain.rot, pchain.prismatic, series)
        p, r = _step_kernels.chain_series(pchain.links, pchain.tip, pchain.prismatic, series)
        assert np.abs(p - p_ref).max() < 1e-12 and np.abs(r - r_ref).max() < 1e-12
        point, rotation, jac = _step_kernels.pose_jacobian(pchain.links, pchain.tip, pchain.axes, pchain.prismatic, q)
        point_ref, rotation_ref, jac_ref = _kernels.pose_jacobian(pchain.tensor, pchain.rot, pchain.prismatic, q)
        assert np.abs(point - point_ref).max() < 1e-14 and np.abs(rotation - rotation_ref).max() < 1e-14
        assert np.abs(jac - jac_ref).max() < 1e-13
        assert np.abs(jac - pchain.pinocchio_jacobian(q)).max() < 1e-12


@pytest.mark.parametrize("name", ["ur5", "kinova", "panda"])
def test_compiled_solve_is_the_numpy_solve(name):
    """pose_speed_ratios by the compiled call equals the numpy route's: the leading joint, every
    ratio and arc-length rate of orders 1-6, the residuals and the condition number, at random
    regular poses on helices with Frenet and key-orientation laws; without s, at the closest point."""
    pchain = pose_chain(name)
    rng = np.random.default_rng(8)
    for law in ("frenet", "keys"):
        for _ in range(3):
            q = regular_pose(pchain, rng, min_ratio=3e-2)
            pose_path = helix_pose_path(pchain, q, rng, law=law)
            order = 2 if law == "keys" else 6
            fast = pose_speed_ratios(pchain, q, pose_path, order, s=0.0)
            ref = pose_speed_ratios(pchain, q, pose_path, order, s=0.0, compiled=False)
            assert fast.leading == ref.leading
            scale = max(1.0, np.abs(ref.ratios).max())
            assert np.abs(fast.ratios - ref.ratios).max() < 1e-11 * scale
            assert np.abs(fast.arc_length_rates - ref.arc_length_rates).max() < 1e-11 * scale
            assert np.abs(fast.residuals - ref.residuals).max() < 1e-11 * scale
            assert fast.condition == pytest.approx(ref.condition, rel=1e-9)
            searched = pose_speed_ratios(pchain, q, pose_path, order)  # s: the closest point, found in the kernel
            assert abs(searched.s) < 1e-9 and np.abs(searched.ratios - ref.ratios).max() < 1e-8 * scale


def test_compiled_solve_leaves_a_singular_pose_to_the_numpy_solve():
    """At UR5's wrist-aligned pose (rank 5) the compiled call declines and the least-squares solve
    answers: the result is the numpy route's, warning included."""
    pchain = pose_chain("ur5")
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.0, 0.4])  # q5 = 0: wrist axes 4 and 6 aligned
    point, rotation = pchain.placement(q)
    taylor, rot_taylor = ratios.path_coefficients(
        PosePath(tk.Line(point, [0.3, 1.0, 0.2]), TurningOrientation(rotation, [0.0, 0.5, 1.0])), 0.0, 3
    )
    out = _step_kernels.solve(
        pchain.links, pchain.tip, pchain.axes, pchain.prismatic, pchain.row_scale, pchain.joint_scale,
        pchain.length_scale, q, taylor, rot_taylor, 3, -1, -1, 6,
    )  # fmt: skip
    assert out[0] == _step_kernels.FALLBACK
    solution = ratios.solve_compiled(pchain, q, taylor, rot_taylor, 3)
    reference = ratios.solve(pchain, q, taylor, rot_taylor, 3)
    assert solution.rank == reference.rank == 5
    assert np.array_equal(solution.a, reference.a)


def _count_reference_steps(monkeypatch):
    calls = {"reference": 0}
    original = PoseTracker.reference_step

    def counted(self, *args):
        calls["reference"] += 1
        return original(self, *args)

    monkeypatch.setattr(PoseTracker, "reference_step", counted)
    return calls


def _same_run(fast, ref):
    assert fast.stop_reason == ref.stop_reason and fast.message == ref.message
    assert len(fast.q) == len(ref.q)
    assert np.array_equal(fast.leading, ref.leading)
    if not len(ref.lambdas):
        return
    assert np.abs(fast.q - ref.q).max() < 1e-9
    assert np.abs(fast.s - ref.s).max() < 1e-9
    assert np.abs(fast.errors - ref.errors).max() < 1e-12
    assert np.abs(fast.angle_errors - ref.angle_errors).max() < 1e-12
    assert np.abs(fast.lambdas - ref.lambdas).max() < 1e-9
    assert fast.retries == ref.retries


CASES = [("ur5", "frenet", 4), ("kinova", "frenet", 3), ("panda", "keys", 2), ("xarm7", "turn", 3), ("ur10", "keys", 1)]


@pytest.mark.parametrize(("name", "law", "order"), CASES)
def test_compiled_runs_are_the_numpy_runs(name, law, order, monkeypatch):
    """track_pose by the compiled step makes the numpy route's run: the same number of steps, stop
    reason, leading joints and retries, the same poses, arc lengths and errors to rounding, every
    pose within both limits; and the compiled step made every step of it."""
    calls = _count_reference_steps(monkeypatch)
    kwargs = {"error_limit": 1e-6, "angle_limit": 1e-5, "length": 0.12}
    for seed in (1, 2):
        pchain, q0, pose_path = _case(name, law, seed)
        fast = track_pose(pchain, q0, pose_path, order, **kwargs)
        assert calls["reference"] == 0
        ref = track_pose(pchain, q0, pose_path, order, compiled=False, **kwargs)
        assert calls["reference"] >= ref.n_steps
        calls["reference"] = 0
        _same_run(fast, ref)
        assert fast.kept_limit and fast.n_steps >= 3


def test_the_rare_steps_fall_back_and_the_runs_still_agree(monkeypatch):
    """Runs that end at a joint limit, with a fixed step over the limit, off the path (correction)
    and out of reach: the compiled route hands those steps to the numpy one, and each run is the
    numpy route's with the same stop reason and words."""
    calls = _count_reference_steps(monkeypatch)
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = pchain.placement(q0)
    near_limit = q0.copy()
    near_limit[0] = pchain.upper_limits[0] - 0.02
    p1, r1 = pchain.placement(near_limit)
    v = pchain.jacobian(near_limit) @ np.array([1.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    shift = np.cross([0.0, 0.0, 1.0], [1.0, 0.2, 0.1]) * 3e-6
    runs = [
        (near_limit, PosePath(tk.Line(p1, v[:3]), TurningOrientation(r1, v[3:] / np.linalg.norm(v[:3]))), {}),
        (q0, PosePath(tk.Line(point, [0.2, 1.0, 0.1]), ConstantOrientation()), {"step": 0.3}),
        (
            q0,
            PosePath(tk.Line(point + shift, [1.0, 0.2, 0.1]), TurningOrientation(rotation, [0.0, 1.0, 0.5])),
            {"length": 0.1},
        ),
        (q0, PosePath(tk.Line(point, point / np.linalg.norm(point)), ConstantOrientation()), {"length": 3.0}),
    ]
    reasons = []
    for q, pose_path, extra in runs:
        kwargs = {"error_limit": 1e-5, "angle_limit": 1e-4, "length": 0.5, **extra}
        calls["reference"] = 0
        fast = track_pose(pchain, q, pose_path, 3, **kwargs)
        fell_back = calls["reference"]
        ref = track_pose(pchain, q, pose_path, 3, compiled=False, **kwargs)
        _same_run(fast, ref)
        assert fast.kept_limit
        reasons.append((fast.stop_reason, fell_back))
    # the stops decided in a step came from the numpy route; a stall is decided by the loop
    assert [r for r, _ in reasons] == ["joint limit", "error limit", "end of path", "unreachable"], reasons
    assert reasons[0][1] >= 1 and reasons[1][1] >= 1 and reasons[2][1] == 0, reasons


def test_the_options_take_the_same_route(monkeypatch):
    """A fixed step, a fixed leading joint, a given rejoin length and travel towards decreasing s,
    each on the compiled step alone: the numpy route's run."""
    calls = _count_reference_steps(monkeypatch)
    pchain, q0, pose_path = _case("ur5", "frenet", 1)
    options = [
        {"step": 0.01},
        {"leading": pchain.joint_names[0], "fixed_leading": True},
        {"rejoin_length": 0.01},
        {"direction": -1},
    ]
    for extra in options:
        kwargs = {"error_limit": 1e-6, "angle_limit": 1e-5, "length": 0.05, **extra}
        calls["reference"] = 0
        fast = track_pose(pchain, q0, pose_path, 3, **kwargs)
        assert calls["reference"] == 0, extra
        ref = track_pose(pchain, q0, pose_path, 3, compiled=False, **kwargs)
        _same_run(fast, ref)
        assert fast.kept_limit and fast.n_steps >= 2, extra
        if "direction" in extra:  # backwards this helix leaves the reach: the stall is the numpy route's too
            assert fast.s[-1] < fast.s[0] - 0.01
        else:
            assert fast.stop_reason == "end of path", extra
        if "fixed_leading" in extra:
            assert set(fast.leading.tolist()) == {0}


@pytest.mark.slow
def test_the_pose_kernels_as_plain_python_pass_the_same_checks():
    """The pose kernels interpreted by Python (NUMBA_DISABLE_JIT=1, for debugging) pass this file's
    differential checks against the numpy route too: one code, two ways of running it."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    selection = "law_series or log3 or transform or compiled_solve or rare"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", __file__, "-k", selection],
        capture_output=True, text=True, env=env, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert " passed" in proc.stdout and "failed" not in proc.stdout
