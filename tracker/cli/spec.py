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
            (a, b numbers or constant expressions: ``t=0,2*pi``)
spline      points=FILE.csv (N rows x,y,z) [, degree=1..5, smoothing=m²]   SplinePath (as given)
poses       points=FILE.csv (header x,y,z,qx,qy,qz,qw) [, degree, smoothing] a pose path (as given)
=========== ============================================================== ====================

A six-joint chain tracks a *pose* path (:func:`build_pose`): the position path of any kind above
and an orientation law for the tool, the key ``tool=`` (default ``constant``), every law through
the frame's rotation R_0 at the start pose and the path's arc length s_0 there:

============================ ===================================================================
``tool=constant``            R_d(s) = R_0
``tool=frenet``              R_d(s) = [T N B](s) [T N B](s_0)ᵀ R_0: the tool keeps its attitude
                             to the seam (a curved path: κ > 0)
``tool=turning(ωx,ωy,ωz)``   R_d(s) = Exp((s − s_0) ω) R_0: a turn at the world angular rate ω
                             [rad/m] (its direction the axis, its norm the rate)
============================ ===================================================================

``poses`` gives its own orientation (the quaternions, a C² rotation spline through them:
:func:`tracker.pose.poses_from_csv`), so it takes no ``tool=``. :func:`build` (a point's path)
refuses a SPEC with a tool law or of kind ``poses``.

Text form: ``"helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"``; each key once.
JSON form: ``'{"kind": "helix", "tangent": [0, 1, 1], "normal": [-1, 0, 0], "curvature": 0.5,
"torsion": 0.5}'``, or the name of a .json file holding that object. Tangent, direction
and normal are normalized; the normal must be perpendicular to the tangent. Scalar keys
(``length``, ``turns``, and ``curvature``/``torsion`` of a helix or circle) take exactly one
number; frenet's ``curvature``/``torsion`` take one or more (κ, κ', κ'', …).

Parametric expressions are the safe language of :mod:`tracker.cli.expressions` (numbers, ``t``,
``pi``, ``+ - * / **`` and sin, cos, tan, exp, log, sqrt), never Python's ``eval``. A SPEC is at
most :data:`MAX_SPEC_CHARS` characters (a .json file at most that many bytes), JSON nested at
most :data:`MAX_JSON_DEPTH` levels.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidOrientationLawError, InvalidPathError
from ..files import input_problem
from ..paths import FrenetPath, Helix, Line, ParametricPath, Path, SplinePath
from .expressions import compile_curve, compile_expression

if TYPE_CHECKING:  # for the annotations only (imported where they are used)
    from ..pose import OrientationLaw, PosePath

KINDS = {
    "frenet": ({"tangent", "normal"}, {"curvature", "torsion"}),
    "helix": ({"tangent", "normal", "curvature", "torsion"}, {"turns"}),
    "circle": ({"tangent", "normal", "curvature"}, set()),
    "line": ({"direction"}, {"length"}),
    "parametric": ({"x", "y", "z", "t"}, set()),
    "spline": ({"points"}, {"degree", "smoothing"}),
    "poses": ({"points"}, {"degree", "smoothing"}),
}
TOOL_KEY = "tool"  # the orientation law of a pose path: optional for every kind but poses
#: the tool laws as a SPEC writes them (:func:`tool_law`)
TOOL_LAWS = ("constant", "frenet", "turning(ωx,ωy,ωz)")
SCALAR_KEYS = {"length", "turns"} | {("helix", "curvature"), ("helix", "torsion"), ("circle", "curvature")}
EXPRESSION_KEYS = {"x", "y", "z"}
MAX_SPEC_CHARS = 20_000
MAX_JSON_DEPTH = 4  # {"kind": ..., "tangent": [..]} is 2 deep
SAMPLES = 9  # points of [t_min, t_max] where a parametric curve is checked finite


#: the most digits of a whole number in a JSON SPEC: 10^309 is past float64's largest, 1.8e308
MAX_INT_DIGITS = 309


def _json_int(text: str) -> int:
    """A JSON whole number, refused past MAX_INT_DIGITS digits: every number of a path is a float64,
    and a longer one overflows it (400 digits: OverflowError) or Python's int parsing (4300: ValueError)."""
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise InvalidPathError(
            f"a whole number in the JSON path SPEC has {digits} digits ({text[:12]}...): numbers are float64, "
            f"at most {MAX_INT_DIGITS} digits (about 1.8e308); give a finite number"
        )
    return int(text)


