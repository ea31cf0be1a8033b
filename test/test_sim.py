"""The simulator: eq. 6 kinematics with limits, contacts counted per event, determinism."""
import math

import numpy as np
import pytest

from fusion_nav.core.control.robot import RobotConfig
from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.sim.lidar import LidarConfig
from fusion_nav.core.sim.simulator import Simulator
from fusion_nav.core.sim.world import BoxObstacle, MovingObstacle, World

ROBOT = RobotConfig(radius=0.25)        # paper limits: v 1 m/s, a_v 0.4 m/s^2, a_w 5 pi rad/s^2


def world(**kw):
    grid = GridMap(np.zeros((100, 200), np.int8), 0.1, (-5.0, -5.0, 0.0))
    return World(grid, **kw)


def test_acceleration_and_velocity_limits_are_applied():
    sim = Simulator(world(), ROBOT, initial_pose=(0.0, 0.0, 0.0))
    sim.step(1.0, 100.0, 0.1)
    v, w = sim.velocity
    assert math.isclose(v, 0.04) and math.isclose(w, 0.5 * math.pi)       # a*dt
    for _ in range(60):
        sim.step(5.0, 100.0, 0.1)
    v, w = sim.velocity
    assert math.isclose(v, 1.0) and math.isclose(w, 2 * math.pi)           # v_max, w_max
    sim.step(0.0, 0.0, 0.1)
    assert math.isclose(sim.velocity[0], 0.96)
    sim.step(float('nan'), 0.0, 0.1)                                         # NaN = stop command
    assert math.isclose(sim.velocity[0], 0.92)
    with pytest.raises(ConfigError, match='dt'):
        sim.step(0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match='command'):
        sim.step('fast', 0.0, 0.1)
    assert -math.pi <= sim.pose[2] < math.pi


def test_straight_and_turning_motion_follow_eq6():
    sim = Simulator(world(), ROBOT, initial_pose=(0.0, 0.0, math.pi / 2))
    for _ in range(30):
        sim.step(0.4, 0.0, 0.1)
    # v ramps 0.04, 0.08, ..., 0.4 then stays: distance = sum of the velocities * dt
    expect = sum(min(0.04 * k, 0.4) for k in range(1, 31)) * 0.1
    np.testing.assert_allclose(sim.pose, [0.0, expect, math.pi / 2], atol=1e-9)
    assert math.isclose(sim.time, 3.0)
    assert sim.steps == 30


def test_contacts_are_counted_per_event_and_the_robot_stops_at_the_wall():
    sim = Simulator(world(boxes=[BoxObstacle(1.0, -1.0, 1.5, 1.0)]), ROBOT,
                    initial_pose=(0.0, 0.0, 0.0))
    for _ in range(60):                        # drive into the box and keep pushing
        sim.step(0.5, 0.0, 0.1)
    assert sim.collisions == 1 and sim.in_collision
    assert sim.pose[0] < 0.75 + 1e-9 and sim.pose[0] > 0.6      # stopped at the face
    assert sim.min_clearance >= -1e-9
    for _ in range(15):                        # back off ...
        sim.step(-0.3, 0.0, 0.1)
    assert not sim.in_collision and sim.collisions == 1
    for _ in range(40):                        # ... and hit it again: a second contact
        sim.step(0.5, 0.0, 0.1)
    assert sim.collisions == 2


def test_passing_mode_goes_through_and_counts_one_contact():
    sim = Simulator(world(boxes=[BoxObstacle(1.0, -1.0, 1.2, 1.0)]), ROBOT, blocking=False)
    for _ in range(80):
        sim.step(0.5, 0.0, 0.1)
    assert sim.pose[0] > 2.0 and sim.collisions == 1 and not sim.in_collision
    assert sim.min_clearance < -0.2


def test_moving_obstacle_hitting_a_parked_robot_is_a_contact():
    w = world(moving=[MovingObstacle(3.0, 0.0, 0.3, -1.0, 0.0)])
    sim = Simulator(w, ROBOT)
    for _ in range(40):
        sim.step(0.0, 0.0, 0.1)
    assert sim.collisions >= 1


