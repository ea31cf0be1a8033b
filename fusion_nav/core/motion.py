"""How moving discs meet each other: the rule the simulated world applies to its discs and the
tracker's predictions assume for the tracked ones (``control.predictive.predict_paths``)."""
from __future__ import annotations

import math

import numpy as np


def collide_discs(discs: np.ndarray, before: np.ndarray) -> None:
    """Moving discs bounce off each other as off a wall, in place: ``discs`` (M, 5) rows
    (x, y, r, vx, vy) just moved from the centres ``before`` (M, 2). When two discs overlap
    and approach each other, each one heading toward the other has the velocity component
    along the line of centres reversed (its speed kept, as at a wall: the discs keep the
    speeds the scenario gave them), and both go back to their centres before the move, so
    that solid discs never pass through one another. Pairs are resolved in index order."""
    gap = np.hypot(*(discs[:, None, :2] - discs[None, :, :2]).transpose(2, 0, 1))
    near = np.triu(gap < discs[:, None, 2] + discs[None, :, 2], 1)
    for i, j in zip(*np.nonzero(near)):
        n = discs[j, :2] - discs[i, :2]              # again: an earlier pair may have moved i
        dist = math.hypot(n[0], n[1])
        if dist >= discs[i, 2] + discs[j, 2] or dist == 0.0:
            continue
        n = n / dist
        toward_j, toward_i = float(discs[i, 3:5] @ n), -float(discs[j, 3:5] @ n)
        if toward_j + toward_i <= 0.0:                  # already moving apart
            continue
        if toward_j > 0.0:
            discs[i, 3:5] -= 2.0 * toward_j * n
        if toward_i > 0.0:
            discs[j, 3:5] += 2.0 * toward_i * n
        discs[i, :2] = before[i]
        discs[j, :2] = before[j]
