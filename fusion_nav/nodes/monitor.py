"""The launcher's in-process node: sends goals and records what the stack does (sim time).

Follows ``/navigation_status``, ``/plan_info``, ``/odom``, ``/plan``, ``/sim/collisions`` and
``/sim/world`` (and, with a recorder, ``/recorder/status``: the stack is ready once the
recorder hears it); publishes ``/goal_pose``. An outcome counts only for the latest goal: a
'failed' plan_info or a 'reached'/'failed' /navigation_status whose "goal" is that goal.
"""
from __future__ import annotations

import json
import math

from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String, UInt32

from fusion_nav.bag.topics import RECORDER_STATUS, recording_gaps
from fusion_nav.nodes.convert import path_to_array, time_to_sec, yaw_to_quaternion
from fusion_nav.nodes.qos import DEFAULT_QOS, POSE_QOS, STATUS_QOS


class Monitor(Node):
    """Goal sender and run recorder."""

    track_dt = 0.3   # [s] the track is sampled at the XQ-5 control period for the metrics

    def __init__(self, name: str = 'fusion_nav_launcher', use_sim_time: bool = True,
                 listeners: tuple[str, ...] = (), **kwargs) -> None:
        super().__init__(name, parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)],
                         **kwargs)
        self.goal_pub = self.create_publisher(PoseStamped, 'goal_pose', DEFAULT_QOS)
        self.create_subscription(String, 'navigation_status', self._on_status, STATUS_QOS)
        self.create_subscription(String, 'plan_info', self._on_info, STATUS_QOS)
        self.create_subscription(Odometry, 'odom', self._on_odom, POSE_QOS)
        self.create_subscription(Path, 'plan', self._on_plan, STATUS_QOS)
        self.create_subscription(UInt32, 'sim/collisions', self._on_collisions, STATUS_QOS)
        self.create_subscription(String, 'sim/world', self._on_world, STATUS_QOS)
        self.create_subscription(String, 'sim/status', self._on_sim_status, STATUS_QOS)
        self.listeners = listeners         # nodes (recorder, ...) that must listen first
        self.recorder_status: dict | None = None
        if 'recorder' in listeners:
            self.create_subscription(String, RECORDER_STATUS, self._on_recorder_status,
                                     STATUS_QOS)
        self.min_clearance: float | None = None
        self.status: dict | None = None
        self.statuses: list[dict] = []
        self.infos: list[dict] = []
        self.plans: list[np.ndarray] = []
        self.world: dict | None = None
        self.collisions = 0
        self.collisions_at_goal = 0
        self.last_odom = None
        self.track: list[tuple[float, float, float, float]] = []
        self.goal = None
        self.goal_sim_time = 0.0
        self.goals: list[list[float]] = []
        self._planned = False
        self._outcome: str | None = None
        self._reason = ''
        self._goal_plan_info: dict | None = None
        self._goal_time_pending = False
        self.end_time: float | None = None   # the local planner's clock at the outcome [s]

    # ------------------------------------------------------------------ readiness
    def sim_time(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _has(self, topic: str, node: str, subscriber: bool) -> bool:
        """Whether ``node`` publishes (subscribes) ``topic``, a name relative to this node."""
        name = self.resolve_topic_name(topic)
        infos = (self.get_subscriptions_info_by_topic(name) if subscriber
                 else self.get_publishers_info_by_topic(name))
        return any(i.node_name == node for i in infos)

    def missing(self) -> list[str]:
        """What the stack does not show yet (empty when it is up)."""
        out = []
        if not self._has('map', 'map_loader', False):
            out.append('map_loader on /map')
        if self.last_odom is None or self.world is None:
            out.append('sim_base /odom and /sim/world')
        if self.sim_time() <= 0.0:
            out.append('/clock')
        if self.goal_pub.get_subscription_count() < 1 \
                or not self._has('scan', 'global_planner', True) \
                or not any('map' in i and i.get('pose') for i in self.infos):
            out.append('global_planner on /goal_pose and /plan_info (ready, with the map and '
                       'a robot pose)')
        # plans_linked: the local planner's own plan subscriptions have matched a publisher
        if self.status is None or not self.status.get('pose') \
                or not self.status.get('plans_linked'):
            out.append('local_planner on /plan and /navigation_status (with a robot pose, '
                       "matched to the global planner's plan topics)")
        for node in self.listeners:
            if node == 'recorder':
                out.extend(self._recorder_missing())
            elif not (self._has('odom', node, True) and self._has('cmd_vel', node, True)):
                out.append(f'{node} on /odom and /cmd_vel')
        return out

    def _recorder_missing(self) -> list[str]:
        if self.recorder_status is None:
            return [f'recorder on {self.resolve_topic_name(RECORDER_STATUS)}']
        shown = {n: len(self.get_publishers_info_by_topic(self.resolve_topic_name(n)))
                 for n in self.recorder_status}
        gaps = recording_gaps(self.recorder_status, shown)
        return ['recorder hearing ' + ', '.join(self.resolve_topic_name(n) for n in gaps)] \
            if gaps else []

    def stack_ready(self) -> bool:
        return not self.missing()

    # ------------------------------------------------------------------ goals
    def send_goal(self, x: float, y: float, yaw: float | None = None) -> None:
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0) if yaw is None \
            else yaw_to_quaternion(yaw)
        self.goal = (float(x), float(y))
        self.goals.append([float(x), float(y)] + ([] if yaw is None else [float(yaw)]))
        if len(self.goals) == 1:
            # this node's clock and odometry are as fresh as its last spin; the planner's
            # goal_time_s (its clock when the goal arrived) replaces the time on the first plan
            self.goal_sim_time = self.sim_time()
            self._goal_time_pending = True
            self.collisions_at_goal = self.collisions
            self.track.clear()
            if self.last_odom is not None:
                self.track.append(self.last_odom)
        self._planned = False
        self._outcome, self._reason, self._goal_plan_info = None, '', None
        self.end_time = None
        self.goal_pub.publish(msg)
        self.get_logger().info(f'goal sent: ({x:.2f}, {y:.2f})')

    def outcome(self) -> str | None:
        return self._outcome

    def caught_up(self) -> bool:
        """Whether the odometry received reaches the outcome's time (this node may take its
        messages later than the local planner took its own)."""
        return self.end_time is None or (self.last_odom is not None
                                         and self.last_odom[0] >= self.end_time - 1e-9)

    def _for_goal(self, info: dict) -> bool:
        g = info.get('goal')
        return (self.goal is not None and g is not None
                and math.hypot(g[0] - self.goal[0], g[1] - self.goal[1]) < 1e-6)

    # ------------------------------------------------------------------ callbacks
    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        self.status = status
        self.statuses.append(dict(status, t=self.sim_time()))
        s = status.get('status')
        if s in ('reached', 'failed') and self._outcome is None and self._for_goal(status):
            self._outcome, self._reason = s, status.get('reason', '')
            stamp = status.get('stamp')
            self.end_time = float(stamp) if isinstance(stamp, (int, float)) else None

    def _on_info(self, msg: String) -> None:
        try:
            info = json.loads(msg.data)
        except ValueError:
            return
        self.infos.append(info)
        if not self._for_goal(info):
            return
        if self._goal_time_pending and isinstance(info.get('goal_time_s'), (int, float)):
            self.goal_sim_time = float(info['goal_time_s'])
            self._goal_time_pending = False
        if info.get('status') == 'failed' and not self._planned:
            self._outcome, self._reason = 'failed', info.get('reason', '')
        elif info.get('status') == 'planned':
            self._planned = True
            if self._goal_plan_info is None:
                self._goal_plan_info = info

    def _on_plan(self, msg: Path) -> None:
        if msg.poses:
            self.plans.append(path_to_array(msg)[:, :2])

    def _on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose
        q = p.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        self.last_odom = (time_to_sec(msg.header.stamp), p.position.x, p.position.y, yaw)
        if self.goal is not None:
            self.track.append(self.last_odom)

    def _on_collisions(self, msg: UInt32) -> None:
        self.collisions = int(msg.data)

    def _on_sim_status(self, msg: String) -> None:
        try:
            self.min_clearance = float(json.loads(msg.data)['min_clearance_m'])
        except (ValueError, KeyError, TypeError):
            pass

    def _on_recorder_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(status, dict) and all(isinstance(v, dict) for v in status.values()):
            self.recorder_status = status

    def _on_world(self, msg: String) -> None:
        try:
            self.world = json.loads(msg.data)
        except ValueError:
            pass

    # ------------------------------------------------------------------ metrics
    def metrics(self, outcome: str, opts=None) -> dict:
        """The run's figures; keys as ``python -m fusion_nav sim --json`` plus ROS extras."""
        from fusion_nav.core.planning.metrics import path_length, turning_angle_deg
        track = np.array(self.track, float).reshape(-1, 4)
        if self.end_time is not None and len(track) > 1:   # the run ends at its outcome
            track = track[:max(1, int(np.searchsorted(track[:, 0], self.end_time + 1e-9)))]
        if len(track) > 1:
            # as `fusion_nav sim`: the track sampled at the control period, Table 1 metrics
            at = np.searchsorted(track[:, 0], np.arange(track[0, 0], track[-1, 0], self.track_dt))
            sampled = np.vstack([track[np.unique(np.minimum(at, len(track) - 1))], track[-1:]])
            length = path_length(sampled[:, 1:3])
            turning = turning_angle_deg(sampled[:, 1:3])
            rotation = float(np.degrees(np.abs(np.diff(np.unwrap(track[:, 3]))).sum()))
            end_t = track[-1, 0] if self.end_time is None else self.end_time
        else:
            length, turning, rotation, end_t = 0.0, 0.0, 0.0, self.goal_sim_time
        first = next((i for i in self.infos if i.get('status') == 'planned'), None)
        planned = [i for i in self.infos if i.get('status') == 'planned']
        goal_info = self._goal_plan_info or first or {}
        return {
            'reached': outcome == 'reached',
            'outcome': outcome,
            'reason': self._reason,
            'collisions': int(self.collisions - self.collisions_at_goal),
            'travel_time_s': float(end_t - self.goal_sim_time),
            'length_m': length,
            'turning_angle_deg': turning,
            'rotation_deg': rotation,
            'min_clearance_m': self.min_clearance,
            'plan_time_s': goal_info.get('plan_wall_s'),      # as `fusion_nav sim`: the call
            'plan_search_s': goal_info.get('search_time_s'),
            'plan_latency_s': goal_info.get('latency_s'),
            'plan_latency_sim_s': _difference(goal_info.get('stamp'),
                                              goal_info.get('goal_time_s')),
            'plan_expanded': goal_info.get('expanded'),
            'plan_length_m': goal_info.get('length_m'),
            'plans': len(planned),
            'replans': sum(1 for i in planned if i.get('trigger') != 'goal'),
            'goals': self.goals,
            'final_pose': list(track[-1, 1:]) if len(track) else None,
            'rtf': None if opts is None else opts.real_time_factor,
            'seed': None if opts is None else opts.seed,
            'world': self.world,
            'track': track[:, 1:3].tolist(),
            'plan_first': self.plans[0].tolist() if self.plans else [],
            'plan_last': self.plans[-1].tolist() if self.plans else [],
        }


def _difference(a, b) -> float | None:
    """a - b for two numbers (to the nanosecond of a stamp), else None."""
    ok = all(isinstance(v, (int, float)) for v in (a, b))
    return round(float(a) - float(b), 9) if ok else None
