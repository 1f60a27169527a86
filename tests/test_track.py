"""Tracking whole paths: error under the limit, adaptive steps, leading-joint switching, stops."""

from pathlib import Path

import numpy as np
import pytest
from problems import (
    PAPER_Q0,
    assert_step_control,
    error_slope,
    inverse_kinematics,
    paper_chain,
    paper_helix,
    workspace_helix_start,
)

import tracker as tk
from tracker.tracking.baseline import resolved_rate
from tracker.tracking.leading import joint_rates

STEP = 0.002  # [rad]
LIMIT = 1e-3  # [m]


@pytest.fixture(scope="module")
def helix_runs():
    chain = paper_chain()
    helix, q0 = workspace_helix_start(chain)
    turn = 2 * np.pi / helix.omega
    return (
        chain,
        helix,
        q0,
        {p: tk.track(chain, q0, helix, p, step=STEP, error_limit=LIMIT, length=turn) for p in (1, 2, 3, 4)},
    )


@pytest.mark.lowest
def test_error_stays_under_the_limit_for_a_whole_helix_turn(helix_runs):
    """Orders 1-4, one full turn (1.91 m, κ ≈ 3.2 m⁻¹), step 0.002 rad: the run reaches the end
    and the distance from the helix stays below the 1 mm limit at every pose."""
    _, helix, _, runs = helix_runs
    for p, run in runs.items():
        assert run.stop_reason == "end of path", (p, run.summary())
        assert run.arc_length == pytest.approx(2 * np.pi / helix.omega, abs=1e-6)
        assert run.max_error < LIMIT, (p, run.summary())


def test_adaptive_steps_need_fewer_steps_at_higher_order(helix_runs):
    """With steps chosen from the error law (step=None) the same turn needs fewer steps the
    higher the order — 133, 41, 28, 20, 15 for orders 1, 2, 3, 4, 6 — every pose stays under the
    limit, and no step was measured over it and halved."""
    chain, helix, q0, _ = helix_runs
    turn = 2 * np.pi / helix.omega
    orders = {1: 133, 2: 41, 3: 28, 4: 20, 6: 15}
    runs = [tk.track(chain, q0, helix, p, error_limit=LIMIT, length=turn) for p in orders]
    steps = [run.n_steps for run in runs]
    assert steps == sorted(steps, reverse=True) and steps[0] > 3 * steps[-1], steps
    for run, expected in zip(runs, orders.values(), strict=True):
        assert run.stop_reason == "end of path" and run.max_error <= LIMIT, run.summary()
        assert run.step is None
        assert_step_control(run, expected)


def test_drift_does_not_build_up_over_a_long_path():
    """100 m of a 0.3 m-radius circle in the 3R's arm plane (53 turns), order 3, adaptive: the
    corrective path keeps the offset bounded, so the last turn's worst error is no larger than
    the first's (within 20 %) and every pose is under the limit, in about 1804 steps none of
    them halved."""
    chain = paper_chain()
    point = chain.position(PAPER_Q0)
    radial = np.array([np.cos(PAPER_Q0[0]), np.sin(PAPER_Q0[0]), 0.0])
    circle = tk.Circle(point - 0.3 * radial, 0.3, normal=np.cross(radial, [0, 0, 1]), start=radial)
    run = tk.track(chain, PAPER_Q0, circle, 3, error_limit=LIMIT, length=100.0)
    assert run.stop_reason == "end of path" and run.arc_length == pytest.approx(100.0)
    assert run.max_error <= LIMIT
    turn = 2 * np.pi * 0.3
    first, last = run.errors[run.s - run.s[0] < turn], run.errors[run.s - run.s[0] > 100.0 - turn]
    assert last.max() <= 1.2 * first.max()
    assert_step_control(run, 1804, share=0.1)


