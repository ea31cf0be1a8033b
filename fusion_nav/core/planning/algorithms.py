"""The names of the global searches and heuristics (no numba, no numpy: command lines offer
them before they load a planner)."""
from __future__ import annotations

HEURISTICS = ('euclidean', 'octile')
ALGORITHMS = ('astar', 'adaptive', 'jps', 'adaptive_jps', 'alt')
JPS_ALGORITHMS = ('jps', 'adaptive_jps')
