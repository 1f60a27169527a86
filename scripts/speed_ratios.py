#!/usr/bin/env python3
"""1. Speed ratios of any order for a chain loaded from a URDF, on a helix through its tip.

python scripts/speed_ratios.py spatial_3r --q0 40 10 70 --order 6 --leading joint2
"""

import argparse

import numpy as np

import tracker as tk


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "urdf",
        nargs="?",
        default="spatial_3r",
        help="URDF file, bundled robot or example-robot-data name (default: the bundled spatial_3r)",
    )
    parser.add_argument("--joints", nargs="+", help="the 3 joints that move (default: all, when there are 3)")
    parser.add_argument("--q0", nargs="+", type=float, default=[40, 10, 70], help="start pose [deg]")
    parser.add_argument("--order", type=int, default=6)
    parser.add_argument("--leading", help="leading joint (the paper's: joint2); default: farthest from a dwell")
    args = parser.parse_args(argv)

    chain = tk.load_chain(args.urdf, joints=args.joints)
    q0 = np.radians(args.q0)
    tangent, normal = np.array([0, 1, 1]) / np.sqrt(2), np.array([-1.0, 0, 0])
    helix = tk.Helix.from_frenet(chain.position(q0), tangent, normal, curvature=0.5, torsion=0.5)
    result = tk.speed_ratios(chain, q0, helix, args.order, leading=args.leading)
    print(chain)
    print(result.table())
    print(f"residual {result.residual:.1e} m, condition {result.condition:.3g}")


if __name__ == "__main__":
    main()
