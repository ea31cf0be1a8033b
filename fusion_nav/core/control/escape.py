"""The escape guard: no command that leaves the robot where a predicted moving disc runs into it.

The DWA looks ``MovingObstacles.horizon`` ahead along arcs of constant (v, w); a robot that
brakes, creeps or turns in place inside a faster disc's future path is safe for that arc and
still gets hit later, when nothing it can do in time gets it out of the way. The guard
judges a command the way an inevitable-collision-state check does: a command is *safe* when,
after ``MovingObstacles.guard_hold`` [s] of it (whole control periods, at least one), some
escape manoeuvre keeps the robot clear of every predicted moving disc and of the static
points for the rest of ``guard_horizon`` [s]. Holding for longer than the one period the
command really lasts keeps a reserve: the guard turns away while an escape is still some
periods off its last moment, so that a disc seen late, a bounce or a new track does not find
the robot where no escape is left.

The escape manoeuvres (``escape_plans``) are the targets (v, w) of ``escape_targets`` -
forward and reverse at full and half speed, straight and turning at full rate either way, and
standing still - reached at the base's acceleration limits and then held, and forward or
reverse at full speed turning at full rate for ``TURN_TIME`` and then straight on (out of a
disc's line for a base too slow to outrun the disc or to turn first); the robot's state is
integrated as the base does (the command of each control period reached at once within
acc * dt, then held for the period, eq. 6 in sub-steps of ``sub_dt``).

``guard`` keeps the controller's command when it is safe; otherwise it takes the best-scoring
safe DWA sample (slowing down or swerving before the disc's line), else the safe escape target
whose best manoeuvre has most clearance on the way (up to 0.3 m) plus most clearance at its
end, from a robot standing there 3 s more (``end_gaps``, up to 0.3 m: out of the disc's way,
not running ahead of it), plus that end clearance of the target itself held on (within
+-0.3 m, -0.3 m when holding it is not safe: a command that only puts the way out off, such
as backing straight away from a disc that follows, loses to the way out), less 0.05 m per
unit of distance from the command and 0.1 m per w_max of turning (so that the robot stays on
its path's heading), and when none is safe the one whose first contact comes last (then the
shallowest). The disc margin is ``guard_margin`` plus ``guard_sigmas`` standard deviations of
the predicted position (at most ``max_margin``; with ``MovingObstacles.guard_measured`` from
the velocity uncertainty the track's own centres show, as the DWA's margin) plus the bounce
spread of the prediction. Static points count as contact at the robot radius + obstacle
radius (when the robot is already closer, only going closer counts). ``first_contacts`` is the
check for any set of (first command, escape) plans.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .dwa import point_clearance
from .predictive import MovingObstacles
from .robot import RobotConfig


@dataclass(frozen=True)
class GuardDecision:
    """The guard's command, whether it replaced the controller's, and why."""

    v: float
    w: float
    replaced: bool
    reason: str
    t_contact: float          # [s] first predicted contact of the chosen plan, inf: none
    clearance: float          # [m] least predicted clearance of the chosen plan


TURN_TIME = 1.5       # [s] the turn of a turn-then-straight escape
END_EXTRA = 3.0       # [s] how long a robot standing at a plan's end is checked (end_gaps)


def escape_targets(robot: RobotConfig) -> np.ndarray:
    """(E, 2) escape targets (v [m/s], w [rad/s]): v in {-v_max, -v_max/2, 0, v_max/2,
    v_max} x w in {-w_max, 0, w_max}."""
    vs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) * robot.v_max
    ws = np.array([-1.0, 0.0, 1.0]) * robot.w_max
    return np.stack(np.meshgrid(vs, ws, indexing='ij'), axis=-1).reshape(-1, 2)


def escape_plans(robot: RobotConfig) -> np.ndarray:
    """(E, 5) escape manoeuvres (v1, w1, t, v2, w2): head for (v1, w1) for t [s], then for
    (v2, w2). The targets of ``escape_targets`` held (t = inf), and forward or reverse at
    full speed turning at full rate either way for ``TURN_TIME``, then straight on: a way
    out of a disc's line for a base too slow to outrun it and too slow to turn first."""
    held = escape_targets(robot)
    plans = [np.column_stack((held, np.full(len(held), np.inf), held))]
    for v in (robot.v_max, -robot.v_max):
        for w in (robot.w_max, -robot.w_max):
            plans.append(np.array([[v, w, TURN_TIME, v, 0.0]]))
    return np.concatenate(plans)


