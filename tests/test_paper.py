"""The paper's illustrative example on the bundled spatial 3R."""

import numpy as np
import pytest
from problems import PAPER_N, PAPER_Q0, PAPER_RATIOS, PAPER_T, paper_chain, paper_helix

import tracker as tk

# the paper's table is the first thing the lowest-versions job checks (.ci/run)
pytestmark = pytest.mark.lowest


def test_bundled_urdf_is_the_papers_mechanism():
    """P of the bundled URDF equals the paper's eq. (17) with a2 = 1, a3 = 1.5, at random poses."""
    chain = paper_chain()
    rng = np.random.default_rng(0)
    for _ in range(20):
        nu, lam, mu = rng.uniform(-np.pi, np.pi, 3)
        q_len = np.cos(lam) + 1.5 * np.cos(lam + mu)
        expected = [q_len * np.cos(nu), q_len * np.sin(nu), np.sin(lam) + 1.5 * np.sin(lam + mu)]
        np.testing.assert_allclose(chain.position([nu, lam, mu]), expected, atol=1e-14)


@pytest.mark.parametrize("make_path", ["helix", "frenet"])
def test_paper_ratios_to_four_decimals(make_path):
    """The six ratios of the paper's table (n, n'', n''' of μ = joint3; k, k'', k''' of ν = joint1),
    leading joint λ = joint2, for the helix κ = τ = 1/2 — from the Helix and from the paper's own
    local description (FrenetPath)."""
    chain = paper_chain()
    point = chain.position(PAPER_Q0)
    path = paper_helix(chain) if make_path == "helix" else tk.FrenetPath(point, PAPER_T, PAPER_N, [0.5], [0.5])
    result = tk.speed_ratios(chain, PAPER_Q0, path, 3, leading="joint2")
    for joint, expected in PAPER_RATIOS.items():
        got = [result.ratio(joint, i) for i in (1, 2, 3)]
        assert np.round(got, 4).tolist() == expected, (joint, got)
    assert result.ratios[1].tolist() == [1.0, 0.0, 0.0]
    assert result.is_exact(1e-12)


def test_first_order_ratios_match_the_papers_closed_form():
    """n and k equal the paper's closed forms (printed after eq. 20; the conversion garbled ν0
    into ψ0 in the first factors):

    n = -a2 T·(Cν Cλ, Sν Cλ, Sλ) / (a3 T·(Cν Cψ, Sν Cψ, Sψ)) - 1,
    k = a2 Sμ (T2 Cν - T1 Sν) / (|Q| T·(Cν Cψ, Sν Cψ, Sψ)),   |Q| = a2 Cλ + a3 Cψ,
    at random poses and tangents."""
    chain = paper_chain()
    rng = np.random.default_rng(3)
    a2, a3 = 1.0, 1.5
    for _ in range(20):
        nu, lam, mu = q0 = rng.uniform(-1.2, 1.2, 3)
        t = rng.normal(size=3)
        t /= np.linalg.norm(t)
        psi = lam + mu
        den = t @ [np.cos(nu) * np.cos(psi), np.sin(nu) * np.cos(psi), np.sin(psi)]
        n_closed = -a2 * (t @ [np.cos(nu) * np.cos(lam), np.sin(nu) * np.cos(lam), np.sin(lam)]) / (a3 * den) - 1
        q_len = a2 * np.cos(lam) + a3 * np.cos(psi)
        k_closed = a2 * np.sin(mu) * (t[1] * np.cos(nu) - t[0] * np.sin(nu)) / (q_len * den)
        result = tk.speed_ratios(chain, q0, tk.Line(chain.position(q0), t), 1, leading="joint2")
        assert result.ratio("joint3", 1) == pytest.approx(n_closed, rel=1e-9, abs=1e-9)
        assert result.ratio("joint1", 1) == pytest.approx(k_closed, rel=1e-9, abs=1e-9)


