"""A hostile user's inputs and in-place edits: each bad value raises a TrackerError subclass that
says what was wrong, and no array or list handed back to the user is shared with later calls."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from problems import PAPER_N, PAPER_Q0, PAPER_T, paper_chain, paper_helix

import tracker as tk
from tracker.cli import spec as tk_spec
from tracker.kinematics.jets import Jet


@pytest.fixture(scope="module")
def chain():
    return paper_chain()


@pytest.fixture(scope="module")
def helix(chain):
    return paper_helix(chain)


def test_editing_a_results_joint_names_leaves_the_chain_alone(chain, helix):
    """Reversing a result's joint_names (e.g. for display) does not rename the chain's joints: a
    later call with leading='joint1' still leads with the root joint."""
    first = tk.speed_ratios(chain, PAPER_Q0, helix, order=2)
    first.joint_names.reverse()
    run = tk.track(chain, PAPER_Q0, helix, order=2, length=0.05, error_limit=1e-4)
    run.joint_names.append("extra")
    assert chain.joint_names == ["joint1", "joint2", "joint3"]
    later = tk.speed_ratios(chain, PAPER_Q0, helix, order=2, leading="joint1")
    assert later.leading == "joint1" and later.leading_index == 0
    np.testing.assert_array_equal(later.ratios[0], [1.0, 0.0])


def test_speed_ratios_keep_their_own_start_pose(chain, helix):
    """A caller that edits its joint vector in place after the call (a loop that updates q)
    does not move an earlier result's q0, nor its q(λ)."""
    q = PAPER_Q0.copy()
    result = tk.speed_ratios(chain, q, helix, order=3)
    at = result.joint_positions(0.05).copy()
    q += 0.3
    np.testing.assert_array_equal(result.q0, PAPER_Q0)
    np.testing.assert_array_equal(result.joint_positions(0.05), at)


def test_a_tracker_step_keeps_its_own_start_pose(chain, helix):
    """Step.ratios (built when asked for) are those of the pose the step started from, even after
    the caller edited that array in place."""
    q = PAPER_Q0.copy()
    point = chain.position(q)
    made = tk.Tracker(chain, helix, 3, 1e-5).step(q, point, helix.closest(point), 1.0)
    q[:] = 0.0
    np.testing.assert_array_equal(made.ratios.q0, PAPER_Q0)


@pytest.mark.parametrize("s", ["a", "0.1", [0.0], np.array([0.0]), 1 + 0j, True])
def test_speed_ratios_refuse_an_arc_length_that_is_not_a_number(chain, helix, s):
    with pytest.raises(tk.InvalidParameterError, match="s must be a finite arc length"):
        tk.speed_ratios(chain, PAPER_Q0, helix, order=2, s=s)


@pytest.mark.parametrize("s_start", [True, "0.1", np.array([0.0])])
def test_track_refuses_a_start_guess_that_is_not_a_number(chain, helix, s_start):
    with pytest.raises(tk.InvalidParameterError, match="s_start must be a number") as caught:
        tk.track(chain, PAPER_Q0, helix, order=2, length=0.1, s_start=s_start)
    assert caught.value.name == "s_start"


@pytest.mark.parametrize(
    "q",
    [PAPER_Q0.astype(complex) + 1j, [True, False, True], np.array(["0.1", "0.2", "0.3"]), ["0.1", "0.2", "0.3"]],
    ids=["complex", "bools", "numeric-strings", "list-of-strings"],
)
def test_a_joint_vector_must_be_real_numbers(chain, q):
    """Complex numbers (whose imaginary part a cast would drop), booleans and strings are refused."""
    with pytest.raises(tk.InvalidConfigurationError, match="real numbers for joints"):
        chain.check_q(q)


@pytest.mark.parametrize(
    "q", [PAPER_Q0.tolist(), PAPER_Q0.astype(np.float32), np.repeat(PAPER_Q0, 2)[::2]], ids=["list", "f32", "strided"]
)
def test_other_real_joint_vectors_give_the_same_ratios(chain, helix, q):
    """A list, a float32 array or a strided view give the ratios of the float64 array (to the
    float32 rounding of the pose)."""
    exact = tk.speed_ratios(chain, np.asarray(q, dtype=float), helix, order=3, tol=1e-5)
    given = tk.speed_ratios(chain, q, helix, order=3, tol=1e-5)
    np.testing.assert_array_equal(given.ratios, exact.ratios)


