"""sim_base: the simulated XQ-5 base around ``core.sim.Simulator``; it owns the clock.

Subscribes ``/cmd_vel`` (Twist, or TwistStamped with ``cmd_vel_stamped``); publishes
``/odom`` (nav_msgs/Odometry, ``odom_rate`` Hz, frame ``odom`` -> ``base_link``), ``/scan``
(sensor_msgs/LaserScan, the lidar's rate, frame ``base_scan`` at the robot centre), ``/clock``
(when ``publish_clock``: simulated time advancing at ``real_time_factor`` x wall time; every
other node then runs with use_sim_time), and the ground truth: ``/sim/obstacles``
(visualization_msgs/MarkerArray: unknown boxes/circles, moving discs, the robot),
``/sim/collisions`` (std_msgs/UInt32, latched, contacts so far) and ``/sim/world``
(std_msgs/String JSON, latched: the obstacle lists). Frames: in simulation the odometry
frame coincides with ``map`` (odometry is exact, the robot starts at ``initial_pose`` in map
coordinates); with tf2_ros it broadcasts ``map -> odom`` (identity) and ``odom -> base_link``
with every odometry message and the static ``base_link -> base_scan`` (``nodes/tf_publish``;
frame names are parameters). The robot stops when no command arrived for ``cmd_timeout`` simulated seconds.
Physics runs in a thread paced by the wall clock; when the machine cannot keep up the
simulation slows down instead of jumping. With ``lockstep`` it also waits for the controller:
it never runs more than ``lockstep_horizon`` simulated seconds past the last command, so a
starved controller slows the simulation down instead of driving blind (used by the tests).
"""
from __future__ import annotations

import json
import threading
import time

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String, UInt32
from visualization_msgs.msg import Marker, MarkerArray

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.sim.frames import Frames
from fusion_nav.core.sim.lidar import LidarConfig
from fusion_nav.core.maps.map_io import load_map
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.sim.simulator import Simulator
from fusion_nav.core.sim.scenario import ScenarioSpec, build_world
from fusion_nav.nodes import resolve_data_file, resolve_preset, run_node
from fusion_nav.nodes.convert import (arrays_to_laserscan, sec_to_time, state_to_odometry,
                                      xyyaw_to_pose)
from fusion_nav.nodes.qos import CLOCK_QOS, DEFAULT_QOS, SENSOR_QOS, STATUS_QOS
from fusion_nav.nodes.tf_publish import TfPublisher

NAME = 'sim_base'
PARAMS = {  # name: (default, description)
    'map_yaml': ('', 'world map (Nav2 YAML); may differ from the planner\'s map'),
    'preset': ('xq5', 'robot preset (paper | xq5 | path to a preset YAML)'),
    'initial_pose': ([0.0, 0.0, 0.0], 'x [m], y [m], yaw [rad] in the map frame'),
    'random_obstacles': (0, 'unknown square obstacles dropped on the path to obstacle_goal (Table 4)'),
    'random_moving': (0, 'moving discs crossing the path to obstacle_goal'),
    'obstacle_goal': ([0.0, 0.0], 'goal whose planned path the random obstacles are put on'),
    'obstacle_size': (0.0, 'side of a random square obstacle [m]; 0.0: the map resolution, '
                           'at least 0.5 m'),
    'passage_margin': (0.15, 'random squares leave a passage for a disc of robot radius + '
                             'this [m]'),
    'moving_speed': (0.3, 'speed of a random moving disc [m/s]'),
    'moving_radius': (0.3, 'radius of a random moving disc [m]'),
    'seed': (0, 'seed of the random obstacles and of the lidar noise'),
    'lidar_beams': (360, 'lidar beams over a full turn'),
    'lidar_range_min': (0.15, '[m]'),
    'lidar_range_max': (12.0, '[m]'),
    'scan_rate': (10.0, 'lidar rate [Hz]'),
    'range_noise': (0.0, 'Gaussian range noise std [m]'),
    'odom_rate': (50.0, '/odom rate [Hz]; also the physics step'),
    'real_time_factor': (1.0, 'simulated seconds per wall second (with publish_clock)'),
    'publish_clock': (True, 'drive /clock (simulated time); false: wall time at factor 1'),
    'cmd_timeout': (0.5, 'stop when no /cmd_vel for this long [s]'),
    'lockstep': (False, 'never run more than lockstep_horizon past the last /cmd_vel (waits for '
                        'the controller; falls back to free running after 1 s wall without one)'),
    'lockstep_horizon': (0.35, 'simulated seconds the physics may run ahead of the last command'),
    'cmd_vel_stamped': (False, 'subscribe geometry_msgs/TwistStamped instead of Twist'),
    'truth_rate': (5.0, 'ground-truth marker rate [Hz]'),
    'map_frame': ('map', 'global frame (map -> odom is the identity in simulation)'),
    'odom_frame': ('odom', 'odometry frame (coincides with map in simulation)'),
    'base_frame': ('base_link', 'robot frame'),
    'scan_frame': ('base_scan', 'lidar frame (at the robot centre)'),
}
ARRAYS = {
    'circles': 'unknown static discs, flat list x, y, r, x, y, r, ... [m]',
    'boxes': 'unknown static boxes, flat list xmin, ymin, xmax, ymax, ... [m]',
    'moving': 'moving discs, flat list x, y, r, vx, vy, ... [m, m/s]',
}