def test_third_order_solution_satisfies_the_papers_coordination_equations():
    """The order-3 solution satisfies the paper's eqs. (5), (8) and (9) as printed:
    r' x T = 0;  r'' x T + κ|r'|² B = 0;
    r''' x T - κτ|r'|³ N + (κ_s |r'|³ + 3κ (r'·r'')) B = 0."""
    chain = paper_chain()
    result = tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 3, leading="joint2")
    r1, r2, r3 = chain.position_derivatives(PAPER_Q0, result, 3)
    t, n = PAPER_T, PAPER_N
    b = np.cross(t, n)
    kappa = tau = 0.5
    np.testing.assert_allclose(np.cross(r1, t), 0, atol=1e-12)
    np.testing.assert_allclose(np.cross(r2, t) + kappa * (r1 @ r1) * b, 0, atol=1e-12)
    eq9 = np.cross(r3, t) - kappa * tau * (r1 @ r1) ** 1.5 * n + 3 * kappa * (r1 @ r2) * b
    np.testing.assert_allclose(eq9, 0, atol=1e-12)


def test_the_workspace_edge_is_where_figure3_turns_back():
    """The helix leaves the 3R's reach at s ≈ 0.531 m: a run tracked there stops as unreachable
    with the arm stretched (joint3 = μ ≈ 0). The order-3 generated path's closest point goes no
    farther than 2 mm past it before turning back (Fig. 3's hook)."""
    from tracker import paper

    edge = paper.workspace_edge()
    assert edge == pytest.approx(0.531, abs=1e-3)
    chain = paper_chain()
    run = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, error_limit=1e-6, length=1.0)
    assert run.stop_reason == "unreachable" and abs(run.q[-1][2]) < np.radians(0.05)
    data = paper.figure_data(orders=(3,), step_degrees=0.05)
    top = int(np.argmax(data["s_3"]))
    assert edge - 0.01 < data["s_3"][top] < edge + 2e-3 and top < len(data["s_3"]) - 1


def test_figure2_labels_sit_clear_of_the_other_arrows(monkeypatch, tmp_path):
    """Fig. 2: on the page, each of the T, N, B labels is farther than 8 px from the other two
    arrows (the B label once sat on the N arrow)."""
    from mpl_toolkits.mplot3d import proj3d

    from tracker import paper
    from tracker.paper import figures as plots

    kept = {}
    monkeypatch.setattr(plots, "_save", lambda plt, fig, file, what: kept.setdefault("fig", fig))
    chain = paper_chain()
    helix = paper_helix(chain)
    plots.figure2(paper.figure_data(step_degrees=0.5), helix, tmp_path / "f.png")
    fig = kept["fig"]
    ax = fig.axes[0]
    fig.canvas.draw()
    origin = helix.position(0.0)
    t, n, _ = helix.frenet(0.0)
    arrows = dict(zip("TNB", (t, n, np.cross(t, n)), strict=True))

    def page(point):
        x, y, _ = proj3d.proj_transform(*point, ax.get_proj())
        return np.asarray(ax.transData.transform((x, y)))

    labels = {text.get_text(): text for text in ax.texts if text.get_text() in arrows}
    assert set(labels) == set(arrows)
    renderer = fig.canvas.get_renderer()
    for name, text in labels.items():
        box = text.get_window_extent(renderer)
        if hasattr(text, "get_position_3d"):  # a 3D text (placed in data space): its anchor is its left baseline
            centre = page(text.get_position_3d()) + np.array([0.5 * box.width, 0.3 * box.height])
        else:
            centre = np.array([0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1)])
        for other, vec in arrows.items():
            if other == name:
                continue
            a, b = page(origin), page(origin + 0.4 * vec)
            u = np.clip(np.dot(centre - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            gap = np.linalg.norm(centre - (a + u * (b - a))) - 0.5 * np.hypot(box.width, box.height)
            assert gap > 8, (name, other, gap)
