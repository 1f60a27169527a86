"""Shared problem factories for the tests: random chains written as URDF, curves through P,
and the error-law measurement."""

from __future__ import annotations

import collections
import importlib
from pathlib import Path

import numpy as np

import tracker as tk

ROOT = Path(__file__).resolve().parent.parent
SPATIAL_3R = ROOT / "robots" / "spatial_3r.urdf"
PAPER_Q0 = np.radians([40.0, 10.0, 70.0])  # ν0, λ0, μ0
PAPER_T = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
PAPER_N = np.array([-1.0, 0.0, 0.0])
# The paper's table (leading joint2): n = joint3 (μ), k = joint1 (ν).
PAPER_RATIOS = {"joint3": [-1.4905, -0.2985, 0.3481], "joint1": [0.5272, -0.4606, -0.5945]}


def paper_chain() -> tk.Chain:
    return tk.load_chain(SPATIAL_3R)


def paper_helix(chain: tk.Chain) -> tk.Helix:
    return tk.Helix.from_frenet(chain.position(PAPER_Q0), PAPER_T, PAPER_N, 0.5, 0.5)


def _origin(xyz, rpy) -> str:
    return f'<origin xyz="{xyz[0]:.12g} {xyz[1]:.12g} {xyz[2]:.12g}" rpy="{rpy[0]:.12g} {rpy[1]:.12g} {rpy[2]:.12g}"/>'


def random_chain_urdf(rng: np.random.Generator, kinds=None, base=None) -> str:
    """A URDF of a serial chain with random link offsets, orientations and joint axes.

    ``kinds`` lists the joint types ("revolute", "prismatic", "continuous"); default three
    random ones, at least one revolute. ``base`` = (xyz, rpy) places the chain in a world
    link through a fixed joint.
    """
    if kinds is None:
        kinds = list(rng.choice(["revolute", "revolute", "prismatic", "continuous"], size=3))
        if "revolute" not in kinds and "continuous" not in kinds:
            kinds[0] = "revolute"
    links = ["<link name='base'/>"]
    joints = []
    parent = "base"
    if base is not None:
        links.append("<link name='world'/>")
        joints.append(
            f"<joint name='world_fixed' type='fixed'><parent link='world'/><child link='base'/>{_origin(*base)}</joint>"
        )
    for i, kind in enumerate(kinds):
        child = f"link{i + 1}"
        links.append(f"<link name='{child}'/>")
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        xyz = rng.uniform(-0.6, 0.6, size=3) if i else rng.uniform(-0.2, 0.2, size=3)
        rpy = rng.uniform(-np.pi, np.pi, size=3)
        limit = "" if kind == "continuous" else "<limit lower='-10' upper='10' effort='1' velocity='1'/>"
        joints.append(
            f"<joint name='j{i + 1}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>"
            f"{_origin(xyz, rpy)}<axis xyz='{axis[0]:.12g} {axis[1]:.12g} {axis[2]:.12g}'/>{limit}</joint>"
        )
        parent = child
    links.append("<link name='tip'/>")
    joints.append(
        f"<joint name='tip_fixed' type='fixed'><parent link='{parent}'/><child link='tip'/>"
        f"{_origin(rng.uniform(-0.6, 0.6, size=3), (0, 0, 0))}</joint>"
    )
    return "<robot name='random_chain'>" + "".join(links) + "".join(joints) + "</robot>"


def write_random_chain(tmp_path: Path, rng: np.random.Generator, **kwargs) -> tk.Chain:
    path = tmp_path / f"chain_{rng.integers(1 << 30)}.urdf"
    path.write_text(random_chain_urdf(rng, **kwargs))
    return tk.load_chain(path)


def random_frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    n = rng.normal(size=3)
    n -= (n @ t) * t
    return t, n / np.linalg.norm(n)


def well_conditioned_pose(chain: tk.Chain, rng: np.random.Generator, tangent_fn, max_condition=30.0, tries=200):
    """A random pose whose coordination matrix (best leading joint) is well conditioned."""
    from tracker.tracking.coordination import coordination_matrix
    from tracker.tracking.leading import choose_leading

    for _ in range(tries):
        q0 = rng.uniform(-np.pi, np.pi, size=chain.n_joints)
        point = chain.position(q0)
        jac = chain.jacobian(q0)
        tangent = tangent_fn(point, jac)
        lead = int(choose_leading(jac, tangent))
        if (
            np.linalg.cond(coordination_matrix(jac, tangent, lead)) < max_condition
            and np.linalg.cond(jac) < max_condition
        ):
            return q0
    raise RuntimeError("no well-conditioned pose found")


