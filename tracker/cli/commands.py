"""The ``tracker`` command line: inspect a robot, solve speed ratios, track a path, replay it
in Meshcat, reproduce the paper.

SOURCE is a URDF file or an example-robot-data robot name; SPEC a path description
(:mod:`tracker.cli.spec`), e.g. ``"helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"``.
With six joints (``--joints`` with six names) the SPEC is a pose path, its tool law in
``tool=constant|frenet|turning(ωx,ωy,ωz)`` (:mod:`tracker.cli.pose`).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path as FilePath
from types import FrameType
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ChainLoadError, InvalidParameterError, TrackerError
from . import pose as cli_pose

if TYPE_CHECKING:  # for the annotations only (imported where they are used)
    from ..kinematics.chain import Chain
    from ..paths.base import Path
    from ..tracking.coordination import SpeedRatios
    from ..tracking.generated import GeneratedPath
    from ..tracking.result import TrackResult

# a command's chain and path: a Chain and a Path, or a PoseChain and a PosePath in pose mode (args.pose,
# which mypy cannot follow)
AnyChain = Any
AnyPath = Any

PAPER_PATH_SPEC = "helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# -- shared helpers ----------------------------------------------------------------------


def _chain(args: argparse.Namespace) -> AnyChain:
    """The tracked chain: a :class:`tracker.pose.PoseChain` in pose mode (:mod:`tracker.cli.pose`)."""
    if args.pose:
        return cli_pose.pose_chain(args)
    from ..exceptions import JointSelectionError
    from ..kinematics.loading import load_chain

    try:
        return load_chain(args.source, joints=args.joints, frame=args.frame, offset=args.offset)
    except JointSelectionError as e:
        if args.joints is None and f"has {cli_pose.POSE_JOINTS} movable joints" in str(e):
            raise JointSelectionError(f"{e}; or all six for a pose path: {cli_pose.POSE_HINT}", list(e.valid)) from e
        raise


def _q0(args: argparse.Namespace, chain: AnyChain) -> np.ndarray:
    if args.q0 is None:
        return chain.reference_coordinates()
    q = np.asarray(args.q0, dtype=float)
    if args.degrees and len(q) == chain.n_joints:  # prismatic coordinates stay in metres
        q = np.where([j.kind == "prismatic" for j in chain.joints], q, np.radians(q))
    return chain.check_q(q, "--q0")


def _path(args: argparse.Namespace, chain: AnyChain, q0: ArrayLike) -> AnyPath:
    """The desired path through P at q0: a :class:`tracker.pose.PosePath` in pose mode."""
    if args.pose:
        return cli_pose.pose_path(args, chain, q0)
    from . import spec

    return spec.build(args.path, chain.position(q0))


def _add_chain_args(p: argparse.ArgumentParser, path_required: bool = True) -> None:
    p.add_argument("source", help="URDF file or example-robot-data robot name")
    p.add_argument(
        "--joints",
        nargs="+",
        help="the 3 (or 2) joints that move, or 6 for a pose path (the SPEC's tool=); default: all when 2 or 3, "
        "or 6 with a tool= SPEC",
    )
    p.add_argument("--frame", help="frame whose origin is P (with six joints: whose pose) (default: the chain's tip)")
    p.add_argument("--offset", nargs=3, type=float, metavar=("X", "Y", "Z"), help="P as a point of the frame [m]")
    p.add_argument("--q0", nargs="+", type=float, help="start pose, one number per joint, root to tip")
    p.add_argument("--degrees", action="store_true", help="--q0 angles in degrees (prismatic stay in m)")
    p.add_argument(
        "--path", required=path_required, metavar="SPEC", help="desired path through P (see tracker.cli.spec)"
    )
    p.add_argument("--order", type=int, default=3, help="order of coordination (default 3)")
    p.add_argument("--leading", help="leading joint (default: the one that moves fastest along the path)")


# -- subcommands -------------------------------------------------------------------------

_LISTED = 40  # chains (and frames) shown without --all


def _cmd_inspect(args: argparse.Namespace) -> int:
    """Joints and frames as the URDF states them, then the joint triples (or pairs) on one branch
    of the kinematic tree that make a full-rank chain for its end
    (:func:`tracker.kinematics.inspection.inspect_robot` reads them)."""
    from ..kinematics.inspection import inspect_robot

    robot = inspect_robot(args.source)
    print(f"{robot.name}: {robot.urdf}")
    rows = []
    for joint in robot.joints:
        axis = "" if joint.axis is None else np.array2string(joint.axis, precision=3)
        lim = ""
        if joint.limits is not None:
            lo, hi = joint.limits
            lim = f"[{lo:.4g}, {hi:.4g}]" + (" (none)" if lo >= hi else "")
        rows.append((joint.name, joint.kind, axis, lim, f"{joint.parent} -> {joint.child}"))
    header = ("joint", "type", "axis", "limits", "parent -> child")
    widths = [max(len(r[c]) for r in [*rows, header]) + 2 for c in range(4)]
    for row in [header, *rows]:
        print("".join(f"{cell:<{w}}" for cell, w in zip(row[:4], widths, strict=False)) + row[4])
    links = robot.links
    shown = links if args.all or len(links) <= _LISTED else links[:_LISTED]
    more = f", ... and {len(links) - len(shown)} more (--all lists them)" if len(shown) < len(links) else ""
    print(f"\nlinks (frames): {', '.join(shown)}{more}")
    chains = robot.chains
    print("\nnon-redundant regional chains (joints -> default tracked frame):")
    listed = chains if args.all else chains[:_LISTED]
    width = max((len(", ".join(c)) for c, _ in listed), default=0)
    for combo, frame in listed:
        print(f"  {', '.join(combo):<{width}} -> {frame}")
    if not chains:
        print(
            "  none: no 3 (or 2) movable joints on one branch move its end with full rank "
            "(try --frame/--offset with tracker ratios)"
        )
    elif len(listed) < len(chains):
        print(f"  ... and {len(chains) - len(listed)} more (tracker inspect {args.source} --all lists them)")
    if robot.pose_chains:  # what --joints with six names and a SPEC with tool= track (tracker.pose)
        print("\nsix-joint pose chains (position and orientation: --joints with these six, a SPEC with tool=):")
        listed = robot.pose_chains if args.all else robot.pose_chains[:_LISTED]
        for combo, frame in listed:
            print(f"  {' '.join(combo)}  (frame {frame})")
        if len(listed) < len(robot.pose_chains):
            rest = len(robot.pose_chains) - len(listed)
            print(f"  ... and {rest} more (tracker inspect {args.source} --all lists them)")
    return 0


def _json_safe(value: object, where: str, reasons: dict[str, str]) -> Any:
    """``value`` with every non-finite number replaced by None (JSON has no Infinity or NaN: a
    strict parser refuses them), and why recorded in ``reasons[where]``."""
    if isinstance(value, dict):
        return {k: _json_safe(v, f"{where}.{k}" if where else k, reasons) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v, f"{where}[{i}]", reasons) for i, v in enumerate(value)]
    if isinstance(value, (float, np.floating)) and not np.isfinite(value):
        reasons[where] = f"{float(value)}: {_NON_FINITE.get(where, 'not a finite number')}"
        return None
    return value


_NON_FINITE = {"condition": "the coordination matrix is singular at this pose (see warning)"}


def _ratios_json(result: SpeedRatios) -> dict[str, Any]:
    """The ratios as strict JSON: a non-finite number is null, its reason under "null_reasons"."""
    reasons: dict = {}
    data = _json_safe(_ratios_fields(result), "", reasons)
    data["null_reasons"] = reasons
    return data


def _ratios_fields(result: SpeedRatios) -> dict[str, Any]:
    return {
        "joint_names": result.joint_names,
        "leading": result.leading,
        "q0": result.q0.tolist(),
        "s": result.s,
        "order": result.order,
        "ratios": {n: row.tolist() for n, row in zip(result.joint_names, result.ratios, strict=False)},
        "arc_length_rates": result.arc_length_rates.tolist(),
        "residual": result.residual,
        "condition": result.condition,
        "rank": result.rank,
        "warning": result.warning,
    }


def _leading_reason(args: argparse.Namespace, chain: AnyChain, result: SpeedRatios) -> str:
    """Why ``result.leading`` leads: --leading, or the default choice (:mod:`tracker.tracking.leading`), and
    how to lead with another; on the paper's robot, which joint its table (and `tracker demo`) uses."""
    from .. import paper
    from ..kinematics.bundled import bundled_urdf

    if args.leading is not None:
        return "--leading"
    if result.singular:
        why = "the default at this singular pose: a joint whose coordination equations stay solvable"
    else:
        why = (
            "the default: the joint that moves fastest along the path (the largest coordination "
            "determinant), so every other first-order ratio is at most 1"
        )
    how = "; --leading NAME leads with another"
    paper_robot = bundled_urdf("spatial_3r")
    on_paper_robot = paper_robot is not None and os.path.realpath(chain.urdf_path) == os.path.realpath(paper_robot)
    if on_paper_robot and result.leading != paper.LEADING:
        how += f" (the paper's table and `tracker demo` use {paper.LEADING}: --leading {paper.LEADING})"
    return why + how