def _limit(robot: RobotConfig, v0: np.ndarray, w0: np.ndarray, vt: np.ndarray, wt: np.ndarray,
           period: float) -> tuple[np.ndarray, np.ndarray]:
    """The velocity the base reaches in one control period toward the targets (the
    simulator's rule: |v| <= v_max, |w| <= w_max, changes within acc * period)."""
    dv, dw = robot.acc_v_max * period, robot.acc_w_max * period
    vt = np.clip(vt, -robot.v_max, robot.v_max)
    wt = np.clip(wt, -robot.w_max, robot.w_max)
    return np.clip(vt, v0 - dv, v0 + dv), np.clip(wt, w0 - dw, w0 + dw)


def rollout_plans(robot: RobotConfig, pose: np.ndarray, vel: np.ndarray, first: np.ndarray,
                  targets: np.ndarray, horizon: float, sub_dt: float = 0.1,
                  hold: int = 1) -> np.ndarray:
    """Poses (C, E, S + 1, 3) of plans 'command ``first[c]`` for ``hold`` control periods,
    then head for ``targets[e]``' from ``pose`` at velocity ``vel``, at times s * h (h: the
    period split into sub-steps of at most ``sub_dt``), S * h >= ``horizon``. ``targets``:
    (E, 2) held (v, w), or (E, 5) manoeuvres (v1, w1, t, v2, w2) of ``escape_plans``, the
    switch t [s] counted from the end of the hold."""
    period = robot.dt
    n_sub = max(1, int(math.ceil(period / sub_dt - 1e-9)))
    h = period / n_sub
    n_per = max(1, int(math.ceil(horizon / period - 1e-9)))
    targets = np.asarray(targets, float)
    if targets.shape[1] == 2:
        targets = np.column_stack((targets, np.full(len(targets), np.inf), targets))
    c, e = len(first), len(targets)
    shape = (c, e)
    x = np.full(shape, float(pose[0]))
    y = np.full(shape, float(pose[1]))
    th = np.full(shape, float(pose[2]))
    v = np.full(shape, float(vel[0]))
    w = np.full(shape, float(vel[1]))
    out = np.empty((c, e, n_per * n_sub + 1, 3))
    out[:, :, 0] = pose
    k = 1
    for p in range(n_per):
        if p < hold:
            vt, wt = first[:, 0:1] + 0.0 * v, first[:, 1:2] + 0.0 * w
        else:
            late = (p - hold) * period >= targets[:, 2] - 1e-9
            vt = np.where(late, targets[:, 3], targets[:, 0])[None, :] + 0.0 * v
            wt = np.where(late, targets[:, 4], targets[:, 1])[None, :] + 0.0 * w
        v, w = _limit(robot, v, w, vt, wt, period)
        for _ in range(n_sub):
            x = x + v * h * np.cos(th)
            y = y + v * h * np.sin(th)
            th = th + w * h
            out[:, :, k, 0], out[:, :, k, 1], out[:, :, k, 2] = x, y, th
            k += 1
    return out


