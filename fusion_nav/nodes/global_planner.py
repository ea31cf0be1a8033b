"""global_planner: the core's ``GlobalNavigator`` as a node.

Subscribes ``map`` (latched), ``goal_pose`` (PoseStamped, RViz's "2D Goal Pose"), the robot
pose (``odom`` Odometry, or a PoseWithCovarianceStamped topic such as ``amcl_pose`` with
``pose_type: pose_with_covariance``), ``scan`` (the obstacle layer) and
``navigation_status`` (the local supervisor's outcome and recovery requests). Publishes
``plan`` (the path the robot follows, poses facing along it, the last one with the goal's
yaw), ``plan_raw`` (A* cells), ``plan_key_points`` and ``plan_info`` (std_msgs/String, JSON,
latched), and ``planning`` (std_msgs/Bool, latched: true from a plan request to the end of
its search, which a simulation in lockstep waits for):

    {"status": "ready" | "planned" | "failed" | "replan_failed", "reason": str,
     "plan_id": int, "goal_id": int, "trigger": "goal" | "blocked_path" |
     "recovery_clear_layer" | "recovery_replan" | "period" | "map", "goal": [x, y],
     "start": [x, y, yaw], "latency_s": goal-to-publish wall time, "plan_wall_s": the
     search's wall time, "stamp": the plan's header stamp [s], "goal_yaw": [rad] | null,
     plus the scalar figures of core PlanResult.to_dict()}

(a "ready" carries "map": [width, height, resolution] once the map has come, and
"pose": true once a robot pose has come too).

Every decision (when to plan, replan, give up) is the navigator's; this node converts
messages, keeps the pose history that places each scan, and runs the search in a worker
thread on the navigator's snapshot, never in a callback. Parameters are generated from the
core's ``PlannerConfig``, ``NavigatorConfig``, ``ObstacleLayerConfig`` (the layer's with
the prefix ``obstacle_``) and ``TrackerConfig`` (prefix ``tracker_``, the layer's tracker of
moving obstacles; the local planner declares the same, so ``/**:`` sets both). Goals in
another frame than ``global_frame`` go through tf2 when it is installed, and are rejected with
the reason otherwise.
"""
from __future__ import annotations

from collections import deque
import json
import math
import threading
import time

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String

from fusion_nav.core.control.presets import load_preset
from fusion_nav.core.errors import ConfigError, MapError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import (
    NavigatorConfig,
    ObstacleLayerConfig,
    PlannerConfig,
    TrackerConfig,
)
from fusion_nav.core.navigation.global_navigator import GlobalNavigator, NavEvent, PlanJob
from fusion_nav.core.navigation.obstacle_layer import pose_at
from fusion_nav.core.planning.planner import plan_path
from fusion_nav.nodes import resolve_preset, run_node
from fusion_nav.nodes.convert import (
    laserscan_to_arrays,
    occupancy_grid_to_grid,
    path_cdr,
    pose_to_xyyaw,
    quaternion_is_zero,
    quaternion_norm,
    quaternion_to_yaw,
    sec_to_time,
    time_to_sec,
)
from fusion_nav.nodes.params import ConfigParams, NodeParams, one_of
from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS, POSE_QOS, SENSOR_QOS, STATUS_QOS
from fusion_nav.nodes.transforms import GoalTransformer

NAME = 'global_planner'


def _threshold(value) -> str:
    return '' if isinstance(value, int) and 0 < value <= 100 else 'must be an integer 1..100'


def _radius(value) -> str:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    return '' if ok else 'must be a finite number (<= 0: the preset radius)'


NODE_PARAMS = {  # name: (default, description, check)
    'preset': ('xq5', 'robot preset giving the radius (paper | xq5 | path to a preset YAML)'),
    'robot_radius': (0.0, 'robot disc radius [m]; <= 0: the preset radius', _radius),
    'global_frame': ('map', 'frame of goals and plans'),
    'map_topic': ('map', 'OccupancyGrid topic (latched)'),
    'map_occupied_threshold': (65, 'OccupancyGrid values >= this are obstacles', _threshold),
    'pose_topic': ('odom', 'robot pose topic (the local planner steers with the same one)'),
    'pose_type': ('odometry', 'odometry (nav_msgs/Odometry) | pose_with_covariance',
                  one_of('odometry', 'pose_with_covariance')),
    'use_scan': (True, 'keep an obstacle layer from the scan'),
    'scan_topic': ('scan', 'LaserScan topic'),
}


