"""Timing a passage past moving discs: a space-time wavefront over the way ahead.

The DWA looks ``MovingObstacles.horizon`` ahead and the escape guard ``guard_horizon``. A disc
that sweeps to and fro across the path (a corridor's width, bouncing off both walls) closes
the way again before the robot is through its lane: the robot drives in, escapes, and does
so again. ``plan_passage`` looks ``passage_horizon`` [s] ahead instead.

- The way ahead is the path from the robot's progress point, ``passage_ahead`` [m] long. Cells
  of ``res`` [m] cover it and ``pad`` [m] around it; each cell has the arc length of the
  nearest point of the way (``along``) and its distance from it (``lateral``).
- A cell is statically free when no static point lies within the robot's reach of its centre
  (``r_sum``). At step j (time j * dt, dt = ``SLACK`` times the time to cross a cell at
  ``v_max``: diagonal steps run at 1.18 v_max, the way is a timing, not a trajectory), a cell
  is taken when a predicted disc centre lies within the disc's radius + ``r_sum`` + the
  guard's margin (``MovingObstacles.guard_margin``) of it. The guard keeps its own larger
  margins on every command; these are the discs as they are predicted to be.
- The cells the robot can be in at step j + 1 are those at or next to a cell it can be in at
  step j, no farther back along the way (the base drives forward only), free, and not taken.
  Step 0 holds the robot's cell.
- Arrival is the first step at which a cell at the way's end (within ``res`` of its arc
  length) can be reached. Without one in the horizon, the farthest cell along the way
  reachable at the last step is the end (``reached`` False). When no cell is reachable at
  some step the robot cannot keep clear of the discs: None (the escape guard's case).
- Tracing back from the end through the reachable sets gives the way, where to be when. At
  each step back it takes the reachable neighbour with the most clearance from the discs (up
  to ``CLEARANCE_CAP``), then the one farthest along, nearest the way and nearest where the
  last way meant to be then (``previous``).

``delay`` is the arrival's lateness against the same wavefront without discs: 0 when the
discs do not hold the robot up. ``FusionController`` lets a way take over only when it is
late and the guard has had to act shortly before (a plain crossing stays the DWA's).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.spatial import cKDTree

from .predictive import MovingObstacles

CLEARANCE_CAP = 0.3      # [m] more clearance than this from the discs does not count
SLACK = 1.2              # a step takes this much longer than a cell's width at v_max
MAX_CELLS = 20000        # a larger window is coarsened to this many cells


@dataclass(frozen=True)
class Passage:
    """The way past the discs: positions ``xy`` (J + 1, 2) [m] at times ``times`` (J + 1,)
    [s] from now, whether it reaches the way's end (``reached``) and its lateness [s] against
    the same way without discs (``delay``)."""

    times: np.ndarray
    xy: np.ndarray
    reached: bool
    delay: float

    def at(self, t: np.ndarray) -> np.ndarray:
        """Where the way is at times ``t`` (T,) [s] from its start (T, 2) [m]; NaN past its
        end."""
        t = np.asarray(t, float)
        out = np.column_stack([np.interp(t, self.times, self.xy[:, 0]),
                               np.interp(t, self.times, self.xy[:, 1])])
        out[(t < 0.0) | (t > self.times[-1])] = np.nan
        return out

    def target(self, lead: float, v_max: float, acc: float,
               still: float = 0.1) -> tuple[np.ndarray, float]:
        """Where to head and how fast at most. The way's position ``lead`` [s] from now is
        the place to head for. When the way stays within ``still`` [m] of its start (the
        centre of the robot's cell) until then, the robot waits: speed 0, heading for the
        first position farther off (the way's end if none). Otherwise it may drive at
        ``v_max``, but no faster than stops it (at ``acc`` [m/s^2]) where the way next stands
        still for two steps or more."""
        j = int(np.searchsorted(self.times, lead, side='right')) - 1
        j = min(max(j, 1), len(self.xy) - 1)
        step = np.hypot(*np.diff(self.xy, axis=0).T)
        if float(np.hypot(*(self.xy[j] - self.xy[0]))) <= still:
            far = np.flatnonzero(np.hypot(*(self.xy - self.xy[0]).T) > still)
            return self.xy[far[0] if far.size else -1].copy(), 0.0
        pause = np.flatnonzero((step[:-1] == 0.0) & (step[1:] == 0.0))
        if not pause.size:
            return self.xy[j].copy(), v_max
        d = float(step[:pause[0]].sum())
        return self.xy[j].copy(), min(v_max, math.sqrt(2.0 * acc * d))


def way_ahead(path: np.ndarray, path_s: np.ndarray, s: float, length: float) -> np.ndarray:
    """The path (M, 2) [m] with arc lengths ``path_s`` (M,) from arc length ``s`` to
    ``s + length`` (or its end): (P, 2), its first and last points on the path there."""
    path = np.asarray(path, float).reshape(-1, 2)
    if len(path) < 2:
        return path.copy()
    end = min(s + length, float(path_s[-1]))
    inner = path[(path_s > s) & (path_s < end)]
    at = np.array([s, end])
    ends = np.column_stack([np.interp(at, path_s, path[:, 0]), np.interp(at, path_s, path[:, 1])])
    return np.vstack([ends[:1], inner, ends[1:]])


def _resample(route: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` [m] along the polyline ``route`` and their arc lengths."""
    seg = np.hypot(*np.diff(route, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    if s[-1] <= 0.0:
        return route[:1].copy(), np.zeros(1)
    at = np.append(np.arange(0.0, s[-1], step), s[-1])
    return np.column_stack([np.interp(at, s, route[:, 0]), np.interp(at, s, route[:, 1])]), at


def _grow(reach: np.ndarray, along: np.ndarray, back: float) -> np.ndarray:
    """The cells at or next to (8-neighbourhood) a True cell of ``reach``, moving no more
    than ``back`` [m] backwards along the way (``along``: each cell's arc length)."""
    out = reach.copy()
    h, w = reach.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            src = reach[max(-dr, 0):h - max(dr, 0), max(-dc, 0):w - max(dc, 0)]
            a_src = along[max(-dr, 0):h - max(dr, 0), max(-dc, 0):w - max(dc, 0)]
            dst = (slice(max(dr, 0), h - max(-dr, 0)), slice(max(dc, 0), w - max(-dc, 0)))
            out[dst] |= src & (along[dst] >= a_src - back)
    return out


def _wavefront(start: tuple[int, int], free: np.ndarray, taken: np.ndarray | None,
               goal: np.ndarray, steps: int, along: np.ndarray,
               back: float) -> tuple[list[np.ndarray], int | None]:
    """Reachable sets per step (from ``start``, through ``free`` cells not ``taken`` (T, H, W)
    at that step, see ``_grow``) until one meets ``goal``: the sets and that step (None: not
    in ``steps``)."""
    reach = np.zeros_like(free)
    reach[start] = True
    sets = [reach]
    if (reach & goal).any():
        return sets, 0
    for j in range(1, steps + 1):
        reach = _grow(reach, along, back) & free
        if taken is not None:
            reach &= ~taken[j]
        sets.append(reach)
        if not reach.any():
            return sets, None
        if (reach & goal).any():
            return sets, j
    return sets, None


def _off(cells: np.ndarray, prev: np.ndarray | None, j: int) -> np.ndarray | float:
    """How far cells (..., 2) lie from where the last way meant to be at step j [m]."""
    if prev is None or not np.isfinite(prev[j]).all():
        return 0.0
    return np.hypot(cells[..., 0] - prev[j, 0], cells[..., 1] - prev[j, 1])


def plan_passage(xy: np.ndarray, route: np.ndarray, static: np.ndarray,
                 moving: MovingObstacles, r_sum: float, v_max: float,
                 horizon: float, res: float = 0.1, pad: float = 1.5,
                 previous=None) -> Passage | None:
    """The timed way from ``xy`` along ``route`` (P, 2) [m] past the discs of ``moving``,
    with ``static`` points (N, 2) [m] (see the module docstring); None when the robot cannot
    keep clear of the discs in the window, or with nothing to plan. ``previous``: a function
    of the times (T,) [s] from now giving where the last way meant to be then (T, 2) [m]
    (NaN where it does not say); the way keeps near it where it can."""
    xy = np.asarray(xy, float)
    route = np.asarray(route, float).reshape(-1, 2)
    if not len(moving) or len(route) < 2 or v_max <= 0.0 or horizon <= 0.0:
        return None
    pts = np.vstack([route, xy[None]])
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    size = hi - lo
    res = max(res, math.sqrt(size[0] * size[1] / MAX_CELLS))
    w, h = (int(math.ceil(v / res)) for v in size)
    cx = lo[0] + (np.arange(w) + 0.5) * res
    cy = lo[1] + (np.arange(h) + 0.5) * res
    cells = np.stack(np.meshgrid(cx, cy), axis=-1)               # (h, w, 2)
    flat = cells.reshape(-1, 2)
    start = (int(np.clip((xy[1] - lo[1]) // res, 0, h - 1)),
             int(np.clip((xy[0] - lo[0]) // res, 0, w - 1)))

    free = np.ones(h * w, bool)
    static = np.asarray(static, float).reshape(-1, 2)
    near = static[((static >= lo - r_sum) & (static <= hi + r_sum)).all(axis=1)]
    if len(near):
        free = cKDTree(near).query(flat, k=1, distance_upper_bound=r_sum)[0] > r_sum
    free = free.reshape(h, w)
    free[start] = True

    samples, s = _resample(route, res)
    d, nearest = cKDTree(samples).query(flat, k=1)
    along = np.where(d <= pad, s[nearest], -1.0).reshape(h, w)
    lateral = d.reshape(h, w)
    goal = (along >= s[-1] - res) & free
    if not goal.any():
        return None

    dt = SLACK * res / v_max
    steps = max(1, int(horizon / dt))
    tau = np.arange(steps + 1) * dt
    centres, _ = moving.centres(tau)
    reach = moving.rows[:, 4] + r_sum + moving.guard_margin
    gap = np.full((steps + 1, h * w), np.inf)
    for c, rr in zip(centres, reach):
        dist = np.hypot(flat[None, :, 0] - c[:, None, 0], flat[None, :, 1] - c[:, None, 1])
        gap = np.minimum(gap, dist - rr)
    taken = (gap <= 0.0).reshape(steps + 1, h, w)

    prev = None if previous is None else np.asarray(previous(tau), float)
    back = 1e-9 * res
    sets, arrive = _wavefront(start, free, taken, goal, steps, along, back)
    if not sets[-1].any():
        return None
    _, free_arrive = _wavefront(start, free, None, goal, steps, along, back)
    if arrive is None:
        last, delay = len(sets) - 1, math.inf
        score = np.where(sets[last], along - lateral - _off(cells, prev, last), -np.inf)
    else:
        last = arrive
        delay = (arrive - (free_arrive if free_arrive is not None else arrive)) * dt
        score = np.where(sets[last] & goal, -np.hypot(*(cells - route[-1]).transpose(2, 0, 1)),
                         -np.inf)
    end = np.unravel_index(int(np.argmax(score)), score.shape)
    clear = np.minimum(gap.reshape(steps + 1, h, w), CLEARANCE_CAP)
    way = [end]
    for j in range(last - 1, -1, -1):
        r, c = way[-1]
        r0, r1, c0, c1 = max(r - 1, 0), min(r + 2, h), max(c - 1, 0), min(c + 2, w)
        ok = sets[j][r0:r1, c0:c1] & (along[r, c] >= along[r0:r1, c0:c1] - back)
        key = np.where(ok, clear[j, r0:r1, c0:c1] * 1e3 + along[r0:r1, c0:c1]
                       - lateral[r0:r1, c0:c1] - _off(cells[r0:r1, c0:c1], prev, j), -np.inf)
        k = np.unravel_index(int(np.argmax(key)), key.shape)
        way.append((r0 + k[0], c0 + k[1]))
    way.reverse()
    out = np.array([cells[r, c] for r, c in way])
    return Passage(tau[:last + 1], out, arrive is not None, max(delay, 0.0))