def _varying_curve():
    """Half a turn of a conical spiral: curvature and torsion both vary along it."""

    def curve(t):
        r = 0.25 + 0.04 * t
        return [1.2 + r * np.cos(t), 0.3 + r * np.sin(t), 0.3 + 0.06 * t + 0.02 * t * t]

    return tk.ParametricPath(curve, (0.0, np.pi))


def test_varying_curvature_and_torsion_under_the_limit():
    """A curve with varying κ and τ (ParametricPath, tracked through its arc-length reversion),
    orders 1-4: under the limit to the end, with steps from the error law in 49, 18, 12, 10 steps."""
    chain = paper_chain()
    path = _varying_curve()
    q0 = inverse_kinematics(chain, path.position(0.0), np.radians([20, 10, 60]))
    steps = []
    for p in (1, 2, 3, 4):
        fixed = tk.track(chain, q0, path, p, step=0.0025, error_limit=2e-3)
        assert fixed.stop_reason == "end of path" and fixed.max_error < 2e-3, (p, fixed.summary())
        run = tk.track(chain, q0, path, p, error_limit=2e-3)
        assert run.stop_reason == "end of path" and run.max_error < 2e-3, (p, run.summary())
        assert_step_control(run, {1: 49, 2: 18, 3: 12, 4: 10}[p])
        steps.append(run.n_steps)
    assert steps == sorted(steps, reverse=True)


def test_leading_joint_switch_keeps_the_joint_path_continuous(helix_runs):
    """Along the helix the first leading joint approaches a dwell (its coordination matrix loses
    conditioning) and another takes over; the joint path has no jump there (each step moves the
    joints by at most a few steps' worth), and the error law holds for the new leader."""
    chain, helix, _, runs = helix_runs
    run = runs[3]
    switches = np.flatnonzero(np.diff(run.leading)) + 1
    assert switches.size >= 1
    k = int(switches[0])
    old, new = run.leading[k - 1], run.leading[k]
    tangent = helix.derivatives(run.s[k], 1)[1]
    jac = chain.jacobian(run.q[k])
    rates = np.abs(joint_rates(jac, tangent, chain.joint_scale))
    assert rates[old] < 0.5 * rates[new] * 1.01  # the old leader's rate fell under half the best's
    steps = np.abs(np.diff(run.q, axis=0)).max(axis=1)
    assert steps.max() < 5 * STEP
    assert abs(steps[k] - steps[k - 1]) < 2 * STEP
    # error law across the switch: from the switch pose, led by the new joint, on the helix
    # through P there (the run is within the error limit of the desired one)
    helix_here = tk.Helix.from_frenet(
        chain.position(run.q[k]), tangent, helix.frenet(run.s[k])[1], helix.curvature, helix.torsion
    )
    for p in (1, 2, 3):
        ratios = tk.speed_ratios(chain, run.q[k], helix_here, p, leading=chain.joint_names[new])
        assert error_slope(chain, ratios, helix_here) == pytest.approx(p + 1, abs=0.3)


@pytest.mark.lowest
def test_geometric_tracking_against_resolved_rate_with_the_same_steps(helix_runs):
    """Same helix, same number of steps: the order-3 geometric run's worst error is below the
    open-loop resolved-rate run's (Euler on J⁺T), and order 4's below the closed-loop one's
    (a Newton step of inverse kinematics per point, with position feedback)."""
    chain, helix, q0, runs = helix_runs
    open_loop = resolved_rate(chain, q0, helix, runs[3].n_steps, runs[3].arc_length, feedback=0.0)
    closed_loop = resolved_rate(chain, q0, helix, runs[4].n_steps, runs[4].arc_length, feedback=1.0)
    assert runs[3].max_error < 0.1 * open_loop.max_error
    assert runs[4].max_error < closed_loop.max_error


