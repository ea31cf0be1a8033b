"""Moving-obstacle tracking from consecutive scans: clusters, association, Kalman filters.

``ObstacleTracker.update(t, pose, points)`` takes one scan's points in the world frame (N, 2)
[m], in beam order, the robot pose and the caller's time [s]:

1. points off the map or within ``static_tolerance`` of an occupied cell of the static map
   (``set_map``), non-finite ones and those beyond ``max_range`` are dropped;
2. the rest are split into clusters wherever neighbouring points (in scan order, the last
   and the first included) are farther apart than ``cluster_gap``; a cluster wider than
   ``split_extent`` is split where its range from the robot peaks by more than
   ``split_depth`` (the concave seam between touching discs, ``split_cluster``); clusters of
   fewer than ``min_points`` points or wider than ``max_extent`` (walls, large boxes) are
   not tracked;
3. each cluster gives a centre and a radius: an algebraic circle fit (Kasa) when it has at
   least four points, a plausible radius, a residual below meas_std / 2 and a centre beyond
   the points as seen from the robot (the lidar sees the near side of a disc), else the
   centroid and half the extent, the centroid's covariance widened by the points' spread,
   and by (max_extent / 2)^2 when something nearer cuts the cluster off on a side (``cut_off``:
   the centroid of the part of a disc that shows beside an occluder is not its centre);
4. the centres are associated with the tracks' predicted positions by the Hungarian
   algorithm over Mahalanobis distances, gated at ``gate`` standard deviations and at
   ``max_speed``; what is left is matched again by distance, a confirmed track to a centre
   it can have reached at ``max_speed`` (a turn or a bounce); an association farther than
   ``maneuver_gate`` from the prediction resets the velocity's confidence; an unassociated
   centre starts a tentative track;
5. each track is a constant-velocity Kalman filter (x, y, vx, vy) with white-acceleration
   process noise ``accel_std``; it is confirmed after ``confirm_hits`` associations and
   dropped after ``max_missed_time`` unseen. A track unseen because something nearer stands
   on its bearing (``occluded``: a disc behind another disc or behind a wall corner) is
   not missed: it is predicted on, and a moving one is still handed on, for up to
   ``occluded_time`` [s] since it was last seen; a scan whose beams pass where it should be
   is what counts as unseen.

A confirmed track faster than ``moving_speed`` whose points have entered space a scan saw free
(``free_lag`` earlier; ``swept_free``) is *moving*: a static box whose visible faces change as
the robot drives past has an apparent centre that moves, but no point of it ever lies where an
earlier beam passed through. ``predicted(t)`` returns those as
rows (x, y, vx, vy, radius, sigma_pos, sigma_vel) for the DWA, and ``labels`` marks the scan
points that belong to them; ``measured_sigma_vel`` gives the DWA a smaller sigma_vel for a
track whose centres since its last turn or bounce lie on a straight line (the Kalman sigma
stays for the escape guard). Static clutter keeps a velocity estimate near zero and is never
moving. Pure numpy/scipy, no clock of its own.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from ..maps.distance import map_distance as exact_distance
from ..maps.grid import GridMap
from .config import TrackerConfig

TRACK_COLUMNS = ('x', 'y', 'vx', 'vy', 'radius', 'sigma_pos', 'sigma_vel')
# [m] nearer the map than this (by the cell's distance) map_distance measures exactly
EXACT_WITHIN = 1.0


@dataclass
class Track:
    """One tracked obstacle: Kalman state (x, y, vx, vy) [m, m/s] and covariance at ``t``."""

    id: int
    x: np.ndarray
    P: np.ndarray
    t: float
    radius: float
    hits: int = 1
    last_seen: float = 0.0
    confirmed: bool = False
    history: list = field(default_factory=list)
    moving_at: float | None = None          # [s] last update at which it was moving
    moving_speed: float = 0.0               # [m/s] its speed then
    fit: list = field(default_factory=list)  # (t, x, y) measured since the last manoeuvre
    swept: bool = False                     # some scan put its points into space seen free
    explained: float = 0.0                  # [s] last scan that saw it or had it occluded

    @property
    def speed(self) -> float:
        return float(math.hypot(self.x[2], self.x[3]))


def cv_matrices(dt: float, accel_std: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition F and process noise Q of the constant-velocity model over ``dt`` [s]
    (white acceleration of standard deviation ``accel_std`` [m/s^2], each axis)."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    q = accel_std ** 2
    a, b, c = dt ** 4 / 4.0, dt ** 3 / 2.0, dt ** 2
    Q = q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
    return F, Q


def cluster_scan(points: np.ndarray, gap: float) -> list[np.ndarray]:
    """Indices of the clusters of ``points`` (N, 2) in scan order: a new cluster wherever two
    neighbours are farther apart than ``gap`` [m]; the last and the first cluster are one
    when the scan's two ends are close (a full-turn scan)."""
    n = len(points)
    if n == 0:
        return []
    d = np.hypot(*np.diff(points, axis=0).T) if n > 1 else np.zeros(0)
    cuts = np.flatnonzero(d > gap) + 1
    groups = np.split(np.arange(n), cuts)
    if len(groups) > 1 and math.hypot(*(points[0] - points[-1])) <= gap:
        groups[0] = np.concatenate((groups.pop(), groups[0]))
    return groups