def test_same_seed_same_track_with_noise():
    def run(seed):
        w = world(moving=[MovingObstacle(2.0, 2.0, 0.3, 0.2, -0.3)])
        sim = Simulator(w, ROBOT, LidarConfig(noise_std=0.05), seed=seed, initial_pose=(0, 0, 0))
        track, scans = [], []
        for k in range(50):
            r = sim.scan()
            near = np.nanmin(np.where(np.isfinite(r), r, np.nan))
            sim.step(0.5, 0.5 if near > 1.5 else -0.5, 0.1)     # a noise-dependent command
            track.append(sim.pose)
            scans.append(r)
        return np.array(track), np.array(scans)
    t1, s1 = run(4)
    t2, s2 = run(4)
    t3, s3 = run(5)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(s1, s2)
    assert not np.array_equal(s1, s3)


def test_bad_arguments():
    with pytest.raises(ConfigError, match='initial_pose'):
        Simulator(world(), ROBOT, initial_pose=(0.0, float('nan'), 0.0))
    with pytest.raises(ConfigError, match='robot'):
        Simulator(world(), object())


def test_track_metrics():
    from fusion_nav.core.sim.run import track_metrics
    # an L: 2 m east, turn 90 deg in place, 1 m north
    xs = np.r_[np.linspace(0.0, 2.0, 21), np.full(10, 2.0)]
    ys = np.r_[np.zeros(21), np.linspace(0.1, 1.0, 10)]
    yaw = np.r_[np.zeros(21), np.full(10, math.pi / 2)]
    vel = np.zeros((31, 2))
    vel[21, 1] = (math.pi / 2) / 0.1
    m = track_metrics(np.stack([xs, ys, yaw], axis=1), vel, 0.1)
    assert math.isclose(m['length_m'], 3.0)
    assert math.isclose(m['turning_angle_deg'], 90.0)
    assert math.isclose(m['rotation_deg'], 90.0)
    assert math.isclose(m['mean_abs_w'], (math.pi / 2) / 0.1 / 30)
    assert m['rms_angular_acc'] > 0.0
    assert track_metrics(np.zeros((1, 3)), np.zeros((1, 2)), 0.1)['length_m'] == 0.0


def test_reset_restarts_everything():
    w = world(moving=[MovingObstacle(2.0, 2.0, 0.3, 0.2, -0.3)])
    sim = Simulator(w, ROBOT, LidarConfig(noise_std=0.05), seed=1, initial_pose=(0, 0, 0))
    first = [sim.scan()]
    for _ in range(20):
        sim.step(0.5, 0.2, 0.1)
    sim.reset()
    assert sim.time == 0.0 and sim.steps == 0 and sim.collisions == 0
    np.testing.assert_array_equal(sim.pose, [0, 0, 0])
    np.testing.assert_array_equal(sim.velocity, [0, 0])
    np.testing.assert_array_equal(sim.scan(), first[0])
    np.testing.assert_allclose(w.moving[0], [2.0, 2.0, 0.3, 0.2, -0.3])
    sim.reset((1.0, -1.0, 4.0))
    np.testing.assert_allclose(sim.pose, [1.0, -1.0, 4.0 - 2 * math.pi])
    with pytest.raises(ConfigError, match='initial_pose'):
        sim.reset((1.0, 2.0))


def test_sensor_dropout_window_and_bad_values():
    from fusion_nav.core.sim.faults import SensorDropout
    off = SensorDropout.from_list([])
    assert not off.enabled and not off.silent(0.0)
    d = SensorDropout.from_list([10.0, 2.0])
    assert d.enabled
    assert [d.silent(t) for t in (9.99, 10.0, 11.99, 12.0)] == [False, True, True, False]
    for bad in ([1.0], [1.0, -2.0], [float('nan'), 1.0], [1.0, 2.0, 3.0]):
        with pytest.raises(ConfigError, match='scan_dropout'):
            SensorDropout.from_list(bad)
