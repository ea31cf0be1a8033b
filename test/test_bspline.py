"""Cubic B-spline smoothing (eq. 16-17) judged by oracles written here: the knot vector spelt
out, the Cox-de Boor triangular table, Bernstein polynomials, de Casteljau and de Boor
evaluation, arc length along a dense oracle curve, and a scripted collision checker that
blocks chosen knot spans and expects the multiplicities the support rule of eq. 16 gives."""
from __future__ import annotations

from math import comb
import re

from grid_oracles import first_touch
import numpy as np
import pytest
from scipy.spatial import cKDTree
from test_postprocess import make_grid

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.planning.bspline import (
    bspline_basis,
    bspline_curve,
    clamped_uniform_knots,
    smooth_path,
)
from fusion_nav.core.planning.douglas_peucker import GridCollision

DENSE = 40001  # oracle curve samples


def knots_oracle(n_ctrl: int, degree: int = 3) -> np.ndarray:
    """degree + 1 zeros, the inner knots j / (n - degree), degree + 1 ones."""
    inner = [j / (n_ctrl - degree) for j in range(1, n_ctrl - degree)]
    return np.array([0.0] * (degree + 1) + inner + [1.0] * (degree + 1))


def basis_table(u: float, knots: np.ndarray, degree: int) -> np.ndarray:
    """Every B_{i, degree + 1}(u) by the triangular Cox-de Boor table over the span of u
    (The NURBS Book, A2.1 and A2.2); u = t_max belongs to the last non-empty span."""
    n = len(knots) - degree - 1
    span = n - 1 if u >= knots[n] else int(np.searchsorted(knots, u, side='right')) - 1
    values = [1.0] + [0.0] * degree
    left = [0.0] * (degree + 1)
    right = [0.0] * (degree + 1)
    for j in range(1, degree + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = 0.0
        for r in range(j):
            temp = values[r] / (right[r + 1] + left[j - r])
            values[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        values[j] = saved
    out = np.zeros(n)
    out[span - degree:span + 1] = values
    return out


def de_casteljau(ctrl, u) -> np.ndarray:
    """The Bezier curve of ``ctrl`` at each u by repeated linear interpolation."""
    u = np.asarray(u, dtype=float)[:, None, None]
    b = np.broadcast_to(np.asarray(ctrl, dtype=float), (len(u), *np.shape(ctrl)))
    while b.shape[1] > 1:
        b = (1.0 - u) * b[:, :-1] + u * b[:, 1:]
    return b[:, 0]


def de_boor(ctrl, u, degree: int = 3) -> np.ndarray:
    """The clamped uniform B-spline of ``ctrl`` at each u in [0, 1] by de Boor's algorithm."""
    ctrl = np.asarray(ctrl, dtype=float)
    u = np.asarray(u, dtype=float)
    n = len(ctrl)
    t = knots_oracle(n, degree)
    span = np.clip(np.searchsorted(t, u, side='right') - 1, degree, n - 1)
    d = np.stack([ctrl[span - degree + j] for j in range(degree + 1)])
    for r in range(1, degree + 1):
        for j in range(degree, r - 1, -1):
            i = span - degree + j
            alpha = ((u - t[i]) / (t[i + degree + 1 - r] - t[i]))[:, None]
            d[j] = (1.0 - alpha) * d[j - 1] + alpha * d[j]
    return d[degree]


class OracleCurve:
    """The clamped uniform cubic of ``ctrl`` sampled densely: distance to it, parameter and
    arc length of points on it."""

    def __init__(self, ctrl) -> None:
        ctrl = np.asarray(ctrl, dtype=float)
        self.u = np.linspace(0.0, 1.0, DENSE)
        self.points = de_boor(ctrl, self.u, min(3, len(ctrl) - 1))
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.points, axis=0).T))])
        self.tree = cKDTree(self.points)

    def locate(self, pts):
        """Distance, parameter u and arc length of the foot of each of ``pts`` on the dense
        polyline (the nearer of the two dense segments at the nearest dense sample)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        _, idx = self.tree.query(pts)
        best = None
        for j in (np.clip(idx - 1, 0, DENSE - 2), np.clip(idx, 0, DENSE - 2)):
            a, b = self.points[j], self.points[j + 1]
            ab = b - a
            den = np.einsum('ij,ij->i', ab, ab)
            t = np.clip(np.einsum('ij,ij->i', pts - a, ab) / np.where(den > 0, den, 1.0), 0, 1)
            dist = np.hypot(*(a + t[:, None] * ab - pts).T)
            cand = (dist, self.u[j] + t * (self.u[j + 1] - self.u[j]),
                    self.s[j] + t * (self.s[j + 1] - self.s[j]))
            if best is None:
                best = cand
            else:
                better = cand[0] < best[0]
                best = tuple(np.where(better, c, b_) for c, b_ in zip(cand, best))
        return best


def arc_gaps(path, ctrl) -> tuple[np.ndarray, float]:
    """Arc length between consecutive points of ``path``, which must lie on the curve of
    ``ctrl``, and the curve's length."""
    curve = OracleCurve(ctrl)
    dist, _, s = curve.locate(path)
    assert dist.max() < 1e-6
    return np.diff(s), float(curve.s[-1])