def split_cluster(points: np.ndarray, origin: np.ndarray, extent: float, depth: float,
                  min_points: int) -> list[np.ndarray]:
    """Indices of the pieces of one cluster (N, 2), in scan order, seen from ``origin``:
    while a piece is wider than ``extent`` [m], it is cut at the interior point whose range
    exceeds the least range on either side of it by the most, if that is more than ``depth``
    [m] (each side keeping ``min_points`` points): touching convex shapes meet at such a
    seam, a straight or convex outline has none."""
    out, todo = [], [np.arange(len(points))]
    while todo:
        idx = todo.pop()
        pts = points[idx]
        n = len(idx)
        if n < 2 * min_points + 1 or \
                float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0)))) <= extent:
            out.append(idx)
            continue
        rng = np.hypot(*(pts - origin).T)
        left = np.minimum.accumulate(rng)
        right = np.minimum.accumulate(rng[::-1])[::-1]
        k = np.arange(min_points, n - min_points)
        peak = rng[k] - np.maximum(left[k - 1], right[k + 1])
        if not k.size or peak.max() <= depth:
            out.append(idx)
            continue
        cut = int(k[np.argmax(peak)])
        todo += [idx[cut + 1:], idx[:cut]]
    return sorted(out, key=lambda a: int(a[0]))


def fit_circle(points: np.ndarray) -> tuple[np.ndarray, float, float] | None:
    """Least-squares circle (Kasa) through points (N >= 3, 2): (centre, radius, RMS radial
    residual [m]) or None."""
    if len(points) < 3:
        return None
    mean = points.mean(axis=0)
    p = points - mean
    A = np.column_stack((2.0 * p, np.ones(len(p))))
    b = (p ** 2).sum(axis=1)
    try:
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    except np.linalg.LinAlgError:
        return None
    r2 = sol[2] + sol[0] ** 2 + sol[1] ** 2
    if not np.isfinite(sol).all() or r2 <= 0.0:
        return None
    r = float(math.sqrt(r2))
    rms = float(np.sqrt(((np.hypot(*(p - sol[:2]).T) - r) ** 2).mean()))
    return sol[:2] + mean, r, rms


