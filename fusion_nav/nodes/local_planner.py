"""local_planner: the core's ``LocalSupervisor`` (fusion controller + recovery) as a node.

Subscribes ``plan``, ``plan_key_points`` and ``plan_info`` (the three parts of one plan are
matched by the plan's header stamp), the robot pose (``pose_topic``: the same source the
global planner plans from, Odometry or PoseWithCovarianceStamped), ``odom`` for the velocity
``scan`` (sensor-data QoS) and ``map`` (latched: the static map, whose walls the
moving-obstacle tracker ignores; without it every still cluster is tracked as static
clutter). Every control period (the preset's dt, Table 3: 0.1 s;
XQ-5: 0.3 s) it publishes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with
``cmd_vel_stamped``), ``local_plan`` (the chosen arc) and, with ``publish_candidates``, the
admissible arcs as a MarkerArray on ``local_plan_candidates``. ``navigation_status``
(std_msgs/String, latched) carries the supervisor's JSON

    {"status": "idle" | "following" | "recovering" | "blocked" | "reached" | "failed",
     "reason": str, "goal": [x, y] | null, "goal_id": int, "request": "clear_layer" |
     "replan" | null, "request_id": int, "recovery": str | null, "recoveries": int,
     "plan_id": int | null, "pose": bool (it has odometry), "plans_linked": bool (its
     subscriptions to plan, plan_key_points and plan_info have each matched a publisher)}

published whenever it changes. Staleness is judged from the header stamps against the node's
clock (simulated time under use_sim_time): zero velocity when the pose or the scan is older
than its timeout, without an active plan, at the goal, and on shutdown. An empty ``plan``
cancels; a 'failed' ``plan_info`` stops the robot with that reason. Parameters are generated
from the core's ``ControllerConfig``, ``SupervisorConfig`` and ``TrackerConfig`` (prefixed
``tracker_``).
"""
from __future__ import annotations

import json

from geometry_msgs.msg import Point, PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from fusion_nav.core.control.controller import ControllerConfig
from fusion_nav.core.control.dwa import DWAPlanner
from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.control.scan import scan_to_points
from fusion_nav.core.errors import ConfigError, MapError
from fusion_nav.core.navigation.config import SupervisorConfig, TrackerConfig
from fusion_nav.core.navigation.global_navigator import Plan
from fusion_nav.core.navigation.supervisor import LocalSupervisor
from fusion_nav.nodes import resolve_preset, run_node
from fusion_nav.nodes.convert import (
    array_to_path,
    laserscan_to_arrays,
    occupancy_grid_to_grid,
    odometry_to_state,
    path_to_array,
    pose_to_xyyaw,
    time_to_sec,
)
from fusion_nav.nodes.params import ConfigParams, NodeParams, one_of, positive
from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS, POSE_QOS, SENSOR_QOS, STATUS_QOS

NAME = 'local_planner'
_EXIT_ACK_S = 1.0  # wall seconds the shutdown's zero velocity waits for its acknowledgements


def _period(value) -> str:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value < 1e3
    return '' if ok else 'must be a number (<= 0: the preset dt)'


NODE_PARAMS = {  # name: (default, description, check)
    'preset': ('xq5', 'robot + DWA preset (paper | xq5 | path to a preset YAML)'),
    'control_period': (0.0, 'control period [s]; <= 0: the preset dt', _period),
    'use_goal_yaw': (True, 'turn to the goal yaw at the end (if the goal gave one)'),
    'cmd_vel_stamped': (False, 'publish geometry_msgs/TwistStamped instead of Twist'),
    'publish_candidates': (False, 'publish the admissible DWA arcs as a MarkerArray'),
    'max_candidates': (40, 'at most this many candidate arcs in the MarkerArray', positive),
    'base_frame': ('base_link', 'frame of TwistStamped'),
    'global_frame': ('map', 'frame of local_plan'),
    'pose_topic': ('odom', 'robot pose topic (the one the global planner plans from)'),
    'pose_type': ('odometry', 'odometry | pose_with_covariance',
                  one_of('odometry', 'pose_with_covariance')),
    'odom_topic': ('odom', 'Odometry topic giving the velocity'),
    'scan_topic': ('scan', 'LaserScan topic'),
    'map_topic': ('map', 'OccupancyGrid topic (latched) of the static map'),
    'map_occupied_threshold': (65, 'OccupancyGrid values >= this are obstacles'),
}


