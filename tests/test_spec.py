"""SPEC strings: the parametric expression language is safe (no code runs, no hang), and every
key and value is checked — nothing is accepted and ignored."""

import json
import time

import numpy as np
import pytest

import tracker as tk
from tracker.cli import spec
from tracker.cli.expressions import MAX_CHARS, compile_expression
from tracker.kinematics.jets import Jet

ESCAPE = (
    '[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == "_wrap_close"][0]'
    '.__init__.__globals__["system"]("touch {file}")'
)


def parametric(x, y="0", z="0", t=(0, 1)) -> str:
    return json.dumps({"kind": "parametric", "x": x, "y": y, "z": z, "t": list(t)})


def test_the_subclasses_escape_runs_nothing(tmp_path):
    """The issue's escape is refused, and the file it would create does not appear."""
    marker = tmp_path / "owned"
    with pytest.raises(tk.InvalidPathError, match="only the listed functions"):
        spec.build(parametric(ESCAPE.format(file=marker)), np.zeros(3))
    assert not marker.exists()


@pytest.mark.parametrize(
    "expr, words",
    [
        ("9**9**9", "exponent"),
        ("2**1000", "exponent"),
        ("t**100", "exponent"),
        ("t.__class__", "Attribute"),
        ("(lambda: 1)()", "only the listed functions"),
        ("[t for t in (1, 2)][0]", "Subscript"),
        ("{t: 1}", "Dict"),
        ("__import__('os')", "only the listed functions"),
        ("u + t", "unknown name 'u'"),
        ("e", "unknown name 'e'"),
        ("abs(t)", "only the listed functions"),
        ("sin(t, 2)", "exactly one argument"),
        ("sin(x=t)", "exactly one argument"),
        ("sin(t, where=0)", "exactly one argument"),  # one argument, and a keyword numpy would take
        ("exp(t, out=None)", "exactly one argument"),
        ("sqrt(t, **{})", "exactly one argument"),
        ("'a'", "not a real number"),
        ("1j * t", "not a real number"),
        ("True", "not a real number"),
        ("t if t > 0 else -t", "IfExp"),
        ("t > 0", "Compare"),
        ("t // 2", "FloorDiv"),
        ("t % 2", "Mod"),
        ("x := 1", "not an expression"),
        ("1e400 * t", "too large"),
        ("", "empty"),
    ],
)
def test_outside_the_grammar(expr, words):
    with pytest.raises(tk.InvalidPathError, match=words.replace("(", r"\(")):
        compile_expression(expr)


@pytest.mark.parametrize(
    "expr",
    [
        "x" * (MAX_CHARS + 1),
        "(" * 300 + "t" + ")" * 300,
        "-" * 1500 + "t",
        "+".join(["t"] * 500),
        "sin(" * 150 + "t" + ")" * 150,
    ],
)
def test_size_and_depth_are_bounded(expr):
    """Huge strings, deep nesting and many nodes are refused quickly (no recursion error)."""
    start = time.perf_counter()
    with pytest.raises(tk.InvalidPathError):
        compile_expression(expr)
    assert time.perf_counter() - start < 2.0


def test_compiled_expression_values_and_derivatives():
    """The closure equals numpy's value, and on a Jet its first derivative equals a central
    difference (so numpy functions carry the Taylor variable)."""
    f = compile_expression("0.5 * cos(2 * t) - sqrt(t + 1) ** 3 / exp(t) + tan(t / 3) * log(t + 2) + pi")
    t0, h = 0.4, 1e-6
    exact = 0.5 * np.cos(2 * t0) - np.sqrt(t0 + 1) ** 3 / np.exp(t0) + np.tan(t0 / 3) * np.log(t0 + 2) + np.pi
    assert f(t0) == pytest.approx(exact, rel=1e-14)
    jet = f(Jet.variable(t0, 3))
    assert jet.c[0] == pytest.approx(exact, rel=1e-14)
    assert jet.c[1] == pytest.approx((f(t0 + h) - f(t0 - h)) / (2 * h), rel=1e-7)


@pytest.mark.lowest
def test_a_parametric_spec_builds_the_right_curve():
    """A helix written as text: its arc length over one turn is 2π·sqrt(r² + c²)."""
    path = spec.build("parametric x=0.5*cos(t) y=0.5*sin(t) z=0.1*t t=0,2*pi", np.zeros(3))
    lo, hi = path.s_range
    assert hi - lo == pytest.approx(2 * np.pi * np.hypot(0.5, 0.1), rel=1e-6)


@pytest.mark.parametrize("expr", ["1/t", "log(t - 2)", "sqrt(t - 5)"])
def test_a_curve_that_is_not_finite_on_its_range(expr):
    with pytest.raises(tk.InvalidPathError, match="not finite"):
        spec.build(parametric(expr), np.zeros(3))


@pytest.mark.parametrize(
    "text, words",
    [
        ("helix tangent=0,1,1 normal=-1,0,0 curvature=0.5,0.1 torsion=0.5", "takes one number"),
        ("line direction=0,1,1 length=1,2", "takes one number"),
        ("line direction=0,1,1 direction=1,0,0", "given twice"),
        ("line direction=0,1,1 colour=red", "unknown"),
        ("line direction=0,1", "3-vector"),
        ("line direction=0,0,0", "3-vector"),
        ("line direction=a,b,c", "numbers"),
        ("line direction=0,1,1 length=nan", "finite"),
        ('{"kind": ["line"]}', "unknown path kind"),
        ('{"kind": "line", "direction": [0, 1, 1], "length": []}', "empty"),
        ('{"kind": "line", "direction": [[0, 1, 1]]}', "flat list"),
        ('{"kind": "line", "direction": [0, 1, true]}', "flat list"),
        ('{"kind": "line", "direction": [0, 1, NaN]}', "finite"),
        ('{"kind": "line", "direction": {"x": 1}}', "flat list"),
        ('{"kind": "line", "direction": [0, 1, 1], "length": null}', "numbers"),
        ('{"kind": "line", "direction": ' + "[" * 50 + "1" + "]" * 50 + "}", "nested"),
        ("{" + '"a": {' * 2500 + "}" * 2501, "JSON"),
        ("[1, 2]", "key=value"),
        ("missing-file.json", "missing-file.json does not exist"),
        ("x" * 30000, "characters"),
        ("parametric x=t y=0 z=0 t=1,0", "t_min < t_max"),
        ("parametric x=t y=0 z=0 t=0,1,2", "t_min < t_max"),
        ("parametric x=t y=0 z=0 t=0,t", "constants"),
    ],
)
def test_bad_specs_are_named(text, words):
    with pytest.raises(tk.InvalidPathError, match=words):
        spec.build(text, np.zeros(3))


def test_a_json_file_spec(tmp_path):
    """A .json file holding a SPEC object builds; a file holding something else is refused."""
    good = tmp_path / "line.json"
    good.write_text(json.dumps({"kind": "line", "direction": [0, 1, 1], "length": 0.5}))
    assert spec.build(str(good), np.zeros(3)).s_range[1] == pytest.approx(0.5)
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2, 3]")
    with pytest.raises(tk.InvalidPathError, match="JSON object"):
        spec.build(str(bad), np.zeros(3))