def _numbers(value: object, key: str) -> np.ndarray:
    """A flat list of finite numbers from ``"1,2,3"``, a number, or a JSON list of numbers."""
    if isinstance(value, (tuple, np.ndarray)):
        value = np.asarray(value).tolist()
    if isinstance(value, (np.integer, np.floating)):
        value = value.item()
    if isinstance(value, str):
        words = value.split(",")
        try:
            arr = np.array([float(w) for w in words])
        except ValueError:
            raise InvalidPathError(f"path key {key!r} must be comma-separated numbers, got {value!r:.80}") from None
    elif isinstance(value, bool) or value is None:
        raise InvalidPathError(f"path key {key!r} must be numbers, got {value!r}")
    elif isinstance(value, (int, float)):
        arr = np.array([float(value)]) if abs(value) < 1e308 or isinstance(value, float) else np.array([np.inf])
    elif isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        try:
            arr = np.array([float(v) for v in value])
        except OverflowError:
            arr = np.array([np.inf])
    else:
        raise InvalidPathError(f"path key {key!r} must be a number or a flat list of numbers, got {value!r:.80}")
    if arr.size == 0:
        raise InvalidPathError(f"path key {key!r} is empty; give one or more numbers")
    if not np.all(np.isfinite(arr)):
        raise InvalidPathError(f"path key {key!r} must be finite, got {value!r:.80}")
    return arr


def _scalar(value: object, key: str) -> float:
    arr = _numbers(value, key)
    if arr.shape != (1,):
        raise InvalidPathError(f"path key {key!r} takes one number, got {arr.size}: {value!r:.80}")
    return float(arr[0])


def _unit(value: object, key: str) -> np.ndarray:
    v = _numbers(value, key)
    if v.shape != (3,) or not np.linalg.norm(v) > 1e-12 or not np.isfinite(np.linalg.norm(v)):
        raise InvalidPathError(f"path key {key!r} must be a non-zero 3-vector, got {value!r:.80}")
    return v / np.linalg.norm(v)


def _depth(value: object) -> int:
    if isinstance(value, dict):
        return 1 + max((_depth(v) for v in value.values()), default=0)
    if isinstance(value, list):
        return 1 + max((_depth(v) for v in value), default=0)
    return 0


def _read_text(spec: object) -> str:
    if not isinstance(spec, str):
        raise InvalidPathError(f"a path SPEC must be text, got {type(spec).__name__}")
    text = spec.strip()
    if len(text) > MAX_SPEC_CHARS:
        raise InvalidPathError(f"path SPEC has {len(text)} characters; at most {MAX_SPEC_CHARS}")
    if _names_json_file(text):
        file = FilePath(text)
        problem = input_problem(text)
        if problem:
            raise InvalidPathError(
                f"path SPEC file {text[:200]} {problem} (a .json SPEC names a file holding one JSON object)"
            )
        if file.stat().st_size > MAX_SPEC_CHARS:
            raise InvalidPathError(
                f"path SPEC file {text[:200]} has {file.stat().st_size} bytes; at most {MAX_SPEC_CHARS}"
            )
        try:
            text = file.read_text(encoding="utf-8").strip()
        except (OSError, UnicodeDecodeError) as e:
            raise InvalidPathError(f"path SPEC file {text[:200]} cannot be read: {e}") from e
        if not text.startswith("{"):
            raise InvalidPathError(f'path SPEC file {file} must hold one JSON object {{"kind": ...}}')
    return text


def _names_json_file(text: str) -> bool:
    return text.lower().endswith(".json") and not text.startswith("{")


def input_files(spec: object) -> dict[str, str]:
    """The files a SPEC reads, {description: name}: its .json file and a spline's points file
    (for a command that must not write over its own inputs). A SPEC that cannot be read gives
    what it names so far (building it reports the error)."""
    if not isinstance(spec, str):
        return {}
    files = {}
    if _names_json_file(spec.strip()):
        files["the SPEC file"] = spec.strip()
    try:
        data = parse(spec)
    except InvalidPathError:
        return files
    if data.get("kind") in ("spline", "poses") and isinstance(data.get("points"), str):
        files[f"the {data['kind']} points file"] = data["points"]
    return files


