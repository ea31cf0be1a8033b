"""The obstacle layer: laser hits marked on a copy of the static map, as Nav2's obstacle layer.

Each scan marks the cells its returns fall in and clears the cells its beams pass through;
marks decay when not seen again, the robot's footprint is kept clear, a new goal resets the
layer. With ``skip_moving`` (and tracking enabled in its ``TrackerConfig``) the layer runs
its own moving-obstacle tracker (``tracker.ObstacleTracker``) on the returns: a return on a
moving track, or within ``moving_margin`` of its disc, marks nothing, and marks under such a
disc are forgotten (the local planner avoids a moving obstacle at its predicted positions; a
plan around the place where it is now would send the robot on a detour after it has gone).
Settings in ``ObstacleLayerConfig``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..errors import ConfigError
from ..maps.grid import OCCUPIED, GridMap
from .config import ObstacleLayerConfig, TrackerConfig
from .tracker import ObstacleTracker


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
    """Marked cells (H, W) bool over ``grid``, each with the time it was last seen.

    ``update`` applies one scan at the caller's time ``t`` [s]: beams clear the cells they pass
    (up to half a cell before the hit, or ``clear_range`` for a beam without return), returns
    not explained by the static map mark their cell, cells overlapping the disc of
    ``footprint_radius`` around the robot are cleared, and marks not seen again for
    ``decay_time`` are forgotten; with ``skip_moving`` returns on moving tracks (``tracker``,
    set up with ``tracker_cfg``) mark nothing and the cells under their discs are cleared.
    Static obstacles are never marked nor cleared.
    ``combined()`` is the map the planner uses,
    ``blocked(radius)`` its inflated mask (the static part computed once per radius).
    """

    def __init__(self, grid: GridMap, cfg: ObstacleLayerConfig | None = None,
                 tracker_cfg: TrackerConfig | None = None) -> None:
        self.grid = grid
        self.cfg = cfg if cfg is not None else ObstacleLayerConfig()
        if not isinstance(self.cfg, ObstacleLayerConfig):
            raise ConfigError(f'cfg must be an ObstacleLayerConfig, got {type(self.cfg).__name__}')
        self.tracker = ObstacleTracker(tracker_cfg)
        self.tracker.set_map(grid)
        self.static = grid.occupied_mask()
        self.marked = np.zeros_like(self.static)
        self.seen = np.full(self.static.shape, -np.inf)
        self._marked_blocked: dict[tuple[float, bool], tuple[bytes, np.ndarray]] = {}

    def reset(self) -> None:
        """Forget every mark (a new goal starts from the static map)."""
        self.marked[:] = False
        self.seen[:] = -np.inf
        self.tracker.reset()

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices of the in-bounds cells of world points (N, 2) and the in-bounds mask."""
        ij = self.grid.world_to_cell(xy)
        ok = self.grid.in_bounds(ij)
        return ij[ok, 1] * self.grid.width + ij[ok, 0], ok

    def clear_around(self, xy, radius: float) -> int:
        """Forget the marks whose cell centre lies within ``radius`` [m] of ``xy``; returns how
        many were forgotten."""
        if not self.marked.any():
            return 0
        j, i = np.nonzero(self.marked)
        centres = self.grid.cell_to_world(np.stack([i, j], axis=-1)).reshape(-1, 2)
        near = np.hypot(centres[:, 0] - float(xy[0]), centres[:, 1] - float(xy[1])) <= radius
        self.marked[j[near], i[near]] = False
        self.seen[j[near], i[near]] = -np.inf
        return int(near.sum())

    def decay(self, t: float) -> None:
        """Forget the marks last seen more than ``decay_time`` before ``t`` [s]."""
        if self.cfg.decay_time > 0.0 and self.marked.any():
            old = self.marked & (self.seen < t - self.cfg.decay_time)
            self.marked[old] = False
            self.seen[old] = -np.inf

    def update(self, t: float, pose, ranges, angles, range_min: float,
               range_max: float) -> np.ndarray:
        """Apply one scan taken at ``pose`` (x, y, yaw) at time ``t`` [s]; ``angles`` (B,) in
        the sensor frame [rad]. Returns the world centres (K, 2) of newly marked cells."""
        x, y, yaw = (float(v) for v in pose[:3])
        r = np.asarray(ranges, dtype=float)
        a = np.asarray(angles, dtype=float) + yaw
        if r.shape != a.shape:
            raise ConfigError(f'a scan needs one angle per range, got {r.shape} and {a.shape}')
        c, s = np.cos(a), np.sin(a)
        res = self.grid.resolution
        cfg = self.cfg
        hit = np.isfinite(r) & (r >= range_min) & (r <= range_max)
        # clearing: sample every beam at res/2 up to half a cell before its hit
        reach = np.where(hit, r - 0.5 * res,
                         np.where(np.isposinf(r), min(range_max, cfg.clear_range), 0.0))
        reach = np.minimum(reach, cfg.clear_range)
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
        keep = hit & (r <= cfg.mark_range)
        skip = cfg.skip_moving and self.tracker.cfg.enabled
        if skip:
            keep &= ~self._on_moving(t, np.array([x, y, yaw]), hit, r, c, s)
        hx, hy = x + c[keep] * r[keep], y + s[keep] * r[keep]
        e = max(cfg.static_tolerance, 0.1 * res)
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
        flat = flat[~self.static.ravel()[flat]]
        self.seen.ravel()[flat] = t
        flat = flat[~self.marked.ravel()[flat]]
        self.marked.ravel()[flat] = True
        # the robot stands in its footprint: never keep a mark there (a Nav2 costmap clears
        # the footprint), or a return beside the robot blocks the start of every replan
        self._clear_footprint(x, y)
        if skip:                # the discs this scan saw (a hidden one left no marks)
            for row in self.tracker.predicted(t, hidden=False):
                self._clear_disc(row[0], row[1], row[4] + cfg.moving_margin)
        flat = flat[self.marked.ravel()[flat]]
        self.decay(t)
        j, i = np.divmod(flat, self.grid.width)
        return self.grid.cell_to_world(np.stack([i, j], axis=-1)).reshape(-1, 2)

    def _on_moving(self, t: float, pose: np.ndarray, hit: np.ndarray, r: np.ndarray,
                   c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Per beam: its return lies on a moving track of the tracker (fed this scan's
        returns in beam order) or within ``moving_margin`` of such a track's disc."""
        idx = np.flatnonzero(hit)
        pts = np.stack([pose[0] + c[idx] * r[idx], pose[1] + s[idx] * r[idx]], axis=-1)
        self.tracker.update(t, pose, pts)
        out = np.zeros(len(r), bool)
        rows = self.tracker.predicted(t, hidden=False)
        if not len(rows):
            return out
        near = np.hypot(pts[:, None, 0] - rows[None, :, 0], pts[:, None, 1] - rows[None, :, 1]) \
            <= rows[None, :, 4] + self.cfg.moving_margin
        out[idx] = near.any(axis=1) | self.tracker.moving_mask()
        return out

    def _clear_disc(self, x: float, y: float, radius: float) -> None:
        """Forget the marks of the cells that overlap the disc of ``radius`` [m] at (x, y)."""
        res = self.grid.resolution
        # in the map frame, where the cells are squares aligned with the axes
        u, v = self.grid.to_map_frame(np.array([x, y], float))
        n = int(np.ceil(radius / res)) + 1
        ci, cj = math.floor(u / res), math.floor(v / res)     # the centre's cell
        i0, i1 = max(ci - n, 0), min(ci + n + 1, self.grid.width)
        j0, j1 = max(cj - n, 0), min(cj + n + 1, self.grid.height)
        if i0 >= i1 or j0 >= j1:
            return
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1))
        gap_x = np.maximum(np.abs((ii + 0.5) * res - u) - 0.5 * res, 0.0)
        gap_y = np.maximum(np.abs((jj + 0.5) * res - v) - 0.5 * res, 0.0)
        near = np.hypot(gap_x, gap_y) < radius
        self.marked[j0:j1, i0:i1][near] = False

    def _clear_footprint(self, x: float, y: float) -> None:
        own = self.grid.world_to_cell(np.array([x, y]))
        if self.grid.in_bounds(own):
            self.marked[int(own[1]), int(own[0])] = False
        if self.cfg.footprint_radius > 0.0:
            self._clear_disc(x, y, self.cfg.footprint_radius)

    def marked_points(self) -> np.ndarray:
        """World centres (K, 2) of every marked cell."""
        j, i = np.nonzero(self.marked)
        return self.grid.cell_to_world(np.stack([i, j], axis=-1)).reshape(-1, 2)

    def blocked(self, robot_radius: float, allow_unknown: bool = False) -> np.ndarray:
        """The planner's blocked mask, read-only: the static map inflated once per grid and
        radius (the planner's shared cache), plus the marked cells inflated in a window around
        them, as ``GridMap.blocked_mask`` would give for ``combined()`` but without a full-map
        distance transform per plan. Without marks it is the static mask itself; with marks
        the same object is returned until the marks change (so the planner's per-mask caches
        hold across plans)."""
        from ..planning.planner import cached_blocked_mask
        static = cached_blocked_mask(self.grid, float(robot_radius), bool(allow_unknown))
        if not self.marked.any():
            return static
        key = (float(robot_radius), bool(allow_unknown))
        marks = np.flatnonzero(self.marked).tobytes()
        hit = self._marked_blocked.get(key)
        if hit is not None and hit[0] == marks:
            return hit[1]
        out = static.copy()
        pad = int(np.ceil(robot_radius / self.grid.resolution)) + 1
        rows, cols = np.nonzero(self.marked)
        r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, self.grid.height)
        c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, self.grid.width)
        window = self.marked[r0:r1, c0:c1]
        dist = ndimage.distance_transform_edt(~window, sampling=self.grid.resolution)
        out[r0:r1, c0:c1] |= dist <= robot_radius + 1e-9
        out.setflags(write=False)
        self._marked_blocked = {key: (marks, out)}
        return out

    def combined(self) -> GridMap:
        """The static map with the marked cells occupied."""
        if not self.marked.any():
            return self.grid
        data = self.grid.data.copy()
        data[self.marked] = OCCUPIED
        return self.grid.with_data(data)