def curve_through(kind: str, point: np.ndarray, tangent: np.ndarray, normal: np.ndarray, rng) -> tk.Path:
    """A desired curve of the named kind through ``point`` with the given unit tangent and normal."""
    if kind == "helix":
        return tk.Helix.from_frenet(point, tangent, normal, rng.uniform(0.3, 1.5), rng.uniform(-1.0, 1.0))
    if kind == "varying":  # κ' and τ' (and κ'') non-zero
        return tk.FrenetPath(
            point,
            tangent,
            normal,
            curvature=[rng.uniform(0.3, 1.0), rng.uniform(-1, 1), rng.uniform(-1, 1)],
            torsion=[rng.uniform(-1, 1), rng.uniform(-1, 1)],
        )
    if kind == "inflection":  # κ = 0, κ' ≠ 0, at P
        return tk.FrenetPath(
            point, tangent, normal, curvature=[0.0, rng.uniform(0.5, 1.5)], torsion=[rng.uniform(-0.5, 0.5)]
        )
    if kind == "line":
        return tk.Line(point, tangent)
    if kind == "parametric":  # a cubic-ish curve in a non-arc-length parameter, P at t = 0
        b = np.cross(tangent, normal)
        c1, c2, c3 = rng.uniform(0.5, 1.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4)

        def curve(t):
            return [
                point[i]
                + c1 * tangent[i] * (t + 0.3 * t * t)
                + c2 * normal[i] * t * t
                + c3 * b[i] * t * t * t
                + 0.1 * normal[i] * np.sin(2 * t) * t
                for i in range(3)
            ]

        return tk.ParametricPath(curve, (-0.5, 0.5))
    raise ValueError(kind)


def tracking_errors(chain: tk.Chain, result: tk.SpeedRatios, path: tk.Path, lams: np.ndarray) -> np.ndarray:
    """Distance from P(q(λ)) (Pinocchio forward kinematics) to the desired path, for each λ."""
    out = []
    for lam in lams:
        point = chain.position(result.joint_positions(lam))
        out.append(path.closest(point, s_guess=float(result.arc_length(lam))).distance)
    return np.array(out)


NOISE_FLOOR = 1e-13  # [m]: distances below this are dominated by rounding, not by the law


def error_slope(chain, result, path, sign: float = 1.0, s_max: float = 0.4, rate: float | None = None) -> float:
    """Log-log slope of the tracking error against |λ| at the smallest |λ| where the error is
    above the rounding floor: the fit uses the first 5 points of a geometric grid whose arc
    lengths |s'| λ span [1e-3, s_max] [m] and whose error exceeds NOISE_FLOOR. ``rate`` [m per unit λ]
    overrides |s'| (where s' = 0)."""
    rate = rate or max(abs(float(result.arc_length_rates[0])), 1e-3)
    kept_lam, kept_err = [], []
    for lam in sign * np.geomspace(1e-3, s_max, 30) / rate:
        err = tracking_errors(chain, result, path, np.array([lam]))[0]
        if err > NOISE_FLOOR:
            kept_lam.append(abs(lam))
            kept_err.append(err)
            if len(kept_lam) == 5:
                break
    if len(kept_lam) < 3:
        raise AssertionError(f"error below the floor {NOISE_FLOOR} m up to s = {s_max} m")
    return float(np.polyfit(np.log(kept_lam), np.log(kept_err), 1)[0])


def inverse_kinematics(chain: tk.Chain, target, q_guess, iterations: int = 60) -> np.ndarray:
    """Newton's method on the position (for placing a test's start pose on a path)."""
    q = np.asarray(q_guess, dtype=float)
    for _ in range(iterations):
        q = q + np.linalg.lstsq(chain.jacobian(q), target - chain.position(q), rcond=None)[0]
    assert np.linalg.norm(chain.position(q) - target) < 1e-12
    return q


def workspace_helix_start(chain: tk.Chain) -> tuple[tk.Helix, np.ndarray]:
    """A helix turn inside the 3R's workspace (vertical axis through (1.2, 0.3), radius 0.3 m,
    rise 0.05 m/rad; κ ≈ 3.2 m⁻¹) and a pose with P at its start."""
    helix = tk.Helix([1.2, 0.3, 0.4], 0.3, 0.05, axis=[0, 0, 1], start=[1, 0, 0])
    return helix, inverse_kinematics(chain, helix.position(0.0), np.radians([20, 10, 60]))


def assert_step_control(run: tk.TrackResult, steps: int, share: float = 0.15) -> None:
    """The error law chose the run's steps: about ``steps`` of them (within ``share``; the count
    measured when the test was written) and hardly any measured over the limit and halved
    (``run.retries`` at most 5 % of the steps, 1 at least). Every pose is under the limit with a
    broken step-size rule too — the measure-and-halve loop sees to that — but a prediction off by
    10x takes 1.4-3x the steps, and one 10x low, or always the largest step, halves about one
    step in two."""
    assert run.retries <= max(1.0, 0.05 * run.n_steps), f"{run.retries} retries: {run.summary()}"
    assert abs(run.n_steps - steps) <= share * steps, f"{run.n_steps} steps, not about {steps}: {run.summary()}"


