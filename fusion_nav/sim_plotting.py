"""Figures of simulated runs (matplotlib, Agg backend; imported only when drawing).

``draw_run`` puts one run on an axes: the static map, the unknown obstacles (grey), the
moving obstacles (their paths, dashed, and final discs), the global path(s) and the driven
track; ``save_runs`` lays several runs side by side into one PNG (the paper's track figures).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np


def _save(plt, fig, path: str | Path, dpi: int) -> Path:
    """Lay out, write (creating the folder) and close ``fig``; returns the path."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def draw_map(ax: Any, grid: Any) -> None:
    """The occupancy grid: occupied black, unknown light grey, free white (world metres)."""
    img = np.full(grid.data.shape, 1.0)
    img[grid.data == 100] = 0.0
    img[grid.data == -1] = 0.8
    ox, oy, _ = grid.origin
    w, h = grid.size_m
    ax.imshow(img, cmap='gray', vmin=0.0, vmax=1.0, origin='lower', interpolation='nearest',
              extent=(ox, ox + w, oy, oy + h))
    ax.set_aspect('equal')
    ax.set_xlim(ox, ox + w)
    ax.set_ylim(oy, oy + h)


def draw_run(ax: Any, grid: Any, result: Any, title: str | None = None,
             colour: str = 'tab:blue') -> None:
    """One ``NavResult`` on ``ax`` over its map."""
    from matplotlib.patches import Circle, Rectangle
    draw_map(ax, grid)
    obs = result.obstacles
    for x0, y0, x1, y1 in obs.get('boxes', []):
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color='0.55', zorder=2))
    for x, y, r in obs.get('circles', []):
        ax.add_patch(Circle((x, y), r, color='0.55', zorder=2))
    mt = getattr(result, 'moving_track', None)
    if mt is not None and len(mt) and mt.shape[1]:
        for k in range(mt.shape[1]):
            ax.plot(mt[:, k, 0], mt[:, k, 1], '--', color='tab:orange', lw=0.8, zorder=3)
            ax.add_patch(Circle((mt[-1, k, 0], mt[-1, k, 1]), obs['moving'][k][2],
                                color='tab:orange', alpha=0.7, zorder=3))
    for k, plan in enumerate(result.plans):
        plan = np.asarray(plan)
        if len(plan):
            ax.plot(plan[:, 0], plan[:, 1], '-', color='tab:green' if k == 0 else 'tab:olive',
                    lw=1.0, alpha=0.9, zorder=4, label='global path' if k == 0 else None)
    track = np.asarray(result.track)
    if len(track):
        ax.plot(track[:, 0], track[:, 1], '-', color=colour, lw=1.6, zorder=5, label='driven')
        ax.plot(track[0, 0], track[0, 1], '^', color='tab:red', ms=7, zorder=6)
    gx, gy = result.goal
    ax.plot(gx, gy, 'o', color='tab:red', ms=7, mfc='none', mew=2, zorder=6)
    if title:
        ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=6)


def save_runs(path: str | Path, panels: Sequence[tuple[Any, Any, str]], ncols: int | None = None,
              dpi: int = 100, panel_size: float = 3.2) -> Path:
    """Save panels (grid, result, title) side by side as one PNG at ``dpi``."""
    plt = _pyplot()
    n = len(panels)
    ncols = ncols or n
    nrows = (n + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel_size * ncols, panel_size * nrows),
                             squeeze=False)
    for ax, (grid, result, title) in zip(axes.ravel(), panels):
        draw_run(ax, grid, result, title)
    for ax in axes.ravel()[n:]:
        ax.axis('off')
    return _save(plt, fig, path, dpi)


def save_bars(path: str | Path, labels: Sequence[str], series: dict[str, Sequence[float]],
              ylabel: str, title: str = '', dpi: int = 100) -> Path:
    """A grouped bar chart (the paper's parameter sweeps, Figs 9-10)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(labels))
    for k, (name, values) in enumerate(series.items()):
        ax.bar(x + (k - (len(series) - 1) / 2) * width, values, width, label=name)
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return _save(plt, fig, path, dpi)