# --- knot vector -------------------------------------------------------------------------


@pytest.mark.parametrize('n_ctrl, degree', [(4, 3), (5, 3), (9, 3), (3, 2), (2, 1), (6, 2)])
def test_knot_vector_is_clamped_and_uniform(n_ctrl, degree):
    knots = clamped_uniform_knots(n_ctrl, degree)
    assert len(knots) == n_ctrl + degree + 1
    assert np.allclose(knots, knots_oracle(n_ctrl, degree), rtol=0.0, atol=1e-15)


def test_default_degree_is_cubic():
    assert clamped_uniform_knots(4).tolist() == [0.0] * 4 + [1.0] * 4


@pytest.mark.parametrize('n_ctrl, degree', [(3, 3), (2, 3), (0, 3), (2, 2), (1, 1)])
def test_knot_vector_needs_degree_plus_one_points(n_ctrl, degree):
    message = (f'a degree-{degree} B-spline needs at least {degree + 1} control points, '
               f'got {n_ctrl}')
    with pytest.raises(ConfigError, match=re.escape(message)):
        clamped_uniform_knots(n_ctrl, degree)


# --- eq. 16: basis functions -------------------------------------------------------------


@pytest.mark.parametrize('n_ctrl', [4, 5, 6, 9])
def test_basis_matches_the_cox_de_boor_table(n_ctrl):
    knots = knots_oracle(n_ctrl)
    grid = np.concatenate([np.linspace(0.0, 1.0, 37), np.unique(knots)])
    for u in grid:
        values = np.array([bspline_basis(i, 4, u, knots) for i in range(n_ctrl)])
        assert np.allclose(values, basis_table(u, knots, 3), rtol=0.0, atol=1e-12)
        assert values.sum() == pytest.approx(1.0, abs=1e-12)  # partition of unity
    # the clamped ends: B_0 = 1 at u = 0, B_n = 1 at u = 1
    assert bspline_basis(0, 4, 0.0, knots) == 1.0
    assert bspline_basis(n_ctrl - 1, 4, 1.0, knots) == 1.0


def test_basis_of_four_points_is_bernstein():
    knots = knots_oracle(4)
    for u in np.linspace(0.0, 1.0, 21):
        for i in range(4):
            ref = comb(3, i) * u ** i * (1.0 - u) ** (3 - i)
            assert bspline_basis(i, 4, u, knots) == pytest.approx(ref, abs=1e-12)


def test_basis_is_never_negative_for_any_order():
    # B_{i,k} >= 0 everywhere, inside and outside its support, down to the sign of zero
    knots = knots_oracle(6)
    for k in range(1, 5):
        for i in range(len(knots) - k):
            for u in np.linspace(-0.5, 1.5, 41):
                value = bspline_basis(i, k, u, knots)
                assert value >= 0.0 and not np.signbit(value), (i, k, u)


