"""The improved Dynamic Window Approach (paper Sections 3.1.2-3.2.1), vectorised with numpy.

One control step: sample the window V_r = V_s & V_d & V_a (eqs. 7-10) on a (v, w) grid,
roll every sample out at once with eq. 6, measure each arc point's clearance to the sensed
obstacle points (a local distance transform built once per step, exact distances near
obstacles), drop colliding arcs, score the rest with
G = sigma(alpha*heading + beta*dist + gamma*velocity + theta*trajcost) (eq. 15; eq. 11 is
theta = 0, the traditional DWA), each term normalised by its sum over the evaluated arcs
(eqs. 12-14), and return the best (v, w). The per-point work (rollout, clearance, heading,
trajcost) runs in two small numba kernels; the numpy functions below are the reference
forms of the same equations (and the 'kdtree'/'brute' clearance path uses them).

Choices beyond the paper (each a DWAConfig field): dist is the arc's clearance capped at
dist_cap; eq. 9 uses the distance along the arc to its first contact; arcs slower than
v_floor are also judged on (v_floor, w); trajcost adds heading/180 and clearance/dist_cap
per point, 0 from the first contact on, averaged over the same arc length for every
sample, and is normalised like eqs. 12-14; loops beyond max_turn per horizon are not
sampled; heading counts the turn made ('turn' mode).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from numba import njit
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..errors import ConfigError
from .predictive import MovingObstacles, reach_standing, track_clearance, track_points
from .robot import RobotConfig, _check_number, wrap_angle

MAX_FIELD_CELLS = 250_000      # distance-field size cap (about 5 ms of EDT)
_SMOOTHING = ('none', 'fox')
_CLEARANCE = ('grid', 'kdtree', 'brute')
_HEADING = ('turn', 'end', 'mean')
_TRAJCOST = ('paper', 'unit')
_TRAJCOST_LENGTH = ('window', 'full')


@dataclass(frozen=True)
class DWAConfig:
    """Weights and options of the improved DWA (units in brackets).

    alpha, beta, gamma, theta: weights of heading, dist, velocity and trajcost (eq. 15);
    the paper's tuned values are the defaults, theta = 0 gives the traditional DWA (eq. 11).
    predict_time [s] / sim_dt [s]: rollout horizon and integration step (None: the robot's
    predict_time and control period dt). dist_cap [m]: clearance above this counts as open
    space. obstacle_radius [m]: radius given to every obstacle point (a safety margin).
    smoothing: 'none' (default) or 'fox' - the sigma of Fox et al. 1997, a Gaussian filter
    of width smoothing_sigma [samples] over the (v, w) grid of weighted sums; the default is
    'none' because the paper's sigma is a constant factor, which does not change the argmax.
    clearance_method: 'grid' (default: a local Euclidean distance transform of cell size
    grid_resolution [m], bilinear lookup, exact KD-tree distances for every arc point that
    comes within ``exact_margin`` [m] of collision, so collision tests stay exact while
    scores carry at most ~1.5 cells of error), 'kdtree' (exact everywhere, slower) or
    'brute' (all pairs; for checks on tiny inputs).
    heading_mode: 'turn' (default): the angle between the heading at the end of the arc and
    the direction to the goal, counted along the turn the arc made, so that an arc looping
    past the goal direction (|w|*predict_time > pi happens with the paper's w_max = 2*pi)
    does not score as if it faced the goal; equal to the paper's angle for arcs turning
    less than half a circle toward the goal. 'end': the paper's wrapped angle. 'mean':
    the 'turn' angle averaged over the arc's points.
    trajcost_units: 'unit' (default): per point heading/180 + clearance/dist_cap, both in
    [0, 1] so that neither half swamps the other; 'paper': heading [deg] + clearance [m]
    added raw as in the pseudocode (the heading half then dominates).
    trajcost_length: 'window' (default): every arc's trajcost averages its points over the
    same length - that of the slowest arc in the window, at least v_floor * predict_time -
    so that a faster arc is not marked down merely for reaching farther (toward obstacles
    and past the goal) in the same time; 'full': each arc's whole rollout, literally.
    v_floor [m/s]: arcs (v, w) slower than this are also judged on the arc (v_floor, w) -
    where the robot goes if it speeds up - for dist, trajcost and eq. 9 (0 disables), so
    that creeping or standing still toward an obstacle does not look safer than driving
    toward it; collisions are still tested on the real arcs. The look-ahead arcs meet the
    static points and only those predicted moving discs that would reach the robot standing
    where it is (``predictive.reach_standing``): the look-ahead's poses are not where the
    robot is at their times, and waiting while a disc crosses ahead is safe when the real
    arc stays clear of it, but not while one comes at the robot. goal_radius [m]: arc points
    within it of the local goal score full heading (an arc through the goal is not penalised for
    pointing past it).
    max_turn [rad]: arcs that would turn more than this over the horizon are left out of the
    sampled window (|w| <= max_turn / predict_time; None keeps all). With the paper's
    w_max = 2*pi an arc can loop several times in 3 s; such loops keep their clearance and
    speed, and with the weak paper heading weight the traditional DWA would circle at full
    speed. Default pi: at most a half turn per horizon.
    turn_gain [1/s]: gain of the in-place turn toward the goal when nothing is admissible.
    """

    alpha: float = 0.06
    beta: float = 0.20
    gamma: float = 0.25
    theta: float = 2.0
    predict_time: float | None = None
    sim_dt: float | None = None
    dist_cap: float = 0.5
    obstacle_radius: float = 0.05
    smoothing: str = 'none'
    smoothing_sigma: float = 1.0
    clearance_method: str = 'grid'
    grid_resolution: float = 0.05
    exact_margin: float = 0.15
    heading_mode: str = 'turn'
    trajcost_units: str = 'unit'
    trajcost_length: str = 'window'
    v_floor: float = 0.3
    goal_radius: float = 0.2
    max_turn: float | None = math.pi
    turn_gain: float = 2.0

    def __post_init__(self) -> None:
        for name in ('alpha', 'beta', 'gamma', 'theta', 'obstacle_radius', 'v_floor',
                     'goal_radius'):
            object.__setattr__(self, name, _check_number(name, getattr(self, name),
                                                         non_negative=True))
        for name in ('dist_cap', 'smoothing_sigma', 'turn_gain', 'grid_resolution',
                     'exact_margin'):
            object.__setattr__(self, name, _check_number(name, getattr(self, name), positive=True))
        for name in ('predict_time', 'sim_dt', 'max_turn'):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _check_number(name, getattr(self, name),
                                                             positive=True))
        for name, allowed in (('smoothing', _SMOOTHING), ('clearance_method', _CLEARANCE),
                              ('heading_mode', _HEADING), ('trajcost_units', _TRAJCOST),
                              ('trajcost_length', _TRAJCOST_LENGTH)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f'{name} must be one of {allowed}, got {getattr(self, name)!r}')
        if self.exact_margin < 2.2 * self.grid_resolution:
            raise ConfigError(f'exact_margin ({self.exact_margin}) must be >= 2.2 * '
                              f'grid_resolution ({2.2 * self.grid_resolution:.4g}) '
                              f'so that collision tests stay exact')
        if self.alpha + self.beta + self.gamma + self.theta <= 0.0:
            raise ConfigError('at least one of alpha, beta, gamma, theta must be > 0')


@dataclass
class DWAResult:
    """One DWA decision. ``scores`` is -inf for samples that were not evaluated."""

    v: float
    w: float
    trajectory: np.ndarray              # (T, 3) rollout of the chosen command
    admissible: bool                    # at least one sample in V_r without collision
    samples: np.ndarray                 # (S, 2) sampled (v [m/s], w [rad/s])
    scores: np.ndarray                  # (S,) G of eq. 15, -inf where excluded
    valid: np.ndarray                   # (S,) bool: in V_r and collision-free
    colliding: np.ndarray               # (S,) bool
    clearance: np.ndarray               # (S,) [m] min clearance of each arc beyond the radii
    best: int                           # index of the chosen sample, -1 when none was admissible
    terms: dict[str, np.ndarray] = field(default_factory=dict)  # normalised terms (S,)
    trajectories: np.ndarray | None = None  # (S, T, 3) when asked for
    first_contact: np.ndarray | None = None  # (S,) [s] time of each arc's first contact, inf


# --- the equations, one function each ----------------------------------------------------

def velocity_space(robot: RobotConfig) -> tuple[float, float, float, float]:
    """Eq. 7: V_s = [v_min, v_max] x [-w_max, w_max] -> (v_lo, v_hi, w_lo, w_hi)."""
    return robot.v_min, robot.v_max, -robot.w_max, robot.w_max


def dynamic_window(robot: RobotConfig, v: float, w: float) -> tuple[float, float, float, float]:
    """Eq. 8: V_d = [v - a_v*dt, v + a_v*dt] x [w - a_w*dt, w + a_w*dt] (dt: control period)."""
    dv, dw = robot.acc_v_max * robot.dt, robot.acc_w_max * robot.dt
    return v - dv, v + dv, w - dw, w + dw


def window_bounds(robot: RobotConfig, v: float, w: float) -> tuple[float, float, float, float]:
    """V_s & V_d (the first two sets of eq. 10). If the current velocity lies outside V_s the
    window is clamped into V_s so that it is never empty."""
    s = velocity_space(robot)
    d = dynamic_window(robot, v, w)
    v_lo, v_hi = max(s[0], d[0]), min(s[1], d[1])
    w_lo, w_hi = max(s[2], d[2]), min(s[3], d[3])
    if v_lo > v_hi:
        v_lo = v_hi = min(max(v, s[0]), s[1])
    if w_lo > w_hi:
        w_lo = w_hi = min(max(w, s[2]), s[3])
    return v_lo, v_hi, w_lo, w_hi


def limit_turn(w_lo: float, w_hi: float, w_limit: float) -> tuple[float, float]:
    """Keep |w| <= w_limit [rad/s] inside the window [w_lo, w_hi]; when the window lies
    wholly beyond the limit (the robot turns faster than that now), keep its edge nearest 0."""
    lo, hi = max(w_lo, -w_limit), min(w_hi, w_limit)
    if lo > hi:
        lo = hi = w_lo if w_lo > 0.0 else w_hi
    return lo, hi


def sample_axis(lo: float, hi: float, resolution: float) -> np.ndarray:
    """Evenly spaced samples from lo to hi (both included), spacing at most ``resolution``."""
    if hi - lo <= 1e-12:
        return np.array([lo])
    n = int(math.ceil((hi - lo) / resolution - 1e-9)) + 1
    return np.linspace(lo, hi, n)


def admissible_velocities(v: np.ndarray, w: np.ndarray, dist: np.ndarray,
                          robot: RobotConfig) -> np.ndarray:
    """Eq. 9: V_a = {v <= sqrt(2*dist*a_v) and |w| <= sqrt(2*dist*a_w)}: the robot can brake
    to a stop before the nearest obstacle on the arc, ``dist`` [m] being the distance along
    the arc to the first point where it would touch one (inf: none on the arc)."""
    d = np.maximum(dist, 0.0)
    return (v <= np.sqrt(2.0 * d * robot.acc_v_max) + 1e-12) & \
        (np.abs(w) <= np.sqrt(2.0 * d * robot.acc_w_max) + 1e-12)


def rollout(pose: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Eq. 6 applied ``steps`` times to every (v, w) at once -> (S, steps + 1, 3), start
    included."""
    k = np.arange(steps + 1, dtype=np.float64)
    yaw = pose[2] + np.outer(w * dt, k)                        # (S, T)
    x = np.empty_like(yaw)
    y = np.empty_like(yaw)
    x[:, 0], y[:, 0] = pose[0], pose[1]
    vd = (v * dt)[:, None]
    np.cumsum(vd * np.cos(yaw[:, :-1]), axis=1, out=x[:, 1:])
    np.cumsum(vd * np.sin(yaw[:, :-1]), axis=1, out=y[:, 1:])
    x[:, 1:] += pose[0]
    y[:, 1:] += pose[1]
    return np.stack((x, y, yaw), axis=-1)


def point_clearance(points: np.ndarray, obstacles: np.ndarray, upper: float,
                    method: str = 'kdtree', *, cell: float = 0.05,
                    exact_below: float = 0.0) -> np.ndarray:
    """Distance [m] from each point (..., 2) to the nearest obstacle point, capped at ``upper``.

    'kdtree' and 'brute' are exact; 'grid' is a distance transform of cell size ``cell`` [m]
    over the points' bounding box grown by ``upper``, exact (KD-tree) where below ``exact_below``.
    """
    flat = np.ascontiguousarray(points.reshape(-1, 2))
    if obstacles.shape[0] == 0 or flat.shape[0] == 0:
        return np.full(points.shape[:-1], float(upper))
    if method == 'brute':
        d = np.sqrt(((flat[:, None, :] - obstacles[None, :, :]) ** 2).sum(-1)).min(axis=1)
    elif method == 'grid':
        grid = _grid_field(flat, obstacles, upper, cell)
        if grid is None:
            return np.full(points.shape[:-1], float(upper))
        field, lo, near = grid
        near = near[np.argsort(near[:, 0], kind='stable')]
        d = _field_lookup(flat, field, float(lo[0]), float(lo[1]), float(cell),
                          np.ascontiguousarray(near[:, 0]), np.ascontiguousarray(near[:, 1]),
                          float(exact_below), float(upper))
    else:
        d, _ = cKDTree(obstacles).query(flat, k=1, distance_upper_bound=upper)
    return np.minimum(d, upper).reshape(points.shape[:-1])


def _grid_field(pts: np.ndarray, obs: np.ndarray, upper: float, cell: float):
    """Distance transform [m] over the points' bounding box grown by ``upper``; returns
    (field, lower-left corner, obstacles inside the box) or None when no obstacle is inside."""
    lo = pts.min(axis=0) - upper
    hi = pts.max(axis=0) + upper
    # farther ones are > upper from every point
    obs = obs[((obs >= lo) & (obs <= hi)).all(axis=1)]
    if obs.shape[0] == 0:
        return None
    shape = (np.ceil((hi - lo) / cell).astype(np.int64) + 2)[::-1]      # (rows = y, cols = x)
    idx = np.rint((obs - lo) / cell).astype(np.int64)
    free = np.ones(shape, dtype=bool)
    free[idx[:, 1], idx[:, 0]] = False
    field = ndimage.distance_transform_edt(free, sampling=cell)
    return np.ascontiguousarray(field, dtype=np.float64), lo, np.ascontiguousarray(obs)


@njit(cache=True)
def _field_lookup(pts, field, lox, loy, cell, obs_x, obs_y,  # pragma: no cover
                  exact_below, upper):
    """Bilinear lookup of the distance field at points (P, 2); exact where the field says
    closer than ``exact_below`` [m] (obstacles sorted by x)."""
    n = pts.shape[0]
    rows, cols = field.shape
    out = np.empty(n)
    for i in range(n):
        fx = (pts[i, 0] - lox) / cell
        fy = (pts[i, 1] - loy) / cell
        ix = min(max(int(np.floor(fx)), 0), cols - 2)
        iy = min(max(int(np.floor(fy)), 0), rows - 2)
        tx = min(max(fx - ix, 0.0), 1.0)
        ty = min(max(fy - iy, 0.0), 1.0)
        d = (field[iy, ix] * (1.0 - tx) * (1.0 - ty) + field[iy, ix + 1] * tx * (1.0 - ty)
             + field[iy + 1, ix] * (1.0 - tx) * ty + field[iy + 1, ix + 1] * tx * ty)
        if d < exact_below:
            d = _nearest_sorted(pts[i, 0], pts[i, 1], obs_x, obs_y, exact_below, upper)
        out[i] = min(d, upper)
    return out


@njit(cache=True)
def _rollout_nb(x0, y0, yaw0, v, w, dt, steps):  # pragma: no cover - jit
    """Eq. 6 for every sample, compiled; cos/sin of the heading advance by a rotation
    (two trig calls per arc), which equals ``rollout`` to rounding."""
    n = v.shape[0]
    out = np.empty((n, steps + 1, 3))
    for s in range(n):
        x, y = x0, y0
        c, sn = np.cos(yaw0), np.sin(yaw0)
        cd, sd = np.cos(w[s] * dt), np.sin(w[s] * dt)
        step = v[s] * dt
        out[s, 0, 0], out[s, 0, 1], out[s, 0, 2] = x, y, yaw0
        for k in range(1, steps + 1):
            x += step * c
            y += step * sn
            c, sn = c * cd - sn * sd, sn * cd + c * sd
            out[s, k, 0], out[s, k, 1], out[s, k, 2] = x, y, yaw0 + w[s] * dt * k
    return out


@njit(cache=True)
def _bbox(trajs):  # pragma: no cover - jit
    """(x_min, y_min, x_max, y_max) of all arc points."""
    x0, y0 = trajs[0, 0, 0], trajs[0, 0, 1]
    x1, y1 = x0, y0
    for s in range(trajs.shape[0]):
        for k in range(trajs.shape[1]):
            x, y = trajs[s, k, 0], trajs[s, k, 1]
            x0, x1 = min(x0, x), max(x1, x)
            y0, y1 = min(y0, y), max(y1, y)
    return x0, y0, x1, y1


@njit(cache=True)
def _nearest_sorted(x, y, obs_x, obs_y, radius, upper):  # pragma: no cover - jit
    """Exact distance from (x, y) to the nearest obstacle, obstacles sorted by x; only those
    with |dx| <= radius are visited. Returns ``upper`` if none is closer."""
    lo, hi = 0, obs_x.shape[0]
    target = x - radius
    while lo < hi:                      # first obstacle with obs_x >= x - radius
        mid = (lo + hi) // 2
        if obs_x[mid] < target:
            lo = mid + 1
        else:
            hi = mid
    q_min = upper * upper
    j = lo
    while j < obs_x.shape[0] and obs_x[j] <= x + radius:
        dx = x - obs_x[j]
        dy = y - obs_y[j]
        q = dx * dx + dy * dy
        if q < q_min:
            q_min = q
        j += 1
    return np.sqrt(q_min)


@njit(cache=True, inline='always')
def _atan2(y, x):  # pragma: no cover - jit
    """atan2 [rad] to within 1e-5 rad (Abramowitz & Stegun 4.4.49), 3x faster than libm."""
    ax, ay = abs(x), abs(y)
    mx, mn = max(ax, ay), min(ax, ay)
    if mx == 0.0:
        return 0.0
    a = mn / mx
    q = a * a
    r = a * (0.9998660 + q * (-0.3302995 + q * (0.1801410 + q * (-0.0851330 + q * 0.0208351))))
    if ay > ax:
        r = 0.5 * np.pi - r
    if x < 0.0:
        r = np.pi - r
    return -r if y < 0.0 else r


@njit(cache=True)
def _arc_terms_nb(trajs, field, lox, loy, cell, obs_x, obs_y, exact_below, upper, r_sum, c0,
                  gx, gy, dist_cap, unwrap, h_scale, c_scale, goal_radius, tc_len,
                  track_pts, n_timed, track_look):  # pragma: no cover
    """Per arc, in one pass over its points (start = index 0, clearance c0): the minimum
    clearance of points 1.. [m], the index of the first point with clearance <= 0 (-1: none),
    heading [deg] at the end and averaged, and trajcost - the formulas of
    point_clearance('grid'), heading_score and trajcost. The field value is replaced by the
    exact distance wherever it is below ``exact_below``. Once a point is within
    ``goal_radius`` of the goal, it and the later points score heading 180. Point k is also
    checked against the moving discs at their predicted positions at its time,
    ``track_pts`` (K, T, 3): x, y and reach (disc radius + r_sum + margin, < 0 beyond the
    horizon) from ``predictive.track_points`` (K = 0: no such check); only the first
    ``n_timed`` arcs against every disc, the others (not rolled out in time) against the
    discs of ``track_look`` (K,) only."""
    n, t = trajs.shape[0], trajs.shape[1]
    n_tracks = track_pts.shape[0]
    rows, cols = field.shape
    first_hit = np.full(n, -1, dtype=np.int64)
    gr2 = goal_radius * goal_radius
    arc_min = np.empty(n)
    head_end = np.empty(n)
    head_mean = np.empty(n)
    tcost = np.empty(n)
    to_deg = 180.0 / np.pi
    for s in range(n):
        timed = s < n_timed
        m_arc = np.inf
        hsum = 0.0
        tsum = 0.0
        h = 0.0
        yaw0 = trajs[s, 0, 2]
        dyaw = trajs[s, 1, 2] - yaw0 if t > 1 else 0.0
        c, sn = np.cos(yaw0), np.sin(yaw0)
        c00, s00 = c, sn
        cd, sd = np.cos(dyaw), np.sin(dyaw)
        at_goal = False
        for k in range(t):
            x, y = trajs[s, k, 0], trajs[s, k, 1]
            if k == 0:
                cl = c0
            else:
                fx = (x - lox) / cell
                fy = (y - loy) / cell
                ix = min(max(int(np.floor(fx)), 0), cols - 2)
                iy = min(max(int(np.floor(fy)), 0), rows - 2)
                tx = min(max(fx - ix, 0.0), 1.0)
                ty = min(max(fy - iy, 0.0), 1.0)
                d = (field[iy, ix] * (1.0 - tx) * (1.0 - ty) + field[iy, ix + 1] * tx * (1.0 - ty)
                     + field[iy + 1, ix] * (1.0 - tx) * ty + field[iy + 1, ix + 1] * tx * ty)
                if d < exact_below:
                    d = _nearest_sorted(x, y, obs_x, obs_y, exact_below, upper)
                cl = min(d, upper) - r_sum
                for j in range(n_tracks):
                    if not (timed or track_look[j]):
                        continue
                    reach = track_pts[j, k, 2]
                    lim = cl + reach
                    if reach >= 0.0 and lim > 0.0:
                        dx = x - track_pts[j, k, 0]
                        dy = y - track_pts[j, k, 1]
                        q = dx * dx + dy * dy
                        if q < lim * lim:
                            cl = np.sqrt(q) - reach
                m_arc = min(m_arc, cl)
                if cl <= 0.0 and first_hit[s] < 0:
                    first_hit[s] = k
            ux, uy = gx - x, gy - y
            at_goal = at_goal or ux * ux + uy * uy <= gr2
            if at_goal:
                e = 0.0
            elif unwrap:   # turned k*dyaw so far; the goal's bearing relative to the start heading
                e = abs(k * dyaw - _atan2(c00 * uy - s00 * ux, c00 * ux + s00 * uy))
                e = min(e, np.pi)
            else:        # the wrapped angle between heading (c, sn) and goal direction
                e = _atan2(abs(c * uy - sn * ux), c * ux + sn * uy)
            h = 180.0 - e * to_deg
            hsum += h
            if k <= tc_len[s]:
                if first_hit[s] < 0:    # points from the first collision on are unreachable: 0
                    tsum += h * h_scale + min(max(cl, 0.0), dist_cap) * c_scale
            c, sn = c * cd - sn * sd, sn * cd + c * sd
        arc_min[s] = m_arc
        head_end[s] = h
        head_mean[s] = hsum / t
        tcost[s] = tsum / (min(tc_len[s], t - 1) + 1)
    return arc_min, first_hit, head_end, head_mean, tcost


def heading_score(traj: np.ndarray, goal: np.ndarray, yaw0: float | None = None) -> np.ndarray:
    """heading (Section 3.1.3, Fig. 4b): 180 deg minus the angle between the robot's heading
    and the direction from its position to the goal, for poses (..., 3) -> [deg] in [0, 180].

    With ``yaw0`` (the start heading [rad]) the angle is counted along the turn made since
    the start: |(yaw - yaw0) - wrap(bearing - yaw0)|, capped at 180 deg ('turn' mode)."""
    direction = np.arctan2(goal[1] - traj[..., 1], goal[0] - traj[..., 0])
    if yaw0 is None:
        err = np.abs(wrap_angle(direction - traj[..., 2]))
    else:
        err = np.minimum(np.abs((traj[..., 2] - yaw0) - wrap_angle(direction - yaw0)), np.pi)
    return 180.0 - np.degrees(err)


def trajcost(heading_pts: np.ndarray, clearance: np.ndarray, dist_cap: float,
             units: str = 'unit', reachable: np.ndarray | None = None,
             included: np.ndarray | None = None) -> np.ndarray:
    """trajcost (Section 3.2.1 pseudocode): mean over the arc's points of heading + dist.

    Per point, heading is heading_score [deg] and dist the clearance [m] capped at dist_cap,
    both larger-is-better, since G is maximised; units 'unit' scales them to [0, 1] first
    (heading/180, dist/dist_cap). Points not ``reachable`` (from the first collision on)
    add 0; only ``included`` points (default all) are averaged. (S, T) arrays -> (S,).
    """
    hs, cs = _trajcost_scales(units, dist_cap)
    per_point = heading_pts * hs + np.clip(clearance, 0.0, dist_cap) * cs
    if reachable is not None:
        per_point = np.where(reachable, per_point, 0.0)
    if included is None:
        return per_point.mean(axis=-1)
    return np.where(included, per_point, 0.0).sum(axis=-1) / np.maximum(included.sum(axis=-1), 1)


def _trajcost_scales(units: str, dist_cap: float) -> tuple[float, float]:
    return (1.0 / 180.0, 1.0 / dist_cap) if units == 'unit' else (1.0, 1.0)


def normalise(term: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Eqs. 12-14: term(i) / sum of term over the evaluated trajectories (0 where not valid)."""
    out = np.where(valid, term, 0.0)
    total = out.sum()
    return out / total if total > 0.0 else np.zeros_like(out)


def evaluate(cfg: DWAConfig, heading: np.ndarray, dist: np.ndarray, velocity: np.ndarray,
             traj_cost: np.ndarray) -> np.ndarray:
    """Eq. 15 without sigma: alpha*heading + beta*dist + gamma*velocity + theta*trajcost
    (normalised terms; theta = 0 is eq. 11)."""
    return cfg.alpha * heading + cfg.beta * dist + cfg.gamma * velocity + cfg.theta * traj_cost


def smooth(scores: np.ndarray, valid: np.ndarray, shape: tuple[int, int],
           sigma: float) -> np.ndarray:
    """sigma of eqs. 11/15 after Fox et al. 1997: Gaussian smoothing of the weighted sum over
    neighbouring (v, w) samples; excluded samples count as 0, so velocities next to
    collisions lose score. Returns -inf where not valid."""
    g = np.where(valid, scores, 0.0).reshape(shape)
    out = ndimage.gaussian_filter(g, sigma=sigma, mode='nearest', truncate=2.0).ravel()
    return np.where(valid, out, -np.inf)


# --- the planner -----------------------------------------------------------------------

def _as_points(obstacles: object) -> np.ndarray:
    obs = np.asarray(obstacles if obstacles is not None else np.zeros((0, 2)), dtype=np.float64)
    if obs.size == 0:
        return np.zeros((0, 2))
    if obs.ndim != 2 or obs.shape[1] != 2:
        raise ConfigError(f'obstacles must have shape (N, 2), got {obs.shape}')
    return np.ascontiguousarray(obs[np.isfinite(obs).all(axis=1)])


class DWAPlanner:
    """The improved DWA for one robot; ``compute`` is one control step."""

    def __init__(self, robot: RobotConfig, cfg: DWAConfig | None = None) -> None:
        if not isinstance(robot, RobotConfig):
            raise ConfigError(f'robot must be a RobotConfig, got {type(robot).__name__}')
        self.robot = robot
        self.cfg = cfg if cfg is not None else DWAConfig()
        if not isinstance(self.cfg, DWAConfig):
            raise ConfigError(f'cfg must be a DWAConfig, got {type(self.cfg).__name__}')
        self.dt = self.cfg.sim_dt if self.cfg.sim_dt is not None else robot.dt
        horizon = (self.cfg.predict_time if self.cfg.predict_time is not None
                   else robot.predict_time)
        self.steps = max(1, int(round(horizon / self.dt)))
        self.r_sum = robot.radius + self.cfg.obstacle_radius
        self.v_floor = min(self.cfg.v_floor, robot.v_max)      # look-ahead speed of slow arcs
        # Beyond this clearance neither dist (capped) nor V_a (eq. 9) can change.
        ub = max(self.cfg.dist_cap, robot.v_max ** 2 / (2.0 * robot.acc_v_max),
                 robot.w_max ** 2 / (2.0 * robot.acc_w_max))
        self.upper = self.r_sum + ub + 1e-6

    def rollout_samples(self, pose: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """(S, T, 3) arcs of the given (v, w) samples from ``pose``."""
        return _rollout_nb(float(pose[0]), float(pose[1]), float(pose[2]),
                           np.ascontiguousarray(samples[:, 0]),
                           np.ascontiguousarray(samples[:, 1]),
                           float(self.dt), int(self.steps))

    def _trajcost_points(self, v: np.ndarray, v_lo: float) -> np.ndarray:
        """Index of the last arc point trajcost counts, per sample: with trajcost_length
        'window' every arc is judged over the same length, that of the slowest arc in the
        window (at least v_floor * predict_time); with 'full' over its whole rollout."""
        last = np.full(len(v), self.steps, dtype=np.int64)
        if self.cfg.trajcost_length == 'window':
            length = max(v_lo, self.v_floor) * self.steps * self.dt
            moving = np.abs(v) > 1e-9
            k = np.floor(length / (np.abs(v[moving]) * self.dt) + 1e-9)
            last[moving] = np.minimum(k, self.steps).astype(np.int64)
        return last

    def _arc_terms(self, trajs: np.ndarray, obs: np.ndarray, goal: np.ndarray,
                   c0: float, tc_len: np.ndarray,
                   moving: MovingObstacles | None = None,
                   n_timed: int | None = None,
                   look: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Per arc of ``trajs`` (S >= 1 arcs, S, T, 3): min clearance of points 1.. [m] (static
        points and predicted moving discs: every disc for the first ``n_timed`` arcs (None:
        all), the discs of ``look`` (K,) bool (None: none) for the others), first colliding
        point index (-1: none), heading at the end and mean [deg], trajcost over points
        0..tc_len (``_trajcost_points``)."""
        cfg = self.cfg
        n_timed = trajs.shape[0] if n_timed is None else n_timed
        track_pts = track_points(moving, trajs.shape[1], self.dt, self.r_sum)
        look = np.zeros(track_pts.shape[0], dtype=np.bool_) if look is None \
            else np.ascontiguousarray(look, dtype=np.bool_)
        hs, cs = _trajcost_scales(cfg.trajcost_units, cfg.dist_cap)
        if cfg.clearance_method == 'grid':
            x0, y0, x1, y1 = _bbox(trajs)
            # Cell size: the configured one, coarser only if the field would get huge
            # (long horizons); the exact band widens with it so collision tests stay exact.
            area = (x1 - x0 + 2 * self.upper) * (y1 - y0 + 2 * self.upper)
            cell = max(cfg.grid_resolution, math.sqrt(area / MAX_FIELD_CELLS))
            margin = max(cfg.exact_margin, 2.2 * cell)
            grid = _grid_field(np.array([[x0, y0], [x1, y1]]), obs, self.upper,
                               cell) if obs.shape[0] else None
            if grid is None:     # nothing within reach: a field that is 'upper' everywhere
                field, lo, near = np.full((2, 2), self.upper), np.zeros(2), np.zeros((0, 2))
            else:
                field, lo, near = grid
            near = near[np.argsort(near[:, 0], kind='stable')]
            return _arc_terms_nb(trajs, field, float(lo[0]), float(lo[1]),
                                 float(cell), np.ascontiguousarray(near[:, 0]),
                                 np.ascontiguousarray(near[:, 1]),
                                 float(self.r_sum + margin), float(self.upper),
                                 float(self.r_sum), float(c0), float(goal[0]), float(goal[1]),
                                 float(cfg.dist_cap), cfg.heading_mode != 'end', hs, cs,
                                 float(cfg.goal_radius), tc_len, track_pts, n_timed, look)
        clear_pts = point_clearance(trajs[:, 1:, :2], obs, self.upper,
                                    cfg.clearance_method) - self.r_sum
        if moving is not None and len(moving):
            for arcs, sub in ((slice(0, n_timed), moving),
                              (slice(n_timed, None), moving.subset(look))):
                if len(sub) and len(clear_pts[arcs]):
                    clear_pts[arcs] = np.minimum(
                        clear_pts[arcs], track_clearance(trajs[arcs], sub, self.dt,
                                                         self.r_sum)[:, 1:])
        full = np.concatenate((np.full((trajs.shape[0], 1), c0), clear_pts), axis=1)
        head_pts = heading_score(trajs, goal,
                                 None if cfg.heading_mode == 'end' else trajs[0, 0, 2])
        near_goal = ((trajs[..., :2] - goal) ** 2).sum(-1) <= cfg.goal_radius ** 2
        head_pts = np.where(np.maximum.accumulate(near_goal, axis=1), 180.0, head_pts)
        hit = clear_pts <= 0.0
        first_hit = np.where(hit.any(axis=1), hit.argmax(axis=1) + 1, -1)
        reach = np.concatenate((np.ones((len(trajs), 1), dtype=bool),
                                ~np.maximum.accumulate(hit, axis=1)), axis=1)
        included = np.arange(trajs.shape[1])[None, :] <= tc_len[:, None]
        return (clear_pts.min(axis=1), first_hit, head_pts[:, -1], head_pts.mean(axis=1),
                trajcost(head_pts, full, cfg.dist_cap, cfg.trajcost_units, reach, included))

    def compute(self, pose: object, velocity: object, local_goal: object, obstacles: object,
                *, max_speed: float | None = None, keep_trajectories: bool = False,
                moving: MovingObstacles | None = None) -> DWAResult:
        """Choose (v, w) for robot ``pose`` (x, y, yaw), current ``velocity`` (v, w), a
        ``local_goal`` (x, y) and obstacle points (N, 2) in the world frame [m].
        ``max_speed`` [m/s] optionally caps v (e.g. to brake for the final goal).
        ``moving``: tracked moving obstacles, checked pose by pose at their predicted
        positions (``core.control.predictive``); their points count only for the start
        pose's clearance. None (or none moving) is the paper's DWA unchanged."""
        pose = np.asarray(pose, dtype=np.float64).reshape(-1)
        vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
        goal = np.asarray(local_goal, dtype=np.float64).reshape(-1)
        if pose.shape != (3,) or vel.shape != (2,) or goal.shape != (2,):
            raise ConfigError(f'pose (3,), velocity (2,), local_goal (2,) expected, got '
                              f'{pose.shape}, {vel.shape}, {goal.shape}')
        if not (np.isfinite(pose).all() and np.isfinite(vel).all() and np.isfinite(goal).all()):
            raise ConfigError('pose, velocity and local_goal must be finite')
        obs = _as_points(obstacles)
        robot, cfg = self.robot, self.cfg
        if moving is not None and not len(moving) and not moving.points.shape[0]:
            moving = None

        v_lo, v_hi, w_lo, w_hi = window_bounds(robot, float(vel[0]), float(vel[1]))
        if max_speed is not None and np.isfinite(max_speed):
            v_hi = max(v_lo, min(v_hi, float(max_speed)))
        vs = sample_axis(v_lo, v_hi, robot.v_resolution)
        if cfg.max_turn is not None:
            w_lo, w_hi = limit_turn(w_lo, w_hi, cfg.max_turn / (self.steps * self.dt))
        ws = sample_axis(w_lo, w_hi, robot.w_resolution)
        samples = np.stack(np.meshgrid(vs, ws, indexing='ij'), axis=-1).reshape(-1, 2)

        # Only obstacles the arcs can come near matter: crop before building the field.
        if obs.shape[0]:
            reach = max(abs(v_lo), abs(v_hi), self.v_floor) * self.steps * self.dt + self.upper
            near = ((obs - pose[:2]) ** 2).sum(axis=1) <= reach * reach
            obs = obs[near]
        # Arcs slower than v_floor are also judged on the arc (v_floor, w) - where the robot
        # goes if it speeds up - so creeping or standing still toward an obstacle does not
        # look safer than driving (dist, trajcost, eq. 9); collisions use the real arcs.
        # Both sets are rolled out and scored in one pass over one distance field. The
        # proxy arcs meet the static points only: their poses are not where the robot is at
        # their times, and a predicted disc crossing ahead does not make waiting unsafe
        # (the real arc of a slow sample is checked against the discs in time) - except a
        # disc that would reach the robot standing where it is (``reach_standing``).
        slow = np.flatnonzero(samples[:, 0] < self.v_floor)
        geo = samples[slow].copy()
        geo[:, 0] = self.v_floor
        n = len(samples)
        both = self.rollout_samples(pose, np.concatenate((samples, geo)) if slow.size else samples)
        trajs = both[:n]                                                     # (S, T, 3)
        c0_obs = obs if moving is None or not moving.points.shape[0] else \
            np.concatenate((obs, moving.points))
        c0 = float(point_clearance(pose[None, :2], c0_obs, self.upper, 'brute')[0]) - self.r_sum
        tc_len = self._trajcost_points(np.concatenate((samples[:, 0], geo[:, 0])), v_lo)
        all_min, all_hit, all_head_end, all_head_mean, all_tc = self._arc_terms(
            both, obs, goal, c0, tc_len, moving, n,
            reach_standing(moving, pose[:2], self.r_sum, self.dt) if slow.size else None)
        arc_min, first_hit = all_min[:n], all_hit[:n]
        head_end, head_mean = all_head_end[:n], all_head_mean[:n]
        tc = all_tc[:n].copy()
        # Colliding: the arc enters an obstacle's disc; when already inside, going deeper.
        colliding = arc_min <= 0.0 if c0 > 0.0 else arc_min < c0 - 1e-9
        stop_dist = np.where(first_hit >= 0, first_hit * np.abs(samples[:, 0]) * self.dt, np.inf)
        clear = np.minimum(arc_min, c0)
        if slow.size:
            ext_hit = all_hit[n:]
            clear[slow] = np.minimum(clear[slow], all_min[n:])
            tc[slow] = all_tc[n:]
            stop_dist[slow] = np.where(ext_hit >= 0, ext_hit * self.v_floor * self.dt, np.inf)
        adm = admissible_velocities(samples[:, 0], samples[:, 1], stop_dist, robot) if c0 > 0.0 \
            else np.ones(len(samples), dtype=bool)   # in contact: escaping has priority over eq. 9
        valid = adm & ~colliding                                             # eq. 10
        head = head_mean if cfg.heading_mode == 'mean' else head_end
        terms = {
            'heading': normalise(head, valid),
            'dist': normalise(np.clip(clear, 0.0, cfg.dist_cap), valid),
            'velocity': normalise(np.maximum(samples[:, 0], 0.0), valid),
            'trajcost': normalise(tc, valid),
        }
        g = evaluate(cfg, terms['heading'], terms['dist'], terms['velocity'], terms['trajcost'])
        if cfg.smoothing == 'fox':
            scores = smooth(g, valid, (len(vs), len(ws)), cfg.smoothing_sigma)
        else:
            scores = np.where(valid, g, -np.inf)

        if valid.any():
            best = int(np.argmax(scores))
            v, w = float(samples[best, 0]), float(samples[best, 1])
            traj = trajs[best]
        else:
            best = -1
            v, w = 0.0, self._safe_turn(pose, vel, goal, c0)
            traj = rollout(pose, np.array([0.0]), np.array([w]), self.dt, self.steps)[0]
        return DWAResult(v=v, w=w, trajectory=traj, admissible=bool(valid.any()), samples=samples,
                         scores=scores, valid=valid, colliding=colliding, clearance=clear,
                         best=best, terms=terms,
                         trajectories=trajs if keep_trajectories else None,
                         first_contact=np.where(first_hit >= 0, first_hit * self.dt, np.inf))

    def _safe_turn(self, pose: np.ndarray, vel: np.ndarray, goal: np.ndarray, c0: float) -> float:
        """Nothing admissible: the command is v = 0. While the base still rolls (it brakes at
        acc_v_max), keep the current curvature, so that it stops on the arc it was on; once
        (nearly) at rest, turn in place toward the goal if the disc is not touching an
        obstacle (turning a disc in place sweeps nothing new), else 0 [rad/s]."""
        v0, w0 = float(vel[0]), float(vel[1])
        dv = self.robot.acc_v_max * self.robot.dt
        if abs(v0) > dv:
            return w0 * (abs(v0) - dv) / abs(v0)
        if c0 + self.cfg.obstacle_radius <= 0.0:
            return 0.0
        err = float(wrap_angle(math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2]))
        lo = max(-self.robot.w_max, w0 - self.robot.acc_w_max * self.robot.dt)
        hi = min(self.robot.w_max, w0 + self.robot.acc_w_max * self.robot.dt)
        return float(np.clip(self.cfg.turn_gain * err, lo, hi)) if lo <= hi else 0.0