def test_paper_helix_stops_at_the_edge_of_the_workspace():
    """The paper's helix leaves the 3R's reach (|P| = a2 + a3): the run stops, unreachable, with
    the elbow nearly straight, and keeps every pose computed."""
    chain = paper_chain()
    run = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=0.02, error_limit=1e-3, length=5.0)
    assert run.stop_reason == "unreachable"
    assert run.n_steps > 10 and len(run.q) == run.n_steps + 1
    assert abs(run.q[-1][2]) < np.radians(5)
    assert run.max_error < 1e-3


@pytest.mark.lowest
def test_planar_chains_track_circles_in_their_plane():
    """The bundled planar 2R and example-robot-data's double pendulum (P at 0.2 m on link2)."""
    for chain in (
        tk.load_chain(paper_chain().urdf_path.replace("spatial_3r", "planar_2r")),
        tk.load_chain("double_pendulum", frame="link2", offset=(0, 0, 0.2)),
    ):
        q0 = np.array([0.4, 1.1])
        jac = chain.jacobian(q0)
        normal = np.cross(jac[:, 0], jac[:, 1])
        normal /= np.linalg.norm(normal)
        point = chain.position(q0)
        reach = np.linalg.norm(jac[:, 0])
        circle = tk.Circle(point + 0.3 * reach * jac[:, 1] / np.linalg.norm(jac[:, 1]), 0.3 * reach, normal=normal)
        run = tk.track(chain, q0, circle, 3, step=0.005, error_limit=1e-3 * reach, length=np.pi * 0.3 * reach)
        assert run.stop_reason in ("end of path", "unreachable", "joint limit"), run.summary()
        assert run.n_steps > 20 and run.max_error < 1e-3 * reach


class TestBadInput:
    def setup_method(self):
        self.chain = paper_chain()
        self.helix = paper_helix(self.chain)

    @pytest.mark.parametrize("step", [0, -0.01, np.nan, "x"])
    def test_bad_step(self, step):
        with pytest.raises(tk.InvalidParameterError, match="step"):
            tk.track(self.chain, PAPER_Q0, self.helix, 2, step=step, error_limit=1e-3, length=0.1)

    @pytest.mark.parametrize("limit", [0, -1e-3, np.inf])
    def test_bad_error_limit(self, limit):
        with pytest.raises(tk.InvalidParameterError, match="error_limit"):
            tk.track(self.chain, PAPER_Q0, self.helix, 2, step=0.01, error_limit=limit, length=0.1)

    def test_start_off_the_path(self):
        with pytest.raises(tk.PointNotOnPathError, match="start pose"):
            tk.track(self.chain, PAPER_Q0 + 0.1, self.helix, 2, step=0.01, error_limit=1e-3, length=0.1)

    def test_unbounded_path_needs_a_length(self):
        with pytest.raises(tk.InvalidParameterError, match="length="):
            tk.track(self.chain, PAPER_Q0, self.helix, 2, step=0.01, error_limit=1e-3)

    def test_path_shorter_than_one_step_ends_exactly_at_its_end(self):
        point = self.chain.position(PAPER_Q0)
        line = tk.Line(point, [0, 1, 1], length=0.001)
        run = tk.track(self.chain, PAPER_Q0, line, 3, step=0.05, error_limit=1e-3)
        assert run.stop_reason == "end of path" and run.n_steps == 1
        assert run.s[-1] == pytest.approx(0.001, abs=1e-9)

    def test_joint_limit_stops_the_run_and_keeps_it(self, tmp_path):
        joint2_limit = (
            '<limit lower="-3.14159" upper="{}" effort="10" velocity="2"/>\n  </joint>\n  <joint name="joint3"'
        )
        urdf = (
            Path(self.chain.urdf_path).read_text().replace(joint2_limit.format("3.14159"), joint2_limit.format("0.3"))
        )
        assert 'upper="0.3"' in urdf
        path = tmp_path / "limited.urdf"
        path.write_text(urdf)
        chain = tk.load_chain(path)
        run = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=0.02, error_limit=1e-3, length=1.0)
        assert run.stop_reason == "joint limit" and "joint2" in run.message
        assert run.n_steps > 0 and np.all(run.q[:, 1] <= 0.3)

    def test_interrupt_keeps_what_was_computed(self):
        calls = []

        def progress(done, total):
            calls.append(done)
            if len(calls) == 5:
                raise KeyboardInterrupt

        run = tk.track(self.chain, PAPER_Q0, self.helix, 2, step=0.005, error_limit=1e-3, length=0.3, progress=progress)
        assert run.stop_reason == "interrupted" and run.n_steps == 5 and len(run.q) == 6