def _cmd_ratios(args: argparse.Namespace) -> int:
    from ..tracking.coordination import speed_ratios

    chain = _chain(args)
    q0 = _q0(args, chain)
    path = _path(args, chain, q0)
    result: Any  # a SpeedRatios; a PoseSpeedRatios (its angle residuals) in pose mode
    if args.pose:
        result = cli_pose.ratios(args, chain, q0, path)
    else:
        result = speed_ratios(chain, q0, path, args.order, leading=args.leading)
    if args.json:
        data = _ratios_json(result) | {"leading_reason": _leading_reason(args, chain, result)}
        if args.pose:
            data |= _json_safe(cli_pose.ratio_fields(result), "", data["null_reasons"])
            data["tool"] = cli_pose.law_name(path)
        print(json.dumps(data, indent=2, allow_nan=False))
        return 0
    if args.pose:
        print(f"pose path: {type(path.path).__name__}, tool {cli_pose.law_name(path)}")
    print(f"lead: {result.leading} ({_leading_reason(args, chain, result)})")
    print(result.table())
    angle = f", angle residual {result.angle_residual:.1e} rad" if args.pose else ""
    print(f"\nresidual {result.residual:.1e} m{angle}, condition number {result.condition:.3g}")
    if result.warning:
        print(f"warning: {result.warning}")
    return 0


