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
frame names are parameters). The robot stops when no command arrived for ``cmd_timeout``
simulated seconds. Physics runs in a thread paced by the wall clock; when the machine cannot
keep up the
simulation slows down instead of jumping. With ``lockstep`` it also waits for the controller:
it never runs more than ``lockstep_horizon`` simulated seconds past the last command, so a
starved controller slows the simulation down instead of driving blind, and it holds while a
robot's global planner says it is searching (``planning``, std_msgs/Bool, latched), as the
ROS-free simulation plans in no simulated time (used by the tests and the ROS campaign).
Fault injection: ``scan_dropout`` [t_start, duration] silences the lidar for that window of
simulated time (also set at run time: ``ros2 param set /sim_base scan_dropout "[40.0, 2.0]"``).

Several robots in one world (``robots`` = [robot1, robot2, ...] with ``initial_poses``): one
``core.sim.fleet.FleetSimulator``; each robot's topics carry its name as a prefix
(``robot1/cmd_vel`` in; ``robot1/odom``, ``robot1/scan``, ``robot1/sim/collisions``,
``robot1/sim/status``, ``robot1/sim/world`` out), so a stack started with ``__ns:=/robot1``
finds them under its relative names; its frames are ``robot1/odom``, ``robot1/base_link``,
``robot1/base_scan`` (``map`` is shared). ``/clock``, ``sim/obstacles`` (every robot drawn)
and ``sim/world`` (every start) are shared. Each lidar sees the other robots; a contact
between two robots counts for both. Lockstep waits for the slowest live controller (one that
sent a command within the last ``lockstep_timeout`` seconds of wall time).
"""
from __future__ import annotations

import json
import threading
import time

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String, UInt32
from visualization_msgs.msg import Marker, MarkerArray

from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import ConfigError
from fusion_nav.core.maps.map_io import load_map
from fusion_nav.core.sim.faults import SensorDropout
from fusion_nav.core.sim.fleet import FleetSimulator, robot_frames
from fusion_nav.core.sim.fleet_scenario import build_fleet, check_robot_names
from fusion_nav.core.sim.frames import Frames
from fusion_nav.core.sim.lidar import LidarConfig
from fusion_nav.core.sim.scenario import ScenarioSpec, build_world
from fusion_nav.core.sim.truth import HEIGHT, ground_truth_shapes
from fusion_nav.nodes import resolve_data_file, resolve_preset, run_node
from fusion_nav.nodes.convert import (
    arrays_to_laserscan,
    sec_to_time,
    state_to_odometry,
    xyyaw_to_pose,
)
from fusion_nav.nodes.qos import CLOCK_QOS, DEFAULT_QOS, ODOM_QOS, SENSOR_QOS, STATUS_QOS
from fusion_nav.nodes.tf_publish import TfPublisher

NAME = 'sim_base'
PARAMS = {  # name: (default, description)
    'map_yaml': ('', "world map (Nav2 YAML); may differ from the planner's map"),
    'preset': ('xq5', 'robot preset (paper | xq5 | path to a preset YAML)'),
    'initial_pose': ([0.0, 0.0, 0.0], 'x [m], y [m], yaw [rad] in the map frame'),
    'random_obstacles': (0, 'unknown square obstacles dropped on the path to obstacle_goal '
                            '(Table 4)'),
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
    'scan_dropout': ([0.0, 0.0], 'fault injection: no scan for [t_start, duration] simulated '
                                 'seconds (duration 0: off); settable at run time'),
    'lockstep': (False, 'never run more than lockstep_horizon past the last /cmd_vel (waits for '
                        'the controller; falls back to free running after lockstep_timeout '
                        'wall seconds without one)'),
    'lockstep_timeout': (5.0, 'with lockstep: wall seconds without a command after which a '
                              'controller counts as gone and the physics runs on'),
    'lockstep_horizon': (0.35, 'simulated seconds the physics may run ahead of the last command'),
    'lockstep_plan_wait': (10.0, 'with lockstep: longest wall time [s] to hold the physics for '
                                 'a planner that says it is searching (then it runs on)'),
    'cmd_vel_stamped': (False, 'subscribe geometry_msgs/TwistStamped instead of Twist'),
    'truth_rate': (5.0, 'ground-truth marker rate [Hz]'),
    'map_frame': ('map', 'global frame (map -> odom is the identity in simulation)'),
    'odom_frame': ('odom', 'odometry frame (coincides with map in simulation)'),
    'base_frame': ('base_link', 'robot frame'),
    'scan_frame': ('base_scan', 'lidar frame (at the robot centre)'),
}
ARRAYS = {
    'robots': 'names (namespaces) of several robots in one world, e.g. [robot1, robot2]; empty: '
              'one robot on the topics without a namespace',
    'initial_poses': 'with robots: x, y, yaw per robot, flat [m, m, rad]',
    'obstacle_goals': 'with robots: x, y per robot, flat [m] (the random obstacles go on the '
                      'path of the first robot; empty: the starts)',
    'circles': 'unknown static discs, flat list x, y, r, x, y, r, ... [m]',
    'boxes': 'unknown static boxes, flat list xmin, ymin, xmax, ymax, ... [m]',
    'moving': 'moving discs, flat list x, y, r, vx, vy, ... [m, m/s]',
}


def _groups(values: list[float], n: int, name: str) -> list[list[float]]:
    if len(values) % n:
        raise ConfigError(f'parameter {name} needs groups of {n} numbers, got {len(values)}')
    return [list(values[k:k + n]) for k in range(0, len(values), n)]


class RobotIO:
    """One simulated robot's topics under ``prefix`` ('' or 'robot1/'): ``cmd_vel`` in;
    ``odom``, ``scan``, ``sim/collisions``, ``sim/status``, ``sim/world`` and TF out."""

    def __init__(self, node: 'SimBase', sim, prefix: str, frames: Frames, world: dict) -> None:
        self.node, self.sim, self.prefix, self.frames = node, sim, prefix, frames
        self.cmd = (0.0, 0.0)
        self.cmd_time = -1e9              # simulated time of the last command
        self.cmd_wall = -1e9              # wall time of the last command
        self.planning_since: float | None = None   # wall time the planner began searching
        self._collisions = -1
        self.pub_odom = node.create_publisher(Odometry, prefix + 'odom', ODOM_QOS)
        self.pub_scan = node.create_publisher(LaserScan, prefix + 'scan', SENSOR_QOS)
        self.pub_collisions = node.create_publisher(UInt32, prefix + 'sim/collisions',
                                                    STATUS_QOS)
        self.pub_status = node.create_publisher(String, prefix + 'sim/status', STATUS_QOS)
        self.tf = TfPublisher(node, frames, node._stamp())
        cmd_type = TwistStamped if node.p['cmd_vel_stamped'] else Twist
        node.create_subscription(cmd_type, prefix + 'cmd_vel', self._on_cmd, DEFAULT_QOS)
        node.create_subscription(Bool, prefix + 'planning', self._on_planning, STATUS_QOS)
        self.world = dict(world, initial_pose=[float(v) for v in sim.pose],
                          robot_radius=sim.robot.radius)
        if prefix:
            self.world['robot'] = prefix.rstrip('/')
            self.pub_world = node.create_publisher(String, prefix + 'sim/world', STATUS_QOS)
            self.pub_world.publish(String(data=json.dumps(self.world)))

    def _on_cmd(self, msg) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        with self.node._lock:
            self.cmd = (float(twist.linear.x), float(twist.angular.z))
            self.cmd_time = self.sim.time
            self.cmd_wall = time.monotonic()
        self.node._cmd_event.set()

    def _on_planning(self, msg: Bool) -> None:
        with self.node._lock:
            if not msg.data:
                self.planning_since = None
            elif self.planning_since is None:
                self.planning_since = time.monotonic()
        self.node._cmd_event.set()

    def command(self) -> tuple[float, float]:
        """The command to apply now: the last one, or a stop after ``cmd_timeout``."""
        fresh = self.sim.time - self.cmd_time <= self.node.p['cmd_timeout']
        return self.cmd if fresh else (0.0, 0.0)

    def publish(self, stamp, k: int, truth: bool) -> None:
        sim, node = self.sim, self.node
        self.pub_odom.publish(state_to_odometry(sim.pose, sim.velocity, stamp,
                                                self.frames.odom, self.frames.base))
        self.tf.publish(stamp, sim.pose)
        if k % node._scan_every == 0 and not node.scan_silent():
            cfg = sim.lidar.cfg
            self.pub_scan.publish(arrays_to_laserscan(
                sim.scan(), cfg.angle_min, cfg.increment, cfg.range_min, cfg.range_max,
                stamp, self.frames.scan, cfg.period))
        if sim.collisions != self._collisions:
            if self._collisions >= 0:
                node.get_logger().warning(f'{self.prefix}collision #{sim.collisions} at '
                                          f'({sim.pose[0]:.2f}, {sim.pose[1]:.2f})')
            self._collisions = sim.collisions
            self.pub_collisions.publish(UInt32(data=int(sim.collisions)))
        if truth:
            self.pub_status.publish(String(data=json.dumps({
                't': sim.time, 'collisions': int(sim.collisions),
                'in_collision': bool(sim.in_collision),
                'clearance_m': float(sim.clearance),
                'min_clearance_m': float(sim.min_clearance),
                'pose': [float(v) for v in sim.pose]})))


class SimBase(Node):
    """The simulated base(s): commands in; odometry, scans, clock and ground truth out."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMS}
        for name, text in ARRAYS.items():
            kind = Parameter.Type.STRING_ARRAY if name == 'robots' else \
                Parameter.Type.DOUBLE_ARRAY
            self.declare_parameter(name, kind, ParameterDescriptor(description=text))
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
        self.fleet = self._make_fleet(p)
        self.sim = self.fleet.sims[0]
        self.dt = 1.0 / p['odom_rate']
        self.rtf = p['real_time_factor'] if p['publish_clock'] else 1.0
        self._scan_every = max(1, round(p['odom_rate'] / p['scan_rate']))
        self._truth_every = max(1, round(p['odom_rate'] / p['truth_rate']))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._cmd_event = threading.Event()
        self._dropout = SensorDropout.from_list(p['scan_dropout'])
        self._silent = False
        self.add_on_set_parameters_callback(self._on_set_parameters)

        # absolute: every node's time source reads /clock, whatever its namespace (one
        # clock for the whole world)
        self.pub_clock = (self.create_publisher(Clock, '/clock', CLOCK_QOS)
                          if p['publish_clock'] else None)
        self.pub_markers = self.create_publisher(MarkerArray, 'sim/obstacles', DEFAULT_QOS)
        self.pub_world = self.create_publisher(String, 'sim/world', STATUS_QOS)
        self.frames = Frames(p['map_frame'], p['odom_frame'], p['base_frame'], p['scan_frame'])
        describe = self.fleet.world.describe()
        describe.update(map_yaml=p['map_yaml'])
        names = p['robots']
        if names:
            self.robots = [RobotIO(self, sim, f'{name}/', robot_frames(self.frames, name),
                                   describe)
                           for name, sim in zip(names, self.fleet.sims)]
            describe.update(robots=list(names), initial_poses=[
                [float(v) for v in sim.pose] for sim in self.fleet.sims],
                robot_radius=self.sim.robot.radius)
        else:
            self.robots = [RobotIO(self, self.sim, '', self.frames, describe)]
            describe = self.robots[0].world
        self.pub_world.publish(String(data=json.dumps(describe)))
        self._thread = threading.Thread(target=self._run, name='physics', daemon=True)
        self._thread.start()
        who = f'{len(names)} robots ({", ".join(names)})' if names else self.sim.robot.name
        self.get_logger().info(
            f"simulating {who} on {p['map_yaml']} at {self.rtf:g}x real time "
            f"({len(describe['boxes']) + len(describe['circles'])} unknown, "
            f"{len(describe['moving'])} moving obstacles)")

    def _make_fleet(self, p: dict) -> FleetSimulator:
        grid = load_map(resolve_data_file(p['map_yaml']))
        robot, _ = load_preset(resolve_preset(p['preset']))
        names = p['robots']
        if names:
            check_robot_names(names)
            starts = _groups(p['initial_poses'], 3, 'initial_poses')
            goals = _groups(p['obstacle_goals'], 2, 'obstacle_goals') or \
                [s[:2] for s in starts]
        else:
            start = np.asarray(p['initial_pose'], float)
            if start.shape != (3,):
                raise ConfigError(f"parameter initial_pose needs x, y, yaw, got "
                                  f"{p['initial_pose']!r}")
            starts, goals = [start], [p['obstacle_goal'][:2]]
        static = _groups(p['circles'], 3, 'circles') + _groups(p['boxes'], 4, 'boxes')
        moving = _groups(p['moving'], 5, 'moving')
        for count, given, what in (('random_obstacles', static, 'circles/boxes'),
                                   ('random_moving', moving, 'moving')):
            if p[count] != 0 and given:
                raise ConfigError(f'parameters {count} and {what} exclude each other: give a '
                                  f'count or explicit obstacles')
        size = p['obstacle_size'] if p['obstacle_size'] != 0.0 else None
        spec = ScenarioSpec(obstacles=static or p['random_obstacles'],
                            moving=moving or p['random_moving'], obstacle_size=size,
                            moving_radius=p['moving_radius'], moving_speed=p['moving_speed'],
                            passage_margin=p['passage_margin'])
        if names:
            scen = build_fleet(grid, starts, goals, spec, p['seed'], robot.radius,
                               robots=len(names))
            world, starts = scen.world, scen.starts
        else:
            world = build_world(grid, starts[0][:2], goals[0], spec, p['seed'],
                                robot.radius).world
        lidar = LidarConfig(beams=int(p['lidar_beams']), range_min=p['lidar_range_min'],
                            range_max=p['lidar_range_max'], rate_hz=p['scan_rate'],
                            noise_std=p['range_noise'], seed=int(p['seed']))
        return FleetSimulator(world, robot, starts, lidar, seed=int(p['seed']))

    # ------------------------------------------------------------------ faults
    def _on_set_parameters(self, params) -> SetParametersResult:
        """A ``scan_dropout`` set at run time is validated and takes effect at once."""
        for param in params:
            if param.name != 'scan_dropout':
                continue
            try:
                dropout = SensorDropout.from_list(param.value or [])
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self._dropout = dropout
            if dropout.enabled:
                self.get_logger().info(f'scan_dropout: no scan from t = {dropout.start:.2f} s '
                                       f'for {dropout.duration:g} s (now {self.sim.time:.2f} s)')
        return SetParametersResult(successful=True)

    def scan_silent(self) -> bool:
        """Whether the lidar is quiet now (``scan_dropout``); logs when it goes quiet and
        when it is back."""
        silent = self._dropout.silent(self.sim.time)
        if silent != self._silent:
            self._silent = silent
            self.get_logger().warning(f'scan_dropout: lidar silent at t = {self.sim.time:.2f} s'
                                      if silent else
                                      f'scan_dropout: lidar back at t = {self.sim.time:.2f} s')
        return silent

    # ------------------------------------------------------------------ ROS side
    def _stamp(self):
        return sec_to_time(self.sim.time) if self.pub_clock else self.get_clock().now().to_msg()

    def _publish_state(self, k: int) -> None:
        stamp = self._stamp()
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        truth = k % self._truth_every == 0
        for io in self.robots:
            io.publish(stamp, k, truth)
        if truth:
            self.pub_markers.publish(self._markers(stamp))

    def _markers(self, stamp) -> MarkerArray:
        out = MarkerArray()
        for shape in ground_truth_shapes(self.fleet.world, self.fleet.discs()):
            m = Marker(ns=shape.ns, id=shape.id, type=shape.type, action=Marker.ADD)
            m.header.frame_id = self.frames.map
            m.header.stamp = stamp
            m.pose = xyyaw_to_pose(shape.x, shape.y, 0.0)
            m.scale.x, m.scale.y, m.scale.z = shape.size_x, shape.size_y, HEIGHT
            m.color.r, m.color.g, m.color.b, m.color.a = shape.rgba
            out.markers.append(m)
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
            if self.p['lockstep'] and self._wait_for_command():
                wall0, sim0 = time.monotonic(), self.sim.time
            with self._lock:
                cmds = [io.command() for io in self.robots]
            try:
                self.fleet.step(cmds, self.dt)
                k += 1
                self._publish_state(k)
            except Exception as exc:  # the context is gone at shutdown, or a bug: stop cleanly
                if not self._stop.is_set():
                    self.get_logger().error(f'simulation stopped: {type(exc).__name__}: {exc}')
                return

    def _last_command_time(self) -> float | None:
        """Lockstep: the oldest last-command time [s] of the robots whose controllers are
        alive (a command within ``lockstep_timeout`` wall seconds); None when none is. A
        controller that commanded and then went silent longer is said once per 10 s."""
        now, timeout = time.monotonic(), self.p['lockstep_timeout']
        with self._lock:
            live = [io.cmd_time for io in self.robots if now - io.cmd_wall <= timeout]
            gone = [io.prefix or 'the robot' for io in self.robots
                    if io.cmd_wall > -1e9 and now - io.cmd_wall > timeout]
        if gone:
            self.get_logger().warning(f'lockstep: no cmd_vel for {timeout:g} s wall from '
                                      f'{", ".join(gone)}, running on without it',
                                      throttle_duration_sec=10.0)
        return min(live) if live else None

    def _planning(self) -> bool:
        """Lockstep: whether a robot's planner is searching (for at most
        ``lockstep_plan_wait`` wall seconds; a longer search no longer holds the physics)."""
        now, wait = time.monotonic(), self.p['lockstep_plan_wait']
        with self._lock:
            since = [io.planning_since for io in self.robots if io.planning_since is not None]
        if any(now - t > wait for t in since):
            self.get_logger().warning(f'lockstep: a planner has searched for more than {wait:g} s '
                                      'wall, running on', throttle_duration_sec=10.0)
        return any(now - t <= wait for t in since)

    def _held(self) -> bool:
        """Lockstep: whether the physics must wait now (a planner searching, or the physics
        ``lockstep_horizon`` past the oldest last command of the live controllers)."""
        if self._planning():
            return True
        last = self._last_command_time()
        return last is not None and self.sim.time >= last + self.p['lockstep_horizon']

    def _wait_for_command(self) -> bool:
        """Lockstep: block while the physics is held (``_held``); True if it had to wait."""
        waited = False
        while not self._stop.is_set():
            self._cmd_event.clear()
            if not self._held():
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
