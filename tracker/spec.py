"""Path specifications for the command line: a small text form, or JSON.

Every kind is placed through the tracked point P at the start pose (the paper's zero
position) unless it gives its own placement:

=========== ============================================================== ====================
kind        keys (vectors as comma-separated numbers)                      path
=========== ============================================================== ====================
frenet      tangent, normal, curvature=κ,κ',…, torsion=τ,τ',…              FrenetPath at P
helix       tangent, normal, curvature, torsion [, turns]                  Helix.from_frenet at P
circle      tangent, normal, curvature                                     a circle through P
line        direction [, length]                                           Line from P
parametric  x, y, z (expressions in t, numpy functions by name), t=a,b    ParametricPath
=========== ============================================================== ====================

Text form: ``"helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"``.
JSON form: ``'{"kind": "helix", "tangent": [0, 1, 1], "normal": [-1, 0, 0], "curvature": 0.5,
"torsion": 0.5}'``, or the name of a .json file holding that object. Tangent, direction
and normal are normalized; the normal must be perpendicular to the tangent.
"""

from __future__ import annotations

import json
from pathlib import Path as FilePath

import numpy as np

from .exceptions import InvalidPathError
from .paths import FrenetPath, Helix, Line, ParametricPath, Path

KINDS = {
    "frenet": ({"tangent", "normal"}, {"curvature", "torsion"}),
    "helix": ({"tangent", "normal", "curvature", "torsion"}, {"turns"}),
    "circle": ({"tangent", "normal", "curvature"}, set()),
    "line": ({"direction"}, {"length"}),
    "parametric": ({"x", "y", "z", "t"}, set()),
}
_EXPRESSION_NAMES = {name: getattr(np, name) for name in ("sin", "cos", "tan", "exp", "log", "sqrt")} | {"pi": np.pi}


def _numbers(value, key: str) -> np.ndarray:
    if isinstance(value, str):
        value = value.split(",")
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"path key {key!r} must be numbers, got {value!r}") from e
    if not np.all(np.isfinite(arr)):
        raise InvalidPathError(f"path key {key!r} must be finite, got {value!r}")
    return arr


def _unit(value, key: str) -> np.ndarray:
    v = _numbers(value, key)
    if v.shape != (3,) or np.linalg.norm(v) < 1e-12:
        raise InvalidPathError(f"path key {key!r} must be a non-zero 3-vector, got {value!r}")
    return v / np.linalg.norm(v)


def parse(spec: str) -> dict:
    """A SPEC string (text form, JSON object, or .json file name) → a dict with "kind"."""
    text = spec.strip()
    if text.endswith(".json") and FilePath(text).is_file():
        text = FilePath(text).read_text()
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise InvalidPathError(f"path SPEC is not valid JSON: {e}") from e
        if not isinstance(data, dict):
            raise InvalidPathError("a JSON path SPEC must be an object with a 'kind'")
    else:
        words = text.split()
        if not words:
            raise InvalidPathError(f"empty path SPEC; kinds: {sorted(KINDS)}")
        data = {"kind": words[0]}
        for word in words[1:]:
            if "=" not in word:
                raise InvalidPathError(f"path SPEC word {word!r} is not key=value (e.g. curvature=0.5)")
            key, value = word.split("=", 1)
            data[key] = value
    kind = data.get("kind")
    if kind not in KINDS:
        raise InvalidPathError(f"unknown path kind {kind!r}; kinds: {sorted(KINDS)} (see tracker.spec)")
    required, optional = KINDS[kind]
    missing = required - set(data)
    unknown = set(data) - required - optional - {"kind"}
    if missing or unknown:
        raise InvalidPathError(f"path kind {kind!r} needs keys {sorted(required)} (optional {sorted(optional)}); "
                               f"missing {sorted(missing)}, unknown {sorted(unknown)}")
    return data


def build(spec: str | dict, point) -> Path:
    """The path a SPEC describes, placed through ``point`` (P at the start pose)."""
    data = parse(spec) if isinstance(spec, str) else dict(spec)
    kind = data["kind"]
    point = np.asarray(point, dtype=float)
    if kind == "line":
        length = float(_numbers(data["length"], "length")[0]) if "length" in data else None
        return Line(point, _unit(data["direction"], "direction"), length=length)
    if kind == "parametric":
        t_range = _numbers(data["t"], "t")
        if t_range.shape != (2,):
            raise InvalidPathError(f"parametric key 't' must be two numbers t_min,t_max, got {data['t']!r}")
        exprs = [str(data[axis]) for axis in "xyz"]

        def curve(t):
            names = dict(_EXPRESSION_NAMES, t=t)
            return [eval(e, {"__builtins__": {}}, names) for e in exprs]  # noqa: S307 - names only

        try:
            start = np.array([float(v) for v in curve(float(t_range[0]))])
        except Exception as e:  # a user's expression: report its own words
            raise InvalidPathError(f"parametric expressions {exprs} cannot be evaluated: {e}") from e
        shift = point - start  # placed through P like every other kind: x(t_min) = P

        def placed(t):
            return [v + d for v, d in zip(curve(t), shift)]

        return ParametricPath(placed, (float(t_range[0]), float(t_range[1])))
    tangent = _unit(data["tangent"], "tangent")
    normal = _unit(data["normal"], "normal")
    if abs(tangent @ normal) > 1e-6:
        raise InvalidPathError(f"normal must be perpendicular to the tangent (T·N = {tangent @ normal:.3g})")
    if kind == "frenet":
        return FrenetPath(point, tangent, normal, _numbers(data.get("curvature", 0.0), "curvature"),
                          _numbers(data.get("torsion", 0.0), "torsion"))
    curvature = float(_numbers(data["curvature"], "curvature")[0])
    torsion = float(_numbers(data["torsion"], "torsion")[0]) if kind == "helix" else 0.0
    turns = float(_numbers(data["turns"], "turns")[0]) if "turns" in data else None
    helix = Helix.from_frenet(point, tangent, normal, curvature, torsion)
    if turns is not None:  # bounded from P onwards
        helix = Helix(helix.center, helix.radius, helix.rise, axis=helix.axis, start=helix.e1, turns=turns)
    return helix