class ObstacleTracker:
    """See the module docstring."""

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = cfg if cfg is not None else TrackerConfig()
        self.tracks: list[Track] = []
        self.labels = np.zeros(0, dtype=np.int64)     # per point of the last scan: track id, -1
        self._next_id = 1
        self._scans: list = []                  # (t, origin, bearings, ranges) of recent scans
        self._static: np.ndarray | None = None
        self._occ: np.ndarray | None = None
        self._grid: GridMap | None = None
        self._dist: np.ndarray | None = None
        self.t: float | None = None

    def configure(self, cfg: TrackerConfig) -> None:
        self.cfg = cfg
        if self._grid is not None:
            self.set_map(self._grid)

    def reset(self) -> None:
        self.tracks, self.t, self._scans = [], None, []
        self.labels = np.zeros(0, dtype=np.int64)

    def set_map(self, grid: GridMap | None) -> None:
        """The static map: points near its occupied cells (or off it) are not tracked."""
        self._grid = grid
        if grid is None:
            self._static = None
            return
        occ = np.ascontiguousarray(grid.occupied_mask())
        self._occ = occ
        # distance [m] from each cell centre to the nearest occupied cell's square, the map's
        # edge counted as a wall (the border ring of the padded transform)
        pad = np.pad(occ, 1, constant_values=True)
        field = ndimage.distance_transform_edt(~pad, sampling=grid.resolution)[1:-1, 1:-1]
        self._dist = np.maximum(field - 0.5 * grid.resolution, 0.0)
        if occ.any():
            d = ndimage.distance_transform_edt(~occ, sampling=grid.resolution)
            self._static = d <= self.cfg.static_tolerance + 0.71 * grid.resolution
        else:
            self._static = occ

    def map_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] from world points (N, 2) to the static map's occupied cell squares and
        its edge (0 off the map; inf without a map): exact (``maps.distance``, as the
        simulated discs measure it) within ``EXACT_WITHIN`` of the map, the cell's distance
        beyond."""
        pts = np.asarray(points, float).reshape(-1, 2)
        if self._grid is None:
            return np.full(len(pts), np.inf)
        ij = self._grid.world_to_cell(pts)
        inside = self._grid.in_bounds(ij)
        out = np.zeros(len(pts))
        out[inside] = self._dist[ij[inside, 1], ij[inside, 0]]
        near = inside & (out < EXACT_WITHIN)
        if near.any():
            out[near] = exact_distance(self._grid, self._occ, pts[near])
        return out

    # ------------------------------------------------------------------ the update
    def _candidates(self, pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Mask of the points the tracker considers (see step 1 of the module docstring)."""
        keep = np.isfinite(pts).all(axis=1)
        keep &= ((pts - pose[:2]) ** 2).sum(axis=1) <= self.cfg.max_range ** 2
        if self._static is not None and keep.any():
            g = self._grid
            xy = np.where(keep[:, None], pts, 0.0)
            ij = g.world_to_cell(xy)
            inside = g.in_bounds(ij)
            on_map = np.zeros(len(pts), bool)
            on_map[inside] = ~self._static[ij[inside, 1], ij[inside, 0]]
            # a point on a coarse cell's face lies in the free neighbour: test the squares
            # of the occupied cells around it
            local = g.to_map_frame(xy)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    nb = ij + (di, dj)
                    ok = on_map & g.in_bounds(nb)
                    ok[ok] = self._occ[nb[ok, 1], nb[ok, 0]]
                    if not ok.any():
                        continue
                    lo = nb[ok] * g.resolution
                    gap = np.maximum(np.maximum(lo - local[ok], local[ok] - lo - g.resolution),
                                     0.0)
                    near = np.hypot(*gap.T) <= self.cfg.static_tolerance
                    on_map[np.flatnonzero(ok)[near]] = False
            keep &= on_map
        return keep

    def _measure(self, pose: np.ndarray, pts: np.ndarray, partial: bool = False) -> tuple | None:
        """Centre, radius and the centre's covariance of one cluster, or None when it is not
        trackable. A circle fit's centre has the covariance meas_std^2 I; a centroid's adds the
        points' own spread (a wall segment seen from a moving robot slides along itself), and
        (max_extent / 2)^2 I when the cluster is ``partial`` (cut off by something nearer);
        its radius is then None (half the extent of a part says nothing of the whole)."""
        cfg = self.cfg
        extent = float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))
        if len(pts) < cfg.min_points or extent > cfg.max_extent:
            return None
        centroid = pts.mean(axis=0)
        if len(pts) >= 4:
            fit = fit_circle(pts)
            if fit is not None:
                c, r, rms = fit
                beyond = float(np.hypot(*(c - pose[:2]))) > float(np.hypot(*(centroid - pose[:2])))
                if beyond and rms <= 0.5 * cfg.meas_std \
                        and cfg.min_radius * 0.5 <= r <= 0.5 * cfg.max_extent:
                    return c, max(r, cfg.min_radius), np.eye(2) * cfg.meas_std ** 2
        spread = np.cov(pts.T) if len(pts) > 1 else np.zeros((2, 2))
        R = np.eye(2) * cfg.meas_std ** 2 + spread
        if partial:
            return centroid, None, R + np.eye(2) * (0.5 * cfg.max_extent) ** 2
        return centroid, max(0.5 * extent, cfg.min_radius), R

    def update(self, t: float, pose, points) -> np.ndarray:
        """One scan at time ``t`` [s] from robot ``pose`` (x, y, yaw): points (N, 2) [m] in
        the world frame, beam order. Returns ``labels`` (N,): the id of the track each point
        belongs to, -1 for none. A scan older than the last one is ignored."""
        cfg = self.cfg
        pose = np.asarray(pose, float).reshape(-1)
        pts = np.asarray(points, float).reshape(-1, 2)
        labels = np.full(len(pts), -1, dtype=np.int64)
        if not (math.isfinite(t) and pose.shape == (3,) and np.isfinite(pose).all()):
            self.labels = labels
            return labels
        if self.t is not None and t < self.t:
            self.labels = labels
            return labels
        self._predict_all(t)
        keep = np.flatnonzero(self._candidates(pose, pts))
        polar = scan_polar(pose[:2], pts)
        groups, meas = [], []
        kept = pts[keep]
        for c in cluster_scan(kept, cfg.cluster_gap):
            for piece in split_cluster(kept[c], pose[:2], cfg.split_extent, cfg.split_depth,
                                       cfg.min_points):
                g = c[piece]
                m = self._measure(pose, pts[keep[g]],
                                  cut_off(pose[:2], pts, keep[g], polar=polar))
                if m is not None:
                    groups.append(keep[g])
                    meas.append(m)
        assigned = self._associate(meas)
        self._explain_unseen(t, pose, pts, set(assigned.values()), polar)
        for j, (c, r, R) in enumerate(meas):
            k = assigned.get(j)
            if k is None:
                tr = self._birth(t, c, r, R)
            else:
                tr = self.tracks[k]
                self._correct(tr, c, r, R, t)
            labels[groups[j]] = tr.id
            if not tr.swept and cfg.free_lag > 0.0:
                tr.swept = swept_free(self._earlier(t), pts[groups[j]], cfg.free_margin,
                                      cfg.free_points)
        self.tracks = [tr for tr in self.tracks if self._kept(tr, t, cfg.max_missed_time)]
        self._remember(t, pose, pts)
        self.t = t
        self.labels = labels
        return labels

    def _kept(self, tr: Track, t: float, unseen: float) -> bool:
        """Whether ``tr`` counts at time ``t`` [s] when ``unseen`` [s] without a scan that saw
        it or had it occluded is allowed: seen or occluded that recently, and seen within
        ``occluded_time`` (at least ``unseen``)."""
        last = max(tr.last_seen, tr.explained)
        return t - last <= unseen + 1e-9 \
            and t - tr.last_seen <= max(unseen, self.cfg.occluded_time) + 1e-9

    def _explain_unseen(self, t: float, pose: np.ndarray, pts: np.ndarray,
                        seen: set, polar: tuple) -> None:
        """Mark the confirmed tracks not associated in this scan (indices not in ``seen``)
        that it could not see (``occluded``) as explained at ``t``; ``polar``: the scan's
        ``scan_polar``."""
        cfg = self.cfg
        if cfg.occluded_time <= 0.0:
            return
        hidden = [tr for k, tr in enumerate(self.tracks) if k not in seen and tr.confirmed]
        if not hidden:
            return
        fin, bearing, _, _ = polar
        finite, bearings = pts[fin], bearing[fin]
        spacing = float(np.median(np.diff(np.sort(bearings)))) if len(finite) > 1 else math.pi
        for tr in hidden:
            if occluded(pose[:2], finite, tr.x[:2], tr.radius, cfg.max_range,
                        bearings=bearings, spacing=spacing):
                tr.explained = t

    def _predict_all(self, t: float) -> None:
        for tr in self.tracks:
            dt = t - tr.t
            if dt > 0.0:
                F, Q = cv_matrices(dt, self.cfg.accel_std)
                if self.cfg.bounces and self._grid is not None:
                    F = self._bounce_transition(tr, dt)
                tr.x = F @ tr.x
                tr.P = F @ tr.P @ F.T + Q
                tr.t = t

    def _bounce_transition(self, tr: Track, dt: float, sub: float = 0.1) -> np.ndarray:
        """The transition over ``dt`` [s] of a track that bounces off the static map as the
        simulated discs do (in sub-steps of at most ``sub`` [s], a move along one axis that
        would bring the centre nearer than the radius to the map is not made and that
        axis' velocity is reversed); the constant-velocity F when nothing is hit."""
        n = max(1, int(math.ceil(dt / sub - 1e-9)))
        h = dt / n
        F = np.eye(4)
        x = tr.x.copy()
        if self.map_distance(x[None, :2])[0] < tr.radius:
            return cv_matrices(dt, self.cfg.accel_std)[0]     # touching already: moves freely
        for _ in range(n):
            Fk = np.eye(4)
            trial = np.array([[x[0] + x[2] * h, x[1]], [x[0], x[1] + x[3] * h]])
            hit = self.map_distance(trial) < tr.radius
            for a in (0, 1):
                if hit[a]:
                    Fk[2 + a, 2 + a] = -1.0
                else:
                    Fk[a, 2 + a] = h
            x = Fk @ x
            F = Fk @ F
        return F

    def _associate(self, meas: list) -> dict[int, int]:
        """Measurement index -> track index (Hungarian over gated Mahalanobis distances)."""
        if not meas or not self.tracks:
            return {}
        cfg = self.cfg
        big = 1e9
        cost = np.full((len(meas), len(self.tracks)), big)
        for k, tr in enumerate(self.tracks):
            dt_seen = max(tr.t - tr.last_seen, 0.0)
            for j, (c, _, R) in enumerate(meas):
                e = c - tr.x[:2]
                d2 = float(e @ np.linalg.solve(tr.P[:2, :2] + R, e))
                # a jump: farther from the last seen centre than max_speed allows
                jump = float(np.hypot(*(c - tr.history[-1]))) if tr.history else 0.0
                reach = cfg.max_speed * max(dt_seen, 1e-3) + 3.0 * cfg.meas_std
                if d2 <= cfg.gate ** 2 and jump <= reach:
                    cost[j, k] = d2
        rows, cols = linear_sum_assignment(cost)
        out = {int(j): int(k) for j, k in zip(rows, cols) if cost[j, k] < big}
        # second pass, for what is left: a confirmed track and a centre it can have reached
        # at max_speed since it was last seen (a turn or a bounce outside the gate)
        free_m = [j for j in range(len(meas)) if j not in out]
        free_t = [k for k, tr in enumerate(self.tracks)
                  if k not in out.values() and tr.confirmed and tr.history]
        if free_m and free_t:
            cost2 = np.full((len(free_m), len(free_t)), big)
            for b, k in enumerate(free_t):
                tr = self.tracks[k]
                reach = cfg.max_speed * max(tr.t - tr.last_seen, 1e-3) + 3.0 * cfg.meas_std
                for a, j in enumerate(free_m):
                    d = float(np.hypot(*(meas[j][0] - tr.history[-1])))
                    if d <= reach:
                        cost2[a, b] = d
            for a, b in zip(*linear_sum_assignment(cost2)):
                if cost2[a, b] < big:
                    out[free_m[a]] = free_t[b]
        return out

    def _birth(self, t: float, c: np.ndarray, r: float, R: np.ndarray) -> Track:
        cfg = self.cfg
        v0 = 0.5 * cfg.max_speed
        P = np.zeros((4, 4))
        P[:2, :2] = R
        P[2, 2] = P[3, 3] = v0 ** 2
        r = cfg.min_radius if r is None else r
        tr = Track(self._next_id, np.array([c[0], c[1], 0.0, 0.0]), P, t, r, last_seen=t,
                   explained=t,
                   confirmed=cfg.confirm_hits <= 1, history=[np.array(c, float)],
                   fit=[(t, float(c[0]), float(c[1]))])
        self._next_id += 1
        self.tracks.append(tr)
        return tr

    def _correct(self, tr: Track, c: np.ndarray, r: float, R: np.ndarray, t: float) -> None:
        cfg = self.cfg
        e = c - tr.x[:2]
        if float(e @ np.linalg.solve(tr.P[:2, :2] + R, e)) > cfg.maneuver_gate ** 2:
            # a turn or a bounce: forget the velocity estimate's confidence
            tr.P[2:, 2:] += np.eye(2) * (0.5 * cfg.max_speed) ** 2
            tr.fit = []
        S = tr.P[:2, :2] + R
        K = tr.P[:, :2] @ np.linalg.inv(S)
        tr.x = tr.x + K @ (c - tr.x[:2])
        tr.P = (np.eye(4) - K[:, :2] @ np.eye(2, 4)) @ tr.P
        tr.P = 0.5 * (tr.P + tr.P.T)
        if r is not None:
            tr.radius = 0.8 * tr.radius + 0.2 * r
        tr.hits += 1
        tr.last_seen = t
        tr.history = (tr.history + [np.array(c, float)])[-10:]
        tr.fit = (tr.fit + [(t, float(c[0]), float(c[1]))])[-cfg.fit_window:]
        if tr.hits >= cfg.confirm_hits:
            tr.confirmed = True

    def _remember(self, t: float, pose: np.ndarray, pts: np.ndarray) -> None:
        """Keep this scan as bearings and ranges from the robot, for ``free_lag`` and one
        second more."""
        if self.cfg.free_lag <= 0.0:
            return
        rel = pts[np.isfinite(pts).all(axis=1)] - pose[:2]
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        order = np.argsort(bearing)
        self._scans.append((t, pose[:2].copy(), bearing[order], np.hypot(*rel[order].T)))
        self._scans = [s for s in self._scans if t - s[0] <= self.cfg.free_lag + 1.0]

    def _earlier(self, t: float):
        """The latest kept scan at least ``free_lag`` [s] before ``t``, or None."""
        old = [s for s in self._scans if t - s[0] >= self.cfg.free_lag - 1e-9]
        return old[-1] if old else None

    # ------------------------------------------------------------------ outputs
    def is_moving(self, tr: Track) -> bool:
        """Confirmed, faster than moving_speed, and the speed is significant (more than two
        standard deviations of the velocity estimate) - or it was so within ``moving_hold``
        [s] of its last update (a turn or a bounce makes the velocity unsure for a while; the
        obstacle still moves)."""
        if not tr.confirmed or not (tr.swept or self.cfg.free_lag <= 0.0):
            return False
        if tr.last_seen < tr.t and tr.explained >= tr.t and tr.moving_at is not None \
                and tr.moving_at >= tr.last_seen - 1e-9:
            return True             # occluded since it was last seen moving: still moving
        sv = math.sqrt(max(0.5 * (tr.P[2, 2] + tr.P[3, 3]), 0.0))
        if tr.speed > self.cfg.moving_speed and tr.speed > 2.0 * sv:
            tr.moving_at, tr.moving_speed = tr.t, tr.speed
            return True
        return tr.moving_at is not None and tr.t - tr.moving_at <= self.cfg.moving_hold

    def moving(self, hidden: bool = True) -> list[Track]:
        """The moving tracks seen (or, with ``hidden``, occluded: see ``occluded_time``)
        within coast_time of the last scan."""
        t = self.t if self.t is not None else -math.inf
        coast = self.cfg.coast_time
        return [tr for tr in self.tracks if self.is_moving(tr) and (
            self._kept(tr, t, coast) if hidden else t - tr.last_seen <= coast + 1e-9)]

    def predicted(self, t: float, hidden: bool = True) -> np.ndarray:
        """Moving tracks (``moving(hidden)``) predicted to time ``t`` [s]: (K, 7) rows of
        TRACK_COLUMNS."""
        out = []
        for tr in self.moving(hidden):
            dt = max(t - tr.t, 0.0)
            F, Q = cv_matrices(dt, self.cfg.accel_std)
            x, P = F @ tr.x, F @ tr.P @ F.T + Q
            sp = math.sqrt(max(0.5 * (P[0, 0] + P[1, 1]), 0.0))
            sv = math.sqrt(max(0.5 * (P[2, 2] + P[3, 3]), 0.0))
            if tr.moving_at != tr.t:
                # held through a turn or a bounce: the velocity's uncertainty counts as if
                # the speed it had when last moving were just significant (two standard
                # deviations), so the margin grows with the look-ahead instead of taking
                # its cap at once
                sv = min(sv, 0.5 * max(tr.speed, tr.moving_speed, self.cfg.moving_speed))
            out.append((x[0], x[1], x[2], x[3], tr.radius, sp, sv))
        return np.array(out, float).reshape(-1, len(TRACK_COLUMNS))

    def measured_sigma_vel(self, rows: np.ndarray) -> np.ndarray:
        """Per row of ``predicted`` (K, 7), in the order of ``moving()``: the velocity
        standard deviation [m/s] as the track's own measurements show it - its sigma_vel, or
        less when the centres measured since its last turn or bounce lie on a straight line
        whose slope agrees with the velocity estimate (``fit_sigma_vel``, at least
        ``fit_sigma_floor``); a held track (a turn or a bounce in progress) keeps its
        sigma_vel. The Kalman sigma assumes an acceleration of accel_std at any time; an
        obstacle that keeps its course shows much less."""
        out = np.array(rows, float).reshape(-1, len(TRACK_COLUMNS))[:, 6].copy()
        for k, tr in enumerate(self.moving()[:len(out)]):
            if tr.moving_at != tr.t:
                continue
            fit = fit_sigma_vel(tr.fit, tr.x[2:], self.cfg.fit_window)
            if fit is not None:
                out[k] = min(out[k], max(fit, self.cfg.fit_sigma_floor))
        return out

    def moving_mask(self) -> np.ndarray:
        """Per point of the last scan: True where it belongs to a moving track."""
        ids = np.array([tr.id for tr in self.moving()], dtype=np.int64)
        return np.isin(self.labels, ids) if ids.size else np.zeros(len(self.labels), bool)


