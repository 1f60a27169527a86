"""The kernels have one implementation: run as plain Python (NUMBA_DISABLE_JIT=1) they give what
the compiled ones give; the batch API equals the single-pose API pose by pose."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from problems import ROOT, SPATIAL_3R, random_frame, write_random_chain

import tracker as tk
from tracker.tracking import batch

_PROBE = """
import json, sys
import numpy as np
import tracker as tk
sys.path.insert(0, {tests!r})
from problems import random_frame
out = []
for urdf, seed in {cases!r}:
    rng = np.random.default_rng(seed)
    chain = tk.load_chain(urdf)
    q0 = rng.uniform(-1.0, 1.0, chain.n_joints)
    t, n = random_frame(rng)
    helix = tk.Helix.from_frenet(chain.position(q0), t, n, 0.7, 0.3)
    series = rng.normal(size=(chain.n_joints, 12)) * 0.5  # joints × orders
    ratios = tk.speed_ratios(chain, q0, helix, 8)
    run = tk.track(chain, q0, helix, 3, error_limit=1e-9, length=0.05)
    out.append({{"track": run.q.tolist(), "derivatives": chain.position_derivatives(q0, series, 12).tolist(),
                "jacobian": chain.kinematics.jacobian(q0).tolist(), "ratios": ratios.ratios.tolist(),
                "rates": ratios.arc_length_rates.tolist(), "leading": ratios.leading}})
