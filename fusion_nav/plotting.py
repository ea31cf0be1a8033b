"""Figures (matplotlib, Agg backend, imported only inside the functions that draw).

``plot_plan`` draws a map with a planning result: the raw A* path, the Douglas-Peucker key
points and the final (B-spline) path.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def map_extent(grid) -> tuple[float, float, float, float]:
    """(left, right, bottom, top) [m] of an unrotated map, for ``imshow(origin='lower')``."""
    ox, oy, _ = grid.origin
    return ox, ox + grid.width * grid.resolution, oy, oy + grid.height * grid.resolution


def draw_map(ax, grid, robot_radius: float = 0.0, allow_unknown: bool = False) -> None:
    """Occupied black, unknown grey, inflated margin light grey, free white (origin yaw
    ignored)."""
    shade = np.ones(grid.data.shape)
    if robot_radius > 0.0:
        shade[grid.blocked_mask(robot_radius, allow_unknown=True)] = 0.82
    shade[grid.data == -1] = 0.6
    shade[grid.data == 100] = 0.0
    ax.imshow(shade, cmap='gray', vmin=0.0, vmax=1.0, origin='lower', extent=map_extent(grid),
              interpolation='nearest')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal')


def plot_plan(grid, result, out_path: str | os.PathLike, *, title: str | None = None,
              robot_radius: float = 0.0) -> Path:
    """Save a figure of ``grid`` with ``result`` (a PlanResult) to ``out_path`` (PNG, ...)."""
    plt = _pyplot()
    raw = np.asarray(result.raw_path, float)
    keys = np.asarray(result.key_points, float)
    path = np.asarray(result.path, float)
    aspect = grid.height / max(grid.width, 1)
    fig, ax = plt.subplots(figsize=(8.0, max(3.0, min(8.0, 8.0 * aspect)) + 0.6))
    try:
        draw_map(ax, grid, robot_radius)
        ax.plot(raw[:, 0], raw[:, 1], color='tab:blue', lw=1.0, alpha=0.7,
                label=f'A* raw path ({len(raw)} cells)')
        ax.plot(keys[:, 0], keys[:, 1], 'o--', color='tab:orange', ms=4, lw=1.0,
                label=f'key points ({len(keys)})')
        ax.plot(path[:, 0], path[:, 1], color='tab:red', lw=2.0,
                label=f'final path ({result.length_m:.2f} m)')
        ax.plot(*raw[0], marker='s', color='tab:green', ms=8, ls='none', label='start')
        ax.plot(*raw[-1], marker='*', color='tab:purple', ms=12, ls='none', label='goal')
        ax.set_title(title or f'{result.expanded} nodes expanded, '
                              f'{result.search_time_s * 1e3:.2f} ms search')
        ax.legend(loc='best', fontsize=8, framealpha=0.85)
        fig.tight_layout()
        out = Path(out_path)
        fig.savefig(out, dpi=120)
    finally:
        plt.close(fig)
    return out
