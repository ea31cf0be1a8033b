"""The global planner's obstacle layer: laser hits marked on a copy of the static map.

ROS-free (numpy only) so that it is tested without DDS. Like Nav2's obstacle layer: each scan
marks the cells its returns fall in and clears the cells its beams pass through (up to the
hit, or up to ``clear_range`` for a beam without return). Static obstacles are never cleared.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..maps.grid import OCCUPIED, GridMap


def pose_at(poses, stamp: float, max_gap: float = 0.5) -> np.ndarray | None:
    """The pose at ``stamp`` [s] from time-ordered ``(t [s], (x, y, yaw))`` pairs: the one with
    that stamp (within 1 ms), else interpolated between the two around it (odometry dropped
    under load, or a sparse source such as /amcl_pose) if they are at most ``max_gap`` [s]
    apart; None when no pose newer than the stamp exists yet, or the gap is larger."""
    if not poses:
        return None
    times = np.fromiter((t for t, _ in poses), float, len(poses))
    k = int(np.searchsorted(times, stamp))
    for j in (k, k - 1):
        if 0 <= j < len(times) and abs(times[j] - stamp) < 1e-3:
            return np.asarray(poses[j][1], float)
    if k == 0 or k == len(times) or times[k] - times[k - 1] > max_gap:
        return None
    a, b = np.asarray(poses[k - 1][1], float), np.asarray(poses[k][1], float)
    f = (stamp - times[k - 1]) / (times[k] - times[k - 1])
    dyaw = math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))
    return np.array([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * dyaw])


class ObstacleLayer:
    """Marked cells (H, W) bool over ``grid``; ``combined()`` is the map the planner uses."""

    def __init__(self, grid: GridMap, mark_range: float = 8.0, clear_range: float = 8.0,
                 static_tolerance: float = 0.05) -> None:
        self.grid = grid
        self.static_tolerance = float(static_tolerance)  # [m] see update()
        self.mark_range = float(mark_range)      # [m] returns farther than this are not marked
        self.clear_range = float(clear_range)    # [m] beams clear at most this far
        self.static = grid.occupied_mask()
        self.marked = np.zeros_like(self.static)
        self._static_blocked: dict[tuple[float, bool], np.ndarray] = {}

    def reset(self) -> None:
        self.marked[:] = False

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices of the in-bounds cells of world points (N, 2) and the in-bounds mask."""
        ij = self.grid.world_to_cell(xy)
        ok = self.grid.in_bounds(ij)
        return ij[ok, 1] * self.grid.width + ij[ok, 0], ok

    def update(self, pose, ranges, angles, range_min: float, range_max: float) -> np.ndarray:
        """Apply one scan taken at ``pose`` (x, y, yaw); ``angles`` (B,) in the sensor frame [rad].

        Returns the world centres (K, 2) of cells that became marked (empty if none).
        """
        x, y, yaw = (float(v) for v in pose[:3])
        r = np.asarray(ranges, dtype=float)
        a = np.asarray(angles, dtype=float) + yaw
        c, s = np.cos(a), np.sin(a)
        res = self.grid.resolution
        hit = np.isfinite(r) & (r >= range_min) & (r <= range_max)
        # clearing: sample every beam at res/2 up to half a cell before its hit
        reach = np.where(hit, r - 0.5 * res, np.where(np.isposinf(r), min(range_max, self.clear_range), 0.0))
        reach = np.minimum(reach, self.clear_range)
        steps = np.arange(0.0, max(float(reach.max(initial=0.0)), 0.0), 0.5 * res)
        if steps.size:
            along = steps[None, :] <= reach[:, None]
            px = x + c[:, None] * steps[None, :]
            py = y + s[:, None] * steps[None, :]
            flat, _ = self._cells(np.stack([px[along], py[along]], axis=-1))
            self.marked.ravel()[flat] = False
        # marking: a return within ``static_tolerance`` of a static obstacle cell is that
        # obstacle (a hit on a wall's edge, at a grazing angle, or with range noise); any other
        # return marks its cell, nudged a fifth of a cell along the beam into the obstacle
        keep = hit & (r <= self.mark_range)
        hx, hy = x + c[keep] * r[keep], y + s[keep] * r[keep]
        e = max(self.static_tolerance, 0.1 * res)
        static = np.zeros(hx.shape, bool)
        for ex, ey in ((-e, -e), (-e, e), (e, -e), (e, e), (0.0, 0.0)):
            ij = self.grid.world_to_cell(np.stack([hx + ex, hy + ey], axis=-1))
            ok = self.grid.in_bounds(ij)
            static[ok] |= self.static[ij[ok, 1], ij[ok, 0]]
            static[~ok] = True                       # the map's outer edge
        d = r[keep][~static] + 0.2 * res
        pts = np.stack([x + c[keep][~static] * d, y + s[keep][~static] * d], axis=-1)
        flat, _ = self._cells(pts)
        flat = np.unique(flat)
        flat = flat[~self.static.ravel()[flat] & ~self.marked.ravel()[flat]]
        # the robot stands in its own cell: never mark it (a Nav2 costmap clears the footprint),
        # or on a coarse map a return beside the robot blocks the start of every replan
        own = self.grid.world_to_cell(np.array([x, y]))
        if self.grid.in_bounds(own):
            own_flat = int(own[1]) * self.grid.width + int(own[0])
            self.marked.ravel()[own_flat] = False
            flat = flat[flat != own_flat]
        self.marked.ravel()[flat] = True
        j, i = np.divmod(flat, self.grid.width)
        return self.grid.cell_to_world(np.stack([i, j], axis=-1)).reshape(-1, 2)

    def marked_points(self) -> np.ndarray:
        """World centres (K, 2) of every marked cell."""
        j, i = np.nonzero(self.marked)
        return self.grid.cell_to_world(np.stack([i, j], axis=-1)).reshape(-1, 2)

    def blocked(self, robot_radius: float, allow_unknown: bool = False) -> np.ndarray:
        """The planner's blocked mask: the static map inflated once (cached) plus the marked
        cells inflated in a window around them, as ``GridMap.blocked_mask`` would give for
        ``combined()`` but without a full-map distance transform per plan."""
        key = (float(robot_radius), bool(allow_unknown))
        if key not in self._static_blocked:
            self._static_blocked[key] = self.grid.blocked_mask(*key)
        out = self._static_blocked[key].copy()
        if not self.marked.any():
            return out
        pad = int(np.ceil(robot_radius / self.grid.resolution)) + 1
        rows, cols = np.nonzero(self.marked)
        r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, self.grid.height)
        c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, self.grid.width)
        window = self.marked[r0:r1, c0:c1]
        dist = ndimage.distance_transform_edt(~window, sampling=self.grid.resolution)
        out[r0:r1, c0:c1] |= dist <= robot_radius + 1e-9
        return out

    def combined(self) -> GridMap:
        """The static map with the marked cells occupied."""
        if not self.marked.any():
            return self.grid
        data = self.grid.data.copy()
        data[self.marked] = OCCUPIED
        return self.grid.with_data(data)
