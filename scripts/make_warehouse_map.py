#!/usr/bin/env python3
"""Write ``maps/warehouse.yaml`` + ``.pgm``: a 100 m x 60 m warehouse at 0.05 m \
(2000 x 1200 cells).

The project's large map for realistic planner timing. Layout (metres, origin at the lower-left
outer corner, x to the right, y up):

* outer walls 0.3 m thick;
* a loading dock on the left (x 0.3-12 m) with pillars and seeded random pallets;
* a rack area (x 14-86 m, y 4-41 m): seven double rack rows 2.4 m deep along x, separated by
  3.2 m aisles and cut by three 4 m cross aisles (x 30-34, 50-54, 68-72);
* a 4 m main corridor above the racks (y 44-48);
* a row of five offices along the top right (x 60-99.7 m, y 48.5-59.7 m), each with a 1.2 m door
  to the corridor; meeting rooms on the top left (x 0.3-40 m) with pillars in front;
* an open storage zone on the right (x 88-99.7 m, y 0.3-42 m) with pillars and pallets.

Everything is deterministic (seed 7). The script checks that the start and the goal are
connected for a robot of radius 0.3 m.

Start and goal that span the map: start (3.0, 3.0) in the loading dock's lower-left corner,
goal (96.0, 56.0) inside the top-right office (about 113 m of path).

Usage: python scripts/make_warehouse_map.py [--out maps/warehouse.yaml]
"""
from __future__ import annotations

from pathlib import Path
import sys
from typing import TYPE_CHECKING

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fusion_nav.cli.args import StrictParser, run_main  # noqa: E402

if TYPE_CHECKING:
    from fusion_nav.core import GridMap

PROG = 'make_warehouse_map.py'

RESOLUTION = 0.05           # [m/cell]
WIDTH_M, HEIGHT_M = 100.0, 60.0
START = (3.0, 3.0)          # [m]
GOAL = (96.0, 56.0)         # [m]
ROBOT_RADIUS = 0.3          # [m] connectivity check
SEED = 7


def fill(grid: np.ndarray, x0: float, x1: float, y0: float, y1: float, value: int = 100) -> None:
    """Set the cells whose centres lie in [x0, x1] x [y0, y1] [m] (row 0 at y = 0)."""
    i0, i1 = int(np.ceil(x0 / RESOLUTION - 0.5)), int(np.floor(x1 / RESOLUTION - 0.5))
    j0, j1 = int(np.ceil(y0 / RESOLUTION - 0.5)), int(np.floor(y1 / RESOLUTION - 0.5))
    grid[max(j0, 0):j1 + 1, max(i0, 0):i1 + 1] = value


def pillars(grid: np.ndarray, xs, ys, size: float = 0.6) -> None:
    for x in xs:
        for y in ys:
            fill(grid, x - size / 2, x + size / 2, y - size / 2, y + size / 2)


def pallets(grid: np.ndarray, rng: np.random.Generator, count: int,
            x_range: tuple[float, float], y_range: tuple[float, float]) -> None:
    """``count`` pallets 1.0-1.4 m square, at least 1.5 m from the start and the goal."""
    placed = 0
    while placed < count:
        w, h = rng.uniform(1.0, 1.4, size=2)
        x = rng.uniform(x_range[0], x_range[1] - w)
        y = rng.uniform(y_range[0], y_range[1] - h)
        if any(x - 1.5 < px < x + w + 1.5 and y - 1.5 < py < y + h + 1.5
               for px, py in (START, GOAL)):
            continue
        fill(grid, x, x + w, y, y + h)
        placed += 1


def build() -> np.ndarray:
    rng = np.random.default_rng(SEED)
    grid = np.zeros((round(HEIGHT_M / RESOLUTION), round(WIDTH_M / RESOLUTION)), np.int8)
    t = 0.3
    fill(grid, 0, WIDTH_M, 0, t)                      # outer walls
    fill(grid, 0, WIDTH_M, HEIGHT_M - t, HEIGHT_M)
    fill(grid, 0, t, 0, HEIGHT_M)
    fill(grid, WIDTH_M - t, WIDTH_M, 0, HEIGHT_M)

    # rack area: double rows 2.4 m deep, 3.2 m aisles, cross aisles
    segments = ((14.0, 30.0), (34.0, 50.0), (54.0, 68.0), (72.0, 86.0))
    for k in range(7):
        y0 = 5.0 + k * 5.6
        for x0, x1 in segments:
            fill(grid, x0, x1, y0, y0 + 2.4)
    pillars(grid, (13.0, 87.0), np.arange(6.2, 42.0, 5.6), size=0.5)   # row-end pillars

    # loading dock (left) and open storage (right): pillars and pallets
    pillars(grid, (6.0,), np.arange(8.0, 42.0, 8.0))
    pallets(grid, rng, 14, (1.5, 11.0), (5.0, 41.0))
    pillars(grid, (93.5,), np.arange(6.0, 42.0, 6.0))
    pallets(grid, rng, 10, (89.0, 99.0), (2.0, 42.0))

    # offices on the top right: wall with doors, partitions every 8 m
    fill(grid, 60.0, WIDTH_M, 48.3, 48.5)
    for k in range(5):
        x0 = 60.0 + k * 8.0
        fill(grid, x0, x0 + 0.15, 48.3, HEIGHT_M)                 # partition
        fill(grid, x0 + 3.4, x0 + 4.6, 48.3, 48.5, value=0)       # door
        fill(grid, x0 + 1.0, x0 + 2.6, 57.0, 58.5)                # desk
    # meeting rooms on the top left, pillars in front
    fill(grid, 0.0, 40.0, 50.3, 50.5)
    for x0 in (12.0, 26.0, 40.0):
        fill(grid, x0, x0 + 0.15, 50.3, HEIGHT_M)
    for x0 in (0.3, 12.0, 26.0):
        fill(grid, x0 + 5.0, x0 + 6.4, 50.3, 50.5, value=0)
    pillars(grid, np.arange(45.0, 60.0, 5.0), (49.0,))
    return grid


def check_connected(grid: GridMap) -> None:
    from scipy import ndimage
    free = ~grid.blocked_mask(robot_radius=ROBOT_RADIUS)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    (si, sj), (gi, gj) = grid.world_to_cell(np.array([START, GOAL]))
    if labels[sj, si] == 0 or labels[sj, si] != labels[gj, gi]:
        raise SystemExit('warehouse map: start and goal are not connected')


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=str(Path(__file__).resolve().parents[1] / 'maps'
                                             / 'warehouse.yaml'))
    args = parser.parse_args(argv)
    from fusion_nav.core import GridMap, save_map
    grid = GridMap(build(), RESOLUTION, (0.0, 0.0, 0.0))
    check_connected(grid)
    comment = (f'100 m x 60 m warehouse at {RESOLUTION} m/cell (2000 x 1200 cells), seed {SEED}.\n'
               f'Start {START} (loading dock, lower left), goal {GOAL} (top-right office) [m]:\n'
               f'  python -m fusion_nav plan --map maps/warehouse.yaml '
               f'--start {START[0]} {START[1]} '
               f'--goal {GOAL[0]} {GOAL[1]} --robot-radius {ROBOT_RADIUS}\n'
               'generated by scripts/make_warehouse_map.py')
    image = save_map(grid, args.out, comment=comment)
    print(f'wrote {args.out} and {image}: {grid.width} x {grid.height} cells, '
          f'{(grid.data == 100).mean():.1%} occupied')
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
