"""track()'s contract: every pose it returns is within error_limit of the desired path, measured
independently (Pinocchio's forward kinematics, a dense search of the path's own positions), or
the run stops before the breach and says why. Random chains, paths and orders; then the cases
that broke the contract before, as regression tests."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from problems import (
    PAPER_Q0,
    assert_step_control,
    paper_chain,
    paper_helix,
    random_frame,
    workspace_helix_start,
    write_random_chain,
)

import tracker as tk
from tracker.cli import commands as cli
from tracker.tracking.coordination import solve_local
from tracker.tracking.leading import joint_rates
from tracker.tracking.stepping import error_coefficients, largest_step, predicted_error

STOPS = {"end of path", "joint limit", "unreachable", "error limit", "max steps"}


def independent_distances(chain: tk.Chain, path: tk.Path, run: tk.TrackResult, samples: int = 600) -> np.ndarray:
    """Distance of each pose's P (Pinocchio FK) from the path: the nearest of a dense sample of
    R over the run's arc-length span, refined by golden-section search on |R(s) - P|. An upper
    bound of the true distance (the search is local), so the contract check is conservative."""
    lo, hi = path.s_range
    margin = 0.05 * max(run.arc_length, 1e-3)
    s_grid = np.linspace(max(lo, run.s.min() - margin), min(hi, run.s.max() + margin), samples)
    grid = np.array([path.position(float(s)) for s in s_grid])
    step = s_grid[1] - s_grid[0]
    out = []
    for q in run.q:
        x = chain.position(q)
        i = int(np.argmin(np.linalg.norm(grid - x, axis=1)))
        a, b = max(s_grid[0], s_grid[i] - step), min(s_grid[-1], s_grid[i] + step)
        g = (np.sqrt(5) - 1) / 2
        for _ in range(45):
            c, d = b - g * (b - a), a + g * (b - a)
            if np.linalg.norm(path.position(c) - x) < np.linalg.norm(path.position(d) - x):
                b = d
            else:
                a = c
        out.append(min(np.linalg.norm(path.position(0.5 * (a + b)) - x), np.linalg.norm(grid[i] - x)))
    return np.array(out)


def assert_promise(chain, path, run):
    assert run.stop_reason in STOPS, run.summary()
    if run.stop_reason != "end of path":
        assert run.message, run.summary()
    assert np.all(run.errors <= run.error_limit), run.summary()
    measured = independent_distances(chain, path, run)
    assert measured.max() <= run.error_limit * (1 + 1e-9), (measured.max(), run.summary())
    steps = np.diff(run.s) * (1 if run.s[-1] >= run.s[0] else -1)
    assert np.all(steps > 0), "the run moved backwards along the path"


def _circle_through(point, tangent, normal, radius):
    return tk.Circle(point + radius * normal, radius, normal=np.cross(tangent, normal), start=-normal)


def _random_path(kind: str, point, t, n, rng, reach: float) -> tk.Path:
    if kind == "helix":
        return tk.Helix.from_frenet(point, t, n, rng.uniform(0.5, 3.0) / reach, rng.uniform(-1.0, 1.0) / reach)
    if kind == "circle":
        return _circle_through(point, t, n, reach * rng.uniform(0.2, 1.0))
    if kind == "line":
        return tk.Line(point, t)
    if kind == "frenet":
        return tk.FrenetPath(
            point,
            t,
            n,
            curvature=[rng.uniform(0.3, 1.5) / reach, rng.uniform(-1, 1) / reach**2],
            torsion=[rng.uniform(-1, 1) / reach],
        )
    b = np.cross(t, n)
    c2, c3 = rng.uniform(-0.5, 0.5) / reach, rng.uniform(-0.3, 0.3) / reach**2

    def curve(u):
        return [point[i] + t[i] * u + c2 * n[i] * u * u + c3 * b[i] * u * u * u for i in range(3)]

    return tk.ParametricPath(curve, (0.0, reach))


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from(["helix", "circle", "line", "frenet", "parametric"]),
    order=st.integers(1, 6),
    limit_exponent=st.integers(2, 4),
    fixed=st.booleans(),
)
def test_every_pose_is_within_the_limit(tmp_path_factory, seed, kind, order, limit_exponent, fixed):
    """Random chains (revolute, prismatic, continuous joints), random paths through P, orders
    1-6, error limits 1e-2 .. 1e-4 of the chain's size, adaptive or fixed steps: every returned
    pose is within the limit by an independent measurement, the run never moves backwards, and
    a run that stops early says why."""
    rng = np.random.default_rng(seed)
    chain = write_random_chain(tmp_path_factory.mktemp("chains"), rng)
    reach = chain.length_scale
    q0 = rng.uniform(-np.pi, np.pi, chain.n_joints)
    t, n = random_frame(rng)
    path = _random_path(kind, chain.position(q0), t, n, rng, reach)
    limit = reach * 10.0**-limit_exponent
    step = 0.02 if fixed else None
    try:
        run = tk.track(
            chain,
            q0,
            path,
            order,
            step=step,
            error_limit=limit,
            length=0.5 * reach if kind != "parametric" else None,
            max_steps=3000,
        )
    except tk.LeadingJointDwellError:
        return
    assert_promise(chain, path, run)


def test_the_step_error_prediction_is_the_leading_term():
    """The predicted error of a step, from the order-(p+1) solve, is the leading term of the
    measured distance: their ratio tends to 1 as λ → 0 (orders 1-4, a random chain and helix)."""
    rng = np.random.default_rng(3)
    chain = paper_chain()
    q0 = np.array([0.4, 0.5, 1.1])
    t, n = random_frame(rng)
    helix = tk.Helix.from_frenet(chain.position(q0), t, n, 0.8, 0.3)
    for p in (1, 2, 3, 4):
        full = solve_local(chain, q0, helix.derivatives(0.0, p + 1), p + 1, s=0.0)
        fact = np.array([float(math.factorial(k)) for k in range(p + 2)])
        jac = chain.kinematics.jacobian(q0)
        coef = error_coefficients(jac, t, full.ratios[:, p] / fact[p + 1], full.residuals / fact[1:])
        ratios_p = full.ratios[:, :p] / fact[1 : p + 1]
        quotients = []
        for lam in (2e-1, 1e-1, 5e-2, 3e-2, 2e-2, 1e-2, 5e-3, 3e-3, 2e-3, 1e-3):
            if predicted_error(coef, lam) < 1e-11:  # below that, rounding dominates the distance
                break
            q = q0 + ratios_p @ (lam ** np.arange(1, p + 1))
            measured = helix.closest(chain.position(q), s_guess=0.0).distance
            quotients.append(measured / predicted_error(coef, lam))
        assert len(quotients) >= 3, p
        assert abs(quotients[-1] - 1) < 0.05 and abs(quotients[-1] - 1) <= abs(quotients[0] - 1) + 1e-3, (p, quotients)


@pytest.mark.parametrize("seed", range(20))
def test_largest_step_meets_the_budget(seed):
    """largest_step returns the |λ| where Σ c_m |λ|^m equals the budget (or the cap)."""
    rng = np.random.default_rng(seed)
    coef = np.where(rng.uniform(size=5) < 0.4, 0.0, 10.0 ** rng.uniform(-3, 3, 5))
    budget, cap = 10.0 ** rng.uniform(-8, -2), 10.0 ** rng.uniform(-3, 0)
    lam = largest_step(coef, budget, cap)
    if lam < cap:
        assert predicted_error(coef, lam) == pytest.approx(budget, rel=1e-6)
    else:
        assert predicted_error(coef, cap) <= budget * (1 + 1e-12)


@pytest.mark.parametrize(
    "coef",
    [[0.0, 0.0, np.nan], [np.nan], [0.0, -1.0, np.nan, 0.0], [np.nan, np.nan]],
)
def test_largest_step_with_no_coefficient_above_zero(coef):
    """A coefficient not > 0 (zero, negative, NaN) adds nothing to the step's error: with none
    left, every step up to the cap fits (the Newton slope is 0; it divided by it before)."""
    assert largest_step(np.array(coef), 1e-6, 0.25) == 0.25


def test_largest_step_ignores_a_nan_beside_a_positive_coefficient():
    """A NaN beside c_2 > 0 gives the step of c_2 alone."""
    alone = largest_step(np.array([0.0, 4.0]), 1e-6, 1.0)
    assert largest_step(np.array([np.nan, 4.0]), 1e-6, 1.0) == pytest.approx(alone, rel=1e-12)
    assert alone == pytest.approx(np.sqrt(1e-6 / 4.0), rel=1e-9)


# -- regression cases: each broke the contract (or chattered) before ------------------------


def _arm_plane_circle(chain, radius=0.3):
    point = chain.position(PAPER_Q0)
    radial = np.array([np.cos(PAPER_Q0[0]), np.sin(PAPER_Q0[0]), 0.0])
    return tk.Circle(point - radius * radial, radius, normal=np.cross(radial, [0, 0, 1]), start=radial)


@pytest.mark.parametrize("order", [3, 6])
def test_circle_with_the_default_settings(order):
    """A 0.3 m circle in the 3R's plane with the CLI's defaults (error limit 1 mm, no step
    given): once round, every pose under the limit (it was 3.75 mm, order 6 4.25 mm), in about 35
    (order 3) and 22 (order 6) steps from the error law, none halved."""
    chain = paper_chain()
    circle = _arm_plane_circle(chain)
    run = tk.track(chain, PAPER_Q0, circle, order, error_limit=1e-3, length=2 * np.pi * 0.3)
    assert run.stop_reason == "end of path"
    assert_promise(chain, circle, run)
    assert_step_control(run, {3: 35, 6: 22}[order])


@pytest.mark.parametrize("order", [3, 8, 12])
def test_a_start_on_the_path_takes_a_full_first_step(order):
    """A start pose on the path (its offset at rounding level, 1e-17 m) does not make the first
    steps tiny: the first step follows R itself (no decay length yet; e (−1/ℓ)^j with ℓ = 10 limits
    made order-12 steps of 4e-7 rad that doubled for 18 steps). 0.2 m of the paper's helix at
    1e-9 m: the first step is the longest or near it, and the run stays within the limit."""
    chain = paper_chain()
    run = tk.track(chain, PAPER_Q0, paper_helix(chain), order, error_limit=1e-9, length=0.2)
    assert run.stop_reason == "end of path" and run.max_error <= 1e-9
    steps = np.abs(run.lambdas[:-1]) if run.n_steps > 1 else np.abs(run.lambdas)
    assert abs(run.lambdas[0]) >= 0.25 * steps.max(), np.abs(run.lambdas)
    assert_step_control(run, {3: 25, 8: 2, 12: 1}[order])


def test_a_fixed_step_over_the_limit_stops_before_the_breach(capsys):
    """Order 1 with a fixed 0.01 rad step cannot keep 1 mm on the circle: the run stops before
    the breach with stop reason "error limit", a warning, and the CLI exits non-zero."""
    chain = paper_chain()
    circle = _arm_plane_circle(chain)
    run = tk.track(chain, PAPER_Q0, circle, 1, step=0.01, error_limit=1e-3, length=2 * np.pi * 0.3)
    assert run.stop_reason == "error limit" and not run.kept_limit
    assert run.warnings and "fixed step" in run.warnings[-1]
    assert_promise(chain, circle, run)
    spec = "circle tangent=0,0,1 normal=-0.766044443,-0.642787610,0 curvature=3.3333333333"
    args = [
        "track",
        str(chain.urdf_path),
        "--q0",
        "40",
        "10",
        "70",
        "--degrees",
        "--path",
        spec,
        "--order",
        "1",
        "--length",
        "1.8",
        "--quiet",
    ]
    assert cli.main([*args, "--step", "0.01"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert (len(err) == 1 and "error limit" in err[0]) or "fixed step" in err[0]
    assert cli.main(args) == 0  # steps from the error law keep it
    assert "end of path" in capsys.readouterr().out


def test_order_one_on_a_workspace_helix():
    """Order 1, fixed step 0.005 rad, a helix turn inside the 3R's workspace (was 2.1 mm against
    1 mm, reported as success): under the limit, or stopped before the breach."""
    chain = paper_chain()
    helix, q0 = workspace_helix_start(chain)
    for step in (0.005, None):
        run = tk.track(chain, q0, helix, 1, step=step, error_limit=1e-3, length=2 * np.pi / helix.omega)
        assert_promise(chain, helix, run)


def test_panda_line_out_of_reach_stops_at_once():
    """panda, joints 1, 2, 4 (others locked), q0 = (0, 30, -10)°, a line along z: P reaches the
    edge of its reach after 0.2 mm. The run stops there within a few steps, as unreachable, never
    stepping back (it made 89 103 alternating steps before)."""
    chain = tk.load_chain("panda", joints=["panda_joint1", "panda_joint2", "panda_joint4"])
    q0 = np.radians([0.0, 30.0, -10.0])
    line = tk.Line(chain.position(q0), [0, 0, 1])
    for step in (None, 0.01):
        run = tk.track(chain, q0, line, 3, step=step, error_limit=1e-3, length=1.0)
        assert run.stop_reason == "unreachable" and run.n_steps <= 10, run.summary()
        assert f"s = {run.s[-1]:.3g}"[:8] in run.message or "s = " in run.message
        assert_promise(chain, line, run)


def test_papers_helix_at_order_one_stops_at_the_edge():
    """The README's helix at order 1 leaves the 3R's reach at s ≈ 0.53 m: the run stops there
    within the limit, having never moved backwards (it crept 1570 steps, 543 of them backwards,
    to 4.3 mm before)."""
    chain = paper_chain()
    helix = paper_helix(chain)
    run = tk.track(chain, PAPER_Q0, helix, 1, error_limit=1e-3, length=5.0)
    assert run.stop_reason == "unreachable" and run.n_steps < 200, run.summary()
    assert 0.5 < run.arc_length < 0.54
    assert_promise(chain, helix, run)


def _on_base_axis() -> np.ndarray:
    lam, mu = 1.0, 0.9  # a2 cos λ + a3 cos(λ + μ) = 0: P on joint1's axis
    for _ in range(30):
        lam -= (np.cos(lam) + 1.5 * np.cos(lam + mu)) / (-np.sin(lam) - 1.5 * np.sin(lam + mu))
    return np.array([0.3, lam, mu])


@pytest.mark.parametrize("tangent", [[1, 0, 0], [0.3, 0.4, 0.5], [0, 0, 1]])
def test_p_on_a_joint_axis_is_a_singular_pose(tangent):
    """P on the 3R's base axis: joint1's column vanishes. The rank is 2, the result warns, the
    ratios stay of order 1 (they were up to 1e17), and joint1 never leads (it would "track" by
    not moving P: every rate zero)."""
    chain = paper_chain()
    q = _on_base_axis()
    assert np.linalg.norm(chain.jacobian(q)[:, 0]) < 1e-12
    result = tk.speed_ratios(chain, q, tk.Line(chain.position(q), tangent), 3)
    assert result.rank == 2 and result.singular and "singular pose" in result.warning
    assert result.leading != "joint1"
    assert np.abs(result.ratios).max() < 10
    assert np.abs(result.ratios[:, 0]).max() > 0.1  # the chain does move


def test_random_singular_poses_are_reported(tmp_path):
    """Random chains whose tracked point is put (by ``offset``) on the first joint's axis at a
    random pose, with a random tangent there: rank < n and a warning every time, and the first
    joint (whose column vanishes) never leads."""
    rng = np.random.default_rng(11)
    for _ in range(10):
        chain = write_random_chain(tmp_path, rng, kinds=["revolute", "revolute", "revolute"])
        q = rng.uniform(-np.pi, np.pi, 3)
        chain.position(q)  # Pinocchio's placements at q
        first = chain.data.oMi[1]
        on_axis = first.translation + rng.uniform(-0.5, 0.5) * (first.rotation @ chain.joints[0].axis)
        tip = chain.data.oMf[chain.frame_id]
        offset = tip.rotation.T @ (on_axis - tip.translation)
        singular = tk.load_chain(chain.urdf_path, frame=chain.frame_name, offset=offset)
        assert np.linalg.norm(singular.jacobian(q)[:, 0]) < 1e-9
        t, _ = random_frame(rng)
        result = tk.speed_ratios(singular, q, tk.Line(singular.position(q), t), 2)
        assert result.rank < 3 and result.warning and "singular pose" in result.warning
        assert result.leading != singular.joint_names[0]


def test_ratios_stay_bounded_along_a_run(tmp_path):
    """Along runs that switch the leading joint, each step's largest first-order ratio (scaled)
    is at most 2 at regular poses — within 10x (here 2x) of what the best leading joint gives
    there (1) — checked against the rates recomputed at each pose."""
    chain = paper_chain()
    helix, q0 = workspace_helix_start(chain)
    run = tk.track(chain, q0, helix, 3, error_limit=1e-4, length=2 * np.pi / helix.omega)
    assert run.stop_reason == "end of path" and len(set(run.leading.tolist())) >= 2
    assert run.max_ratios.max() <= 2.0 + 1e-9
    assert_step_control(run, 51)
    for k in range(run.n_steps):
        rates = np.abs(joint_rates(chain.jacobian(run.q[k]), helix.derivatives(run.s[k], 1)[1], chain.joint_scale))
        best = rates.max() / rates.max()
        assert run.max_ratios[k] <= 10 * best
        assert rates.max() / rates[run.leading[k]] <= 2.0 * 1.05  # the leader's own share


class TestParameters:
    """Every tracking parameter is checked: an invalid value is an InvalidParameterError, never a
    silent change of behaviour."""

    def setup_method(self):
        self.chain = paper_chain()
        self.helix = paper_helix(self.chain)

    @pytest.mark.parametrize(
        "name,value",
        [
            ("rejoin_length", -1.0),
            ("rejoin_length", np.nan),
            ("rejoin_length", "x"),
            ("rejoin_length", 0.0),
            ("correct_at", -0.1),
            ("correct_at", 1.0),
            ("correct_at", np.nan),
            ("max_steps", -5),
            ("max_steps", 0),
            ("max_steps", 2.5),
            ("max_steps", True),
            ("direction", np.nan),
            ("direction", 0),
            ("direction", 2),
            ("direction", True),
            ("direction", "up"),
            ("s_start", np.nan),
            ("s_start", "a"),
            ("s_start", np.inf),
            ("max_step", 0.0),
            ("max_step", 1e300),
            ("step", 1e300),
            ("max_step", np.nan),
            ("step", np.nan),
            ("step", -0.01),
            ("error_limit", np.nan),
            ("length", -1.0),
            ("length", np.nan),
        ],
    )
    def test_invalid_parameter(self, name, value):
        """The error names the parameter and carries it (``.name``) with the value given."""
        kwargs = {"error_limit": 1e-3, "length": 0.1, name: value}
        with pytest.raises(tk.InvalidParameterError, match=name) as caught:
            tk.track(self.chain, PAPER_Q0, self.helix, 2, **kwargs)
        assert caught.value.name == name
        assert caught.value.value is value or (caught.value.value != caught.value.value and value != value)

    def test_unknown_leading_joint_is_a_joint_selection_error_everywhere(self):
        """One error class per kind of mistake: an unknown leading joint, in track and in
        speed_ratios, is a JointSelectionError listing the valid joints."""
        for call in (
            lambda: tk.track(self.chain, PAPER_Q0, self.helix, 2, error_limit=1e-3, length=0.1, leading="joint9"),
            lambda: tk.speed_ratios(self.chain, PAPER_Q0, self.helix, 2, leading="joint9"),
        ):
            with pytest.raises(tk.JointSelectionError, match="joint9") as caught:
                call()
            assert caught.value.valid == self.chain.joint_names

    @pytest.mark.parametrize("tol", [np.nan, -1.0, 0.0, "x"])
    def test_invalid_tolerance_of_speed_ratios(self, tol):
        with pytest.raises(tk.InvalidParameterError, match="tol"):
            tk.speed_ratios(self.chain, PAPER_Q0, self.helix, 2, tol=tol)

    def test_a_bounded_path_out_of_s_range_start(self):
        line = tk.Line(self.chain.position(PAPER_Q0), [0, 1, 1], length=0.3)
        with pytest.raises(tk.InvalidParameterError, match="s_start"):
            tk.track(self.chain, PAPER_Q0, line, 2, error_limit=1e-3, s_start=5.0)
