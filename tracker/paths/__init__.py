"""Desired paths R(s), parameterized by arc length s.

Every path gives ``derivatives(s, order)`` → array (order+1, 3) holding R, dR/ds, …,
d^order R/ds^order at s, and ``closest(point, s_guess=None)`` → :class:`ClosestPoint`, the
point of the path nearest to a given point (the paper's tracking error is its distance).
``s_range`` is the interval of valid arc lengths (possibly infinite).

One module per family: :mod:`.analytic` (line, circle, helix: closed forms), :mod:`.frenet`
(κ(s), τ(s) integrated by the Frenet-Serret equations), :mod:`.parametric` (a user's x(t)),
:mod:`.spline` (measured points); :mod:`.arclength` holds the arc-length map the last two share
and :mod:`.base` the shared closest-point polish.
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
