#!/usr/bin/env python3
"""Where the adaptive A* (eq. 5) spends its nodes against the traditional A* (eq. 1).

On a seeded random map (``--size`` cells a side, 20 % blocked, corner cutting allowed as in
the scaling benchmark, octile heuristic) it runs both searches on the far-corner pair and
``--pairs`` random pairs and splits the generated cells into the start half (octile distance
to the start below the one to the goal, where h > g along the way and the weight h/g is
above 1) and the goal half (h/g below 1). Prints expanded and generated nodes, the path
cost [cells] and the two halves for each search.

    python scripts/adaptive_nodes.py [--size 2000] [--pairs 5] [--seed 0]
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fusion_nav.bench import far_corner_pair, random_blocked, random_pairs  # noqa: E402
from fusion_nav.core.planning.astar import _search, pad_blocked, warm_up  # noqa: E402


def octile(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    dx, dy = np.abs(dx), np.abs(dy)
    return np.maximum(dx, dy) + (np.sqrt(2.0) - 1.0) * np.minimum(dx, dy)


def halves(flat: np.ndarray, width: int, start, goal, adaptive: bool) -> dict:
    """One search on the padded flat mask: nodes, cost and the generated cells per half."""
    s = (start[1] + 1) * width + start[0] + 1
    g = (goal[1] + 1) * width + goal[0] + 1
    parent, expanded, generated, cost = _search(flat, np.int64(width), np.int64(s),
                                                np.int64(g), adaptive, True, True)
    cells = np.flatnonzero(parent >= 0)
    x, y = cells % width, cells // width
    to_start = octile(x - (start[0] + 1), y - (start[1] + 1))
    to_goal = octile(x - (goal[0] + 1), y - (goal[1] + 1))
    goal_half = int((to_goal < to_start).sum())
    return {'expanded': int(expanded), 'generated': int(generated), 'cost': float(cost),
            'start_half': len(cells) - goal_half, 'goal_half': goal_half}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--size', type=int, default=2000)
    ap.add_argument('--pairs', type=int, default=5)
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    if args.size < 10 or args.pairs < 0:
        ap.error('--size must be at least 10 and --pairs at least 0')
    warm_up()
    blocked = random_blocked(args.size, 0.2, args.seed)
    flat = pad_blocked(blocked).reshape(-1)
    width = args.size + 2
    cases = [('far corner', far_corner_pair(blocked))]
    cases += [('random', p) for p in random_pairs(blocked, args.pairs, args.seed)]
    print(f'random {args.size} x {args.size}, 20 %: generated cells in the start half '
          f'(h/g > 1) and the goal half (h/g < 1)')
    print(f'{"pair":10s} {"search":8s} {"expanded":>9s} {"generated":>9s} {"cost":>8s} '
          f'{"start half":>10s} {"goal half":>10s}')
    for label, (start, goal) in cases:
        for name, adaptive in (('astar', False), ('adaptive', True)):
            r = halves(flat, width, start, goal, adaptive)
            print(f'{label:10s} {name:8s} {r["expanded"]:9d} {r["generated"]:9d} '
                  f'{r["cost"]:8.1f} {r["start_half"]:10d} {r["goal_half"]:10d}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