class GlobalPlanner(Node):
    """Turns goals, map, pose and scans into plans through the core navigator."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        self.p = NodeParams(self, NODE_PARAMS)
        robot, _ = load_preset(resolve_preset(self.p['preset']))
        if self.p['robot_radius'] > 0.0:
            from dataclasses import replace
            robot = replace(robot, radius=float(self.p['robot_radius']))
        self.planner_params = ConfigParams(self, PlannerConfig, on_change=self._on_config)
        self.nav_params = ConfigParams(self, NavigatorConfig, on_change=self._on_config)
        self.layer_params = ConfigParams(self, ObstacleLayerConfig, prefix='obstacle_',
                                         on_change=self._on_config)
        self.tracker_params = ConfigParams(self, TrackerConfig, prefix='tracker_',
                                           on_change=self._on_config)
        self.nav = GlobalNavigator(robot, self.planner_params.value, self.nav_params.value,
                                   self.layer_params.value, self.tracker_params.value)
        self.transformer = GoalTransformer(self, self.p['global_frame'])
        self._wake = threading.Event()
        self._stop = False
        self._poses: deque = deque(maxlen=200)   # (stamp [s], pose) for placing scans
        self._pose_lock = threading.Lock()
        self._pending_scan: LaserScan | None = None
        # goal id -> when the goal arrived: (wall time, this node's clock [s])
        self._received: dict[int, tuple[float, float]] = {}
        self._new_map: GridMap | None = None

        self.pub_plan = self.create_publisher(Path, 'plan', STATUS_QOS)
        self.pub_raw = self.create_publisher(Path, 'plan_raw', STATUS_QOS)
        self.pub_keys = self.create_publisher(Path, 'plan_key_points', STATUS_QOS)
        self.pub_info = self.create_publisher(String, 'plan_info', STATUS_QOS)
        self.pub_planning = self.create_publisher(Bool, 'planning', STATUS_QOS)
        self._busy = False
        self._planned = False                   # a plan was published
        self._map_info: list | None = None      # the map's width, height, resolution
        self._said_pose: bool | None = None     # the "pose" of the last 'ready' with this map
        self._requests = 0                      # plan requests made so far
        self._busy_lock = threading.Lock()
        self.create_subscription(OccupancyGrid, self.p['map_topic'], self._on_map, MAP_QOS)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, DEFAULT_QOS)
        pose_type = Odometry if self.p['pose_type'] == 'odometry' else PoseWithCovarianceStamped
        self.create_subscription(pose_type, self.p['pose_topic'], self._on_pose, POSE_QOS)
        if self.p['use_scan']:
            self.create_subscription(LaserScan, self.p['scan_topic'], self._on_scan, SENSOR_QOS)
        self.create_subscription(String, 'navigation_status', self._on_status, STATUS_QOS)
        self.create_timer(0.2, self._on_timer)
        self._worker = threading.Thread(target=self._work, name='planner', daemon=True)
        self._worker.start()
        pc = self.planner_params.value
        self.get_logger().info(f'{pc.algorithm} planner ready (robot radius {robot.radius:g} m '
                               f'+ inflation {pc.inflation:g} m)')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_config(self, _new) -> None:
        self.nav.configure(self.planner_params.value, self.nav_params.value,
                           self.layer_params.value, self.tracker_params.value)

    # ------------------------------------------------------------------ subscriptions
    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            grid = occupancy_grid_to_grid(msg, self.p['map_occupied_threshold'],
                                          self.p['map_topic'])
        except MapError as exc:
            self.get_logger().error(f'map ignored: {exc}')
            return
        self._new_map = grid                # inflated in the worker: callbacks go on meanwhile
        self._wake.set()

    def _on_pose(self, msg) -> None:
        pose = pose_to_xyyaw(msg.pose.pose)
        if not np.isfinite(pose).all():
            self.get_logger().warning('pose with NaN or infinite values ignored',
                                      throttle_duration_sec=5.0)
            return
        stamp = time_to_sec(msg.header.stamp)
        self.nav.set_pose(stamp, pose)
        with self._pose_lock:
            self._poses.append((stamp, pose))
            scan, self._pending_scan = self._pending_scan, None
        if scan is not None:
            self._on_scan(scan)

    def _on_goal(self, msg: PoseStamped) -> None:
        received = time.perf_counter()
        p, q = msg.pose.position, msg.pose.orientation
        values = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values):
            self._reject((p.x, p.y), 'goal has NaN or infinite coordinates', 'goal')
            return
        norm = quaternion_norm(q)
        if not quaternion_is_zero(q) and abs(norm - 1.0) > 1e-3:
            self.get_logger().warning(f'goal orientation is not a unit quaternion (norm '
                                      f'{norm:.4g}): using its rotation, normalised')
        yaw = None if quaternion_is_zero(q) else quaternion_to_yaw(q)
        xy, yaw, why = self.transformer.to_global(msg.header.frame_id, (p.x, p.y), yaw)
        if why:
            self._reject((p.x, p.y), why, 'goal')
            return
        now = self._now()
        try:
            goal_id = self.nav.set_goal(now, xy, yaw)
        except ConfigError as exc:
            self._reject((p.x, p.y), str(exc), 'goal')
            return
        self._received[goal_id] = (received, now)
        self._requested()
        self.get_logger().info(f'goal ({xy[0]:.2f}, {xy[1]:.2f})'
                               + ('' if yaw is None else f' yaw {yaw:.2f}'))

    def _on_scan(self, msg: LaserScan) -> None:
        """Update the layer with the scan seen from the pose of the scan's stamp (a newer pose
        would smear the hits off the walls); waits for that pose if it is still on the way."""
        stamp = time_to_sec(msg.header.stamp)
        with self._pose_lock:
            pose = pose_at(self._poses, stamp)
            if pose is None:
                if self._poses and self._poses[-1][0] < stamp:
                    self._pending_scan = msg
                return
        try:
            a = laserscan_to_arrays(msg)
            angles = a['angle_min'] + a['angle_increment'] * np.arange(len(a['ranges']))
            if self.nav.update_scan(stamp, pose, a['ranges'], angles, a['range_min'],
                                    a['range_max']):
                self._requested()
        except ConfigError as exc:
            self.get_logger().warning(f'scan ignored: {exc}', throttle_duration_sec=5.0)

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(status, dict) and self.nav.on_status(self._now(), status):
            self._requested()

    def _on_timer(self) -> None:
        if self.nav.tick(self._now()):
            self._requested()
        self._wake.set()

    # ------------------------------------------------------------------ lockstep
    def _requested(self) -> None:
        """A plan was requested: ``planning`` is true until the worker has handled it."""
        self._set_busy(True, count=True)
        self._wake.set()

    def _set_busy(self, busy: bool, count: bool = False, unless_after: int | None = None) -> None:
        """Publish ``planning`` when it changes; ``unless_after``: not when a request came
        after that many requests (the next round of the worker handles it)."""
        with self._busy_lock:
            self._requests += count
            if unless_after is not None and self._requests != unless_after:
                return
            if busy != self._busy:
                self._busy = busy
                self.pub_planning.publish(Bool(data=busy))

    # ------------------------------------------------------------------ publishing
    def _reject(self, xy, reason: str, trigger: str, goal_id: int | None = None) -> None:
        self.get_logger().warning(f'goal ({xy[0]:.2f}, {xy[1]:.2f}) rejected: {reason}')
        info = {'status': 'failed', 'reason': reason, 'trigger': trigger,
                'goal': [float(v) for v in xy], 'goal_id': goal_id}
        self.pub_info.publish(String(data=json.dumps(info)))
        empty = Path()
        empty.header.frame_id = self.p['global_frame']
        empty.header.stamp = self.get_clock().now().to_msg()
        self.pub_plan.publish(empty)

    def _publish(self, event: NavEvent, job: PlanJob, plan_wall: float) -> None:
        if event.kind == 'failed':
            self._reject(event.goal, event.reason, event.trigger, job.goal_id)
            return
        if event.kind == 'replan_failed':
            self.get_logger().warning(f'replan failed ({event.reason}); keeping the current plan')
            self.pub_info.publish(String(data=json.dumps({
                'status': 'replan_failed', 'reason': event.reason, 'trigger': event.trigger,
                'goal': [float(v) for v in event.goal], 'goal_id': job.goal_id})))
            return
        plan = event.plan
        stamp, frame = sec_to_time(plan.stamp), self.p['global_frame']
        # the plan first (serialized with numpy, no message object per pose), then the rest
        self.pub_plan.publish(path_cdr(plan.path, stamp, frame, plan.goal_yaw))
        self._planned = True
        received, goal_time = self._received.get(plan.goal_id, (time.perf_counter(), None))
        latency = time.perf_counter() - received
        self.pub_raw.publish(path_cdr(plan.raw_path, stamp, frame))
        self.pub_keys.publish(path_cdr(plan.key_points, stamp, frame))
        info = dict(plan.info)
        info.update(status='planned', reason='', goal_id=plan.goal_id, stamp=time_to_sec(stamp),
                    goal_time_s=goal_time, latency_s=latency,
                    plan_wall_s=plan_wall)
        self.pub_info.publish(String(data=json.dumps(info)))
        res = plan.result
        self.get_logger().info(
            f'plan {plan.plan_id} ({plan.trigger}): {res.length_m:.2f} m, {res.expanded} nodes, '
            f'search {1e3 * res.search_time_s:.1f} ms, goal-to-plan {1e3 * latency:.1f} ms')

    # ------------------------------------------------------------------ worker
    def _say_ready(self) -> None:
        """The latched 'ready' plan_info once the map, and then once the map and a robot
        pose, have come (a goal can be planned); the latched plan_info of a plan stays."""
        pose = self.nav.pose is not None
        if self._planned or self._map_info is None or self._said_pose == pose:
            return
        self.pub_info.publish(String(data=json.dumps({
            'status': 'ready', 'plan_id': 0, 'map': self._map_info, 'pose': pose,
            'reason': 'planner warmed up, map and pose received' if pose
            else 'planner warmed up, map received'})))
        self._said_pose = pose

    def _warm_up(self) -> None:
        """Load (or compile) the numba searches and the post-processing once, before the first
        real goal (``plan_path`` loads every search on its first call)."""
        grid = GridMap(np.zeros((4, 4), np.int8), 1.0)
        try:
            plan_path(grid, (0.5, 0.5), (3.5, 3.5))
        except Exception:  # noqa: BLE001 - a warm-up failure shows on the first real plan
            pass

    def _work(self) -> None:
        self._warm_up()
        self.pub_info.publish(String(data=json.dumps({'status': 'ready',
                                                      'reason': 'planner warmed up',
                                                      'plan_id': 0})))
        while not self._stop:
            self._wake.wait(timeout=0.1)
            self._wake.clear()
            if self._stop:
                return
            seen = self._requests
            try:
                grid, self._new_map = self._new_map, None
                if grid is not None:
                    self.nav.set_map(grid)
                    self.get_logger().info(f'map {grid.width} x {grid.height} at '
                                           f'{grid.resolution:g} m')
                    self._map_info = [grid.width, grid.height, grid.resolution]
                    self._said_pose = None
                self._say_ready()
                job = self.nav.take_job(self._now())
                if job is None:
                    continue
                if isinstance(job, NavEvent):
                    self._reject(job.goal, job.reason, job.trigger)
                    continue
                self._set_busy(True)
                t0 = time.perf_counter()
                outcome = self.nav.search(job)
                wall = time.perf_counter() - t0
                event = self.nav.finish(self._now(), job, outcome)
                if event is not None:
                    self._publish(event, job, wall)
            except Exception as exc:  # noqa: BLE001 - a bug must not kill the worker silently
                self.get_logger().error(f'planning crashed: {type(exc).__name__}: {exc}')
            finally:
                self._set_busy(False, unless_after=seen)

    def destroy_node(self) -> None:
        self._stop = True
        self._wake.set()
        self._worker.join(timeout=10.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``global_planner``."""
    return run_node(GlobalPlanner, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