def first_contacts(plans: np.ndarray, h: float, moving: MovingObstacles, static: np.ndarray,
                   robot_radius: float, r_sum: float) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] of the first pose of each plan (..., S + 1, 3), pose s at s * h [s], that
    meets a predicted moving disc (its radius + ``robot_radius`` + the guard margin) or a
    static point (``r_sum``; when the start is already nearer, going nearer), inf when none;
    and the least clearance [m] of poses 1.. . Returns two arrays of shape (...)."""
    lead = plans.shape[:-2]
    s1 = plans.shape[-2]
    xy = plans[..., 1:, :2].reshape(-1, s1 - 1, 2)
    tau = np.arange(1, s1) * h
    clear = np.full(xy.shape[:2], np.inf)
    if len(moving):
        centres, spread = moving.centres(tau)
        reach = (moving.rows[:, 4:5] + robot_radius + moving.guard_margin + spread
                 + moving.margins(tau, moving.guard_sigmas, moving.max_margin,
                                  plan=moving.guard_measured))
        for cen, rc in zip(centres, reach):
            d = np.hypot(xy[..., 0] - cen[None, :, 0], xy[..., 1] - cen[None, :, 1]) - rc[None]
            np.minimum(clear, d, out=clear)
    hit = clear <= 0.0
    if static.shape[0]:
        start = float(point_clearance(plans.reshape(-1, s1, 3)[0, 0, None, :2], static,
                                      r_sum + 1.0, 'brute')[0]) - r_sum
        upper = r_sum + 0.5
        ds = point_clearance(xy, static, upper, 'grid', exact_below=r_sum + 0.15) - r_sum
        np.minimum(clear, ds, out=clear)
        hit |= ds <= 0.0 if start > 0.0 else ds < start - 1e-9
    first = np.where(hit.any(axis=1), (hit.argmax(axis=1) + 1) * h, np.inf)
    return first.reshape(lead), clear.min(axis=1).reshape(lead)


def hold_periods(guard_hold: float, period: float) -> int:
    """The whole control periods (at least one) the guard holds a command for."""
    return max(1, int(math.floor(guard_hold / period + 1e-9)))


def guard_span(guard_horizon: float, guard_hold: float, period: float) -> float:
    """The latest time [s] from now at which the guard reads the predicted discs: its
    rollouts' end (``guard_horizon``, or the hold when longer, in whole control periods of
    ``period`` [s]) plus the ``END_EXTRA`` of ``end_gaps``."""
    horizon = max(guard_horizon, hold_periods(guard_hold, period) * period)
    return max(1, math.ceil(horizon / period - 1e-9)) * period + END_EXTRA


def end_gaps(final: np.ndarray, moving: MovingObstacles, t0: float, robot_radius: float,
             extra: float = END_EXTRA, step: float = 0.25) -> np.ndarray:
    """Clearance [m] of a robot standing at ``final`` (..., 2) from time ``t0`` [s] on for
    ``extra`` [s] to the predicted discs (radius + ``robot_radius`` + the guard margin):
    how far out of the discs' way a plan ends. Returns (...)."""
    tau = t0 + np.arange(int(math.ceil(extra / step - 1e-9)) + 1) * step
    centres, _ = moving.centres(tau)
    reach = moving.rows[:, 4] + robot_radius + moving.guard_margin
    xy = np.asarray(final, float)[..., None, None, :]
    d2 = ((xy[..., 0] - centres[..., 0]) ** 2 + (xy[..., 1] - centres[..., 1]) ** 2).min(-1)
    return (np.sqrt(d2) - reach).min(axis=-1)