def test_lowest_order_basis_is_a_half_open_box():
    knots = np.arange(8.0)  # unclamped: the last non-empty span [6, 7] is the last one
    assert bspline_basis(2, 1, 2.0, knots) == 1.0
    assert bspline_basis(2, 1, 2.999, knots) == 1.0
    assert bspline_basis(2, 1, 3.0, knots) == 0.0
    assert bspline_basis(5, 1, 6.0, knots) == 0.0
    assert bspline_basis(6, 1, 6.0, knots) == 1.0
    assert bspline_basis(6, 1, 7.0, knots) == 1.0  # closed at the very end
    assert bspline_basis(5, 1, 7.0, knots) == 0.0
    # on a clamped vector the last span closes at u = 1
    clamped = knots_oracle(5)
    assert bspline_basis(4, 1, 1.0, clamped) == 1.0
    assert bspline_basis(3, 1, 1.0, clamped) == 0.0


def test_basis_reads_integer_knots_as_real_numbers():
    knots = np.array([-100] * 4 + [100] * 4, dtype=np.int8)  # differences overflow int8
    values = [bspline_basis(i, 4, 0.0, knots) for i in range(4)]
    assert values == pytest.approx([1 / 8, 3 / 8, 3 / 8, 1 / 8], abs=1e-12)


# --- eq. 17: the curve -------------------------------------------------------------------