def scan_polar(origin: np.ndarray, points: np.ndarray) -> tuple:
    """The scan ``points`` (N, 2) [m] in beam order seen from ``origin``: which are finite,
    their bearings and ranges (NaN where not finite) and the median beam spacing [rad]
    between neighbouring finite returns (``cut_off``'s input, computed once per scan)."""
    finite = np.isfinite(points).all(axis=1)
    rel = np.where(finite[:, None], points - origin, np.nan)
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    rng = np.hypot(rel[:, 0], rel[:, 1])
    spacing = float(np.median(np.abs(np.angle(np.exp(1j * np.diff(bearing[finite])))))) \
        if finite.sum() > 1 else math.pi
    return finite, bearing, rng, spacing


def cut_off(origin: np.ndarray, points: np.ndarray, members: np.ndarray,
            depth: float = 0.15, polar: tuple | None = None) -> bool:
    """Whether the cluster of scan points ``points[members]`` (``points``: the whole scan in
    beam order, (N, 2) [m]) is cut off by something nearer on a side: the return just before
    its first point or just after its last (within 1.5 beam spacings in bearing) is more
    than ``depth`` [m] nearer ``origin`` than that end point. ``polar``: ``scan_polar`` of
    the same scan, when already at hand."""
    finite, bearing, rng, spacing = scan_polar(origin, points) if polar is None else polar
    if len(members) == 0 or finite.sum() < 3:
        return False
    n = len(points)
    for end, step in ((int(members[0]), -1), (int(members[-1]), 1)):
        k = (end + step) % n
        while not finite[k] and k != end:
            k = (k + step) % n
        if k == end or k in members:
            continue
        gap = abs(float(np.angle(np.exp(1j * (bearing[k] - bearing[end])))))
        if gap <= 1.5 * spacing and rng[k] < rng[end] - depth:
            return True
    return False


