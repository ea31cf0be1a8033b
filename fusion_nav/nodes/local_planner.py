"""local_planner: the improved DWA and the fusion controller (core.controller) as a node.

Subscribes ``/plan``, ``/plan_key_points`` and ``/plan_info`` (the three parts of one plan are
matched by the plan's header stamp), ``/odom`` and ``/scan`` (sensor-data QoS). Every control
period (the preset's dt, Table 3: 0.1 s; XQ-5: 0.3 s) it publishes ``/cmd_vel``
(geometry_msgs/Twist, or TwistStamped with ``cmd_vel_stamped``), ``/local_plan`` (the chosen
arc as nav_msgs/Path) and, with ``publish_candidates``, the admissible arcs as a MarkerArray
on ``/local_plan_candidates``. ``/navigation_status`` (std_msgs/String, latched) carries JSON

    {"status": "idle" | "following" | "reached" | "blocked" | "failed", "reason": str,
     "goal": [x, y] | null}

published whenever status or reason change. Safety: zero velocity when odometry or the scan
is older than its timeout, without an active plan, at the goal, and on shutdown. An empty
``/plan`` cancels; a 'failed' ``/plan_info`` (rejected goal) stops the robot with that reason.
"""
from __future__ import annotations

import json

import numpy as np
from geometry_msgs.msg import Point, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from fusion_nav.core.control.controller import ControllerConfig, FusionController, NavStatus
from fusion_nav.core.control.dwa import DWAPlanner
from fusion_nav.core.errors import ConfigError
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.control.scan import scan_to_points
from fusion_nav.nodes import resolve_preset, run_node
from fusion_nav.nodes.convert import (array_to_path, laserscan_to_arrays, odometry_to_state,
                                      path_to_array, time_to_sec)
from fusion_nav.nodes.qos import DEFAULT_QOS, SENSOR_QOS, STATUS_QOS

NAME = 'local_planner'
PARAMS = {  # name: (default, description)
    'preset': ('xq5', 'robot + DWA preset (paper | xq5 | path to a preset YAML)'),
    'control_period': (0.0, 'control period [s]; <= 0: the preset dt'),
    'odom_timeout': (0.5, 'stop when /odom is older than this [s]'),
    'scan_timeout': (1.0, 'stop when /scan is older than this [s]'),
    'xy_goal_tolerance': (0.25, 'goal reached within this distance [m]'),
    'yaw_goal_tolerance': (0.25, 'final yaw tolerance when the goal has a yaw [rad]'),
    'use_goal_yaw': (True, 'turn to the goal yaw at the end (if the goal gave one)'),
    'cmd_vel_stamped': (False, 'publish geometry_msgs/TwistStamped instead of Twist'),
    'blocked_timeout': (30.0, 'blocked this long without a new plan: failed [s]'),
    'publish_candidates': (False, 'publish the admissible DWA arcs as a MarkerArray'),
    'max_candidates': (40, 'at most this many candidate arcs in the MarkerArray'),
    'base_frame': ('base_link', 'frame of TwistStamped'),
    'global_frame': ('map', 'frame of /local_plan'),
}


def _controller_config(p: dict) -> ControllerConfig:
    """ControllerConfig from the node parameters it knows (the rest keep their defaults)."""
    fields = getattr(ControllerConfig, '__dataclass_fields__', {})
    kwargs = {k: p[k] for k in ('xy_goal_tolerance', 'yaw_goal_tolerance') if k in fields}
    return ControllerConfig(**kwargs)