def parse(spec: object) -> dict:
    """A SPEC string (text form, JSON object, or .json file name) → a dict with "kind"."""
    text = _read_text(spec)
    if text.startswith("{"):
        try:
            data = json.loads(text, parse_constant=lambda c: math.nan, parse_int=_json_int)
        except (json.JSONDecodeError, RecursionError) as e:
            raise InvalidPathError(f"path SPEC is not valid JSON: {str(e)[:200]}") from None
        if not isinstance(data, dict):
            raise InvalidPathError("a JSON path SPEC must be an object with a 'kind'")
        if _depth(data) > MAX_JSON_DEPTH:
            raise InvalidPathError(
                f"a JSON path SPEC is nested at most {MAX_JSON_DEPTH} levels deep "
                "(an object of numbers, strings and flat lists)"
            )
    else:
        words = _joined_parentheses(text).split()
        if not words:
            raise InvalidPathError(f"empty path SPEC; kinds: {sorted(KINDS)}")
        data = {"kind": words[0]}
        for word in words[1:]:
            if "=" not in word:
                raise InvalidPathError(f"path SPEC word {word[:80]!r} is not key=value (e.g. curvature=0.5)")
            key, value = word.split("=", 1)
            if key in data:
                raise InvalidPathError(f"path SPEC key {key[:80]!r} is given twice")
            data[key] = value
    return _check_keys(data)


def _joined_parentheses(text: str) -> str:
    """``text`` with the spaces inside parentheses removed, so that ``tool=turning(0, 0, 2)`` is
    one word as ``tool=turning(0,0,2)`` is."""
    return re.sub(r"\(([^()]*)\)", lambda m: "(" + "".join(m.group(1).split()) + ")", text)


def _check_keys(data: dict) -> dict:
    kind = data.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        raise InvalidPathError(f"unknown path kind {kind!r:.80}; kinds: {sorted(KINDS)} (see tracker.cli.spec)")
    required, optional = KINDS[kind]
    if kind != "poses":
        optional = optional | {TOOL_KEY}
    elif TOOL_KEY in data:
        raise InvalidOrientationLawError(
            "path kind 'poses' takes its orientation from the file's quaternions (qx, qy, qz, qw): leave tool= out",
            data[TOOL_KEY],
            TOOL_LAWS,
        )
    missing = required - set(data)
    unknown = set(data) - required - optional - {"kind"}
    if missing or unknown:
        raise InvalidPathError(
            f"path kind {kind!r} needs keys {sorted(required)} (optional {sorted(optional)}); "
            f"missing {sorted(missing)}, unknown {sorted(k[:40] for k in unknown)}"
        )
    return data


def _is_scalar(kind: str, key: str) -> bool:
    return key in SCALAR_KEYS or (kind, key) in SCALAR_KEYS


def build(spec: str | dict, point: ArrayLike) -> Path:
    """The path a SPEC describes, placed through ``point`` (P at the start pose)."""
    data = _check_keys(dict(spec)) if isinstance(spec, dict) else parse(spec)
    kind = data["kind"]
    if kind == "poses" or TOOL_KEY in data:
        what = "is of kind 'poses'" if kind == "poses" else f"gives the tool law {TOOL_KEY}={data[TOOL_KEY]!r:.80}"
        raise InvalidPathError(
            f"the path SPEC {what}: a pose path, for a six-joint chain (tracker.cli.spec.build_pose; on the command "
            "line --joints with six names); a point's path has no tool law"
        )
    point = np.asarray(point, dtype=float)
    if kind == "spline":  # a file name and its options: checked by _spline
        return _spline(data)
    for key, value in data.items():  # every value checked, none ignored
        if key == "kind" or (kind == "parametric" and key in EXPRESSION_KEYS | {"t"}):
            continue
        (_scalar if _is_scalar(kind, key) else _numbers)(value, key)
    if kind == "line":
        length = _scalar(data["length"], "length") if "length" in data else None
        return Line(point, _unit(data["direction"], "direction"), length=length)
    if kind == "parametric":
        return _parametric(data, point)
    tangent = _unit(data["tangent"], "tangent")
    normal = _unit(data["normal"], "normal")
    if abs(tangent @ normal) > 1e-6:
        raise InvalidPathError(f"normal must be perpendicular to the tangent (T·N = {tangent @ normal:.3g})")
    if kind == "frenet":
        return FrenetPath(
            point,
            tangent,
            normal,
            _numbers(data.get("curvature", 0.0), "curvature"),
            _numbers(data.get("torsion", 0.0), "torsion"),
        )
    curvature = _scalar(data["curvature"], "curvature")
    torsion = _scalar(data["torsion"], "torsion") if kind == "helix" else 0.0
    turns = _scalar(data["turns"], "turns") if "turns" in data else None
    helix = Helix.from_frenet(point, tangent, normal, curvature, torsion)
    if turns is not None:  # bounded from P onwards
        helix = Helix(helix.center, helix.radius, helix.rise, axis=helix.axis, start=helix.e1, turns=turns)
    return helix


