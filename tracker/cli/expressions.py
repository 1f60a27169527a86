"""A safe expression language for curves x(t) written as text (the ``parametric`` SPEC).

An expression is parsed with :mod:`ast` and compiled into a closure; nothing is ever passed
to ``eval``. The grammar accepted:

.. code-block:: text

    expr   := number | "t" | "pi" | expr op expr | "-" expr | "+" expr | func "(" expr ")"
    op     := "+" | "-" | "*" | "/" | "**"
    func   := sin | cos | tan | exp | log | sqrt

The functions are numpy's, so the closure works on floats and on :class:`tracker.kinematics.jets.Jet`
(and so gives the curve's Taylor coefficients of any order). Bounds keep a hostile text from
hanging or exhausting the process: at most :data:`MAX_CHARS` characters, :data:`MAX_NODES`
syntax nodes, :data:`MAX_DEPTH` levels of nesting, and a constant exponent of magnitude at most
:data:`MAX_EXPONENT` (``9**9**9`` is refused before it is computed). Numbers are float64, so a
division by zero gives ±inf (reported by the caller as a non-finite curve), never an exception.
Anything else — attribute access, subscripts, lambdas, comprehensions, calls of other names,
names other than ``t`` and ``pi``, strings — is an :class:`InvalidPathError` naming the part.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..exceptions import InvalidPathError

MAX_CHARS = 2000  # characters of one expression
MAX_NODES = 400  # syntax nodes of one expression
MAX_DEPTH = 100  # nesting levels of one expression (a sum of n terms nests n deep)
MAX_EXPONENT = 64.0  # largest |constant exponent| of a power

FUNCTIONS = {name: getattr(np, name) for name in ("sin", "cos", "tan", "exp", "log", "sqrt")}
CONSTANTS = {"pi": np.float64(np.pi)}
VARIABLE = "t"

_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.true_divide, ast.Pow: np.power}
_BINARY_SYMBOL = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


def _fail(text: str, node: ast.AST | None, what: str) -> InvalidPathError:
    part = ast.get_source_segment(text, node) if node is not None else None
    where = f" in {part!r}" if part and part != text else ""
    err = InvalidPathError(
        f"expression {text[:80]!r}{'...' if len(text) > 80 else ''}: {what}{where}; allowed: numbers, "
        f"{VARIABLE!r}, 'pi', + - * / **, unary -, and {sorted(FUNCTIONS)} of one argument"
    )
    err.value = text
    return err


def _depth(node: ast.AST) -> int:
    """Nesting depth, iteratively (a recursive walk could itself overflow the stack)."""
    deepest, stack = 0, [(node, 1)]
    while stack:
        current, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((child, level + 1) for child in ast.iter_child_nodes(current))
    return deepest


def _constant(fn: Callable) -> float | None:
    """The value of a sub-expression that does not depend on t, else None."""
    return getattr(fn, "constant", None)


def _const(value: float) -> Callable:
    value = np.float64(value)

    def fn(t: object) -> float:
        return value

    fn.constant = value  # type: ignore[attr-defined]  # what _constant reads
    return fn


def compile_expression(text: object) -> Callable:
    """A closure ``f(t)`` computing the expression ``text`` (see the module's grammar).

    Raises :class:`InvalidPathError` for text outside the grammar or its bounds.
    """
    if not isinstance(text, str):
        if isinstance(text, (int, float, np.integer, np.floating)) and not isinstance(text, bool):
            try:
                text = repr(float(text))
            except OverflowError:
                raise InvalidPathError(
                    f"an expression number has {len(str(abs(int(text))))} digits: too large for float64 (at most "
                    "about 1.8e308); give a finite number"
                ) from None
        else:
            raise InvalidPathError(f"an expression must be text or a number, got {type(text).__name__} {text!r:.80}")
    text = text.strip()
    if not text:
        raise InvalidPathError("an expression is empty; e.g. '0.5 * cos(t)'")
    if len(text) > MAX_CHARS:
        raise InvalidPathError(f"an expression has {len(text)} characters; at most {MAX_CHARS} are allowed")
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as e:
        raise _fail(text, None, f"not an expression ({type(e).__name__}: {getattr(e, 'msg', e)})") from None
    nodes = sum(1 for _ in ast.walk(tree))
    if nodes > MAX_NODES:
        raise _fail(text, None, f"{nodes} syntax nodes, at most {MAX_NODES} are allowed")
    depth = _depth(tree)
    if depth > MAX_DEPTH:
        raise _fail(text, None, f"nested {depth} levels deep, at most {MAX_DEPTH} are allowed")
    return _compile(text, tree.body)


def _compile(text: str, node: ast.AST) -> Callable:
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(text, node, f"{type(value).__name__} constant {value!r:.40} is not a real number")
        try:
            number = float(value)
        except OverflowError:
            number = np.inf
        if not np.isfinite(number):
            raise _fail(text, node, "a number too large for float64")
        return _const(number)
    if isinstance(node, ast.Name):
        if node.id == VARIABLE:
            return lambda t: t
        if node.id in CONSTANTS:
            return _const(CONSTANTS[node.id])
        raise _fail(text, node, f"unknown name {node.id!r}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _compile(text, node.operand)
        if isinstance(node.op, ast.UAdd):
            return inner
        constant = _constant(inner)
        if constant is not None:
            return _const(-constant)
        return lambda t: -inner(t)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = _compile(text, node.left), _compile(text, node.right)
        ufunc = _BINARY[type(node.op)]
        if isinstance(node.op, ast.Pow):
            exponent = _constant(right)
            if exponent is not None and not abs(exponent) <= MAX_EXPONENT:
                raise _fail(text, node, f"exponent {float(exponent):.6g} is larger than {MAX_EXPONENT:g} in size")
        a, b = _constant(left), _constant(right)
        if a is not None and b is not None:
            with np.errstate(all="ignore"):
                value = ufunc(a, b)
            if not np.isfinite(value):
                raise _fail(text, node, f"the constant {_BINARY_SYMBOL[type(node.op)]} gives {value}")
            return _const(value)
        return lambda t: ufunc(left(t), right(t))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            raise _fail(text, node.func, "only the listed functions may be called")
        if len(node.args) != 1 or node.keywords or isinstance(node.args[0], ast.Starred):
            raise _fail(text, node, f"{node.func.id}() takes exactly one argument")
        fn, inner = FUNCTIONS[node.func.id], _compile(text, node.args[0])
        constant = _constant(inner)
        if constant is not None:
            with np.errstate(all="ignore"):
                value = fn(constant)
            if not np.isfinite(value):
                raise _fail(text, node, f"{node.func.id} of {float(constant):.6g} is {value}")
            return _const(value)
        return lambda t: fn(inner(t))
    what = {ast.BinOp: "operator", ast.UnaryOp: "operator"}.get(type(node), type(node).__name__)
    if isinstance(node, (ast.BinOp, ast.UnaryOp)):
        what = f"operator {type(node.op).__name__}"
    raise _fail(text, node, f"{what} is not allowed")


def compile_curve(expressions: Sequence[object]) -> Callable:
    """A curve ``f(t) -> [x, y, z]`` from three expression texts; numpy's floating-point warnings
    are silenced inside it (non-finite values are for the caller to check and report)."""
    if isinstance(expressions, (str, bytes)) or not hasattr(expressions, "__len__") or len(expressions) != 3:
        raise InvalidPathError(f"a curve needs 3 expressions x, y, z; got {expressions!r:.80}")
    parts = [compile_expression(e) for e in expressions]

    def curve(t: Any) -> list[Any]:
        if not hasattr(t, "c"):  # a float: compute in float64 (division by zero → inf, not an exception)
            t = np.float64(t)
        with np.errstate(all="ignore"):
            return [part(t) for part in parts]

    return curve
