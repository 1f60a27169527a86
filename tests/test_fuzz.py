"""Fuzzing the API and the command line with random, often hostile, arguments.

Every case must end in one of: a result with no NaN in it, a :class:`TrackerError`, or (CLI) exit 0,
or exit 2 with exactly one line on stderr — never another exception, a traceback, or a hang
(each example has a deadline). Examples are few and bounded so the file runs in well under a
minute on two cores; hypothesis shrinks any failure to a small case.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from problems import PAPER_Q0, ROOT, SPATIAL_3R, paper_chain, paper_helix

import tracker as tk
from tracker.cli import commands as cli
from tracker.cli import spec
from tracker.timing import timed as timing
from tracker.tracking.batch import speed_ratios_batch

PLANAR_2R = ROOT / "robots" / "planar_2r.urdf"
# TRACKER_FUZZ_EXAMPLES=500 TRACKER_FUZZ_RANDOM=1 for a longer, fresh hunt; CI runs the fixed short one
FUZZ = settings(
    max_examples=int(os.environ.get("TRACKER_FUZZ_EXAMPLES", 100)),
    deadline=4000,
    derandomize=not os.environ.get("TRACKER_FUZZ_RANDOM"),
    suppress_health_check=[HealthCheck.too_slow],
)
# for the cases that run a tracker or build a path per example: fewer examples, no shrinking
FUZZ_SLOW = settings(
    FUZZ, max_examples=min(FUZZ.max_examples, 25), phases=[Phase.explicit, Phase.generate], report_multiple_bugs=True
)

# -- strategies ------------------------------------------------------------------------------

weird_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1e-12, 0.5, -2.0, 3.0]),
)
small_floats = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
junk = st.one_of(
    st.none(),
    st.text(max_size=12),
    st.integers(-5, 5),
    weird_floats,
    st.booleans(),
    st.lists(st.integers(-2, 2), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)
joint_names = st.sampled_from(["joint1", "joint2", "joint3", "tip_joint", "nope", ""])


def _finite(value) -> bool:
    return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))


@pytest.fixture(scope="module")
def chain():
    return paper_chain()


@pytest.fixture(scope="module")
def run(chain):
    return tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=0.02, error_limit=1e-3, length=0.3)


@pytest.fixture(scope="module", autouse=True)
def warm_kernels(chain, run):
    """One valid call of each kind the examples make, before any example runs: on a cold numba
    cache the first call compiles for seconds, which the examples' deadline would count
    (test_parametric_paths: DeadlineExceeded, 7.9 s against 4 s). The run fixture warms tracking."""
    paths = [
        tk.ParametricPath(CURVES["helix"], (0.0, 1.0)),
        spec.build("parametric x=0.5*cos(t) y=0.5*sin(t) z=0.1*t t=0,2*pi", np.zeros(3)),
        spec.build(cli.PAPER_PATH_SPEC, np.zeros(3)),
        tk.FrenetPath(np.zeros(3), (0, 1, 0), (1, 0, 0), curvature=[1.0, 0.5, -0.5]),
        tk.Line(np.zeros(3), (0, 0, 1)),
        tk.Circle(np.zeros(3), 0.5, normal=(1, 0, 0), start=(0, 0, 1)),
    ]
    for path in paths:
        lo, hi = path.s_range
        path.derivatives(0.5 * (lo + hi) if math.isfinite(hi - lo) else 0.0, 12)
    tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 8)
    derivs = np.zeros((4, 3))
    derivs[1], derivs[2] = (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    speed_ratios_batch(chain, np.tile(PAPER_Q0, (2, 1)), derivs, 3, None)
    timing.timed_trajectory(run, timing.constant_speed(0.1, run.s[0]), [0.0, 0.1], order=3)


# -- load_chain --------------------------------------------------------------------------------


@FUZZ
@given(
    source=st.one_of(
        st.sampled_from(
            [str(SPATIAL_3R), str(PLANAR_2R), "double_pendulum", "ur55", "", "x" * 5000, "/dev/null", str(ROOT)]
        ),
        junk,
    ),
    joints=st.one_of(st.none(), st.lists(st.one_of(joint_names, junk), max_size=4), junk),
    frame=st.one_of(st.none(), st.sampled_from(["tip", "link2", "base_link", "nope"]), junk),
    locked=st.one_of(
        st.none(),
        st.dictionaries(
            st.one_of(joint_names, st.text(max_size=6), st.integers()), st.one_of(weird_floats, junk), max_size=2
        ),
        junk,
    ),
    offset=st.one_of(st.none(), st.lists(weird_floats, min_size=0, max_size=4), junk),
)
def test_load_chain(source, joints, frame, locked, offset):
    try:
        chain = tk.load_chain(source, joints=joints, frame=frame, locked=locked, offset=offset)
    except tk.TrackerError:
        return
    q = np.clip(np.zeros(chain.n_joints), chain.lower_limits, chain.upper_limits)
    assert _finite(chain.position(q)) and _finite(chain.jacobian(q))


# -- SPEC strings --------------------------------------------------------------------------------

keys = st.sampled_from(
    ["tangent", "normal", "curvature", "torsion", "turns", "direction", "length", "x", "y", "z", "t", "kind", "colour"]
)
numbers_text = st.lists(
    st.one_of(
        st.sampled_from(["0", "1", "-1", "0.5", "nan", "inf", "1e300", "1e-300", "abc", ""]), st.floats(-2, 2).map(repr)
    ),
    min_size=0,
    max_size=4,
).map(",".join)
tokens = st.sampled_from(
    [
        "t",
        "pi",
        "1",
        "2.5",
        "0",
        "+",
        "-",
        "*",
        "/",
        "**",
        "(",
        ")",
        "sin(",
        "cos(",
        "exp(",
        "log(",
        "sqrt(",
        "tan(",
        "abs(",
        "__class__",
        ".",
        "[",
        "]",
        "9**9**9",
        "lambda:",
        ",",
        "t if t else 0",
        "'a'",
        "1e400",
        "__import__('os')",
    ]
)
expressions = st.lists(tokens, min_size=1, max_size=12).map("".join)


@st.composite
def spec_texts(draw):
    kind = draw(st.sampled_from(["line", "circle", "helix", "frenet", "parametric", "spline", "", "{", "[1]"]))
    words = [kind]
    for _ in range(draw(st.integers(0, 6))):
        key = draw(keys)
        value = draw(expressions) if key in "xyz" and key else draw(numbers_text)
        words.append(f"{key}={value}")
    return " ".join(words)


def _parse_only(text: str) -> dict:
    """The SPEC's own checks (parsing, values, expressions), without building a path."""
    data = spec.parse(text)
    for key, value in data.items():
        if key in ("x", "y", "z") and data["kind"] == "parametric":
            from tracker.cli.expressions import compile_expression

            compile_expression(value)
        elif key != "kind":
            spec._numbers(value, key)
    return data