class LocalPlanner(Node):
    """Drives along /plan with the fusion controller; reports /navigation_status."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        self.p = p = {name: self.get_parameter(name).value for name in PARAMS}
        for name in ('odom_timeout', 'scan_timeout', 'xy_goal_tolerance', 'yaw_goal_tolerance'):
            if not p[name] > 0.0:
                raise ConfigError(f'parameter {name} must be > 0, got {p[name]!r}')
        self.robot, self.dwa_cfg = load_preset(resolve_preset(p['preset']))
        self._warm_up()
        self.ctrl = FusionController(self.robot, self.dwa_cfg, _controller_config(p))
        self._candidates = DWAPlanner(self.robot, self.dwa_cfg) if p['publish_candidates'] else None
        self.period = p['control_period'] if p['control_period'] > 0.0 else self.robot.dt
        self._odom = None            # (t, pose, velocity)
        self._scan = None            # (t, LaserScan)
        self._parts: dict[float, dict] = {}
        self._active = False
        self._goal = None
        self._published = None
        self._stale_logged = False
        self._blocked_since = 0.0

        cmd_type = TwistStamped if p['cmd_vel_stamped'] else Twist
        self.pub_cmd = self.create_publisher(cmd_type, '/cmd_vel', DEFAULT_QOS)
        self.pub_local = self.create_publisher(Path, '/local_plan', DEFAULT_QOS)
        self.pub_status = self.create_publisher(String, '/navigation_status', STATUS_QOS)
        self.pub_cand = (self.create_publisher(MarkerArray, '/local_plan_candidates', DEFAULT_QOS)
                         if p['publish_candidates'] else None)
        self.create_subscription(Path, '/plan', lambda m: self._on_part('path', m), STATUS_QOS)
        self.create_subscription(Path, '/plan_key_points', lambda m: self._on_part('keys', m), STATUS_QOS)
        self.create_subscription(String, '/plan_info', self._on_info, STATUS_QOS)
        self.create_subscription(Odometry, '/odom', self._on_odom, DEFAULT_QOS)
        self.create_subscription(LaserScan, '/scan', self._on_scan, SENSOR_QOS)
        self.create_timer(self.period, self._on_timer)
        self._set_status('idle', 'no plan yet')
        self.get_logger().info(f'{self.robot.name} fusion controller, control period {self.period:g} s')

    def _warm_up(self) -> None:
        """One throwaway control step, so that the DWA's compiled code (numba) is loaded
        before the first real one (a first step would otherwise take seconds)."""
        ctrl = FusionController(self.robot, self.dwa_cfg, _controller_config(self.p))
        ctrl.set_path(np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))
        ctrl.update(0.0, np.zeros(3), np.zeros(2), np.array([[1.0, 1.0]]))

    # ------------------------------------------------------------------ inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg: Odometry) -> None:
        pose, vel = odometry_to_state(msg)
        self._odom = (self._now(), pose, vel)

    def _on_scan(self, msg: LaserScan) -> None:
        self._scan = (self._now(), msg)

    def _on_part(self, kind: str, msg: Path) -> None:
        if kind == 'path' and not msg.poses:
            if self._active:
                self._deactivate('idle', 'plan cleared')
            return
        stamp = time_to_sec(msg.header.stamp)
        self._parts.setdefault(stamp, {})[kind] = path_to_array(msg)
        self._try_activate(stamp)

    def _on_info(self, msg: String) -> None:
        try:
            info = json.loads(msg.data)
        except ValueError:
            return
        if info.get('status') == 'failed':
            self._goal = info.get('goal')
            self._deactivate('failed', info.get('reason', 'global planning failed'))
        elif info.get('status') == 'planned' and 'stamp' in info:
            self._parts.setdefault(float(info['stamp']), {})['info'] = info
            self._try_activate(float(info['stamp']))

    def _try_activate(self, stamp: float) -> None:
        part = self._parts.get(stamp, {})
        if not {'path', 'keys', 'info'} <= part.keys():
            return
        self._parts = {k: v for k, v in self._parts.items() if k > stamp}
        info = part['info']
        goal_yaw = info.get('goal_yaw') if self.p['use_goal_yaw'] else None
        self.ctrl.set_path(part['keys'][:, :2], part['path'][:, :2], goal_yaw=goal_yaw)
        self._goal = info.get('goal')
        self._active = True
        self._set_status('following', f"plan {info.get('plan_id')} ({info.get('trigger')})")

    # ------------------------------------------------------------------ control
    def _on_timer(self) -> None:
        now = self._now()
        if not self._active:
            self._send(0.0, 0.0)
            return
        stale = []
        if self._odom is None or now - self._odom[0] > self.p['odom_timeout']:
            stale.append('odometry')
        if self._scan is None or now - self._scan[0] > self.p['scan_timeout']:
            stale.append('scan')
        if stale:
            self._send(0.0, 0.0)
            if not self._stale_logged:
                self.get_logger().warning(f"{' and '.join(stale)} stale: stopping")
                self._stale_logged = True
            return
        self._stale_logged = False
        _, pose, vel = self._odom
        obstacles = scan_to_points(pose=pose, **laserscan_to_arrays(self._scan[1]))
        out = self.ctrl.update(now, pose, vel, obstacles)
        status = out.status.value if isinstance(out.status, NavStatus) else str(out.status)
        if status in ('reached', 'failed', 'idle'):
            self._deactivate(status, out.reason or '')
            return
        if status == 'blocked':
            if self._status[0] != 'blocked':
                self._blocked_since = now
            elif now - self._blocked_since > self.p['blocked_timeout']:
                self._deactivate('failed', f"{out.reason}; no new plan for {self.p['blocked_timeout']:g} s")
                return
        self._send(out.v, out.w)
        self._set_status(status, out.reason or '')
        if out.dwa is not None:
            self.pub_local.publish(array_to_path(out.dwa.trajectory, self.get_clock().now().to_msg(),
                                                 self.p['global_frame']))
            if self.pub_cand is not None:
                self._publish_candidates(pose, out.dwa)

    def _deactivate(self, status: str, reason: str) -> None:
        self._active = False
        self._send(0.0, 0.0)
        self._set_status(status, reason)

    def _send(self, v: float, w: float) -> None:
        twist = Twist()
        twist.linear.x, twist.angular.z = float(v), float(w)
        if self.p['cmd_vel_stamped']:
            msg = TwistStamped(twist=twist)
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.p['base_frame']
            self.pub_cmd.publish(msg)
        else:
            self.pub_cmd.publish(twist)

    def _set_status(self, status: str, reason: str) -> None:
        self._status = (status, reason, None if self._goal is None else tuple(self._goal))
        self._publish_status()

    def _publish_status(self) -> None:
        if self._status == self._published:
            return
        self._published = self._status
        status, reason, _ = self._status
        self.pub_status.publish(String(data=json.dumps(
            {'status': status, 'reason': reason, 'goal': self._goal})))
        text = f'status {status}' + (f': {reason}' if reason else '')
        if status in ('blocked', 'failed'):   # rclpy: one severity per call site
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _publish_candidates(self, pose: np.ndarray, dwa) -> None:
        idx = np.flatnonzero(dwa.valid)
        if len(idx) > self.p['max_candidates']:
            idx = idx[np.linspace(0, len(idx) - 1, self.p['max_candidates']).astype(int)]
        out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
        if len(idx):
            trajs = self._candidates.rollout_samples(pose, dwa.samples[idx])
            for k, traj in enumerate(trajs):
                m = Marker(ns='candidates', id=k, type=Marker.LINE_STRIP, action=Marker.ADD)
                m.header.frame_id = self.p['global_frame']
                m.scale.x = 0.02
                m.color.g, m.color.a = 0.8, 0.5
                m.points = [Point(x=float(x), y=float(y)) for x, y in traj[:, :2]]
                out.markers.append(m)
        self.pub_cand.publish(out)

    def on_exit(self) -> None:
        """Zero velocity on shutdown (called by run_node while the context is valid)."""
        self._send(0.0, 0.0)


def main(args: list[str] | None = None) -> int:
    """Entry point ``local_planner``."""
    return run_node(LocalPlanner, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
