"""The compiled kernels and the numpy reference engine agree; the batch API equals the
single-pose API pose by pose."""

import numpy as np
import pytest

import tracker as tk
from problems import SPATIAL_3R, random_frame, well_conditioned_pose, write_random_chain
from tracker import batch, compiled

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed: only the numpy engine runs")


def _cases(tmp_path, count=5):
    rng = np.random.default_rng(77)
    out = []
    for kinds in (None, None, ["prismatic", "revolute", "continuous"], ["revolute", "prismatic", "prismatic"], None):
        chain = write_random_chain(tmp_path, rng, kinds=kinds)
        t, n = random_frame(rng)
        q0 = well_conditioned_pose(chain, rng, lambda p, j: t)
        out.append((chain, q0, tk.Helix.from_frenet(chain.position(q0), t, n, rng.uniform(0.3, 1.5),
                                                     rng.uniform(-1, 1))))
    return out[:count]


def test_compiled_and_numpy_engines_agree(tmp_path):
    """Derivatives (order 12), Jacobians and speed ratios (order 8, every leading joint) from the
    kernels equal the numpy engine's to 1e-12 relative, on random chains with prismatic and
    continuous joints."""
    rng = np.random.default_rng(5)
    for chain, q0, helix in _cases(tmp_path):
        series = rng.normal(size=(12, chain.n_joints)) * 0.5
        fast = (chain.position_derivatives(q0, series.T, 12), chain.kinematics.jacobian(q0),
                [tk.speed_ratios(chain, q0, helix, 8, leading=j) for j in chain.joint_names])
        previous = compiled.use("numpy")
        try:
            slow = (chain.position_derivatives(q0, series.T, 12), chain.kinematics.jacobian(q0),
                    [tk.speed_ratios(chain, q0, helix, 8, leading=j) for j in chain.joint_names])
        finally:
            compiled.use(previous)
        np.testing.assert_allclose(fast[0], slow[0], rtol=1e-12, atol=1e-12 * np.abs(slow[0]).max())
        np.testing.assert_allclose(fast[1], slow[1], atol=1e-14)
        for a, b in zip(fast[2], slow[2]):
            np.testing.assert_allclose(a.ratios, b.ratios, rtol=1e-12, atol=1e-12 * np.abs(b.ratios).max())
            np.testing.assert_allclose(a.arc_length_rates, b.arc_length_rates, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_batch_equals_single_pose(tmp_path, engine):
    """speed_ratios_batch on many poses (each with its own helix) equals speed_ratios pose by
    pose, 1e-12, including the choice of leading joint."""
    previous = compiled.use(engine)
    try:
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
    finally:
        compiled.use(previous)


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