@FUZZ
@given(text=st.one_of(spec_texts(), st.text(max_size=60)))
def test_spec_parsing(text):
    """Parsing and expression compilation alone: a dict of a known kind, or an InvalidPathError
    (any other exception fails the test)."""
    try:
        data = _parse_only(text)
    except tk.InvalidPathError:
        return
    assert isinstance(data, dict) and data["kind"] in spec.KINDS


@FUZZ
@given(expr=expressions, t=small_floats)
def test_expressions_compile_or_refuse(expr, t):
    """A compiled expression returns a float64 (perhaps inf/nan, which callers refuse) or is refused."""
    from tracker.cli.expressions import compile_curve

    try:
        curve = compile_curve([expr, "0", "0"])
    except tk.InvalidPathError:
        return
    value = curve(t)[0]
    assert isinstance(float(value), float)


@FUZZ
@given(text=spec_texts())
def test_spec_build(text):
    """Building reaches the path constructors (Helix with 1e-300 curvature, ...)."""
    try:
        path = spec.build(text, np.zeros(3))
    except tk.TrackerError:
        return
    lo, _hi = path.s_range
    s = lo if math.isfinite(lo) else 0.0
    assert _finite(path.derivatives(s, 12))


# -- speed_ratios (through the lead's checks) -------------------------------------------------------


@FUZZ
@given(
    q0=st.one_of(st.lists(st.one_of(small_floats, weird_floats), min_size=0, max_size=4), junk),
    order=st.one_of(st.integers(-2, 70), junk),
    leading=st.one_of(st.none(), joint_names, junk),
    s=st.one_of(st.none(), weird_floats),
)
def test_speed_ratios(chain, q0, order, leading, s):
    try:
        result = tk.speed_ratios(chain, q0, paper_helix(chain), order, leading=leading, s=s)
    except tk.TrackerError:
        return
    assert _finite(result.ratios) and _finite(result.arc_length_rates)


