"""Kinematics: a robot reduced to the joints that move the tracked point, and the derivatives of
that point along joint series.

- :mod:`.loading` — a URDF or a robot by name into Pinocchio, the moving joints chosen and checked
  (:mod:`.bundled`: the URDFs shipped with tracker; :mod:`.inspection`: which joints can track);
- :mod:`.chain` — :class:`Chain`, the point P and its Taylor jets;
- :mod:`.forward` — P(q) as a multilinear form over the joints' (1, cos, sin) bases;
- :mod:`.jets` — truncated Taylor arithmetic;
- :mod:`._kernels` — the compiled jets of P and its Jacobian.
"""