@pytest.mark.lowest
def test_save_and_load_round_trip(tmp_path, helix_runs):
    run = helix_runs[3][2]
    target = tmp_path / "run.npz"
    run.save(target)
    back = tk.TrackResult.load(target)
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.ratios, run.ratios)
    assert back.stop_reason == run.stop_reason and back.retries == run.retries and back.step == run.step
    np.testing.assert_array_equal(back.max_ratios, run.max_ratios)
    assert back.joint_names == run.joint_names and back.order == run.order


def test_interrupted_save_leaves_no_file(tmp_path, helix_runs, monkeypatch):
    """An error while writing leaves neither a half-written target nor a temporary file."""
    run = helix_runs[3][2]

    def broken(handle, **arrays):
        handle.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(tk.OutputFileError, match="disk full"):
        run.save(tmp_path / "run.npz")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("order", [1, 3, 6])
def test_the_stored_series_reproduce_every_step(order):
    """Each step's stored speed ratios (joint × order, as d^i q/dλ^i) and its λ give the next pose:
    q_{k+1} = q_k + Σ_i ratios[k][:, i-1] λ_k^i / i!, with the leading joint's row [1, 0, …];
    and the step's own SpeedRatios (Tracker.step) are the stored ones."""
    from math import factorial

    chain = paper_chain()
    path, q0 = workspace_helix_start(chain)
    run = tk.track(chain, q0, path, order, error_limit=1e-6, length=0.3)
    assert run.n_steps > 3 and run.stop_reason == "end of path"
    assert_step_control(run, {1: 587, 3: 17, 6: 4}[order])
    fact = np.array([factorial(i) for i in range(1, order + 1)])
    for k in range(run.n_steps):
        lam = run.lambdas[k]
        moved = run.q[k] + run.ratios[k] @ (lam ** np.arange(1, order + 1) / fact)
        np.testing.assert_allclose(moved, run.q[k + 1], rtol=0, atol=1e-12)
        lead = run.leading[k]
        np.testing.assert_array_equal(run.ratios[k][lead], np.eye(order)[0])
    tracker = tk.Tracker(chain, path, order, 1e-6)
    point = chain.kinematics.positions(q0)
    near = path.closest(point)
    made = tracker.step(q0, point, near, near.s + 0.3)
    np.testing.assert_allclose(made.ratios.ratios, run.ratios[0], rtol=1e-12)
    np.testing.assert_allclose(made.ratios.arc_length_rates, run.arc_length_rates[0], rtol=1e-12)
    assert made.ratios.leading == chain.joint_names[run.leading[0]]


def test_a_step_takes_any_joint_vector_and_refuses_a_wrong_one():
    """Tracker.step checks q as every entry point does (a list works; a wrong length or a string
    is an InvalidConfigurationError, not a compiled kernel's typing error)."""
    chain = paper_chain()
    path, q0 = workspace_helix_start(chain)
    tracker = tk.Tracker(chain, path, 3, 1e-4)
    point = chain.position(q0)
    near = path.closest(point)
    made = tracker.step(list(q0), list(point), near, near.s + 0.1)
    from tracker.tracking.track import Step

    assert isinstance(made, Step) and made.near.distance <= 1e-4
    for bad in ([0.1, 0.2], ["a", 0.1, 0.2], np.full(3, np.nan)):
        with pytest.raises(tk.InvalidConfigurationError):
            tracker.step(bad, point, near, near.s + 0.1)
    with pytest.raises(tk.InvalidParameterError, match="point must be P at q"):  # a stale or wrong point
        tracker.step(q0, point + 1e-6, near, near.s + 0.1)