# -- a planar 2R (tests/test_two_joints.py, the controller's compiled cycle) -------------------------
def planar_chain(tmp_path, rng, i: int) -> tk.Chain:
    """A planar 2R of random link offsets about a random common axis (P moves in a plane normal to it)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = " ".join(f"{v:.12g}" for v in axis)

    def offset():  # a link of 0.2-0.6 m across the axis, and some along it (which moves the plane)
        v = rng.normal(size=3)
        v -= (v @ axis) * axis
        v *= rng.uniform(0.2, 0.6) / np.linalg.norm(v)
        return " ".join(f"{x:.12g}" for x in v + rng.uniform(-0.3, 0.3) * axis)

    links, joints, parent = ["<link name='base'/>"], [], "base"
    for j in range(2):
        xyz = offset()
        links.append(f"<link name='l{j}'/>")
        joints.append(
            f"<joint name='j{j}' type='revolute'><parent link='{parent}'/><child link='l{j}'/>"
            f"<origin xyz='{xyz}' rpy='0 0 0'/><axis xyz='{a}'/>"
            "<limit lower='-10' upper='10' effort='1' velocity='1'/></joint>"
        )
        parent = f"l{j}"
    tip = offset()
    links.append("<link name='tip'/>")
    joints.append(
        f"<joint name='tip_fixed' type='fixed'><parent link='{parent}'/><child link='tip'/>"
        f"<origin xyz='{tip}' rpy='0 0 0'/></joint>"
    )
    path = tmp_path / f"planar_{i}.urdf"
    path.write_text("<robot name='planar'>" + "".join(links) + "".join(joints) + "</robot>")
    return tk.load_chain(path)


def regular_pose(chain, rng):
    """A pose whose Jacobian is well conditioned, its plane's unit normal, and P."""
    for _ in range(200):
        q = rng.uniform(-2.0, 2.0, 2)
        jac = chain.jacobian(q)
        sv = np.linalg.svd(jac, compute_uv=False)
        if sv[1] > 0.2 * sv[0] and sv[1] > 0.05:
            normal = np.cross(jac[:, 0], jac[:, 1])
            return q, normal / np.linalg.norm(normal), chain.position(q)
    raise AssertionError("no regular pose")


def in_plane_paths(point, normal, rng):
    t = np.cross(normal, rng.normal(size=3))
    t /= np.linalg.norm(t)
    inward = np.cross(normal, t)
    radius = rng.uniform(0.2, 0.6)
    return {
        "line": tk.Line(point, t, length=0.3),
        "circle": tk.Circle(point - radius * inward, radius, normal=normal, start=inward),
        "frenet": tk.FrenetPath(point, t, inward, [1.0 / radius, 0.3], [0.0]),
    }


def off_plane_paths(point, normal, rng):
    """Paths through P tangent to the plane that leave it: at order 2 (a circle tilted about its
    tangent) and at order 3 (a helix about the plane's normal: its torsion)."""
    t = np.cross(normal, rng.normal(size=3))
    t /= np.linalg.norm(t)
    inward = np.cross(normal, t)
    tilted = np.cos(0.4) * inward + np.sin(0.4) * normal
    return {
        "tilted circle": tk.Circle(point - 0.4 * tilted, 0.4, normal=np.cross(t, tilted), start=tilted),
        "helix": tk.Helix.from_frenet(point, t, inward, 2.0, 0.8),
    }


#: the arrays of a TrackResult, compared between the compiled and the Python route
TRACK_FIELDS = ("q", "points", "s", "errors", "leading", "lambdas", "ratios", "arc_length_rates", "max_ratios")


def both_routes(monkeypatch, *args, **kwargs):
    """tk.track(*args, **kwargs) by the compiled steps and by the Python route: (compiled run,
    Python run, counts), counts["compiled"] the steps the compiled kernel made and
    counts["fallback"] the times it handed a step back."""
    kernel = importlib.import_module("tracker.tracking._track_kernel")
    track_module = importlib.import_module("tracker.tracking.track")
    counts: collections.Counter = collections.Counter()
    original = kernel.run_steps

    def spy(*a):
        made, outcome = original(*a)
        counts["compiled"] += made
        counts["fallback"] += outcome == kernel.FALLBACK
        return made, outcome

    monkeypatch.setattr(kernel, "run_steps", spy)
    compiled = tk.track(*args, **kwargs)
    monkeypatch.setattr(kernel, "run_steps", original)
    monkeypatch.setattr(track_module, "COMPILED_STEPS", False)
    python = tk.track(*args, **kwargs)
    monkeypatch.setattr(track_module, "COMPILED_STEPS", True)
    return compiled, python, counts