class LocalPlanner(Node):
    """Drives along the plan with the core supervisor; reports navigation_status."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        self.p = p = NodeParams(self, NODE_PARAMS)
        self.robot, self.dwa_cfg = load_preset(resolve_preset(p['preset']))
        self.ctrl_params = ConfigParams(self, ControllerConfig, on_change=self._on_config)
        self.sup_params = ConfigParams(self, SupervisorConfig, on_change=self._on_config)
        self.tracker_params = ConfigParams(self, TrackerConfig, prefix='tracker_',
                                           on_change=self._on_config)
        self.sup = LocalSupervisor(self.robot, self.dwa_cfg, self.ctrl_params.value,
                                   self.sup_params.value, self.tracker_params.value)
        self._warm_up()
        self._candidates = (DWAPlanner(self.robot, self.dwa_cfg) if p['publish_candidates']
                            else None)
        self.period = p['control_period'] if p['control_period'] > 0.0 else self.robot.dt
        self._parts: dict[float, dict] = {}
        self._velocity = np.zeros(2)
        self._published = None
        self._stale_logged = False
        self._goal_seq = 0
        self._last_goal = None

        cmd_type = TwistStamped if p['cmd_vel_stamped'] else Twist
        self.pub_cmd = self.create_publisher(cmd_type, 'cmd_vel', DEFAULT_QOS)
        self.pub_local = self.create_publisher(Path, 'local_plan', DEFAULT_QOS)
        self.pub_status = self.create_publisher(String, 'navigation_status', STATUS_QOS)
        self.pub_cand = (self.create_publisher(MarkerArray, 'local_plan_candidates', DEFAULT_QOS)
                         if p['publish_candidates'] else None)
        # a plan comes in three parts; until every part's subscription has matched the global
        # planner's publisher a plan can arrive late (``plans_linked`` in the status)
        self._plan_subs = (
            self.create_subscription(Path, 'plan', lambda m: self._on_part('path', m),
                                     STATUS_QOS),
            self.create_subscription(Path, 'plan_key_points', lambda m: self._on_part('keys', m),
                                     STATUS_QOS),
            self.create_subscription(String, 'plan_info', self._on_info, STATUS_QOS))
        self.create_subscription(Odometry, p['odom_topic'], self._on_odom, DEFAULT_QOS)
        if p['pose_type'] == 'pose_with_covariance':
            self.create_subscription(PoseWithCovarianceStamped, p['pose_topic'], self._on_pose,
                                     POSE_QOS)
        elif p['pose_topic'] != p['odom_topic']:
            self.create_subscription(Odometry, p['pose_topic'], self._on_pose, POSE_QOS)
        self.create_subscription(LaserScan, p['scan_topic'], self._on_scan, SENSOR_QOS)
        self.create_subscription(OccupancyGrid, p['map_topic'], self._on_map, MAP_QOS)
        self._timer = self.create_timer(self.period, self._on_timer)
        self._publish_status()
        self.get_logger().info(f'{self.robot.name} fusion controller, control period '
                               f'{self.period:g} s')

    def _on_config(self, _new) -> None:
        self.sup.configure(self.ctrl_params.value, self.sup_params.value,
                           self.tracker_params.value)

    def _warm_up(self) -> None:
        """One throwaway control step, so that the DWA's compiled code (numba) is loaded
        before the first real one (a first step would otherwise take seconds)."""
        sup = LocalSupervisor(self.robot, self.dwa_cfg, self.ctrl_params.value,
                              self.sup_params.value)
        path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
        sup.on_plan(0.0, Plan(1, 1, 0.0, (2.0, 0.0), None, path, path[[0, -1]], path, 'warm-up',
                              (0.0, 0.0, 0.0)))
        sup.set_odom(0.0, np.zeros(3), np.zeros(2))
        sup.set_scan(0.0, np.array([[1.0, 1.0]]))
        sup.step(0.0)

    # ------------------------------------------------------------------ inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg: Odometry) -> None:
        pose, vel = odometry_to_state(msg)
        if not np.isfinite(np.r_[pose, vel]).all():
            self.get_logger().warning('odometry with NaN or infinite values ignored',
                                      throttle_duration_sec=5.0)
            return
        self._velocity = vel
        if self.p['pose_topic'] == self.p['odom_topic'] and self.p['pose_type'] == 'odometry':
            self.sup.set_odom(time_to_sec(msg.header.stamp), pose, vel)

    def _on_pose(self, msg) -> None:
        pose = pose_to_xyyaw(msg.pose.pose)
        if np.isfinite(pose).all():
            self.sup.set_odom(time_to_sec(msg.header.stamp), pose, self._velocity)

    def _on_scan(self, msg: LaserScan) -> None:
        odom = self.sup.odom
        if odom is None:
            return
        try:
            pts = scan_to_points(pose=odom[1], **laserscan_to_arrays(msg))
        except ConfigError as exc:
            self.get_logger().warning(f'scan ignored: {exc}', throttle_duration_sec=5.0)
            return
        self.sup.set_scan(time_to_sec(msg.header.stamp), pts)

    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            grid = occupancy_grid_to_grid(msg, self.p['map_occupied_threshold'],
                                          self.p['map_topic'])
        except MapError as exc:
            self.get_logger().error(f'map ignored: {exc}')
            return
        self.sup.set_map(grid)

    def _on_part(self, kind: str, msg: Path) -> None:
        if kind == 'path' and not msg.poses:
            if self.sup.phase not in ('idle', 'done'):
                self.sup.cancel('plan cleared')
                self._send(0.0, 0.0)
                self._publish_status()
            return
        stamp = time_to_sec(msg.header.stamp)
        self._parts.setdefault(stamp, {})[kind] = path_to_array(msg)
        self._try_activate(stamp)

    def _on_info(self, msg: String) -> None:
        try:
            info = json.loads(msg.data)
        except ValueError:
            return
        if not isinstance(info, dict):
            return
        now = self._now()
        if info.get('status') == 'failed':
            self.sup.on_goal_failed(now, info.get('reason', 'global planning failed'),
                                    info.get('goal'))
            self._send(0.0, 0.0)
            self._publish_status()
        elif info.get('status') == 'replan_failed':
            self.sup.on_replan_failed(now, info.get('reason', ''))
            self._publish_status()
        elif info.get('status') == 'planned' and 'stamp' in info:
            self._parts.setdefault(float(info['stamp']), {})['info'] = info
            self._try_activate(float(info['stamp']))

    def _goal_id(self, info: dict) -> int:
        """The planner's goal id; a planner that gives none gets one per distinct goal."""
        if isinstance(info.get('goal_id'), int):
            return info['goal_id']
        goal = tuple(info.get('goal') or ())
        if goal != self._last_goal or self.sup.phase == 'done':
            self._goal_seq = max(self._goal_seq, self.sup.goal_id) + 1
            self._last_goal = goal
        return self._goal_seq

    def _try_activate(self, stamp: float) -> None:
        part = self._parts.get(stamp, {})
        if not {'path', 'keys', 'info'} <= part.keys():
            return
        self._parts = {k: v for k, v in self._parts.items() if k > stamp}
        info = part['info']
        goal_yaw = info.get('goal_yaw') if self.p['use_goal_yaw'] else None
        path, keys = part['path'][:, :2], part['keys'][:, :2]
        goal = tuple(info.get('goal') or path[-1])
        plan = Plan(plan_id=int(info.get('plan_id', 0)), goal_id=self._goal_id(info),
                    stamp=stamp, goal=goal, goal_yaw=goal_yaw, path=path, key_points=keys,
                    raw_path=path, trigger=str(info.get('trigger', '')),
                    start=tuple(info.get('start') or (0.0, 0.0, 0.0)), info=info)
        try:
            followed = self.sup.on_plan(self._now(), plan)
        except ConfigError as exc:
            self.get_logger().warning(f'plan {plan.plan_id} ignored: {exc}')
            followed = False
        if followed:
            self._on_timer()                # act on a new plan now, not a period later,
            self._timer.reset()             # and the next step one period after this one
        else:
            self._publish_status()

    # ------------------------------------------------------------------ control
    def _on_timer(self) -> None:
        cmd = self.sup.step(self._now())
        stale = 'stale' in cmd.reason and cmd.status not in ('reached', 'failed', 'idle')
        if stale and not self._stale_logged:
            self.get_logger().warning(cmd.reason)
        self._stale_logged = stale
        self._send(cmd.v, cmd.w)
        self._publish_status()
        if cmd.dwa is not None:
            self.pub_local.publish(array_to_path(cmd.dwa.trajectory,
                                                 self.get_clock().now().to_msg(),
                                                 self.p['global_frame']))
            if self.pub_cand is not None and self.sup.odom is not None:
                self._publish_candidates(self.sup.odom[1], cmd.dwa)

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

    def _publish_status(self) -> None:
        status = self.sup.status_dict()
        status['plans_linked'] = all(sub.get_publisher_count() > 0 for sub in self._plan_subs)
        key = json.dumps(status, sort_keys=True)
        if key == self._published:
            return
        self._published = key
        status['stamp'] = self._now()       # when it changed, on this node's clock [s]
        self.pub_status.publish(String(data=json.dumps(status)))
        text = f"status {status['status']}" + (f": {status['reason']}" if status['reason'] else '')
        if status['status'] in ('blocked', 'failed', 'recovering'):  # one severity per call site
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
        """Zero velocity on shutdown (called by run_node while the context is valid), held
        until every subscriber has acknowledged it (at most ``_EXIT_ACK_S``): a reliable
        sample still unacknowledged when the publisher is destroyed is lost, and the base
        would keep the last non-zero command."""
        self._send(0.0, 0.0)
        self.pub_cmd.wait_for_all_acked(Duration(seconds=_EXIT_ACK_S))


def main(args: list[str] | None = None) -> int:
    """Entry point ``local_planner``."""
    return run_node(LocalPlanner, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