def test_tracker_step_checks_its_inputs(chain, helix):
    """Tracker.step is public: a bad pose, point, closest point or end raises a TrackerError
    (the compiled kernels never see a list, a string or a NaN); good inputs as lists make the
    step that track makes first."""
    point = chain.position(PAPER_Q0)
    near = helix.closest(point)
    bad = [
        ({"q": "abc"}, tk.InvalidConfigurationError),
        ({"q": [np.nan, 0.0, 0.0]}, tk.InvalidConfigurationError),
        ({"q": PAPER_Q0[:2]}, tk.InvalidConfigurationError),
        ({"q": [10.0, 0.0, 0.0]}, tk.JointLimitError),
        ({"point": [np.nan, 0.0, 0.0]}, tk.InvalidPathError),
        ({"near": (near.s, point, 0.0)}, tk.InvalidParameterError),
        ({"near": None}, tk.InvalidParameterError),
        ({"end": "a"}, tk.InvalidParameterError),
        ({"end": np.nan}, tk.InvalidParameterError),
    ]
    for change, error in bad:
        args = {"q": PAPER_Q0, "point": point, "near": near, "end": 1.0, **change}
        with pytest.raises(error):
            tk.Tracker(chain, helix, 3, 1e-5).step(**args)
    made = tk.Tracker(chain, helix, 3, 1e-5).step(PAPER_Q0.tolist(), point.tolist(), near, near.s + 0.3)
    run = tk.track(chain, PAPER_Q0, helix, order=3, error_limit=1e-5, length=0.3, max_steps=1)
    np.testing.assert_allclose(made.q, run.q[1], rtol=0, atol=1e-12)  # P: Pinocchio here, the multilinear form in track


def test_a_frenet_path_refuses_an_arc_length_it_would_integrate_for_ever(chain):
    """s = 1e300 on an unbounded FrenetPath (or a guess that far) is refused at once rather than
    integrated knot by knot for ever; the path stays usable, with the same derivatives."""
    point = chain.position(PAPER_Q0)
    path = tk.FrenetPath(point, PAPER_T, PAPER_N, curvature=[0.5, 0.1], torsion=[0.5])
    before = path.derivatives(1.0, 3)
    started = time.perf_counter()
    for call in (lambda: path.derivatives(1e300, 2), lambda: path.closest(point, s_guess=-1e300)):
        with pytest.raises(tk.InvalidParameterError, match="beyond what a FrenetPath integrates"):
            call()
    assert time.perf_counter() - started < 5.0  # refused, not integrated (20000 knots would take ~5 s)
    assert len(path._knots) < 100  # nothing integrated towards 1e300
    np.testing.assert_array_equal(path.derivatives(1.0, 3), before)
    assert path.closest(point).distance < 1e-12
    with pytest.raises(tk.InvalidParameterError):
        tk.FrenetPath(point, PAPER_T, PAPER_N, curvature=[0.5], s_range=(0.0, 1e12))


def test_closest_point_of_a_point_far_away_is_far(chain):
    """A finite point ~1e300 m away has a closest point at an infinite or huge distance on a line,
    a spline and a parametric curve — not an OverflowError or a compiled kernel's TypingError."""
    point = chain.position(PAPER_Q0)
    u = np.linspace(0.0, 1.0, 10)
    paths = [
        tk.Line(point, PAPER_T, length=2.0),
        tk.SplinePath(point + np.c_[u, np.sin(u), np.zeros(10)]),
        tk.ParametricPath(lambda t: [point[0] + t, point[1] + t * t, point[2] + 0 * t], (-1.0, 1.0)),
    ]
    far = np.array([1e300, 0.0, 0.0])
    for path in paths:
        with np.errstate(over="ignore"):
            near = path.closest(far)
        assert near.distance >= 1e299
        lo, hi = path.s_range
        assert lo <= near.s <= hi


def test_a_dwell_error_does_not_offer_the_dwelling_joint(chain):
    """Near a dwell of the leading joint (its rate 1e-9 of the others'), the error's ``valid``
    joints — those the message tells the user to lead with — exclude that joint."""
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-2, 2, 3)
    point, jac = chain.position(q0), chain.jacobian(q0)
    tangent = jac[:, [1, 2]] @ rng.normal(size=2)
    tangent = tangent / np.linalg.norm(tangent) + 1e-9 * jac[:, 0]
    tangent /= np.linalg.norm(tangent)
    normal = np.cross(tangent, rng.normal(size=3))
    normal /= np.linalg.norm(normal)
    path = tk.Helix.from_frenet(point, tangent, normal, 0.7, 0.2)
    with pytest.raises(tk.LeadingJointDwellError) as caught:
        tk.speed_ratios(chain, q0, path, 3, leading="joint1")
    assert caught.value.joint == "joint1"
    assert caught.value.valid == ["joint2", "joint3"]
    assert tk.speed_ratios(chain, q0, path, 3).leading in caught.value.valid