class _ProgressBar:
    """A tqdm bar on stderr, opened at the first update (so bad input prints no empty bar)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.bar: Any = None  # tqdm's, once opened

    def update(self, done: float, total: float) -> None:
        if self.bar is None and not sys.stderr.isatty():  # a log or a pipe gets no bar, only the result
            return
        if self.bar is None:
            try:
                from tqdm import tqdm
            except ImportError:  # the bar is a nicety: run without it
                return
            self.bar = tqdm(total=1000, desc=self.label, unit="‰", file=sys.stderr, leave=False, mininterval=0.2)
        self.bar.n = int(1000 * done / total) if total else 0
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _track(args: argparse.Namespace, chain: AnyChain, q0: ArrayLike, path: AnyPath) -> TrackResult:
    from ..tracking.track import track

    bar = None if getattr(args, "quiet", False) else _ProgressBar("tracking")
    try:
        if args.pose:
            return cli_pose.track(args, chain, q0, path, progress=bar.update if bar else None)
        return track(
            chain,
            q0,
            path,
            args.order,
            step=args.step,
            error_limit=args.error_limit,
            length=args.length,
            leading=args.leading,
            s_start=args.s_start,
            progress=bar.update if bar else None,
            stream=getattr(args, "stream", None),
        )
    finally:
        if bar is not None:
            bar.close()


def _add_track_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--step",
        type=float,
        default=None,
        help="fixed step of the leading joint [rad or m] (default: each step chosen from the error law)",
    )
    p.add_argument("--error-limit", type=float, default=1e-3, help="largest distance from the path [m]")
    p.add_argument(
        "--angle-limit",
        type=float,
        default=cli_pose.DEFAULT_ANGLE_LIMIT,
        help=f"six joints: largest angle from the path's orientation [rad] (default {cli_pose.DEFAULT_ANGLE_LIMIT:g})",
    )
    p.add_argument("--length", type=float, help="arc length to track [m] (default: to the path's end)")
    p.add_argument(
        "--s-start",
        type=float,
        metavar="S",
        help="arc length [m] where the run starts, a guess of P's closest point (default: the closest point; "
        "a closed curve started at its junction starts at its beginning)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


EXIT_STATUS = """exit status:
  0    done: the run (if any) covered the length asked (--length, else the path's end)
  1    a fixed --step would have broken the error limit (or the angle limit, six joints) (stop
       reason "error limit"; not saved)
  2    bad input, or any other error (one line on stderr)
  3    the run stopped short of the length asked (stop reason "joint limit", "unreachable" or
       "max steps"): it kept the error limit and is still saved (--out) or shown (view)
  130  Ctrl-C (also a run stopped by it)
  141  stdout closed early (`tracker demo | head`)"""
SHORT = 3  # exit status of a run that stopped short of the length asked


def _short_of_length(run: TrackResult, path: AnyPath, args: argparse.Namespace) -> int:
    """0 when ``run`` reached the length asked; else one line on stderr saying how far it got and
    why, and the exit status: :data:`SHORT`, or 130 when Ctrl-C stopped it."""
    if run.stop_reason in ("end of path", "error limit"):
        return 0
    if args.length is not None:
        of = f" of the {args.length:.4g} m asked"
    else:  # to the path's end
        rest = abs(path.s_range[1] - float(run.s[0]))
        of = f" of the {rest:.4g} m to the path's end" if np.isfinite(rest) else ""
    print(
        f"tracker: stopped short: covered {run.arc_length:.4g} m{of} ({run.stop_reason}"
        + (f": {run.message}" if run.message else "")
        + f"); exit status {130 if run.stop_reason == 'interrupted' else SHORT}",
        file=sys.stderr,
    )
    return 130 if run.stop_reason == "interrupted" else SHORT


def _cmd_track(args: argparse.Namespace) -> int:
    chain = _chain(args)
    q0 = _q0(args, chain)
    path = _path(args, chain, q0)
    run = _track(args, chain, q0, path)
    if args.pose:
        print(f"pose path: {type(path.path).__name__}, tool {cli_pose.law_name(path)}")
    print(run.summary())
    for w in run.warnings[:3]:
        print(f"warning: {w}")
    if run.stop_reason == "error limit":  # a fixed step that would have broken a limit: never a plain success
        unsaved = f"; the run was not saved to {args.out}" if args.out else ""
        print(f"tracker: error: {run.message}{unsaved}", file=sys.stderr)
        return 1  # a failed run never replaces the file --out names (a good run, maybe)
    if args.out:
        run.save(args.out)
        print(f"saved {args.out}")
    return _short_of_length(run, path, args)


def _generated_paths(
    chain: Chain, q0: ArrayLike, path: Path, order: int, leading: str | int | None
) -> dict[int, GeneratedPath]:
    """The generated paths of orders 1..order over their meaningful λ range (tracker.tracking.generated)."""
    from ..tracking.generated import generated_paths

    return generated_paths(chain, q0, path, range(1, order + 1), leading=leading)


def _progress_line(label: str) -> Callable[[str | None], None]:
    """A callable that shows one line of progress on stderr (rewritten in place on a terminal,
    one line per step in a log); ``None`` ends it."""
    tty = sys.stderr.isatty()
    state = {"open": False}

    def say(text: str | None) -> None:
        if text is None:
            if state["open"] and tty:
                print("\r\033[K", end="", file=sys.stderr, flush=True)
            state["open"] = False
            return
        line = f"{label}: {text}"
        if tty:
            print(f"\r\033[K{line[:200]}", end="", file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)
        state["open"] = True

    return say


def _cmd_view(args: argparse.Namespace) -> int:
    from ..tracking.track import TrackResult
    from ..viewer import view

    chain = _chain(args)
    q0 = _q0(args, chain)
    path = _path(args, chain, q0)
    run = None
    if args.run:
        run = cli_pose.load_run(args.run) if args.pose else TrackResult.load(args.run)
        _check_run_joints(run, chain, args.run)
        q0 = run.q[0]
        if args.pose:  # the tool law through the run's start pose
            path = _path(args, chain, q0)
    elif args.length:
        run = _track(args, chain, q0, path)
    short = _short_of_length(run, path, args) if run is not None and not args.run else 0
    if args.pose:
        generated = cli_pose.pose_generated_paths(args, chain, q0, path)
        pose_path, path, chain = path, path.path, chain.chain
    else:
        generated, pose_path = _generated_paths(chain, q0, path, args.order, args.leading), None
    t, n, _ = path.frenet(path.closest(chain.position(q0)).s)
    say = _progress_line("tracker view")
    scene = view.replay(
        chain,
        path,
        q0,
        generated,
        run=run,
        frenet=(chain.position(q0), t, n),
        robot=not args.no_robot,
        progress=say,
        pose_path=pose_path,
    )
    if args.html:
        say(f"writing {args.html}")
        written = scene.save_html(args.html)
        say(None)
        print(f"wrote {args.html} ({os.path.getsize(written) / 1e6:.1f} MB)")
        return short
    say(None)
    print(f"Meshcat viewer: {scene.url}  (Ctrl-C to stop)")
    print("legend: " + ", ".join(f"{label} #{color:06x}" for label, color in scene.legend))
    try:
        while True:
            import time

            time.sleep(1.0)
    except KeyboardInterrupt:
        return short


def _check_run_joints(run: TrackResult, chain: AnyChain, file: object) -> None:
    """A --run of this chain's joints (a point run shown on six joints, or another robot's, is refused)."""
    from ..exceptions import RunFileError

    if list(run.joint_names) != list(chain.joint_names):
        raise RunFileError(
            f"--run {file} moves the joints {run.joint_names}, the chain has {chain.joint_names}: give the run's "
            "--joints (and SOURCE)",
            str(file),
        )


REPRODUCE_FILES = ("fig2_generated_paths.png", "fig3_tracking_error.png", "fig3_tracking_error.npz")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """The table, then the three files, written together (:func:`tracker.files.atomic_write_all`):
    each atomically, and none replaced unless all could be written."""
    from .. import paper
    from ..exceptions import OutputFileError
    from ..files import atomic_write_all
    from ..paper import figures as plots

    out = FilePath(args.out)
    print(paper.comparison_table(paper.paper_ratios(args.order)))
    data: dict[str, Any] = paper.figure_data(step_degrees=args.step_degrees)  # its arrays, and edge_s (a float)
    data["edge_s"] = paper.workspace_edge()  # where the helix leaves the 3R's reach (Fig. 3)
    helix = paper.paper_helix(paper.paper_chain())
    arrays = {k: v for k, v in data.items() if not k.startswith("points")}
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputFileError(f"--out folder {out} cannot be created: {e.strerror or e}", str(out)) from e
    fig2, fig3, npz = atomic_write_all(
        [
            (out / REPRODUCE_FILES[0], lambda handle: plots.figure2(data, helix, handle)),
            (out / REPRODUCE_FILES[1], lambda handle: plots.figure3(data, handle)),
            (out / REPRODUCE_FILES[2], lambda handle: np.savez(handle, **arrays)),
        ],
        "--out file",
    )
    print(f"\nwrote {fig2}, {fig3} and {npz}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .. import paper
    from ..tracking.track import track

    result = paper.paper_ratios(args.order)
    print('The paper\'s example: the bundled spatial 3R (load_chain("spatial_3r")), ν0 = 40°, λ0 = 10°, μ0 = 70°,')
    print("helix κ = τ = 1/2, leading joint λ = joint2.\n")
    print(paper.comparison_table(result))
    print(f"\ncoordination residual {result.residual:.1e} m, condition number {result.condition:.2f}")
    chain = paper.paper_chain()
    print("\nTracking 0.5 m of the helix from there (steps from the error law, error limit 1 mm):")
    for order in (1, 2, 3):
        run = track(chain, paper.paper_q0(), paper.paper_helix(chain), order, error_limit=1e-3, length=0.5)
        print(f"  order {order}: {run.summary()}")
    return 0


_RAW = argparse.RawDescriptionHelpFormatter


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tracker", description=__doc__, epilog=EXIT_STATUS, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("inspect", help="joints, frames and the joint triples that can track")
    p.add_argument("source", help="URDF file, bundled robot or example-robot-data robot name")
    p.add_argument("--all", action="store_true", help="list every frame and chain (default: the first 40)")
    p.set_defaults(handler=_cmd_inspect)

    p = sub.add_parser("ratios", help="speed ratios of any order at a pose")
    _add_chain_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_ratios)

    p = sub.add_parser("track", help="track a path with correction", epilog=EXIT_STATUS, formatter_class=_RAW)
    _add_chain_args(p)
    _add_track_args(p)
    p.add_argument("--out", help="save the run (.npz, written atomically)")
    p.add_argument(
        "--stream",
        metavar="FOLDER",
        help="write the run's poses and steps to .npy files in FOLDER as they are made (q.npy, points.npy, ...): "
        "a long run holds a few thousand steps in memory, not all of them",
    )
    p.set_defaults(handler=_cmd_track)

    view_help = "replay in Meshcat (or --html FILE for a self-contained page)"
    p = sub.add_parser("view", help=view_help, epilog=EXIT_STATUS, formatter_class=_RAW)
    _add_chain_args(p)
    _add_track_args(p)
    p.add_argument("--run", help="a saved run (.npz) to animate; else --length tracks a fresh one")
    p.add_argument("--html", help="write a static page instead of serving")
    p.add_argument("--no-robot", action="store_true", help="the paths alone: no meshes embedded or loaded")
    p.set_defaults(handler=_cmd_view)

    p = sub.add_parser("reproduce", help="the paper's table, Fig. 2 and Fig. 3 (PNG)")
    p.add_argument("--out", default="paper_figures", help="output folder (default paper_figures)")
    p.add_argument("--order", type=int, default=6, help="highest order in the table (default 6)")
    p.add_argument("--step-degrees", type=float, default=1e-3, help="λ sampling for the figures (default 1e-3°)")
    p.set_defaults(handler=_cmd_reproduce)

    p = sub.add_parser("demo", help="the paper's ratio table and a short tracked run")
    p.add_argument("--order", type=int, default=6, help="highest order (default 6)")
    p.set_defaults(handler=_cmd_demo)
    return parser


# -- argument checks before any work ------------------------------------------------------

STEP_DEGREES_RANGE = (1e-4, 10.0)  # [deg] reproduce's λ sampling: 1.1 million to 11 samples per order


def _number(
    value: Any, option: str, unit: str, low: float | None = 0.0, high: float | None = None, open_low: bool = True
) -> None:
    if value is None:
        return
    low_ok = low is None or (value > low if open_low else value >= low)
    if not (np.isfinite(value) and low_ok and (high is None or value <= high)):
        bounds = f" {'>' if open_low else '>='} {low:g}" if low is not None else ""
        if high is not None:
            bounds += f" and <= {high:g}"
        err = InvalidParameterError(f"{option} must be a finite number{bounds} [{unit}], got {value!r}")
        err.value = value
        raise err


def _check_args(args: argparse.Namespace) -> None:
    """Every number and output path checked before a chain is loaded or a run computed, so a bad
    argument costs nothing and a finished run is never lost to an unwritable file."""
    from ..checks import check_order
    from ..files import check_not_input, check_output_folder, check_output_path

    if getattr(args, "source", None) is not None:
        _check_source(args.source)
    if getattr(args, "order", None) is not None:
        try:
            check_order(args.order)
        except TrackerError as e:
            raise type(e)(f"--order: {e}") from None
    for option in ("q0", "offset"):
        values = getattr(args, option, None)
        if values is not None and not np.all(np.isfinite(values)):
            raise InvalidParameterError(f"--{option.replace('_', '-')} must be finite numbers, got {values}")
    _number(getattr(args, "step", None), "--step", "rad or m")
    _number(getattr(args, "error_limit", None), "--error-limit", "m")
    _number(getattr(args, "angle_limit", None), "--angle-limit", "rad")
    args.pose = cli_pose.is_pose(args)
    _number(getattr(args, "length", None), "--length", "m")
    _number(getattr(args, "s_start", None), "--s-start", "m", low=None)
    if args.command == "reproduce":
        _number(args.step_degrees, "--step-degrees", "deg", *STEP_DEGREES_RANGE, open_low=False)
        folder = check_output_folder(args.out, "--out folder")
        if folder.is_dir():  # its files too: no link, device, pipe or read-only file among them
            for name in REPRODUCE_FILES:
                check_output_path(folder / name, "--out file")
    inputs = _input_files(args)
    if args.command == "track" and args.out is not None:
        check_output_path(args.out, "--out file")
        check_not_input(args.out, inputs, "--out file")
    if args.command == "track" and args.stream is not None:
        if args.pose:
            raise InvalidParameterError("--stream writes a point run's steps; a six-joint run is held in memory")
        from ..tracking.track import STREAM_FILES

        folder = check_output_folder(args.stream, "--stream folder")
        for name in STREAM_FILES if folder.is_dir() else ():  # no link, device, pipe, read-only file or input
            check_output_path(folder / name, "--stream file")
            check_not_input(folder / name, inputs, "--stream file")
    if args.command == "view":
        if args.html is not None:
            check_output_path(args.html, "--html page")
            check_not_input(args.html, inputs, "--html page")
        if args.run is not None:
            _check_run_file(args.run)


def _input_files(args: argparse.Namespace) -> dict[str, str]:
    """The files a command reads, {description: name}: SOURCE (a URDF file), the SPEC's .json file
    and spline points file, and view's --run."""
    from .spec import input_files

    files = {}
    if getattr(args, "source", None) is not None and os.path.isfile(args.source):
        files["SOURCE"] = args.source
    if getattr(args, "path", None) is not None:
        files.update(input_files(args.path))
    if getattr(args, "run", None) is not None:
        files["the --run file"] = args.run
    return files