def build_pose(spec: str | dict, point: ArrayLike, rotation: ArrayLike, s_start: float | None = None) -> PosePath:
    """The pose path (:class:`tracker.pose.PosePath`) a SPEC describes: its position path placed
    through ``point`` as :func:`build` places it, its tool law (``tool=``, default ``constant``)
    through ``rotation`` (3×3, the frame's at the start pose) at the start's arc length s_0 (the
    closest point to ``point``, searched from ``s_start``); a ``poses`` SPEC as its file gives it."""
    from ..pose import PosePath, poses_from_csv

    data = _check_keys(dict(spec)) if isinstance(spec, dict) else parse(spec)
    if data["kind"] == "poses":  # the file and the options checked as a spline's
        source = FilePath(str(data["points"]))
        problem = input_problem(source)
        if problem:
            raise InvalidPathError(
                f"poses file {str(source)!r} {problem} (give a CSV with a header x,y,z,qx,qy,qz,qw and a pose a row)"
            )
        if source.stat().st_size > MAX_POINTS_BYTES:
            raise InvalidPathError(
                f"poses file {str(source)!r} has {source.stat().st_size} bytes; at most {MAX_POINTS_BYTES}"
            )
        degree, smoothing = _spline_options(data)
        return poses_from_csv(source, degree=degree, smoothing=smoothing)
    law = data.pop(TOOL_KEY, "constant")
    path = build(data, point)
    s0 = path.closest(np.asarray(point, dtype=float), s_guess=s_start).s
    return PosePath(path, tool_law(law, path, rotation, s0))


def tool_law(text: object, path: Path, rotation: ArrayLike, s0: float) -> OrientationLaw:
    """The orientation law a ``tool=`` value names (:data:`TOOL_LAWS`), through ``rotation`` at
    arc length ``s0`` of ``path`` (module docstring); else :class:`InvalidOrientationLawError`
    listing the laws."""
    from ..pose import ConstantOrientation, FrenetOrientation, TurningOrientation

    if not isinstance(text, str):
        raise _law_error(f"path key 'tool' must be text naming a law, got {text!r:.80}", text)
    word = _joined_parentheses(text.strip())
    if word == "constant":
        return ConstantOrientation(rotation)
    if word == "frenet":
        try:
            frame = FrenetOrientation().frame_series(path, s0, 0)[..., 0]
        except InvalidPathError:
            raise _law_error(
                f"tool=frenet needs a curved path (curvature > 0) at the start, s = {s0:.6g} m: a straight one has "
                "no normal (give tool=constant or tool=turning(ωx,ωy,ωz) there)",
                text,
            ) from None
        return FrenetOrientation(frame.T @ np.asarray(rotation, dtype=float))
    turning = re.fullmatch(r"turning\(([^()]*)\)", word)
    if turning:
        try:
            rate = _numbers(turning.group(1), "tool=turning(…)")
        except InvalidPathError as e:
            raise _law_error(f"{e}: turning(ωx,ωy,ωz) takes 3 numbers [rad/m]", text) from None
        if rate.shape != (3,):
            raise _law_error(
                f"tool=turning(…) takes the world angular rate ωx,ωy,ωz [rad/m], 3 numbers; got {rate.size}", text
            )
        return TurningOrientation(rotation, rate, s0=s0)
    raise _law_error(f"unknown tool law {text!r:.80} (e.g. tool=frenet, tool=turning(0,0,2))", text)


def _law_error(message: str, text: object) -> InvalidOrientationLawError:
    return InvalidOrientationLawError(f"{message}; laws: {', '.join(TOOL_LAWS)}", text, TOOL_LAWS)


def _t_range(value: object) -> np.ndarray:
    """t=a,b: two numbers, or constant expressions of the same language (``t=0,2*pi``)."""
    if not isinstance(value, str):
        return _numbers(value, "t")
    out = []
    for part in value.split(","):
        fn = compile_expression(part)
        if getattr(fn, "constant", None) is None:
            raise InvalidPathError(f"parametric key 't' takes constants (numbers, pi), got {part!r:.80}")
        out.append(float(getattr(fn, "constant")))  # noqa: B009 (an attribute of some functions only)
    return np.array(out)