@FUZZ_SLOW
@given(
    direction=st.one_of(st.sampled_from([1, -1, 0, 2, -1.0, 0.5]), weird_floats, junk),
    max_steps=st.one_of(st.integers(-5, 50), weird_floats, junk),
    rejoin_length=st.one_of(st.none(), weird_floats, junk),
    step=st.one_of(st.sampled_from([0.02, 0.05]), weird_floats),
    error_limit=st.one_of(st.just(1e-3), weird_floats),
    length=st.one_of(st.sampled_from([0.02, 0.1]), weird_floats),
)
def test_track_parameters(chain, direction, max_steps, rejoin_length, step, error_limit, length):
    """Tracking parameters: a finite run moving the way it was asked, or a TrackerError
    (direction=nan used to run backwards, max_steps=-5 was accepted)."""
    if isinstance(step, float) and isinstance(length, float) and 0 < step < 1e-3 and length > 0.2:
        step = 0.02  # keep every example short: a tiny step over a long path is a legitimately long run
    try:
        result = tk.track(
            chain,
            PAPER_Q0,
            paper_helix(chain),
            2,
            step=step,
            error_limit=error_limit,
            length=length,
            direction=direction,
            max_steps=max_steps,
            rejoin_length=rejoin_length,
        )
    except tk.TrackerError:
        return
    assert direction in (1, -1), f"direction={direction!r} was accepted"
    assert isinstance(max_steps, int) and max_steps > 0, f"max_steps={max_steps!r} was accepted"
    assert _finite(result.q) and _finite(result.s)


CURVES = {
    "math.sin": lambda t: [math.sin(t), t, 0 * t],
    "float": lambda t: [float(t), t, 0 * t],
    "zero speed": lambda t: [t * t, t * t * t, 0 * t],
    "constant": lambda t: [0 * t, 0 * t, 0 * t + 1],
    "nan": lambda t: [np.sqrt(t - 0.5), t, 0 * t],
    "branch": lambda t: [t if t > 0 else -t, t, 0 * t],
    "string": lambda t: ["a", t, t],
    "two values": lambda t: [t, t],
    "helix": lambda t: [np.cos(t), np.sin(t), 0.1 * t],
}


@FUZZ_SLOW
@given(name=st.sampled_from(sorted(CURVES)), lo=st.floats(-1, 1), width=st.floats(1e-3, 2), order=st.integers(1, 8))
def test_parametric_paths(name, lo, width, order):
    """A user's curve: finite derivatives, or a TrackerError (math.*, zero speed, NaN, branches)."""
    try:
        path = tk.ParametricPath(CURVES[name], (lo, lo + width))
        s0, s1 = path.s_range
        derivs = path.derivatives(0.5 * (s0 + s1), order)
    except tk.TrackerError:
        return
    assert _finite(derivs)
    assert np.linalg.norm(derivs[1]) == pytest.approx(1.0, abs=1e-6)  # unit tangent in arc length


# -- timing -----------------------------------------------------------------------------------------


@FUZZ
@given(
    speed=weird_floats,
    s0=st.one_of(st.just(None), weird_floats),
    times=st.one_of(st.lists(st.one_of(st.floats(-1, 5), weird_floats), max_size=4), junk),
    order=st.one_of(st.integers(0, 45), junk),
)
def test_timed_trajectory(run, speed, s0, times, order):
    try:
        law = timing.constant_speed(speed, run.s[0] if s0 is None else s0)
        traj = timing.timed_trajectory(run, law, times, order=order)
    except tk.TrackerError:
        return
    assert _finite(traj.derivatives) and _finite(traj.s)


# -- batch ------------------------------------------------------------------------------------------


@FUZZ
@given(
    n=st.integers(0, 3),
    order=st.one_of(st.integers(0, 45), junk),
    tangent=st.lists(st.one_of(small_floats, weird_floats), min_size=3, max_size=3),
    curvature=st.lists(st.one_of(small_floats, weird_floats), min_size=3, max_size=3),
    leading=st.one_of(st.none(), joint_names, st.lists(st.integers(-1, 3), max_size=3), junk),
    q_noise=st.one_of(small_floats, weird_floats),
)
def test_speed_ratios_batch(chain, n, order, tangent, curvature, leading, q_noise):
    q0 = np.tile(PAPER_Q0, (n, 1)) + q_noise
    order_rows = order + 1 if isinstance(order, int) and not isinstance(order, bool) and 2 <= order < 45 else 3
    derivs = np.zeros((order_rows, 3))
    derivs[1] = tangent
    if order_rows > 2:
        derivs[2] = curvature
    try:
        result = speed_ratios_batch(chain, q0, derivs, order, leading)
    except tk.TrackerError:
        return
    assert _finite(result.ratios) and _finite(result.arc_length_rates)


# -- the command line, in-process -------------------------------------------------------------------