def _check_source(source: str) -> None:
    """A SOURCE the file system can look up (not too long, no NUL), before any subcommand does."""
    from ..kinematics.loading import MAX_SOURCE_CHARS

    if len(source) > MAX_SOURCE_CHARS or "\0" in source:
        raise ChainLoadError(
            f"SOURCE has {len(source)} characters (or a NUL); a URDF file name or robot name "
            f"has at most {MAX_SOURCE_CHARS}"
        )
    try:
        os.stat(source)
    except FileNotFoundError:
        pass  # a robot name, or a missing file: the subcommand says which
    except OSError as e:  # a name too long for the file system, a loop of links
        raise ChainLoadError(f"SOURCE {source[:200]!r} cannot be looked up: {e.strerror or e}") from e


def _check_run_file(path: str) -> None:
    """A saved run (.npz from `tracker track --out`) that TrackResult.load reads (RunFileError)."""
    from ..exceptions import RunFileError
    from ..tracking.result import TrackResult

    try:
        TrackResult.load(path)
    except RunFileError as e:
        raise RunFileError(f"--run: {e}", e.path) from e


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return text if len(text) <= 2000 else text[:2000] + " ..."


def _quiet_libraries() -> None:
    """Only our own words on stderr: yourdfpy's log lines ("Using different parsing approach.")
    are dropped; numpy's RuntimeWarnings are silenced by the caller (a NaN result is refused by
    the library itself, in words)."""
    logging.getLogger("yourdfpy").setLevel(logging.CRITICAL + 1)  # and its module loggers (yourdfpy.urdf)


def _stdout_gone() -> int:
    """stdout closed by the reader (`tracker demo | head`): stop quietly, as Unix tools do."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 141  # 128 + SIGPIPE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (:data:`EXIT_STATUS`): 0, 1 for a fixed step
    over the error limit, 2 for bad input or any TrackerError (one line on stderr), 3 for a run
    that stopped short of the length asked, 130 on Ctrl-C, 141 when stdout is closed early."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2, already one line)
        return e.code if isinstance(e.code, int) else 2
    _quiet_libraries()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            _check_args(args)
            code = args.handler(args)
        sys.stdout.flush()
        return code
    except (TrackerError, ImportError) as e:
        print(f"tracker: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return _stdout_gone()
    except KeyboardInterrupt:
        previous = _ignore_sigint()  # a second Ctrl-C while we finish is ignored
        try:
            print("tracker: interrupted", file=sys.stderr)
        except (BrokenPipeError, OSError):
            pass
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        return 130


def _ignore_sigint() -> Callable[[int, FrameType | None], Any] | int | None:
    try:
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not in the main thread
        return None