@pytest.mark.parametrize("guess", [1e9, 1e16, 1e300])
def test_a_circles_far_guess_still_finds_the_point_on_it(chain, guess):
    """P on a circle, with a guess of s so large that its angle is rounded by more than 1e-9 rad:
    the closest point is P itself (distance ~0, and the path's point at the s returned), not
    the point where Newton stalled (0.8 m off at 1e16); track from there starts."""
    point = chain.position(PAPER_Q0)
    circle = tk.Circle(point + np.array([0.5, 0.0, 0.0]), 0.5, start=[-1.0, 0.0, 0.0])
    near = circle.closest(point, s_guess=guess)
    assert near.distance < 1e-12
    np.testing.assert_allclose(circle.position(near.s), point, rtol=0, atol=1e-12)
    run = tk.track(chain, PAPER_Q0, circle, order=3, length=0.05, error_limit=1e-6, s_start=guess)
    assert run.n_steps >= 1 and run.max_error <= 1e-6


def test_checked_joint_vectors_have_the_kernels_layout(chain):
    """A strided view or a read-only array comes back as a C-contiguous, writeable float64 copy
    with the same values (the compiled kernels see one layout, never compiled again for another)."""
    strided = np.tile(PAPER_Q0[:, None], (1, 2))[:, 0]
    read_only = PAPER_Q0.copy()
    read_only.flags.writeable = False
    for given in (strided, read_only, chain.lower_limits):
        checked = chain.check_q(given)
        assert checked.dtype == np.float64 and checked.flags.c_contiguous and checked.flags.writeable
        np.testing.assert_array_equal(checked, given)
        assert not np.shares_memory(checked, given)
    usual = PAPER_Q0.copy()
    assert chain.check_q(usual) is usual


# -- nothing raw: each of these is a named TrackerError saying what was wrong ----------------


BIG = "1" + "0" * 400  # 401 digits: past float64 (OverflowError in float())
HUGE = "1" + "0" * 5000  # past Python's 4300-digit limit on int parsing (ValueError)


@pytest.mark.parametrize(
    "spec",
    [
        '{"kind": "line", "direction": [' + BIG + ", 0, 0]}",
        '{"kind": "line", "direction": [' + HUGE + ", 0, 0]}",
        '{"kind": "line", "direction": [1, 0, 0], "length": -' + HUGE + "}",
        '{"kind": "parametric", "x": ' + BIG + ', "y": "t", "z": "0", "t": [0, 1]}',
    ],
    ids=["401 digits", "5001 digits", "negative 5001 digits", "401-digit expression"],
)
def test_json_numbers_too_long_for_float64_are_path_errors(spec):
    with pytest.raises(tk.InvalidPathError, match=r"digits .*float64, at most 309 digits"):
        tk_spec.build(spec, np.zeros(3))


def test_a_309_digit_expression_number_is_a_path_error():
    """10^309 - 1 has 309 digits, within the JSON limit, and still overflows float64."""
    spec = {"kind": "parametric", "x": int("9" * 309), "y": "t", "z": "0", "t": [0, 1]}
    with pytest.raises(tk.InvalidPathError, match="too large for float64"):
        tk_spec.build(spec, np.zeros(3))


@pytest.mark.parametrize("path", ["line direction=0,1,1", {"kind": "line", "direction": [0, 1, 1]}, None, 3.0])
def test_speed_ratios_refuse_what_is_not_a_path(chain, path):
    """A SPEC given where a path belongs (it was an AttributeError: 'str' object has no attribute
    'closest') is an InvalidPathError naming the kinds and, for a SPEC, tracker.cli.spec.build."""
    with pytest.raises(tk.InvalidPathError, match="must be a tracker path") as caught:
        tk.speed_ratios(chain, PAPER_Q0, path, 2)
    assert ("tracker.cli.spec.build" in str(caught.value)) == isinstance(path, (str, dict))


@pytest.mark.parametrize("name", [b"run.npz", 7, None])
def test_saving_a_run_under_a_name_that_is_not_text_is_an_output_error(chain, helix, name):
    run = tk.track(chain, PAPER_Q0, helix, order=2, length=0.02, error_limit=1e-4)
    with pytest.raises(tk.OutputFileError, match="must be a file name"):
        run.save(name)


def _raising(error):
    def function(t):
        if error is RecursionError:
            return function(t)
        if error is ZeroDivisionError:
            return [t, t, 1 / 0]
        if error is KeyError:
            return [{}["x"], t, t]
        raise error("the user's own bug")

    return function


