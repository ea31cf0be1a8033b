"""Cubic B-spline smoothing of the key points (Section 3.2.2, eq. 16-17), never in collision.

The key points are the control points P_0..P_n of a clamped uniform cubic B-spline (order
k = 4 in eq. 16, degree 3): the curve starts at P_0, ends at P_n and stays in the convex
hull of every four consecutive control points. It is evaluated with scipy's BSpline (tested
against eq. 16 here) and resampled by arc length at about the map resolution.

Collision safety: the sampled curve (as a polyline) is checked cell by cell on the blocked
mask. Where a sample segment is blocked, the control points acting on it get a higher
multiplicity (1 -> 2 -> 3). A control point repeated three times pins the curve to the
straight key-point segments around it, and with every point tripled the curve *is* the
pruned polyline, which Douglas-Peucker already made free (with the same checker, including
its clearance); so the repair ends after at most
2 (n + 1) rounds, and if the curve is still blocked the polyline itself is returned.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

from ..errors import ConfigError
from .douglas_peucker import GridCollision

DEGREE = 3
MAX_MULTIPLICITY = 3


def bspline_basis(i: int, k: int, u: float, knots) -> float:
    """Eq. 16: the i-th B-spline basis function of order k (degree k - 1) at parameter u.

    B_{i,1}(u) = 1 on [u_i, u_{i+1}) and 0 elsewhere (the last non-empty span is closed at
    its right end so that the clamped curve reaches u = u_max); 0/0 terms count as 0.
    """
    t = np.asarray(knots, dtype=float)
    if k == 1:
        if t[i] <= u < t[i + 1]:
            return 1.0
        last = int(np.flatnonzero(t[:-1] < t[1:])[-1])  # last non-empty span
        return 1.0 if (i == last and u == t[i + 1]) else 0.0
    out = 0.0
    if t[i + k - 1] > t[i]:
        out += (u - t[i]) / (t[i + k - 1] - t[i]) * bspline_basis(i, k - 1, u, t)
    if t[i + k] > t[i + 1]:
        out += (t[i + k] - u) / (t[i + k] - t[i + 1]) * bspline_basis(i + 1, k - 1, u, t)
    return out


def clamped_uniform_knots(n_ctrl: int, degree: int = DEGREE) -> np.ndarray:
    """Knot vector on [0, 1] for ``n_ctrl`` control points: degree + 1 equal knots at each
    end, uniform inside (n_ctrl + degree + 1 knots)."""
    if n_ctrl < degree + 1:
        raise ConfigError(f'a degree-{degree} B-spline needs at least {degree + 1} control '
                          f'points, got {n_ctrl}')
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def bspline_curve(ctrl, u, degree: int = DEGREE) -> np.ndarray:
    """Eq. 17: P(u) = sum_i P_i B_{i,k}(u) for control points ``ctrl`` (n+1, 2) at parameters u.

    Fewer than degree + 1 control points lower the degree (two points give the segment).
    """
    ctrl = np.asarray(ctrl, dtype=float)
    deg = min(degree, len(ctrl) - 1)
    if deg < 1:
        return np.repeat(ctrl[:1], len(np.atleast_1d(u)), axis=0)
    spline = BSpline(clamped_uniform_knots(len(ctrl), deg), ctrl, deg, extrapolate=False)
    return spline(np.clip(u, 0.0, 1.0))


def densify(polyline: np.ndarray, spacing: float) -> np.ndarray:
    """``polyline`` (N, 2) with every segment split into pieces of at most ``spacing`` [m];
    all vertices are kept, so the result traces exactly the same line."""
    seg = np.diff(polyline, axis=0)
    pieces = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing).astype(int), 1)
    start = np.repeat(np.arange(len(seg)), pieces)
    frac = np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t = frac / np.repeat(pieces, pieces)
    return np.vstack([polyline[start] + t[:, None] * seg[start], polyline[-1:]])


def _smooth_once(ctrl: np.ndarray, spacing: float, oversample: int) -> np.ndarray:
    """Curve samples (M, 3) as (x, y, u), about ``spacing`` [m] apart by arc length.

    Every interior knot is a sample as well: where a control point is tripled the curve
    passes through it at a knot, so the sampled polyline keeps that vertex exactly.
    """
    poly_len = float(np.hypot(*np.diff(ctrl, axis=0).T).sum())
    if poly_len <= 0.0:  # all control points equal: one point (evaluating would add noise)
        return np.column_stack([ctrl[:1], [0.0]])
    u = np.linspace(0.0, 1.0,
                    max(int(math.ceil(poly_len / spacing)) * oversample, 2 * len(ctrl)) + 1)
    dense = bspline_curve(ctrl, u)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
    deg = min(DEGREE, len(ctrl) - 1)
    knots = np.unique(clamped_uniform_knots(len(ctrl), deg))[1:-1]
    s_knot = np.interp(knots, u, s)
    target = np.linspace(0.0, s[-1], max(int(math.ceil(s[-1] / spacing)), 1) + 1)
    if len(knots):  # drop regular samples that would nearly coincide with a knot sample
        idx = np.searchsorted(s_knot, target)
        lower = s_knot[np.clip(idx - 1, 0, len(s_knot) - 1)]
        upper = s_knot[np.clip(idx, 0, len(s_knot) - 1)]
        near = np.minimum(np.abs(target - lower), np.abs(upper - target)) < 0.3 * spacing
        near[[0, -1]] = False
        target = target[~near]
    u_out = np.unique(np.concatenate([np.interp(target, s, u), knots]))
    return np.column_stack([bspline_curve(ctrl, u_out), u_out])


def smooth_path(key_points, spacing: float, collision: GridCollision | None = None,
                oversample: int = 8) -> tuple[np.ndarray, bool]:
    """Cubic B-spline through the ends of ``key_points`` (K, 2), sampled every ~``spacing`` [m].

    Returns ``(path (M, 2), smoothed)``; ``smoothed`` is False when the curve could not be
    made free and the key-point polyline (densified to ``spacing``) is returned instead.
    With ``collision`` the returned polyline is always free.
    """
    key = np.asarray(key_points, dtype=float)
    if key.ndim != 2 or key.shape[1] != 2 or len(key) == 0 or not np.isfinite(key).all():
        raise ConfigError(f'key_points must be a finite, non-empty (K, 2) array, '
                          f'got shape {key.shape}')
    if not (np.isfinite(spacing) and spacing > 0.0):
        raise ConfigError(f'spacing must be a positive distance [m], got {spacing!r}')
    if len(key) < 3:  # a point, or a straight segment (the spline of two points)
        return _polyline(key, spacing, collision), len(key) == 2
    mult = np.ones(len(key), dtype=int)
    for _ in range(2 * len(key) + 1):
        ctrl = np.repeat(key, mult, axis=0)
        samples = _smooth_once(ctrl, spacing, oversample)
        path = samples[:, :2]
        if collision is None:
            return path, True
        bad = np.flatnonzero(~collision.segments_free(path))
        if bad.size == 0:
            return path, True
        # raise the multiplicity of the control points acting on each blocked piece: the
        # deg + 1 points of every knot span the piece touches (the support of eq. 16)
        deg = min(DEGREE, len(ctrl) - 1)
        knots = clamped_uniform_knots(len(ctrl), deg)
        spans = np.clip(np.searchsorted(knots, samples[:, 2], side='right') - 1, deg,
                        len(ctrl) - 1)
        lo, hi = spans[bad], spans[bad + 1]
        touched = np.zeros(len(ctrl) + 1, dtype=int)
        np.add.at(touched, lo - deg, 1)
        np.add.at(touched, hi + 1, -1)
        owner = np.repeat(np.arange(len(key)), mult)
        hit = np.unique(owner[np.cumsum(touched)[:-1] > 0])
        hit = hit[mult[hit] < MAX_MULTIPLICITY]
        if hit.size == 0:
            break
        mult[hit] += 1
    return _polyline(key, spacing, collision), False


def _polyline(key: np.ndarray, spacing: float, collision: GridCollision | None) -> np.ndarray:
    """The key-point polyline densified to ``spacing``; the key points alone if a split point
    would fall on a cut corner (only possible with corner cutting)."""
    if len(key) < 2:
        return key.copy()
    dense = densify(key, spacing)
    return dense if collision is None or collision.path_free(dense) else key.copy()