import types
from tracker.tracking import _solve_kernels as compiled
print(json.dumps({{"interpreted": isinstance(compiled.solve_batch, types.FunctionType), "cases": out}}))
"""


@pytest.mark.slow
def test_kernels_as_plain_python_equal_the_compiled_ones(tmp_path):
    """Derivatives (order 12), Jacobians, speed ratios (order 8) and a tracked run (the step
    control's kernels) on random chains with prismatic and continuous joints: the kernels
    interpreted by Python (NUMBA_DISABLE_JIT=1, for debugging) equal the compiled ones to 1e-12
    relative (the run to 1e-9) — one code, two ways of running it."""
    rng = np.random.default_rng(5)
    cases = []
    for kinds in (None, ["prismatic", "revolute", "continuous"], ["revolute", "prismatic", "prismatic"]):
        chain = write_random_chain(tmp_path, rng, kinds=kinds)
        cases.append((str(chain.urdf_path), int(rng.integers(1 << 30))))
    cases.append((str(ROOT / "robots" / "spatial_3r.urdf"), 3))
    code = _PROBE.format(tests=str(ROOT / "tests"), cases=cases)
    results = []
    for disable in ("1", "0"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert results[0]["interpreted"] and not results[1]["interpreted"]
    for plain, fast in zip(results[0]["cases"], results[1]["cases"], strict=False):
        assert len(plain["track"]) == len(fast["track"]) > 3
        # a run of ~100 steps carries last-bit differences of libm (numba's pow, cos) forward: 1e-9
        np.testing.assert_allclose(np.array(plain["track"]), np.array(fast["track"]), rtol=1e-9, atol=1e-9)
        for key in ("derivatives", "jacobian", "ratios", "rates"):
            a, b = np.array(plain[key]), np.array(fast[key])
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))
        assert plain["leading"] == fast["leading"]


def test_batch_equals_single_pose(tmp_path):
    """speed_ratios_batch on many poses (each with its own helix) equals speed_ratios pose by
    pose, 1e-12, including the choice of leading joint."""
    rng = np.random.default_rng(9)
    chain = write_random_chain(tmp_path, rng)
    poses, derivs, singles = [], [], []
    for _ in range(40):
        t, n = random_frame(rng)
        q0 = rng.uniform(-np.pi, np.pi, chain.n_joints)
        helix = tk.Helix.from_frenet(chain.position(q0), t, n, rng.uniform(0.3, 1.5), rng.uniform(-1, 1))
        try:
            single = tk.speed_ratios(chain, q0, helix, 5)
        except tk.TrackerError:
            continue
        poses.append(q0)
        derivs.append(helix.derivatives(0.0, 5))
        singles.append(single)
    result = batch.speed_ratios_batch(chain, np.array(poses), np.array(derivs), 5)
    assert len(result) == len(singles) > 30
    for k, single in enumerate(singles):
        assert chain.joint_names[result.leading[k]] == single.leading
        np.testing.assert_allclose(result.ratios[k], single.ratios, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(result.arc_length_rates[k], single.arc_length_rates, rtol=1e-12, atol=1e-12)


def test_workspace_map_flags_dwells_and_singular_poses():
    """Over a grid of the 3R's elbow angle, tracking a vertical tangent: the Jacobian's rank drops
    at the straight elbow (μ = 0), and the condition number grows towards it."""
    chain = tk.load_chain(SPATIAL_3R)
    mu = np.linspace(-0.5, 0.5, 101)
    poses = np.stack([np.full_like(mu, 0.3), np.full_like(mu, 0.2), mu], axis=1)
    result = batch.workspace_map(chain, poses, tangent=[0, 0, 1], order=2)
    straight = int(np.argmin(np.abs(mu)))
    assert result.rank[straight] == 2 and np.all(np.delete(result.rank, straight) == 3)
    assert result.condition[straight - 10] > result.condition[straight - 40]
    assert result.condition[straight + 10] > result.condition[straight + 40]


def test_the_one_call_solve_equals_the_general_route(tmp_path):
    """coordination.solve's compiled regular case (Jacobian, certificate, leading joint, matrix and
    solve in one call) gives what the general route gives — the batch solve with the leading joint
    chosen by tracker.tracking.leading (kept or switched from a current one) — on random chains, poses,
    paths and current leaders, including prismatic joints and 2-joint planar chains."""
    from tracker.kinematics.jets import factorials
    from tracker.tracking.coordination import solve, solve_coefficients
    from tracker.tracking.leading import choose_leading, keep_or_switch, lead_scores

    rng = np.random.default_rng(11)
    kinds = (None, ["prismatic", "revolute", "continuous"], ["revolute", "prismatic"], ["revolute", "revolute"])
    chains = [write_random_chain(tmp_path, rng, kinds=k) for k in kinds for _ in range(3)]
    compared = 0
    for i in range(60):
        chain = chains[i % len(chains)]
        n = chain.n_joints
        q0 = rng.uniform(-1.5, 1.5, n)
        order = int(rng.integers(1, 8))
        derivs = rng.normal(size=(order + 1, 3))
        derivs[1] *= rng.uniform(0.3, 3.0) / np.linalg.norm(derivs[1])  # any regular parameter
        taylor = derivs / factorials(order + 1)[:, None]
        current = int(rng.integers(-1, n))
        got = solve(chain, q0, taylor, order, -1, current)
        jac = chain.kinematics.jacobian(q0)
        tangent = taylor[1] / np.linalg.norm(taylor[1])
        best = int(choose_leading(jac, tangent, chain.joint_scale))
        lead = keep_or_switch(lead_scores(jac, tangent, chain.joint_scale), None if current < 0 else current, best)
        assert got.lead == lead
        a, sigma, residuals, condition, _ = solve_coefficients(
            chain, q0[None], taylor[None], np.array([lead]), order, jac[None]
        )
        scale = max(1.0, np.abs(a).max())
        np.testing.assert_allclose(got.a, a[0], rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(got.sigma, sigma[0], rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(got.residuals, residuals[0], atol=1e-12 * scale)
        assert got.condition == pytest.approx(condition[0], rel=1e-12)
        compared += 1
    assert compared == 60


def test_speed_ratios_one_call_equals_the_general_route_field_by_field(monkeypatch):
    """speed_ratios' one compiled call (regular 3-joint poses) gives what the general route
    (solve_local → speed_ratios_of) gives, bit for bit, for every path kind, leading joint and
    order; and the result is its own (editing it, or q0, changes no later call)."""
    from tracker.tracking.coordination import solve_local

    chain = tk.load_chain(SPATIAL_3R)
    rng = np.random.default_rng(22)
    fast_calls = 0
    for _ in range(12):
        q0 = rng.uniform(-1.2, 1.2, 3)
        t, n = random_frame(rng)
        point = chain.position(q0)
        helix = tk.Helix.from_frenet(point, t, n, 0.7, 0.3)
        paths = [tk.Line(point, t), helix, tk.FrenetPath(point, t, n, [0.5, 0.1], [0.2])]
        for path, order, leading in zip(paths, (1, 3, 6), (None, "joint2", 0), strict=True):
            fast = tk.speed_ratios(chain, q0, path, order, leading=leading)
            s = path.closest(chain.kinematics.positions(q0)).s
            general = solve_local(chain, q0, path.derivatives(s, order), order, leading, s)
            for name in ("joint_names", "leading", "s", "condition", "rank", "warning"):
                assert getattr(fast, name) == getattr(general, name), name
            for name in ("q0", "ratios", "arc_length_rates", "residuals"):
                assert np.array_equal(getattr(fast, name), getattr(general, name)), name
            with monkeypatch.context() as patch:  # the one call made it: no general route taken
                patch.setattr("tracker.tracking.coordination.solve_local", None)
                try:
                    again = tk.speed_ratios(chain, q0, path, order, leading=leading)
                    fast_calls += bool(np.array_equal(again.ratios, fast.ratios))
                except TypeError:  # a near-singular or near-dwell pose: the general route says so
                    assert fast.warning is not None
            fast.ratios[:] = 0.0
            fast.joint_names.append("x")
            assert tk.speed_ratios(chain, q0, path, order, leading=leading).ratios.any()
            assert tk.speed_ratios(chain, q0, path, order, leading=leading).joint_names == chain.joint_names
    assert fast_calls >= 30


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
@pytest.mark.parametrize("joint", [0, 1, 2])
def test_the_quick_joint_check_still_refuses_what_is_not_finite(tmp_path, bad, joint):
    """check_q's quick case (a float64 array inside finite limits) lets nothing non-finite through
    where a joint has no limits (continuous): inf or NaN on any joint is an
    InvalidConfigurationError or JointLimitError, with and without within_limits, and a finite
    value past a bounded joint's limit is still a JointLimitError on such a chain."""
    chain = write_random_chain(tmp_path, np.random.default_rng(5), kinds=["continuous", "revolute", "prismatic"])
    q = np.array([0.1, 0.2, 0.3])
    assert chain.check_q(q, within_limits=True) is q
    q[joint] = bad
    for within in (True, False):
        with pytest.raises((tk.InvalidConfigurationError, tk.JointLimitError)):
            chain.check_q(q.copy(), within_limits=within)
    beyond = np.array([0.1, 20.0, 0.3])  # finite, joint 2 past its limit 10 on a chain not bounded everywhere
    with pytest.raises(tk.JointLimitError, match="joint"):
        chain.check_q(beyond, within_limits=True)
    assert chain.check_q(beyond) is beyond
