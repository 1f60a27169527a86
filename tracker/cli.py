"""The ``tracker`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .exceptions import TrackerError


def _cmd_demo(args) -> int:
    from . import paper

    result = paper.paper_ratios(args.order)
    print("The paper's example: spatial 3R (robots/spatial_3r.urdf), ν0 = 40°, λ0 = 10°, μ0 = 70°,")
    print("helix κ = τ = 1/2, leading joint λ = joint2.\n")
    print(paper.comparison_table(result))
    print(f"\ncoordination residual {result.residual:.1e} m, condition number {result.condition:.2f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tracker", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="the paper's ratio table from the bundled 3R URDF")
    demo.add_argument("--order", type=int, default=6, help="highest order (default 6)")
    demo.set_defaults(run=_cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except TrackerError as e:
        print(f"tracker: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