option_values = {
    "--order": st.one_of(st.integers(-2, 60).map(str), st.sampled_from(["x", "2.5", "nan", ""])),
    "--q0": st.lists(
        st.one_of(st.floats(-1, 1).map(repr), st.sampled_from(["nan", "inf", "a"])), min_size=0, max_size=4
    ).map(" ".join),
    "--path": st.one_of(spec_texts(), st.just(cli.PAPER_PATH_SPEC), st.just("line direction=0,1,1")),
    "--leading": joint_names,
    "--joints": st.lists(joint_names, min_size=0, max_size=4).map(" ".join),
    "--frame": st.sampled_from(["tip", "nope", "link2"]),
    "--offset": st.lists(st.sampled_from(["0", "0.1", "nan", "1e200", "x"]), min_size=0, max_size=4).map(" ".join),
    "--step": st.sampled_from(["0.02", "0.05", "0", "-1", "nan", "inf", "x"]),
    "--error-limit": st.sampled_from(["1e-3", "0", "nan", "-1", "x"]),
    "--length": st.sampled_from(["0.05", "0.1", "0", "nan", "-1", "x"]),
    "--out": st.sampled_from(["", "/dev/full", "/tmp", "/nonexistent/x.npz"]),
    "--html": st.sampled_from(["", "/dev/full", "/tmp", "/nonexistent/x.html"]),
    "--run": st.sampled_from(["/etc/hostname", "/nonexistent.npz", "/tmp"]),
    "--step-degrees": st.sampled_from(["0", "-1", "nan", "1e-9", "100"]),
}
subcommands = {
    "ratios": ["--order", "--q0", "--path", "--leading", "--joints", "--frame", "--offset"],
    "track": ["--order", "--q0", "--path", "--leading", "--step", "--error-limit", "--length", "--out"],
    "view": ["--path", "--html", "--run", "--order", "--step"],  # only refusals: a valid view would serve forever
    "reproduce": ["--step-degrees", "--out", "--order"],  # only refusals: a valid run takes minutes
    "inspect": [],
}


@st.composite
def argv_lists(draw):
    command = draw(st.sampled_from(sorted(subcommands)))
    argv = [command]
    if command != "reproduce":
        argv.append(draw(st.sampled_from([str(SPATIAL_3R), str(PLANAR_2R), "nope", "x" * 300, "x" * 5000])))
    chosen = (
        draw(st.lists(st.sampled_from(subcommands[command]), unique=True, max_size=4)) if subcommands[command] else []
    )
    for option in chosen:
        value = draw(option_values[option])
        argv.append(option)
        argv.extend(value.split(" ") if option in ("--q0", "--joints", "--offset") and value else [value])
    if command == "track":
        argv.append("--quiet")
        if "--length" not in chosen:
            argv += ["--length", "0.05"]
    if command == "view":  # never a live server: always a refused output or run file
        argv += ["--html", "/dev/full"]
    if command == "reproduce":
        argv += ["--out", "/dev/null/figures"]
    return argv


def run_main(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


@FUZZ
@given(argv=argv_lists())
def test_cli_in_process(argv):
    """Exit 0 with output, exit 3 (a run stopped short) with output and one stderr line saying so,
    or exit 2 with exactly one stderr line that is ours."""
    code, out, err = run_main(argv)
    assert code in (0, 2, 3), (argv, code, err)
    if code == 3:
        assert out and err.startswith("tracker: stopped short") and len(err.splitlines()) == 1, (argv, err)
    elif code == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("tracker"), (argv, err)
        assert "Traceback" not in err
    else:
        assert out and not re.search(r"\bnan\b", out.lower()), (argv, out)


# -- the command line, as a process ----------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["ratios", str(SPATIAL_3R), "--path", "parametric x=9**9**9 y=0 z=0 t=0,1"],
        ["ratios", str(SPATIAL_3R), "--path", "line direction=0,1,1", "--order", "500"],
        ["track", str(SPATIAL_3R), "--path", "line direction=0,1,1", "--out", "/dev/full"],
        ["ratios", "/nonexistent.urdf", "--path", "line direction=0,1,1"],
        ["reproduce", "--step-degrees", "0"],
    ],
)
def test_cli_as_a_process(argv):
    """The real process: exit 2, one stderr line, no traceback, whatever C++ or logging print."""
    done = subprocess.run([sys.executable, "-m", "tracker.cli", *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.splitlines()) == 1 and "Traceback" not in done.stderr, done.stderr


@pytest.mark.slow
def test_demo_into_a_closed_pipe():
    """`tracker demo | head -1`: no BrokenPipeError traceback."""
    done = subprocess.run(
        f"{sys.executable} -m tracker.cli demo --order 2 | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.stdout.startswith("The paper's example") and "Traceback" not in done.stderr, done.stderr
    assert "BrokenPipe" not in done.stderr


@pytest.mark.parametrize("value", [5, None, 1.5, "t", b"xyz", ["t", "t"], ("t", "0", "0", "0"), object()])
def test_a_curve_that_is_not_three_expressions_is_refused_by_name(value):
    """compile_curve of anything but three expression texts is an InvalidPathError that says so
    (a number or None was a TypeError from len())."""
    from tracker.cli.expressions import compile_curve

    with pytest.raises(tk.InvalidPathError, match="a curve needs 3 expressions"):
        compile_curve(value)
