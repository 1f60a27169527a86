"""The kernels have one implementation: run as plain Python (NUMBA_DISABLE_JIT=1) they give what
the compiled ones give; the batch API equals the single-pose API pose by pose."""

import json
import os
import subprocess
import sys

import numpy as np
from problems import ROOT, SPATIAL_3R, random_frame, write_random_chain

import tracker as tk
from tracker import batch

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
    out.append({{"derivatives": chain.position_derivatives(q0, series, 12).tolist(),
                "jacobian": chain.kinematics.jacobian(q0).tolist(), "ratios": ratios.ratios.tolist(),
                "rates": ratios.arc_length_rates.tolist(), "leading": ratios.leading}})
import types
from tracker import compiled
print(json.dumps({{"interpreted": isinstance(compiled.solve_batch, types.FunctionType), "cases": out}}))
"""


def test_kernels_as_plain_python_equal_the_compiled_ones(tmp_path):
    """Derivatives (order 12), Jacobians and speed ratios (order 8) on random chains with
    prismatic and continuous joints: the kernels interpreted by Python (NUMBA_DISABLE_JIT=1, for
    debugging) equal the compiled ones to 1e-12 relative — one code, two ways of running it."""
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