def occluded(origin: np.ndarray, points: np.ndarray, centre: np.ndarray, radius: float,
             max_range: float, separation: float = 0.3,
             bearings: np.ndarray | None = None, spacing: float | None = None) -> bool:
    """Whether a scan from ``origin`` (2,) with returns ``points`` (N, 2) [m] could not see a
    disc of ``radius`` [m] at ``centre`` (2,): the return of the beam through its centre (the
    return nearest in bearing, within a beam spacing and the disc's angular half-width) lies
    nearer than the disc's near side and more than ``radius + separation`` [m] from its centre
    (something else stands in front of it, not the disc itself). A disc beyond ``max_range``,
    one the beam through its centre passes (no return there), or one whose own side is there,
    is not occluded. ``bearings``: those of ``points`` from ``origin``, and ``spacing``: the
    median difference of the sorted bearings, when at hand (once per scan)."""
    rel_c = np.asarray(centre, float) - origin
    d = float(np.hypot(*rel_c))
    if d <= radius or d > max_range or not len(points):
        return False
    b = math.atan2(rel_c[1], rel_c[0])
    half = math.asin(min(1.0, radius / d))
    rel = np.asarray(points, float) - origin
    if bearings is None:
        bearings = np.arctan2(rel[:, 1], rel[:, 0])
    gap = np.abs(np.angle(np.exp(1j * (bearings - b))))
    if spacing is None:
        spacing = float(np.median(np.diff(np.sort(bearings)))) if len(points) > 1 else math.pi
    inside = np.flatnonzero(gap <= min(half, spacing))
    if not inside.size:
        return False
    k = inside[int(np.argmin(gap[inside]))]
    nearer = float(np.hypot(*rel[k])) < d - radius
    apart = float(np.hypot(*(points[k] - centre))) > radius + separation
    return nearer and apart


