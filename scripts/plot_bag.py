#!/usr/bin/env python3
"""Draw a recorded fusion_nav run (a rosbag2 from --record) as a top view PNG.

    python scripts/plot_bag.py BAG OUT.png [--at SECONDS]
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.cli.args import StrictParser, bounded, fail, run_main  # noqa: E402

PROG = 'plot_bag.py'


def main(argv=None) -> int:
    ap = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument('bag')
    ap.add_argument('out')
    ap.add_argument('--at', type=bounded(0.0, unit='s'), default=None,
                    help='simulated time [s] (default: middle)')
    args = ap.parse_args(argv)
    if not (Path(args.bag) / 'metadata.yaml').is_file():
        return fail(PROG, f'{args.bag} is not a rosbag2 directory (no metadata.yaml)')
    from fusion_nav.bag.view import render
    s = render(args.bag, args.out, args.at)
    print(f'wrote {args.out} (t = {s["t"]:.1f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
