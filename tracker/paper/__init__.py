"""The paper's illustrative example (Ambike, Schmiedeler, Stanisic): the spatial 3R of its
Fig. 1 (bundled as ``robots/spatial_3r.urdf``, loaded by name: ``load_chain("spatial_3r")``)
tracking a helix with κ = τ = 1/2; its table, and its figures as PNG files
(:mod:`.figures`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..exceptions import ChainLoadError
from ..kinematics.bundled import bundled_names, bundled_urdf
from ..kinematics.chain import Chain
from ..kinematics.loading import load_chain
from ..paths import Helix
from ..tracking.coordination import SpeedRatios, speed_ratios
from ..tracking.generated import generated_paths

Q0_DEGREES = (40.0, 10.0, 70.0)  # ν0 (joint1), λ0 (joint2), μ0 (joint3)
TANGENT = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
NORMAL = np.array([-1.0, 0.0, 0.0])
CURVATURE = TORSION = 0.5
LEADING = "joint2"
# The paper's table: n^(i) of μ (joint3) and k^(i) of ν (joint1), i = 1..3.
TABLE = {"joint3": (-1.4905, -0.2985, 0.3481), "joint1": (0.5272, -0.4606, -0.5945)}
SYMBOLS = {"joint3": "n", "joint1": "k"}


def bundled_robot(name: str) -> Path:
    """Path of a URDF bundled with tracker (the checkout's ``robots/``, shipped inside the package)."""
    path = bundled_urdf(name)
    if path is None:
        raise ChainLoadError(
            f"no bundled robot {name!r} (bundled: {bundled_names()}); the package data "
            "tracker/robots/ is missing from this installation"
        )
    return path


def paper_chain() -> Chain:
    return load_chain(bundled_robot("spatial_3r"))


def paper_q0() -> np.ndarray:
    return np.radians(Q0_DEGREES)


def paper_helix(chain: Chain) -> Helix:
    """The helix of eq. (23) through P at the paper's pose (its axis is parallel to Z)."""
    return Helix.from_frenet(chain.position(paper_q0()), TANGENT, NORMAL, CURVATURE, TORSION)


def paper_ratios(order: int = 6) -> SpeedRatios:
    chain = paper_chain()
    return speed_ratios(chain, paper_q0(), paper_helix(chain), order, leading=LEADING)


def comparison_table(result: SpeedRatios) -> str:
    """The ratios beside the paper's values (the paper gives orders 1-3)."""
    lines = [
        f"{'order':<7}{'n(i) = d^i μ/dλ^i, joint3':>26}  {'k(i) = d^i ν/dλ^i, joint1':>26}",
        (f"{'':<7}" + f"{'tracker':>12}{'paper':>14}  " * 2).rstrip(),
    ]
    for i in range(1, result.order + 1):
        row = f"{i:<7}"
        for joint in ("joint3", "joint1"):
            paper = f"{TABLE[joint][i - 1]:14.4f}" if i <= 3 else f"{'-':>14}"
            row += f"{result.ratio(joint, i):12.4f}{paper}  "
        lines.append(row.rstrip())
    return "\n".join(lines)


def workspace_edge() -> float:
    """Arc length [m] where the helix leaves the 3R's workspace, ≈ 0.531 m: the run tracked from
    the paper's pose (order 3, error limit 1 µm) stops there as unreachable, the arm stretched
    straight (μ = joint3 = 0, a singular pose). Past it no pose puts P on the helix: Fig. 3's
    generated paths of orders 2 and 3 reach their largest s near there and turn back."""
    from ..tracking.track import track

    chain = paper_chain()
    run = track(chain, paper_q0(), paper_helix(chain), 3, error_limit=1e-6, length=1.0)
    return float(run.s[-1])


def figure_data(
    orders: Sequence[int] = (1, 2, 3), lam_degrees: tuple[float, float] = (-60.0, 50.0), step_degrees: float = 1e-3
) -> dict[str, np.ndarray]:
    """The paper's Figs. 2 and 3: for each order, λ sampled every ``step_degrees`` over
    ``lam_degrees`` (the paper's range, not the meaningful range :mod:`tracker.tracking.generated` picks),
    the generated points P(q(λ)) and their distance from the helix.

    Returns a dict: ``lam`` [rad], and per order ``points_p`` (N, 3), ``s_p`` (closest arc length
    on the helix [m]) and ``error_p`` [m] (110 001 samples per order by default).
    """
    chain = paper_chain()
    lo, hi = lam_degrees
    lam = np.radians(np.arange(lo, hi + step_degrees / 2, step_degrees))
    out = {"lam": lam}
    for p, g in generated_paths(chain, paper_q0(), paper_helix(chain), orders, leading=LEADING, lam=lam).items():
        out[f"points_{p}"], out[f"s_{p}"], out[f"error_{p}"] = g.points, g.s, g.error
    return out