def swept_free(scan, points: np.ndarray, margin: float, need: int) -> bool:
    """Whether at least ``need`` of ``points`` (N, 2) [m] lie where the earlier ``scan``
    (t, origin (2,), bearings sorted (M,), ranges (M,)) saw free space: more than ``margin``
    [m] nearer its origin than the nearer return of the two beams beside it in bearing (those
    within 1.5 beam spacings), or on a bearing with no such return (the beams went out of
    range). None: False."""
    if scan is None or len(points) < need:
        return False
    _, origin, bearing, rng = scan
    rel = np.asarray(points, float) - origin
    b = np.arctan2(rel[:, 1], rel[:, 0])
    d = np.hypot(rel[:, 0], rel[:, 1])
    if len(bearing) == 0:
        return len(points) >= need
    spacing = float(np.median(np.diff(bearing))) if len(bearing) > 1 else math.pi
    k = np.searchsorted(bearing, b)
    earlier = np.full(len(b), np.inf)
    for kk in (k - 1, k):                       # the neighbours in bearing, around +-pi
        idx = np.mod(kk, len(bearing))
        gap = np.abs(np.angle(np.exp(1j * (bearing[idx] - b))))
        near = gap <= 1.5 * spacing
        # the nearer of the two returns: a face seen at a grazing angle changes its range
        # fast from beam to beam
        earlier[near] = np.minimum(earlier[near], rng[idx][near])
    return int((d < earlier - margin).sum()) >= need