@pytest.mark.parametrize("error", [KeyError, RuntimeError, RecursionError, ZeroDivisionError])
def test_a_user_function_that_raises_is_a_path_error(error):
    """Whatever a user's curve or Frenet law raises becomes an InvalidPathError naming the
    function, the error and the t where it happened (KeyError, RuntimeError and RecursionError
    came out raw)."""
    with pytest.raises(tk.InvalidPathError, match=rf"the function .*function raised {error.__name__} at t = ") as got:
        tk.ParametricPath(_raising(error), (0.0, 1.0))
    assert isinstance(got.value.__cause__, error)
    with pytest.raises(tk.InvalidPathError, match=rf"raised {error.__name__}"):
        tk.FrenetPath([0, 0, 0], PAPER_T, PAPER_N, curvature=lambda s: _raising(error)(s)[0] + 0.5)


def test_a_user_function_that_fails_later_is_a_path_error():
    """A curve that raises past t = 0.5 only on jets (after it was checked at its samples there
    would be no raw error either): the path error names the t."""

    def late(t):
        if isinstance(t, Jet) and t.c[0] > 0.9:
            raise KeyError("late")
        return [t, t * t, 0 * t]

    with pytest.raises(tk.InvalidPathError, match=r"raised KeyError at t = 0.9"):
        path = tk.ParametricPath(late, (0.0, 1.0))
        path.derivatives(path.s_range[1] * 0.999, 10)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"point": "abc"}, "point"),
        ({"point": [1.0, 2.0]}, "point"),
        ({"point": [np.nan, 0.0, 0.0]}, "point"),
        ({"distance": None}, "distance"),
        ({"distance": -1.0}, "distance"),
        ({"distance": np.nan}, "distance"),
        ({"distance": "0"}, "distance"),
        ({"s": np.nan}, "s"),
    ],
)
def test_a_malformed_closest_point_is_refused_when_made(chain, helix, change, field):
    """A ClosestPoint made by hand for Tracker.step with a point that is not 3 finite numbers, a
    distance that is not >= 0 or a non-finite s: an InvalidParameterError naming the field (a
    string point was a raw TypeError deep in the step)."""
    near = helix.closest(chain.position(PAPER_Q0))
    fields = {"s": near.s, "point": near.point, "distance": near.distance, **change}
    with pytest.raises(tk.InvalidParameterError, match=f"ClosestPoint.{field}"):
        tk.ClosestPoint(**fields)
    made = tk.ClosestPoint(near.s, near.point.tolist(), np.float32(near.distance))
    assert made.point.dtype == np.float64 and type(made.distance) is float


def test_a_damaged_run_file_is_a_run_file_error(chain, helix, tmp_path):
    """TrackResult.load on a truncated zip (BadZipFile or EOFError), a zip missing a run's arrays
    (KeyError), one array (.npy), a text file, a folder or no file: RunFileError saying which."""
    run = tk.track(chain, PAPER_Q0, helix, order=2, length=0.02, error_limit=1e-4)
    good = tmp_path / "good.npz"
    run.save(good)
    data = good.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "tail.npz").write_bytes(data[:-30])
    with np.load(good) as arrays:
        kept = ("q", "s", "ratios", "lambdas", "arc_length_rates")  # what the CLI once checked for
        np.savez(tmp_path / "partial.npz", **{k: arrays[k] for k in kept})
        np.savez(tmp_path / "mismatched.npz", **{**{k: arrays[k] for k in arrays.files}, "points": np.zeros((1, 3))})
    np.save(tmp_path / "one.npy", np.zeros(3))
    (tmp_path / "text.npz").write_text("hello")
    expected = {
        "truncated.npz": "damaged",
        "tail.npz": "damaged",
        "partial.npz": "it lacks ['points', 'errors'",
        "mismatched.npz": "do not fit together",
        "one.npy": "holds one array",
        "text.npz": "not a run saved by",
        ".": "not a regular file",
        "missing.npz": "no such file",
    }
    for name, words in expected.items():
        with pytest.raises(tk.RunFileError, match=re.escape(words)):
            tk.TrackResult.load(tmp_path / name)
    assert tk.TrackResult.load(good).n_steps == run.n_steps


@pytest.mark.parametrize("keyword", ["where=0", "out=None", "dtype=int"])
def test_an_expression_call_with_a_keyword_is_refused(keyword):
    """sin(t, where=0) has the one argument the grammar allows, and a keyword numpy would take
    (where=0: the result left uninitialized); the compiled closure would silently drop it."""
    spec = {"kind": "parametric", "x": f"0.3*sin(t, {keyword})", "y": "t", "z": "0", "t": [0, 1]}
    with pytest.raises(tk.InvalidPathError, match=r"sin\(\) takes exactly one argument"):
        tk_spec.build(spec, np.zeros(3))
