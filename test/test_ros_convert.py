"""Message conversions of fusion_nav.nodes.convert (no node, no DDS traffic)."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from fusion_nav.core.errors import MapError  # noqa: E402
from fusion_nav.core.maps.grid import GridMap  # noqa: E402
from fusion_nav.launcher import format_param, node_command  # noqa: E402
from fusion_nav.nodes import convert  # noqa: E402


@pytest.mark.parametrize('yaw', [0.0, 0.3, -1.2, math.pi / 2, 3.0, -3.0])
def test_yaw_quaternion_round_trip(yaw):
    q = convert.yaw_to_quaternion(yaw)
    assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0)
    assert math.isclose(convert.quaternion_to_yaw(q), yaw, abs_tol=1e-12)


def test_time_round_trip():
    t = convert.sec_to_time(12.345678901)
    assert (t.sec, t.nanosec) == (12, 345678901)
    assert math.isclose(convert.time_to_sec(t), 12.345678901, abs_tol=1e-9)


def _grid():
    rng = np.random.default_rng(3)
    data = rng.choice(np.array([0, 100, -1], dtype=np.int8), size=(7, 11))
    return GridMap(data, 0.05, (-1.5, 2.0, 0.0), 'test')


def test_grid_occupancy_round_trip_keeps_rows_and_geometry():
    grid = _grid()
    msg = convert.grid_to_occupancy_grid(grid, frame_id='map')
    assert (msg.info.width, msg.info.height) == (11, 7)
    assert msg.header.frame_id == 'map'
    # row-major, row 0 first: cell (i=col, j=row) is data[j * width + i]
    assert msg.data[3 * 11 + 5] == grid.data[3, 5]
    back = convert.occupancy_grid_to_grid(msg)
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == pytest.approx(0.05)
    assert back.origin == pytest.approx(grid.origin)


def test_occupancy_grid_thresholds_costmap_values():
    grid = _grid()
    msg = convert.grid_to_occupancy_grid(grid)
    msg.data[0], msg.data[1], msg.data[2] = 30, 65, 99
    back = convert.occupancy_grid_to_grid(msg, occupied_threshold=65)
    assert list(back.data.ravel()[:3]) == [0, 100, 100]


def test_inconsistent_occupancy_grid_is_a_map_error():
    msg = convert.grid_to_occupancy_grid(_grid())
    msg.info.width = 12
    with pytest.raises(MapError, match='cells'):
        convert.occupancy_grid_to_grid(msg)


def test_path_orientations_follow_the_path():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    msg = convert.array_to_path(pts, frame_id='map')
    back = convert.path_to_array(msg)
    np.testing.assert_allclose(back[:, :2], pts)
    np.testing.assert_allclose(back[:, 2], [0.0, math.pi / 2, math.pi, math.pi])
    assert all(p.header.frame_id == 'map' for p in msg.poses)


def test_path_final_yaw_and_explicit_yaws():
    pts = np.array([[0.0, 0.0], [1.0, 1.0]])
    back = convert.path_to_array(convert.array_to_path(pts, final_yaw=-0.5))
    assert back[-1, 2] == pytest.approx(-0.5)
    assert back[0, 2] == pytest.approx(math.pi / 4)
    xyz = np.array([[0.0, 0.0, 0.7], [2.0, 0.0, -0.2]])
    np.testing.assert_allclose(convert.path_to_array(convert.array_to_path(xyz)), xyz)


def test_empty_and_bad_paths():
    assert len(convert.array_to_path(np.zeros((0, 2))).poses) == 0
    assert convert.path_to_array(convert.array_to_path([])).shape == (0, 3)
    with pytest.raises(ValueError):
        convert.array_to_path(np.zeros((3, 4)))


def test_odometry_round_trip():
    stamp = convert.sec_to_time(1.5)
    msg = convert.state_to_odometry((1.0, -2.0, 0.4), (0.3, -0.1), stamp, 'odom', 'base_link')
    pose, vel = convert.odometry_to_state(msg)
    np.testing.assert_allclose(pose, [1.0, -2.0, 0.4])
    np.testing.assert_allclose(vel, [0.3, -0.1])
    assert msg.child_frame_id == 'base_link'


def test_laserscan_round_trip_keeps_inf_and_nan():
    ranges = np.array([1.0, np.inf, np.nan, 0.1, 5.0])
    msg = convert.arrays_to_laserscan(ranges, -math.pi, 0.25, 0.15, 12.0, convert.sec_to_time(0))
    assert msg.angle_max == pytest.approx(-math.pi + 1.0)
    args = convert.laserscan_to_arrays(msg)
    assert args['angle_increment'] == pytest.approx(0.25)
    assert args['range_min'] == pytest.approx(0.15) and args['range_max'] == pytest.approx(12.0)
    np.testing.assert_array_equal(np.isinf(args['ranges']), np.isinf(ranges))
    np.testing.assert_array_equal(np.isnan(args['ranges']), np.isnan(ranges))


def test_launcher_parameters_keep_float_types():
    assert format_param('rtf', 4.0) == 'rtf:=4.0'
    assert format_param('n', 4) == 'n:=4'
    assert format_param('flag', True) == 'flag:=true'
    assert format_param('start', [5.0, 2.0, 1.57]) == 'start:=[5.0,2.0,1.57]'
    argv = node_command('map_loader', 'p.yaml', {'yaml_filename': 'm.yaml'}, python='py')
    assert argv == ['py', '-m', 'fusion_nav.nodes.map_loader', '--ros-args', '--params-file',
                    'p.yaml', '-p', 'yaml_filename:=m.yaml']


def test_domain_locks_are_exclusive():
    from fusion_nav.launcher import DomainLock
    a = DomainLock(5)
    b = DomainLock(5)
    try:
        assert 1 <= a.domain_id <= 100 and 1 <= b.domain_id <= 100
        assert a.domain_id != b.domain_id
    finally:
        a.release()
        b.release()


def test_thin_path_keeps_ends_and_spacing():
    from fusion_nav.core.navigation.global_navigator import thin_path
    path = np.stack([np.linspace(0.0, 10.0, 201), np.zeros(201)], axis=1)   # 0.05 m steps
    thin = thin_path(path, 0.1)
    np.testing.assert_allclose(thin[[0, -1]], path[[0, -1]])
    assert len(thin) == 101
    np.testing.assert_allclose(np.diff(thin[:, 0]), 0.1)
    assert thin_path(path, 0.0) is path
    coarse = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.5, 0.0]])
    np.testing.assert_allclose(thin_path(coarse, 0.1), coarse)          # already sparser


@pytest.mark.parametrize('frame', ['map', 'm', 'odom_frame', ''])
@pytest.mark.parametrize('n', [0, 1, 2, 7])
def test_path_cdr_deserializes_to_the_message(frame, n):
    """rclpy's own deserializer reads the numpy-built bytes as the message array_to_path
    builds (every header alignment: frame ids of 1 to 11 bytes with the NUL)."""
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message
    rng = np.random.default_rng(n)
    pts = rng.uniform(-50.0, 50.0, size=(n, 2))
    stamp = convert.sec_to_time(12.25)
    msg = deserialize_message(convert.path_cdr(pts, stamp, frame, final_yaw=0.7), Path)
    assert msg == convert.array_to_path(pts, stamp, frame, final_yaw=0.7)
    assert len(msg.poses) == n and msg.header.frame_id == frame
