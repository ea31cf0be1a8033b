"""A PNG of one launcher run: map, unknown and moving obstacles, plans and the driven track."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_run(grid, metrics: dict, out_path: str | Path) -> Path:
    """Draw ``grid`` with the run recorded in ``metrics`` (see Monitor.metrics) to ``out_path``."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.patches import Circle, Rectangle
    import matplotlib.pyplot as plt

    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    ox, oy, _ = grid.origin
    extent = (ox, ox + grid.width * grid.resolution, oy, oy + grid.height * grid.resolution)
    shade = np.ones(grid.data.shape)
    shade[grid.data == -1] = 0.6
    shade[grid.data == 100] = 0.0
    aspect = grid.height / max(grid.width, 1)
    fig, ax = plt.subplots(figsize=(8.0, max(3.0, min(8.0, 8.0 * aspect)) + 0.6))
    try:
        ax.imshow(shade, cmap='gray', vmin=0.0, vmax=1.0, origin='lower', extent=extent,
                  interpolation='nearest')
        world = metrics.get('world') or {}
        for x0, y0, x1, y1 in world.get('boxes', []):
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color='tab:orange', alpha=0.8))
        for x, y, r in world.get('circles', []):
            ax.add_patch(Circle((x, y), r, color='tab:orange', alpha=0.8))
        for x, y, r, vx, vy in world.get('moving', []):
            ax.add_patch(Circle((x, y), r, color='tab:red', alpha=0.4))
            ax.arrow(x, y, 3 * vx, 3 * vy, color='tab:red', width=0.03)
        for key, style, label in (('plan_first', dict(color='tab:blue', ls='--', lw=1.2),
                                   'first plan'),
                                  ('plan_last', dict(color='tab:cyan', ls=':', lw=1.2),
                                   'last plan')):
            pts = np.asarray(metrics.get(key) or [], float).reshape(-1, 2)
            if len(pts) and (key == 'plan_first' or metrics.get('plans', 0) > 1):
                ax.plot(pts[:, 0], pts[:, 1], label=label, **style)
        track = np.asarray(metrics.get('track') or [], float).reshape(-1, 2)
        if len(track):
            ax.plot(track[:, 0], track[:, 1], color='tab:red', lw=2.0,
                    label=f"driven ({metrics.get('length_m', 0.0):.1f} m)")
            ax.plot(*track[0], marker='s', color='tab:green', ms=8, ls='none', label='start')
        for g in metrics.get('goals') or []:
            ax.plot(g[0], g[1], marker='*', color='tab:purple', ms=14, ls='none')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        ax.set_aspect('equal')
        ax.set_title(f"{metrics.get('outcome')}: {metrics.get('travel_time_s', 0.0):.1f} s, "
                     f"{metrics.get('collisions', 0)} collisions, "
                     f"{metrics.get('plans', 0)} plan(s)")
        ax.legend(loc='upper left', fontsize=8)
        fig.tight_layout()
        fig.savefig(out_path, dpi=110)
    finally:
        plt.close(fig)
    return out_path
