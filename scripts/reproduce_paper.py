#!/usr/bin/env python3
"""4. The paper's results from the bundled 3R: the ratio table beside the paper's values, and
Figs. 2 and 3 as PNG files (with the data of Fig. 3 beside them).

    python scripts/reproduce_paper.py --out paper_figures
"""

import argparse

from tracker.cli import commands as cli


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="paper_figures")
    parser.add_argument("--step-degrees", type=float, default=1e-3, help="λ sampling of the figures [deg]")
    args = parser.parse_args(argv)
    raise SystemExit(cli.main(["reproduce", "--out", args.out, "--step-degrees", str(args.step_degrees)]))


if __name__ == "__main__":
    main()
