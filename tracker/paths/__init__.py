"""Desired paths R(s), parameterized by arc length s.

Every path gives ``derivatives(s, order)`` → array (order+1, 3) holding R, dR/ds, …,
d^order R/ds^order at s, and ``closest(point, s_guess=None)`` → :class:`ClosestPoint`, the
point of the path nearest to a given point (the paper's tracking error is its distance).
``s_range`` is the interval of valid arc lengths (possibly infinite).

One module per family: :mod:`.analytic` (line, circle, helix: closed forms), :mod:`.frenet`
(κ(s), τ(s) integrated by the Frenet-Serret equations), :mod:`.parametric` (a user's x(t)),
:mod:`.spline` (measured points); :mod:`.arclength` holds the arc-length map the last two share,
:mod:`.base` the input checks and :mod:`._kernels` the compiled per-call work of the last three:
one safeguarded Newton for closest points on a piecewise power series, the Frenet-Serret
recursion, the arc-length map and its series reversion.

Closest points from a guess (``s_guess``, the previous arc length while tracking) are a Newton
from the guess, kept unless a stored sample of the curve lies nearer to the point than the answer
(the guess was in another basin, e.g. a turn off on a coil): then, as without a guess, Newton from
the local minima of the sampled distance.
"""

from .analytic import Circle, Helix, Line
from .arclength import ReparameterizedPath, arc_length_derivatives
from .base import ClosestPoint, Path
from .frenet import FrenetPath, frenet_derivatives
from .parametric import ParametricPath
from .spline import SplinePath

__all__ = [
    "Circle",
    "ClosestPoint",
    "FrenetPath",
    "Helix",
    "Line",
    "ParametricPath",
    "Path",
    "ReparameterizedPath",
    "SplinePath",
    "arc_length_derivatives",
    "frenet_derivatives",
]