def _parametric(data: dict, point: np.ndarray) -> ParametricPath:
    """The user's curve, placed through P like every other kind: translated so that x(t_min) = P."""
    t_range = _t_range(data["t"])
    if t_range.shape != (2,) or not t_range[0] < t_range[1]:
        raise InvalidPathError(
            f"parametric key 't' must be two numbers t_min,t_max with t_min < t_max, got {data['t']!r:.80}"
        )
    exprs = [data[axis] for axis in "xyz"]
    for axis, expr in zip("xyz", exprs, strict=False):
        if not isinstance(expr, (str, int, float)) or isinstance(expr, bool):
            raise InvalidPathError(f"parametric key {axis!r} must be an expression in t, got {expr!r:.80}")
    curve = compile_curve(exprs)
    for t in np.linspace(t_range[0], t_range[1], SAMPLES):
        values = np.array([float(v) for v in curve(float(t))])
        bad = [axis for axis, v in zip("xyz", values, strict=False) if not np.isfinite(v)]
        if bad:
            raise InvalidPathError(
                f"parametric curve is not finite at t = {t:.6g} in {bad} "
                f"(x, y, z = {values.tolist()}); choose t within its domain"
            )
    shift = point - np.array([float(v) for v in curve(float(t_range[0]))])

    def placed(t: Any) -> list[Any]:
        return [v + d for v, d in zip(curve(t), shift, strict=True)]

    return ParametricPath(placed, (float(t_range[0]), float(t_range[1])))


def _spline(data: dict) -> SplinePath:
    """A SplinePath through the points of a CSV file (one point x,y,z a row; '#' comments)."""
    source = FilePath(str(data["points"]))
    problem = input_problem(source)
    if problem:
        raise InvalidPathError(f"spline points file {str(source)!r} {problem} (give a CSV of x,y,z rows)")
    points = _read_points(source)
    degree, smoothing = _spline_options(data)
    return SplinePath(points, degree=degree, smoothing=smoothing)


def _spline_options(data: dict) -> tuple[int, float]:
    """A spline's (or poses') degree and smoothing [m²], each one number."""
    kind = data["kind"]
    degree = _numbers(data.get("degree", 5), "degree")
    if degree.shape != (1,) or degree[0] != int(degree[0]):
        raise InvalidPathError(f"{kind} key 'degree' must be one whole number 1..5, got {data.get('degree')!r}")
    smoothing = _numbers(data.get("smoothing", 0.0), "smoothing")
    if smoothing.shape != (1,):
        raise InvalidPathError(f"{kind} key 'smoothing' must be one number >= 0 [m²], got {data.get('smoothing')!r}")
    return int(degree[0]), float(smoothing[0])


#: the largest spline points file [bytes] (a million points of 3 numbers is ~60 MB)
MAX_POINTS_BYTES = 100_000_000


def _read_points(source: FilePath) -> np.ndarray:
    """The rows x,y,z of a CSV file ('#' starts a comment; blank lines are skipped). An error names
    the line and what is wrong with it, never its text (any readable file could be named here, and
    the message may end up in a log)."""
    where = f"spline points file {str(source)!r}"
    try:
        size = source.stat().st_size
        if size > MAX_POINTS_BYTES:
            raise InvalidPathError(f"{where} has {size} bytes; at most {MAX_POINTS_BYTES}")
        raw = source.read_bytes()
    except OSError as e:
        raise InvalidPathError(f"{where} cannot be read: {e.strerror or type(e).__name__}") from e
    rows = []
    for number, line in enumerate(raw.split(b"\n"), start=1):
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError:
            raise InvalidPathError(f"{where}, line {number}: not text (UTF-8); give a CSV of x,y,z rows") from None
        text = text.split("#", 1)[0].strip()
        if not text:
            continue
        fields = text.split(",")
        if len(fields) != 3:
            raise InvalidPathError(
                f"{where}, line {number}: {len(fields)} comma-separated fields, a row needs 3 (x,y,z numbers [m])"
            )
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            bad = next(i for i, f in enumerate(fields, start=1) if not _is_number(f))
            raise InvalidPathError(
                f"{where}, line {number}: field {bad} is not a number (a row is x,y,z numbers [m])"
            ) from None
    if not rows:
        raise InvalidPathError(f"{where} holds no rows; give a CSV of x,y,z rows")
    return np.array(rows)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
