#!/usr/bin/env python3
"""A disc sweeping across a corridor, with and without the timed way past it.

The robot (XQ-5, 0.4 m/s) drives 10 m along a walled corridor; one disc (radius 0.3 m) at
x = 7 m sweeps from wall to wall at each ``--speeds`` value, from two starting heights. Each
scenario runs with the default tracker and with ``passage_horizon`` 0 (no timed way) in the
ROS-free simulator; the table gives reached, contacts and the travel time.

    python scripts/bench_wiper.py [--width 2.9] [--speeds 0.3 0.4 0.5 0.6] [--timeout 120]
"""
from __future__ import annotations

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fusion_nav.cli.args import StrictParser, bounded, positive, run_main  # noqa: E402

PROG = 'bench_wiper.py'
RES = 0.05
LENGTH = 14.0


def corridor(width: float):
    """A walled corridor (GridMap) of free ``width`` [m] between walls two cells thick."""
    import numpy as np

    from fusion_nav.core.maps.grid import GridMap
    data = np.zeros((int(round((width + 4 * RES) / RES)), int(round(LENGTH / RES))), np.int8)
    data[:2] = data[-2:] = 100
    data[:, :2] = data[:, -2:] = 100
    return GridMap(data, RES)


def main(argv: list[str] | None = None) -> int:
    p = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument('--width', type=bounded(1.5, 6.0, unit='m'), default=2.9,
                   help='free width [m] (1.5-6)')
    p.add_argument('--speeds', type=positive(2.0, 'm/s'), nargs='+',
                   default=[0.3, 0.4, 0.5, 0.6], help="the disc's speeds [m/s]")
    p.add_argument('--timeout', type=positive(600.0, 's'), default=120.0,
                   help='simulated seconds a run')
    args = p.parse_args(argv)
    if len(args.speeds) > 20:
        p.error(f'--speeds: {len(args.speeds)} values, the cap is 20')
    # the simulator (numba) only once the arguments are good
    from fusion_nav.core import run_navigation
    from fusion_nav.core.navigation.config import TrackerConfig
    from fusion_nav.core.sim.world import MovingObstacle
    grid = corridor(args.width)
    mid = args.width / 2 + 2 * RES
    print(f'corridor {LENGTH:g} x {args.width:g} m, start (2, {mid:.2f}), goal (12, {mid:.2f})')
    print(f'{"speed":>6} {"y0":>5} | {"timed way":^22} | {"without":^22}')
    totals = {True: [0, 0], False: [0, 0]}
    for speed in args.speeds:
        for y0 in (0.5, 1.0):
            cells = []
            for timed in (True, False):
                cfg = TrackerConfig() if timed else TrackerConfig(passage_horizon=0.0)
                r = run_navigation(grid, (2.0, mid, 0.0), (12.0, mid), seed=0,
                                   moving=[MovingObstacle(7.0, y0, 0.3, 0.0, speed)],
                                   timeout_s=args.timeout, tracker_cfg=cfg)
                totals[timed][0] += r.reached and r.collisions == 0
                totals[timed][1] += r.collisions > 0
                cells.append(f'{"reached" if r.reached else "not"} c{r.collisions} '
                             f'{r.travel_time_s:6.1f} s')
            print(f'{speed:6.2f} {y0:5.2f} | {cells[0]:^22} | {cells[1]:^22}', flush=True)
    n = 2 * len(args.speeds)
    print(f'reached without contact: timed way {totals[True][0]}/{n} '
          f'(runs with contact {totals[True][1]}), without {totals[False][0]}/{n} '
          f'(runs with contact {totals[False][1]})')
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