@pytest.mark.parametrize("path", ["helix tangent=0,1,1 radius=0.2", {"kind": "line"}, None, 3.0])
def test_a_path_that_is_no_path_is_an_invalid_path_error(path):
    """A SPEC text or dict (or None, a number) as the path: an InvalidPathError naming the path
    kinds, and for a SPEC the way to build one, from track() and Tracker alike (was a raw
    AttributeError on path.s_range)."""
    chain = tk.load_chain("spatial_3r")
    q0 = np.array([0.3, 0.2, 1.0])
    for call in (lambda: tk.track(chain, q0, path, 3), lambda: tk.Tracker(chain, path, 3, 1e-3)):
        with pytest.raises(tk.InvalidPathError, match="Helix, Circle, Line") as info:
            call()
        if isinstance(path, (str, dict)):
            assert "tracker.cli.spec.build" in str(info.value)


def test_a_step_refuses_a_closest_point_that_does_not_match_the_path_or_p():
    """Tracker.step with a ClosestPoint of the right types but wrong values: its point off the
    path at its s, or its distance not |P - point|, is an InvalidParameterError that says which
    and by how much; rounding (1e-12 m) is accepted, a distance off by 1e-6 m is not."""
    from tracker.paths import ClosestPoint
    from tracker.tracking.track import Step

    chain = paper_chain()
    path, q0 = workspace_helix_start(chain)
    tracker = tk.Tracker(chain, path, 3, 1e-4)
    point = chain.position(q0)
    near = path.closest(point)
    end = near.s + 0.1
    rounded = ClosestPoint(near.s, near.point + 1e-12, near.distance + 1e-12)
    assert isinstance(tracker.step(q0, point, rounded, end), Step)
    moved = ClosestPoint(near.s + 0.05, near.point, near.distance)  # the point of another s
    with pytest.raises(tk.InvalidParameterError, match=r"near.point is 0.0[45]\d* m from the path's point"):
        tk.Tracker(chain, path, 3, 1e-4).step(q0, point, moved, end)
    with pytest.raises(tk.InvalidParameterError, match=r"near.distance is .* \(off by 1e-06 m"):
        tk.Tracker(chain, path, 3, 1e-4).step(q0, point, ClosestPoint(near.s, near.point, near.distance + 1e-6), end)


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize("q0", [np.array([0.3, 0.2, 1.0]), np.array([-1.9, 1.25, 1.65]), np.array([1.31, 0.95, -1.49])])
def test_a_fixed_leading_joint_at_a_dwell_stops_the_run_as_speed_ratios_refuses_it(q0, sign):
    """A Line through P along joint 1's axis on the bundled 3R, led by joint 1 fixed: joint 1
    dwells (the coordination matrix is singular, condition inf). speed_ratios refuses the pose
    with a LeadingJointDwellError; the run stops at once with "unreachable" and that error's
    message, both ways along the line (one way took 3-6 steps on the singular solve, silently)."""
    chain = tk.load_chain("spatial_3r")
    path = tk.Line(chain.position(q0), (0.0, 0.0, sign))
    with pytest.raises(tk.LeadingJointDwellError) as info:
        tk.speed_ratios(chain, q0, path, 3, leading="joint1")
    run = tk.track(chain, q0, path, 3, leading="joint1", fixed_leading=True, length=0.1)
    assert (run.n_steps, run.stop_reason) == (0, "unreachable"), run.summary()
    assert str(info.value) in run.message
    assert "'joint1' is at a dwell" in run.message and "joint2" in run.message
    free = tk.track(chain, q0, path, 3, leading="joint1", length=0.1)  # not fixed: another joint leads
    assert free.stop_reason == "end of path" and set(free.leading.tolist()) <= {1, 2}, free.summary()
