#!/usr/bin/env python3
"""3. Replay a tracked helix in Meshcat: robot meshes, desired and generated paths, the Frenet
trihedron at P, the motion animated. Prints the viewer URL, or writes a page with --html.

    python scripts/view_in_meshcat.py spatial_3r --html scene.html
"""

import argparse
import time

import numpy as np

import tracker as tk
from tracker.tracking.generated import generated_paths
from tracker.viewer import view


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "urdf",
        nargs="?",
        default="spatial_3r",
        help="URDF file, bundled robot or example-robot-data name (default: the bundled spatial_3r)",
    )
    parser.add_argument("--joints", nargs="+")
    parser.add_argument("--q0", nargs="+", type=float, default=[40, 10, 70], help="start pose [deg]")
    parser.add_argument("--order", type=int, default=3)
    parser.add_argument("--html", help="write a self-contained page instead of serving")
    args = parser.parse_args(argv)

    chain = tk.load_chain(args.urdf, joints=args.joints)
    q0 = np.radians(args.q0)
    point = chain.position(q0)
    tangent, normal = np.array([0, 1, 1]) / np.sqrt(2), np.array([-1.0, 0, 0])
    helix = tk.Helix.from_frenet(point, tangent, normal, curvature=0.5, torsion=0.5)
    generated = generated_paths(chain, q0, helix, range(1, args.order + 1))  # each over its meaningful λ range
    run = tk.track(chain, q0, helix, order=args.order, step=0.01, error_limit=1e-3, length=0.4)
    scene = view.replay(chain, helix, q0, generated, run=run, frenet=(point, tangent, normal))
    if args.html:
        scene.save_html(args.html)
        print(f"wrote {args.html}")
        return
    print(f"Meshcat viewer: {scene.url}  (Ctrl-C to stop)")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
