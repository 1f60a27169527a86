"""Invariances of the speed ratios: base placement, curve parameterization, leading-joint choice."""

import numpy as np
import pinocchio as pin
from problems import PAPER_N, PAPER_Q0, PAPER_T, paper_chain, paper_helix, random_frame, write_random_chain

import tracker as tk


def test_moving_and_rotating_the_base_leaves_the_ratios_unchanged(tmp_path):
    """The same random chain placed in the world by a random rigid transform G, tracking the
    image under G of the same helix, has the same ratios and arc-length rates (1e-10)."""
    for seed in range(4):
        rng = np.random.default_rng(seed)
        base = (rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3))
        plain = write_random_chain(tmp_path, np.random.default_rng(50 + seed))
        moved = write_random_chain(tmp_path, np.random.default_rng(50 + seed), base=base)
        g = pin.SE3(pin.rpy.rpyToMatrix(*base[1]), base[0])
        t, n = random_frame(rng)
        q0 = rng.uniform(-2, 2, plain.n_joints)
        np.testing.assert_allclose(moved.position(q0), g.act(plain.position(q0)), atol=1e-12)
        helix = tk.Helix.from_frenet(plain.position(q0), t, n, 0.8, 0.3)
        moved_helix = tk.Helix.from_frenet(moved.position(q0), g.rotation @ t, g.rotation @ n, 0.8, 0.3)
        a = tk.speed_ratios(plain, q0, helix, 5, leading=plain.joint_names[1])
        b = tk.speed_ratios(moved, q0, moved_helix, 5, leading=moved.joint_names[1])
        np.testing.assert_allclose(b.ratios, a.ratios, atol=1e-10)
        np.testing.assert_allclose(b.arc_length_rates, a.arc_length_rates, atol=1e-10)


def test_the_same_curve_by_arc_length_or_another_parameter_gives_the_same_ratios():
    """The paper's helix given as Helix (arc length) and as ParametricPath in θ = t + t²/2 (not
    arc length) give the same ratios to 1e-8, orders 1..6."""
    chain = paper_chain()
    helix = paper_helix(chain)
    point = chain.position(PAPER_Q0)
    b = np.cross(PAPER_T, PAPER_N)
    axis = (0.5 * PAPER_T + 0.5 * b) / np.sqrt(0.5)
    center = point + 1.0 * PAPER_N
    e1 = -PAPER_N
    e2 = np.cross(axis, e1)

    def curve(t):
        theta = t + 0.5 * t * t
        return [center[i] + np.cos(theta) * e1[i] + np.sin(theta) * e2[i] + theta * axis[i] for i in range(3)]

    param = tk.ParametricPath(curve, (-0.4, 0.6))
    a = tk.speed_ratios(chain, PAPER_Q0, helix, 6, leading="joint2")
    c = tk.speed_ratios(chain, PAPER_Q0, param, 6, leading="joint2")
    np.testing.assert_allclose(c.ratios, a.ratios, atol=1e-8)
    np.testing.assert_allclose(c.arc_length_rates, a.arc_length_rates, atol=1e-8)


def test_changing_the_leading_joint_describes_the_same_joint_path():
    """Ratios with joint1 leading and with joint2 leading are two parameterizations of one joint
    path: q(λ2) from the joint2 solution, reparameterized by λ1 = ν(λ2), matches the joint1
    solution to O(λ^(p+1))."""
    chain = paper_chain()
    helix = paper_helix(chain)
    p = 5
    by2 = tk.speed_ratios(chain, PAPER_Q0, helix, p, leading="joint2")
    by1 = tk.speed_ratios(chain, PAPER_Q0, helix, p, leading="joint1")
    for lam2 in (0.02, -0.02, 0.04):
        q2 = by2.joint_positions(lam2)
        lam1 = q2[0] - PAPER_Q0[0]
        q1 = by1.joint_positions(lam1)
        np.testing.assert_allclose(q1, q2, atol=50 * abs(lam2) ** (p + 1))