def _groups(values: list[float], n: int, name: str) -> list[list[float]]:
    if len(values) % n:
        raise ConfigError(f'parameter {name} needs groups of {n} numbers, got {len(values)}')
    return [list(values[k:k + n]) for k in range(0, len(values), n)]


class SimBase(Node):
    """The simulated base: commands in; odometry, scans, clock and ground truth out."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMS}
        for name, text in ARRAYS.items():
            self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                   ParameterDescriptor(description=text))
            try:
                p[name] = list(self.get_parameter(name).value)
            except ParameterUninitializedException:
                p[name] = []
        self.p = p
        for name in ('odom_rate', 'real_time_factor', 'truth_rate', 'scan_rate'):
            if not p[name] > 0.0:
                raise ConfigError(f'parameter {name} must be > 0, got {p[name]!r}')
        if not p['map_yaml']:
            raise ConfigError('parameter map_yaml is empty: give the world map (Nav2 YAML)')
        self.sim = self._make_simulator(p)
        self.dt = 1.0 / p['odom_rate']
        self.rtf = p['real_time_factor'] if p['publish_clock'] else 1.0
        self._scan_every = max(1, round(p['odom_rate'] / p['scan_rate']))
        self._truth_every = max(1, round(p['odom_rate'] / p['truth_rate']))
        self._lock = threading.Lock()
        self._cmd = (0.0, 0.0)
        self._cmd_time = -1e9
        self._stop = threading.Event()
        self._cmd_event = threading.Event()

        self.pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS) if p['publish_clock'] else None
        self.pub_odom = self.create_publisher(Odometry, 'odom', DEFAULT_QOS)
        self.pub_scan = self.create_publisher(LaserScan, 'scan', SENSOR_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, 'sim/obstacles', DEFAULT_QOS)
        self.pub_collisions = self.create_publisher(UInt32, 'sim/collisions', STATUS_QOS)
        self.pub_world = self.create_publisher(String, 'sim/world', STATUS_QOS)
        self.pub_status = self.create_publisher(String, 'sim/status', STATUS_QOS)
        self.frames = Frames(p['map_frame'], p['odom_frame'], p['base_frame'], p['scan_frame'])
        self.tf = TfPublisher(self, self.frames, self._stamp())
        cmd_type = TwistStamped if p['cmd_vel_stamped'] else Twist
        self.create_subscription(cmd_type, 'cmd_vel', self._on_cmd, DEFAULT_QOS)
        describe = self.sim.world.describe()
        describe.update(initial_pose=[float(v) for v in self.sim.pose], robot_radius=self.sim.robot.radius,
                        map_yaml=p['map_yaml'])
        self.pub_world.publish(String(data=json.dumps(describe)))
        self._collisions = -1
        self._thread = threading.Thread(target=self._run, name='physics', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"simulating {self.sim.robot.name} on {p['map_yaml']} at {self.rtf:g}x real time "
            f"({len(describe['boxes']) + len(describe['circles'])} unknown, "
            f"{len(describe['moving'])} moving obstacles)")

    def _make_simulator(self, p: dict) -> Simulator:
        grid = load_map(resolve_data_file(p['map_yaml']))
        robot, _ = load_preset(resolve_preset(p['preset']))
        start = np.asarray(p['initial_pose'], float)
        if start.shape != (3,):
            raise ConfigError(f"parameter initial_pose needs x, y, yaw, got {p['initial_pose']!r}")
        static = _groups(p['circles'], 3, 'circles') + _groups(p['boxes'], 4, 'boxes')
        moving = _groups(p['moving'], 5, 'moving')
        for count, given, names in (('random_obstacles', static, 'circles/boxes'),
                                    ('random_moving', moving, 'moving')):
            if p[count] != 0 and given:
                raise ConfigError(f'parameters {count} and {names} exclude each other: give a '
                                  f'count or explicit obstacles')
        size = p['obstacle_size'] if p['obstacle_size'] != 0.0 else None
        spec = ScenarioSpec(obstacles=static or p['random_obstacles'],
                            moving=moving or p['random_moving'], obstacle_size=size,
                            moving_radius=p['moving_radius'], moving_speed=p['moving_speed'],
                            passage_margin=p['passage_margin'])
        world = build_world(grid, start[:2], p['obstacle_goal'][:2], spec, p['seed'],
                            robot.radius).world
        lidar = LidarConfig(beams=int(p['lidar_beams']), range_min=p['lidar_range_min'],
                            range_max=p['lidar_range_max'], rate_hz=p['scan_rate'],
                            noise_std=p['range_noise'], seed=int(p['seed']))
        return Simulator(world, robot, lidar, seed=int(p['seed']), initial_pose=start)

    # ------------------------------------------------------------------ ROS side
    def _on_cmd(self, msg) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        with self._lock:
            self._cmd = (float(twist.linear.x), float(twist.angular.z))
            self._cmd_time = self.sim.time
        self._cmd_event.set()

    def _stamp(self):
        return sec_to_time(self.sim.time) if self.pub_clock else self.get_clock().now().to_msg()

    def _publish_state(self, k: int) -> None:
        stamp = self._stamp()
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        self.pub_odom.publish(state_to_odometry(self.sim.pose, self.sim.velocity, stamp,
                                                self.frames.odom, self.frames.base))
        self.tf.publish(stamp, self.sim.pose)
        if k % self._scan_every == 0:
            cfg = self.sim.lidar.cfg
            self.pub_scan.publish(arrays_to_laserscan(
                self.sim.scan(), cfg.angle_min, cfg.increment, cfg.range_min, cfg.range_max,
                stamp, self.frames.scan, cfg.period))
        if self.sim.collisions != self._collisions:
            if self._collisions >= 0:
                self.get_logger().warning(f'collision #{self.sim.collisions} at '
                                          f'({self.sim.pose[0]:.2f}, {self.sim.pose[1]:.2f})')
            self._collisions = self.sim.collisions
            self.pub_collisions.publish(UInt32(data=int(self.sim.collisions)))
        if k % self._truth_every == 0:
            self.pub_markers.publish(self._markers(stamp))
            self.pub_status.publish(String(data=json.dumps({
                't': self.sim.time, 'collisions': int(self.sim.collisions),
                'in_collision': bool(self.sim.in_collision),
                'clearance_m': float(self.sim.clearance),
                'min_clearance_m': float(self.sim.min_clearance),
                'pose': [float(v) for v in self.sim.pose]})))

    def _markers(self, stamp) -> MarkerArray:
        out = MarkerArray()
        world = self.sim.world

        def marker(ns, k, shape, x, y, sx, sy, rgba):
            m = Marker(ns=ns, id=k, type=shape, action=Marker.ADD)
            m.header.frame_id = self.frames.map
            m.header.stamp = stamp
            m.pose = xyyaw_to_pose(x, y, 0.0)
            m.scale.x, m.scale.y, m.scale.z = float(sx), float(sy), 0.5
            m.color.r, m.color.g, m.color.b, m.color.a = rgba
            return m
        for k, (x0, y0, x1, y1) in enumerate(world.box_array):
            out.markers.append(marker('unknown', k, Marker.CUBE, (x0 + x1) / 2, (y0 + y1) / 2,
                                      x1 - x0, y1 - y0, (0.9, 0.5, 0.1, 0.9)))
        for k, (x, y, r) in enumerate(world.circle_array):
            out.markers.append(marker('unknown', 1000 + k, Marker.CYLINDER, x, y, 2 * r, 2 * r,
                                      (0.9, 0.5, 0.1, 0.9)))
        for k, (x, y, r) in enumerate(world.moving_circles()):
            out.markers.append(marker('moving', k, Marker.CYLINDER, x, y, 2 * r, 2 * r,
                                      (0.8, 0.1, 0.1, 0.9)))
        x, y, _ = self.sim.pose
        d = 2 * self.sim.robot.radius
        out.markers.append(marker('robot', 0, Marker.CYLINDER, x, y, d, d, (0.1, 0.4, 0.9, 0.8)))
        return out

    # ------------------------------------------------------------------ physics thread
    def _run(self) -> None:
        wall0, sim0, k = time.monotonic(), self.sim.time, 0
        self._publish_state(0)
        while not self._stop.is_set():
            target = wall0 + (self.sim.time + self.dt - sim0) / self.rtf
            lag = time.monotonic() - target
            if lag < 0.0:
                self._stop.wait(-lag)
            elif lag > 0.2:                     # overloaded: slow down, do not jump
                wall0, sim0 = time.monotonic(), self.sim.time
            if self.p['lockstep'] and self._cmd_time > -1e8 and self._wait_for_command():
                wall0, sim0 = time.monotonic(), self.sim.time
            with self._lock:
                fresh = self.sim.time - self._cmd_time <= self.p['cmd_timeout']
                v, w = self._cmd if fresh else (0.0, 0.0)
            try:
                self.sim.step(v, w, self.dt)
                k += 1
                self._publish_state(k)
            except Exception as exc:  # the context is gone at shutdown, or a bug: stop cleanly
                if not self._stop.is_set():
                    self.get_logger().error(f'simulation stopped: {type(exc).__name__}: {exc}')
                return

    def _wait_for_command(self, wall_timeout: float = 1.0) -> bool:
        """Lockstep: block while the physics is ``lockstep_horizon`` past the last command;
        True if it had to wait."""
        horizon = self.p['lockstep_horizon']
        deadline = time.monotonic() + wall_timeout
        waited = False
        while not self._stop.is_set() and self.sim.time >= self._cmd_time + horizon:
            if time.monotonic() > deadline:
                self.get_logger().warning('lockstep: no /cmd_vel for 1 s wall, running on',
                                          throttle_duration_sec=10.0)
                break
            self._cmd_event.clear()
            if self.sim.time < self._cmd_time + horizon:
                break
            self._cmd_event.wait(0.05)
            waited = True
        return waited

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``sim_base``."""
    return run_node(SimBase, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
