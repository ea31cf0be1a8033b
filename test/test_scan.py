"""Laser scan to world points: inf, NaN, out-of-range, empty, offsets, bad shapes."""
import math

import numpy as np
import pytest

from fusion_nav.core.control.scan import check_scan, grid_points, scan_to_points
from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap

ARGS = dict(angle_min=0.0, angle_increment=math.pi / 2, range_min=0.1, range_max=10.0)


def test_beams_land_in_the_world_frame():
    pts = scan_to_points([1.0, 2.0, 3.0, 4.0], pose=(1.0, 1.0, 0.0), **ARGS)
    assert pts == pytest.approx(np.array([[2.0, 1.0], [1.0, 3.0], [-2.0, 1.0], [1.0, -3.0]]))


def test_robot_yaw_and_sensor_offset_are_applied():
    pts = scan_to_points([1.0], pose=(0.0, 0.0, math.pi / 2),
                         sensor_offset=(0.5, 0.0, math.pi / 2), **ARGS)
    # sensor at (0, 0.5) in the world, looking along -x
    assert pts == pytest.approx(np.array([[-1.0, 0.5]]))


def test_inf_nan_and_out_of_range_are_dropped():
    pts = scan_to_points([math.inf, math.nan, 0.05, 11.0, 2.0, -math.inf, -1.0, 10.0],
                         angle_min=0.0, angle_increment=0.1, range_min=0.1, range_max=10.0,
                         pose=(0.0, 0.0, 0.0))
    assert pts.shape == (2, 2)
    assert np.hypot(*pts.T) == pytest.approx([2.0, 10.0])
    assert math.atan2(pts[0, 1], pts[0, 0]) == pytest.approx(0.4)


@pytest.mark.parametrize('ranges', [[], [math.inf] * 10, [math.nan] * 10, [0.0] * 5])
def test_empty_or_all_invalid_scans_give_an_empty_array(ranges):
    pts = scan_to_points(ranges, pose=(0.0, 0.0, 0.0), **ARGS)
    assert pts.shape == (0, 2) and pts.dtype == np.float64


@pytest.mark.parametrize('kwargs', [
    dict(ranges=[[1.0, 2.0]]),
    dict(ranges=[1.0], pose=(0.0, 0.0)),
    dict(ranges=[1.0], pose=(0.0, math.nan, 0.0)),
    dict(ranges=[1.0], sensor_offset=(0.0, 0.0)),
    dict(ranges=[1.0], range_min=5.0, range_max=1.0),
    dict(ranges=[1.0], angle_increment=math.nan),
    dict(ranges=['a', 'b']),
])
def test_bad_input_raises_config_error(kwargs):
    base = dict(ARGS, pose=(0.0, 0.0, 0.0))
    base.update(kwargs)
    with pytest.raises(ConfigError):
        scan_to_points(**base)


def test_grid_points_lists_occupied_cells_near_a_point():
    data = np.zeros((10, 10), np.int8)
    data[5, 5] = 100        # centre (5.5, 5.5) with 1 m cells
    data[0, 9] = 100        # centre (9.5, 0.5)
    g = GridMap(data, 1.0)
    near = grid_points(g, (5.0, 5.0), 2.0)
    assert near == pytest.approx(np.array([[5.5, 5.5]]))
    assert grid_points(g, (5.0, 5.0), 20.0).shape == (2, 2)
    assert grid_points(g, (50.0, 50.0), 2.0).shape == (0, 2)


@pytest.mark.parametrize('n, a0, a1, inc', [
    (360, -math.pi, math.pi - 2 * math.pi / 360, 2 * math.pi / 360),   # the simulated lidar
    (361, -math.pi, math.pi - 2 * math.pi / 360, 2 * math.pi / 360),   # a driver one beam off
    (720, -math.pi, math.pi, 2 * math.pi / 719),
])
def test_scans_that_fit_their_geometry_pass(n, a0, a1, inc):
    check_scan(np.full(n, np.inf), a0, a1, inc)          # all 'no return' is a valid scan
    check_scan(np.r_[np.nan, np.ones(n - 1)], a0, a1, inc)


@pytest.mark.parametrize('ranges, words', [
    (np.ones(17), '17 ranges for a beam geometry of 360'),
    (np.ones(358), '358 ranges'),
    (np.full(360, np.nan), 'all 360 ranges are NaN'),
])
def test_scans_that_cannot_be_trusted_are_refused(ranges, words):
    inc = 2 * math.pi / 360
    with pytest.raises(ConfigError, match=words):
        check_scan(ranges, -math.pi, math.pi - inc, inc)