def guard(robot: RobotConfig, pose: np.ndarray, vel: np.ndarray, command: tuple[float, float],
          moving: MovingObstacles | None, static: np.ndarray, r_sum: float,
          alternatives: np.ndarray | None = None, sub_dt: float = 0.1) -> GuardDecision:
    """See the module docstring. ``command``: the controller's (v, w); ``alternatives``:
    other admissible DWA samples (M, 2), best score first."""
    v_c, w_c = float(command[0]), float(command[1])
    if moving is None or not len(moving):
        return GuardDecision(v_c, w_c, False, '', math.inf, math.inf)
    pose = np.asarray(pose, float)
    vel = np.asarray(vel, float)
    horizon = moving.guard_horizon
    reach = robot.v_max * (horizon + robot.dt) + r_sum + 0.6
    near = static[((static - pose[:2]) ** 2).sum(axis=1) <= reach * reach] \
        if static.shape[0] else static
    rel = moving.rows[:, :2] - pose[:2]
    relevant = np.hypot(*rel.T) - moving.rows[:, 4] <= reach + np.hypot(
        *moving.rows[:, 2:4].T) * horizon
    if not relevant.any():
        return GuardDecision(v_c, w_c, False, '', math.inf, math.inf)
    targets = escape_plans(robot)
    alt = np.zeros((0, 2)) if alternatives is None else np.asarray(alternatives, float)
    held = targets[np.isinf(targets[:, 2]), :2]          # the targets of escape_targets
    first = np.concatenate(([[v_c, w_c]], alt.reshape(-1, 2), held))
    hold = hold_periods(moving.guard_hold, robot.dt)
    plans = rollout_plans(robot, pose, vel, first, targets, max(horizon, hold * robot.dt),
                          sub_dt, hold)
    h = robot.dt / max(1, int(math.ceil(robot.dt / sub_dt - 1e-9)))
    t_hit, least = first_contacts(plans, h, moving, near, robot.radius, r_sum)
    t_end = (plans.shape[2] - 1) * h

    def best(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per first command of ``rows``: the safe escape with most clearance on the way (up
        to 0.3 m) and out of the discs' way at its end (up to 0.3 m), else the one whose
        contact comes last; its contact time, clearance and end clearance, and the end
        clearance of every escape (len(rows), E)."""
        gap = end_gaps(plans[rows, :, -1, :2], moving, t_end, robot.radius)
        t, c = t_hit[rows], least[rows]
        key = np.where(np.isinf(t), 1e9 + np.minimum(c, 0.3) + np.minimum(gap, 0.3),
                       t + 1e-3 * np.tanh(c))
        e = key.argmax(axis=1)
        r = np.arange(len(rows))
        return t[r, e], c[r, e], gap[r, e], gap

    if np.isinf(t_hit[0]).any():          # the command is safe: only its own escapes matter
        return GuardDecision(v_c, w_c, False, '', math.inf, float(best(np.array([0]))[1][0]))
    t_best, c_best, g_best, gaps = best(np.arange(len(first)))
    safe = np.isinf(t_best)
    k = len(moving)
    rel_d = np.hypot(*rel.T) - moving.rows[:, 4]
    who = f'moving obstacle {moving.ids[int(np.argmin(rel_d))]}' if k else 'an obstacle'
    n_alt = len(alt.reshape(-1, 2))
    if n_alt and safe[1:1 + n_alt].any():
        i = 1 + int(np.flatnonzero(safe[1:1 + n_alt])[0])
        why = f'yielding to {who}'
    elif safe[1 + n_alt:].any():
        idx = 1 + n_alt + np.flatnonzero(safe[1 + n_alt:])
        # the escape target held on (plans[i, i - 1 - n_alt]): where it leads counts too, or
        # a command that only postpones the way out (backing straight away from a disc
        # that follows) scores as well as the way out itself
        own = idx - 1 - n_alt
        own_gap = np.where(np.isinf(t_hit[idx, own]), np.clip(gaps[idx, own], -0.3, 0.3), -0.3)
        moved = np.hypot((first[idx, 0] - v_c) / robot.v_max, (first[idx, 1] - w_c) / robot.w_max)
        score = np.minimum(c_best[idx], 0.3) + np.minimum(g_best[idx], 0.3) + own_gap \
            - 0.05 * moved - 0.1 * np.abs(first[idx, 1]) / robot.w_max
        i = int(idx[int(np.argmax(score))])
        why = f'escaping from {who}'
    else:
        kk = np.where(np.isinf(t_best), 1e9, t_best) + 1e-3 * np.tanh(c_best)
        i = int(np.argmax(kk))
        why = f'escaping from {who} (first contact in {t_best[i]:.1f} s)'
    v1, w1 = _limit(robot, np.array([vel[0]]), np.array([vel[1]]), first[i:i + 1, 0],
                    first[i:i + 1, 1], robot.dt)
    return GuardDecision(float(v1[0]), float(w1[0]), True, f'emergency: {why}',
                         float(t_best[i]), float(c_best[i]))