@pytest.mark.parametrize('n_ctrl', [2, 3, 4])
def test_curve_of_at_most_four_points_is_the_bezier(n_ctrl):
    rng = np.random.default_rng(n_ctrl)
    ctrl = rng.uniform(-5.0, 5.0, size=(n_ctrl, 2))
    u = np.linspace(0.0, 1.0, 41)
    assert np.allclose(bspline_curve(ctrl, u), de_casteljau(ctrl, u), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('n_ctrl', [5, 8])
def test_curve_matches_de_boor(n_ctrl):
    rng = np.random.default_rng(10 + n_ctrl)
    ctrl = rng.uniform(-5.0, 5.0, size=(n_ctrl, 2))
    u = np.concatenate([np.linspace(0.0, 1.0, 53), knots_oracle(n_ctrl)])
    assert np.allclose(bspline_curve(ctrl, u), de_boor(ctrl, u), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('n_ctrl', [2, 4, 6])
def test_curve_holds_its_ends_outside_the_parameter_range(n_ctrl):
    ctrl = np.column_stack([np.arange(n_ctrl, dtype=float), np.arange(n_ctrl) % 2 * 3.0])
    out = bspline_curve(ctrl, [-0.5, -1e-9, 0.0, 1.0, 1.0 + 1e-9, 1.5, 7.0])
    assert np.allclose(out, ctrl[[0, 0, 0, -1, -1, -1, -1]], rtol=0.0, atol=1e-12)


def test_curve_of_one_point_is_that_point():
    out = bspline_curve([[1.5, -2.0]], [0.0, 0.3, 1.0])
    assert out.shape == (3, 2)
    assert out.tolist() == [[1.5, -2.0]] * 3
    assert bspline_curve([[1.5, -2.0]], 0.4).tolist() == [[1.5, -2.0]]
    ints = bspline_curve(np.array([[1, 2]], dtype=np.int8), [0.0, 1.0])
    assert ints.dtype == np.float64 and ints.tolist() == [[1.0, 2.0]] * 2


# --- smooth_path: input checks and small inputs ------------------------------------------


@pytest.mark.parametrize('key, shape', [
    ([1.0, 2.0], '(2,)'),
    (np.zeros((1, 2, 2)), '(1, 2, 2)'),
    (np.zeros((3, 3)), '(3, 3)'),
    (np.zeros((4, 1)), '(4, 1)'),
    (np.zeros((0, 2)), '(0, 2)'),
    ([[0.0, 0.0], [np.nan, 1.0], [2.0, 2.0]], '(3, 2)'),
    ([[0.0, np.inf], [1.0, 1.0]], '(2, 2)'),
])
def test_key_points_must_be_a_finite_k_by_2_array(key, shape):
    message = f'key_points must be a finite, non-empty (K, 2) array, got shape {shape}'
    with pytest.raises(ConfigError, match=re.escape(message)):
        smooth_path(key, 0.5)


@pytest.mark.parametrize('spacing', [0.0, -0.5, float('nan'), float('inf')])
def test_spacing_must_be_a_positive_distance(spacing):
    message = f'spacing must be a positive distance [m], got {spacing!r}'
    with pytest.raises(ConfigError, match=re.escape(message)):
        smooth_path([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], spacing)


def test_one_key_point_is_the_path_and_not_smoothed():
    path, smoothed = smooth_path(np.array([[3, 4]], dtype=np.int64), 0.5)
    assert path.dtype == np.float64 and path.tolist() == [[3.0, 4.0]]
    assert smoothed is False


def test_two_key_points_give_the_split_segment():
    path, smoothed = smooth_path([[0.0, 1.0], [2.0, 1.0]], 0.5)
    assert path.tolist() == [[0.0, 1.0], [0.5, 1.0], [1.0, 1.0], [1.5, 1.0], [2.0, 1.0]]
    assert smoothed is True


def test_integer_key_points_are_read_as_real_numbers():
    key = np.array([[-100, 0], [100, 0]], dtype=np.int8)  # a difference overflows int8
    path, smoothed = smooth_path(key, 50.0)
    assert path.tolist() == [[-100.0, 0.0], [-50.0, 0.0], [0.0, 0.0], [50.0, 0.0], [100.0, 0.0]]
    assert smoothed is True


def test_three_key_points_give_the_quadratic():
    key = np.array([[0.0, 0.0], [4.0, 4.0], [8.0, 0.0]])
    path, smoothed = smooth_path(key, 0.25)
    assert smoothed is True
    dense = de_casteljau(key, np.linspace(0.0, 1.0, DENSE))
    dist, _ = cKDTree(dense).query(path)
    assert dist.max() < 1e-3
    assert np.allclose(path[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)
    assert path[:, 1].max() == pytest.approx(2.0, abs=0.01)  # the apex of the parabola


@pytest.mark.parametrize('n_key', [3, 4, 5, 8])
def test_coincident_key_points_give_one_point(n_key):
    path, smoothed = smooth_path([[2.0, 3.0]] * n_key, 0.5)
    assert path.tolist() == [[2.0, 3.0]] and smoothed is True


def test_the_end_is_reached_at_the_smallest_positive_distance():
    # the last key point 5e-324 m away: every curve point before u = 1 rounds to the start
    key = np.array([[0.0, 0.0]] * 7 + [[0.0, 5e-324]])
    path, smoothed = smooth_path(key, 0.5)
    assert path[0].tolist() == [0.0, 0.0] and path[-1].tolist() == [0.0, 5e-324]
    assert smoothed is True


def test_a_curve_that_rests_at_its_start_still_reaches_the_end():
    # four equal control points: the curve stays at the start over the whole first span
    key = np.array([[1.0, 1.0]] * 4 + [[5.0, 2.0]])
    path, smoothed = smooth_path(key, 0.5)
    assert smoothed is True
    assert np.allclose(path[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)
    dist, _, _ = OracleCurve(key).locate(path)
    assert dist.max() < 1e-6 and len(path) >= 8


# --- sampling by arc length --------------------------------------------------------------


@pytest.mark.parametrize('spacing', [0.05, 0.3, 0.7])
def test_a_bezier_is_sampled_at_equal_arc_length(spacing):
    key = np.array([[0.0, 0.0], [0.3, 3.0], [6.0, 3.5], [6.5, -1.0]])  # uneven parametric speed
    path, smoothed = smooth_path(key, spacing)
    gaps, length = arc_gaps(path, key)
    count = int(np.ceil(length / spacing))
    assert len(path) == count + 1  # no interior knot: the regular samples only
    assert np.allclose(gaps, length / count, rtol=0.005, atol=0.0)
    assert np.allclose(path[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('spacing', [2.6, 3.4, 6.0])
def test_without_oversampling_the_table_keeps_two_samples_per_control_point(spacing):
    # a line whose parameter speed varies 30-fold: x is the arc length; with a table of only
    # ceil(length / spacing) samples the gaps would vary by 15-25 %, with 2 per control
    # point by 3 % at most
    key = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [10.0, 0.0]])
    path, _ = smooth_path(key, spacing, oversample=1)
    gaps = np.diff(path[:, 0])
    assert np.allclose(gaps, gaps.mean(), rtol=0.04, atol=0.0)


@pytest.mark.parametrize('spacing, count', [(0.999, 4), (1.0, 3), (1.5, 2), (2.9, 2), (3.0, 1),
                                            (10.0, 1)])
def test_samples_on_a_straight_curve_are_at_most_spacing_apart(spacing, count):
    key = np.column_stack([np.arange(4.0), np.zeros(4)])  # a 3 m line
    path, _ = smooth_path(key, spacing)
    assert np.allclose(path[:, 0], np.linspace(0.0, 3.0, count + 1), rtol=0.0, atol=1e-9)
    assert np.allclose(path[:, 1], 0.0, rtol=0.0, atol=0.0)


def wave(n_key: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(0.8, 2.5, n_key))
    return np.column_stack([x, rng.uniform(-1.0, 1.0, n_key)])


@pytest.mark.parametrize('seed', range(4))
def test_every_knot_is_a_sample_and_no_other_sample_crowds_it(seed):
    key = wave(7 + seed, seed)
    n = len(key)
    curve = OracleCurve(key)
    knot_pts = de_boor(key, np.arange(1, n - 3) / (n - 3))
    _, _, s_knot = curve.locate(knot_pts)
    for spacing in np.linspace(0.21, 0.93, 13):
        path, _ = smooth_path(key, spacing)
        dist, _, s = curve.locate(path)
        assert dist.max() < 1e-6
        assert np.allclose(path[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)
        # every interior knot point is in the path, exactly
        is_knot = np.zeros(len(path), dtype=bool)
        for p in knot_pts:
            d = np.hypot(*(path - p).T)
            assert d.min() < 1e-9
            is_knot[np.argmin(d)] = True
        # the other samples (the ends excepted) keep 0.3 spacing from every knot sample
        inner = ~is_knot
        inner[[0, -1]] = False
        if inner.any():
            gap = np.abs(s[inner][:, None] - s_knot[None, :]).min()
            assert gap >= 0.3 * spacing - 2e-3
        # a dropped sample lies within 0.3 spacing of a kept knot sample on either side
        assert np.diff(s).max() <= 1.6 * spacing + 2e-3


def test_a_sample_exactly_0_3_spacing_from_a_knot_stays():
    # On the x axis with dyadic control points and knots every arc length is exact in binary
    # floating point: the curve is 6 m long, its knot sample x(0.5) = (1 + 2 * 2 + 3) / 4 = 2,
    # and 0.3 * (5 / 3) rounds to exactly 0.5, so the regular sample at s = 1.5 (6 / 4) lies
    # exactly 0.3 spacing from the knot sample. Only samples nearer than that are dropped.
    key = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [6.0, 0.0]])
    spacing = 5.0 / 3.0
    assert 0.3 * spacing == 0.5
    path, _ = smooth_path(key, spacing)
    assert np.allclose(path[:, 0], [0.0, 1.5, 2.0, 3.0, 4.5, 6.0], rtol=0.0, atol=0.01)
    assert path[2, 0] == 2.0
    # a little wider and the sample at 1.5 goes
    path, _ = smooth_path(key, 1.7)
    assert np.allclose(path[:, 0], [0.0, 2.0, 3.0, 4.5, 6.0], rtol=0.0, atol=0.01)


def test_a_tripled_key_point_is_passed_through_exactly():
    key = np.array([[0.0, 0.0], [2.0, 3.0], [2.0, 3.0], [2.0, 3.0], [5.0, 0.0]])
    path, _ = smooth_path(key, 0.4)
    assert np.hypot(*(path - key[1]).T).min() < 1e-12
    # and the curve on each side is the straight segment to it
    left = path[path[:, 0] < 2.0] - key[0]
    assert np.allclose(left[:, 0] * 3.0 - left[:, 1] * 2.0, 0.0, rtol=0.0, atol=1e-9)


# --- the collision repair loop -----------------------------------------------------------


def expected_rounds(n_key: int, plan):
    """Multiplicities of each round when round r finds a blocked piece inside each knot span
    of ``plan[r]``: every control point acting on such a span (its degree + 1 points, the
    support of eq. 16) goes up by one, to at most three. Returns (rounds, gives_up)."""
    mult = np.ones(n_key, dtype=int)
    rounds = [mult.copy()]
    for spans in plan:
        n = int(mult.sum())
        deg = min(3, n - 1)
        owner = np.repeat(np.arange(n_key), mult)
        acting = sorted({int(owner[c]) for j in spans for c in range(j - deg, j + 1)})
        up = [o for o in acting if mult[o] < 3]
        if not up:
            return rounds, True
        mult[up] += 1
        rounds.append(mult.copy())
    return rounds, False


class ScriptedCollision:
    """A stand-in for GridCollision. In round r it reports one blocked piece (a sample segment
    with both ends in the span) in each knot span of ``plan[r]``, located by parameter on the
    curve this test expects for that round; later rounds are free. It records every path it
    is asked about."""

    def __init__(self, key, plan) -> None:
        self.key = np.asarray(key, dtype=float)
        self.plan = plan
        self.rounds, self.gives_up = expected_rounds(len(key), plan)
        self.seen = []

    def expected_ctrl(self, r: int) -> np.ndarray:
        return np.repeat(self.key, self.rounds[r], axis=0)

    def segments_free(self, path) -> np.ndarray:
        r = len(self.seen)
        self.seen.append(np.array(path, dtype=float))
        free = np.ones(len(path) - 1, dtype=bool)
        if r >= len(self.plan) or r >= len(self.rounds):
            return free
        ctrl = self.expected_ctrl(r)
        n = len(ctrl)
        deg = min(3, n - 1)
        _, u, _ = OracleCurve(ctrl).locate(path)
        breaks = np.arange(n - deg + 1) / (n - deg)
        near = np.abs(u[:, None] - breaks[None, :]).min(axis=1) < 1e-7
        u = np.where(near, breaks[np.abs(u[:, None] - breaks[None, :]).argmin(axis=1)], u)
        for j in self.plan[r]:
            lo, hi = breaks[j - deg], breaks[j - deg + 1]
            last = j == n - 1  # u = 1 belongs to the last span
            inside = np.flatnonzero((u[:-1] >= lo) & ((u[1:] < hi) | (last & (u[1:] <= hi))))
            if inside.size:
                free[inside[len(inside) // 2]] = False
        return free

    def path_free(self, path) -> bool:
        return True


def on_key_polyline(path, key) -> bool:
    """Every point of ``path`` on a segment of the key polyline, every key point in it."""
    key = np.asarray(key, dtype=float)
    for p in path:
        d = min(abs((b - a)[0] * (p - a)[1] - (b - a)[1] * (p - a)[0]) / np.hypot(*(b - a))
                + max(0.0, np.dot(p - a, p - b)) for a, b in zip(key[:-1], key[1:]))
        if d > 1e-9:
            return False
    return all(np.hypot(*(path - k).T).min() < 1e-12 for k in key)


PLANS = {
    # a single Bezier (4 points) or quadratic (3 points): every point acts everywhere
    'four points': (wave(4, 1), [[3]]),
    'three points': (wave(3, 2), [[2]]),
    'first span': (wave(7, 3), [[3]]),
    'last span': (wave(6, 4), [[5]]),
    'two far spans': (wave(10, 5), [[4, 8]]),
    'two overlapping spans': (wave(9, 6), [[4, 5]]),
    'repeated rounds': (wave(6, 7), [[5], [8], [6]]),
    'one point left to raise': (wave(5, 8), [[3], [3], [6]]),
    'everything tripled, still blocked': (wave(4, 9), [[3], [3, 7], [3]]),
    'first points tripled, still blocked': (wave(5, 10), [[3], [3], [3]]),
}


@pytest.mark.parametrize('name', PLANS)
def test_repair_raises_the_points_acting_on_blocked_spans(name):
    key, plan = PLANS[name]
    spacing = 0.15
    col = ScriptedCollision(key, plan)
    path, smoothed = smooth_path(key, spacing, col)
    rounds = len(col.rounds)
    assert len(col.seen) == rounds
    for r, seen in enumerate(col.seen):  # each round's curve is the expected B-spline
        dist, _, _ = OracleCurve(col.expected_ctrl(r)).locate(seen)
        assert dist.max() < 1e-6, (name, r, col.rounds[r])
        assert np.allclose(seen[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)
    if col.gives_up:  # the key-point polyline, split to the spacing
        assert smoothed is False
        assert on_key_polyline(path, key)
        assert np.hypot(*np.diff(path, axis=0).T).max() <= spacing + 1e-12
    else:
        assert smoothed is True
        assert np.array_equal(path, col.seen[-1])


def test_expected_rounds_of_the_plans():
    # the bookkeeping of the scripted checker, spelt out for two plans
    rounds, gives_up = expected_rounds(5, [[3], [3], [6]])
    assert [m.tolist() for m in rounds] == [[1, 1, 1, 1, 1], [2, 2, 2, 2, 1], [3, 3, 2, 2, 1],
                                            [3, 3, 3, 2, 1]] and not gives_up
    rounds, gives_up = expected_rounds(10, [[4, 8]])
    assert rounds[-1].tolist() == [1, 2, 2, 2, 2, 2, 2, 2, 2, 1] and not gives_up
    assert expected_rounds(4, [[3]] * 3)[1]


def test_a_blocked_key_polyline_is_returned_as_it_is():
    blocked = np.zeros((6, 12), dtype=bool)
    blocked[2, 6] = True  # on the line y = 2.5
    grid = make_grid(blocked)
    col = GridCollision(grid, blocked)
    key = np.array([[0.5, 2.5], [4.5, 2.5], [9.5, 2.5]])
    path, smoothed = smooth_path(key, 0.5, col)
    assert smoothed is False
    assert np.array_equal(path, key)


def test_repair_on_a_grid_frees_the_cut_corner():
    # an L-shaped corridor, 2 cells wide then 2 cells wide up; the plain curve cuts the corner
    blocked = np.ones((14, 14), dtype=bool)
    blocked[1:3, 1:13] = False
    blocked[1:13, 11:13] = False
    grid = make_grid(blocked, 0.5)
    col = GridCollision(grid, blocked)
    key = np.array([[0.75, 1.0], [3.0, 1.0], [6.0, 1.0], [6.0, 3.5], [6.0, 6.0]])
    assert first_touch(blocked, grid, key) == -1
    assert first_touch(blocked, grid, bspline_curve(key, np.linspace(0.0, 1.0, 2001))) != -1
    path, smoothed = smooth_path(key, grid.resolution, col)
    assert smoothed is True
    assert first_touch(blocked, grid, path) == -1
    assert np.allclose(path[[0, -1]], key[[0, -1]], rtol=0.0, atol=1e-12)
    assert not on_key_polyline(path, key)  # still a curve, not the polyline