def fit_sigma_vel(fit: list, v: np.ndarray, n: int) -> float | None:
    """How far the velocity ``v`` (2,) [m/s] may be off, judged from the measured centres
    ``fit`` ((t [s], x, y) since the last manoeuvre): the difference between ``v`` and the
    slope of a least-squares straight line through them, and that slope's standard error
    (the residuals of both axes pooled over 2 (n - 2) degrees of freedom); None with fewer
    than ``n`` centres."""
    if len(fit) < max(n, 3):
        return None
    a = np.asarray(fit, float)
    tt = a[:, 0] - a[:, 0].mean()
    s2 = float(tt @ tt)
    if s2 <= 1e-12:
        return None
    xy = a[:, 1:] - a[:, 1:].mean(axis=0)
    slope = tt @ xy / s2
    res = xy - tt[:, None] * slope
    se = math.sqrt(float((res ** 2).sum()) / (2.0 * (len(a) - 2)) / s2)
    return math.hypot(float(np.hypot(*(v - slope))), se)


def velocity_errors(rows: np.ndarray, truth: np.ndarray, reach: float = 0.5) -> np.ndarray:
    """Velocity errors [m/s] of tracked obstacles against ground truth: each row of ``rows``
    (K, >= 4: x, y, vx, vy) is matched to the nearest true disc of ``truth`` (M, 5: x, y, r,
    vx, vy) whose centre lies within ``reach`` [m]; unmatched rows are left out."""
    rows = np.atleast_2d(np.asarray(rows, float))
    truth = np.asarray(truth, float).reshape(-1, 5)
    if not len(rows) or not len(truth):
        return np.zeros(0)
    d = np.hypot(rows[:, None, 0] - truth[None, :, 0], rows[:, None, 1] - truth[None, :, 1])
    j = d.argmin(axis=1)
    ok = d[np.arange(len(rows)), j] <= reach
    return np.hypot(rows[ok, 2] - truth[j[ok], 3], rows[ok, 3] - truth[j[ok], 4])
