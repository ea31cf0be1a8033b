"""global_planner: the adaptive A* (or A*) + Douglas-Peucker + B-spline planner as a node.

Subscribes ``/map`` (latched), ``/goal_pose`` (PoseStamped, RViz's "2D Goal Pose"), the robot
pose (``/odom`` Odometry, or a PoseWithCovarianceStamped topic such as ``/amcl_pose`` with
``pose_type: pose_with_covariance``), ``/scan`` (obstacle layer) and ``/navigation_status``
(the local planner's outcome). Publishes ``/plan`` (the smoothed path, poses facing along the
path, the last one with the goal's yaw if the goal has one), ``/plan_raw`` (A* cells),
``/plan_key_points`` (Douglas-Peucker) and ``/plan_info`` (std_msgs/String, JSON, latched):

    {"status": "ready" | "planned" | "failed", "reason": str, "plan_id": int, "trigger": "goal" |
     "blocked_path" | "local_blocked" | "period", "goal": [x, y], "start": [x, y, yaw],
     "latency_s": goal-to-publish wall time, "plan_wall_s": the plan_path call's wall time,
     "stamp": the plan's header stamp [s],
     "goal_yaw": [rad] | null, plus the scalar figures of core PlanResult.to_dict()}

"ready" is published once, when the planner has loaded its compiled search (numba) and
takes goals without delay. Planning runs in a worker thread, never in a subscription callback. A goal with a zero
quaternion (all four components 0) has no goal yaw.
"""
from __future__ import annotations

import json
import math
import threading
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from scipy.spatial import cKDTree
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

from fusion_nav.core.errors import FusionNavError, MapError, PlanningError
from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.planning.planner import plan_path
from fusion_nav.nodes import run_node
from fusion_nav.nodes.convert import (array_to_path, laserscan_to_arrays, occupancy_grid_to_grid,
                                      pose_to_xyyaw, quaternion_is_zero, quaternion_to_yaw,
                                      time_to_sec)
from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer, pose_at
from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS, POSE_QOS, SENSOR_QOS, STATUS_QOS

NAME = 'global_planner'
PARAMS = {  # name: (default, description)
    'algorithm': ('adaptive', 'adaptive (the paper) | astar (traditional)'),
    'heuristic': ('euclidean', 'euclidean (the paper) | octile'),
    'corner_cutting': (False, 'allow diagonal steps past a blocked corner'),
    'robot_radius': (0.25, 'robot disc radius [m] (XQ-5)'),
    'inflation': (0.05, 'extra clearance added to robot_radius for planning [m]'),
    'allow_unknown': (False, 'plan through unknown (-1) cells'),
    'dp_threshold': (-1.0, 'Douglas-Peucker distance threshold [m]; < 0: the core default'),
    'smoothing': (True, 'cubic B-spline smoothing of the key points'),
    'goal_tolerance': (0.5, 'an occupied goal moves to the nearest free cell within this [m]'),
    'plan_spacing': (0.1, 'publish /plan with about this spacing of its points [m] (0: every '
                          'B-spline sample); rclpy (de)serialises a 2500-pose Path in ~100 ms'),
    'replan_period': (0.0, 'replan every this many seconds while a goal is active; 0: never'),
    'replan_min_interval': (1.0, 'at least this long between obstacle-triggered replans [s]'),
    'max_replan_failures': (3, 'failed replans in a row (keeping the old plan) before giving up'),
    'input_wait': (5.0, 'a goal waits this long for the map and the first pose [s, wall]'),
    'global_frame': ('map', 'frame of goals and plans; odom is accepted (it coincides in sim)'),
    'map_topic': ('/map', 'OccupancyGrid topic (latched)'),
    'map_occupied_threshold': (65, 'OccupancyGrid values >= this are obstacles'),
    'pose_topic': ('/odom', 'robot pose topic'),
    'pose_type': ('odometry', 'odometry (nav_msgs/Odometry) | pose_with_covariance'),
    'use_scan': (True, 'keep an obstacle layer from /scan'),
    'scan_topic': ('/scan', 'LaserScan topic'),
    'obstacle_mark_range': (6.0, 'laser returns closer than this are marked [m]'),
    'obstacle_clear_range': (8.0, 'beams clear cells up to this far [m]'),
    'obstacle_static_tolerance': (0.05, 'returns this close to a map obstacle are that obstacle [m]'),
    'path_check_distance': (6.0, 'look this far ahead along the plan for new obstacles [m]'),
}


def thin_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """``path`` (M, 2) with one point per ``spacing`` [m] of arc length (the first sample of
    each stretch), always with the first and the last point."""
    if spacing <= 0.0 or len(path) < 3:
        return path
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    bucket = np.floor(s / spacing + 1e-9)
    keep = np.flatnonzero(np.diff(bucket, prepend=-1.0) > 0)
    if keep[-1] != len(path) - 1:
        keep = np.append(keep, len(path) - 1)
    return path[keep]


def _finite_xy(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class GlobalPlanner(Node):
    """Plans on /goal_pose from the robot pose over the map + obstacle layer."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        self.p = {name: self.get_parameter(name).value for name in PARAMS}
        if self.p['algorithm'] not in ('adaptive', 'astar'):
            raise PlanningError(f"parameter algorithm must be adaptive or astar, got {self.p['algorithm']!r}")
        if self.p['pose_type'] not in ('odometry', 'pose_with_covariance'):
            raise PlanningError(f"parameter pose_type must be odometry or pose_with_covariance, "
                                f"got {self.p['pose_type']!r}")
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._stop = False
        self._grid = None
        self._layer: ObstacleLayer | None = None
        self._pose: np.ndarray | None = None
        self._poses: deque = deque(maxlen=200)   # (stamp [s], pose) for matching scans
        self._pending_scan: LaserScan | None = None
        self._goal: dict | None = None          # active goal: {'xy', 'yaw', 'id'}
        self._request: dict | None = None       # pending planning request (latest wins)
        self._plan: np.ndarray | None = None    # current smoothed path (M, 2)
        self._plan_id = 0
        self._goal_id = 0
        self._last_plan_wall = 0.0
        self._replan_failures = 0

        self.pub_plan = self.create_publisher(Path, '/plan', STATUS_QOS)
        self.pub_raw = self.create_publisher(Path, '/plan_raw', STATUS_QOS)
        self.pub_keys = self.create_publisher(Path, '/plan_key_points', STATUS_QOS)
        self.pub_info = self.create_publisher(String, '/plan_info', STATUS_QOS)
        self.create_subscription(OccupancyGrid, self.p['map_topic'], self._on_map, MAP_QOS)
        self.create_subscription(PoseStamped, '/goal_pose', self._on_goal, DEFAULT_QOS)
        if self.p['pose_type'] == 'odometry':
            self.create_subscription(Odometry, self.p['pose_topic'], self._on_pose, POSE_QOS)
        else:
            self.create_subscription(PoseWithCovarianceStamped, self.p['pose_topic'],
                                     self._on_pose, POSE_QOS)
        if self.p['use_scan']:
            self.create_subscription(LaserScan, self.p['scan_topic'], self._on_scan, SENSOR_QOS)
        self.create_subscription(String, '/navigation_status', self._on_status, STATUS_QOS)
        if self.p['replan_period'] > 0.0:
            self.create_timer(self.p['replan_period'], self._on_replan_timer)
        self._worker = threading.Thread(target=self._work, name='planner', daemon=True)
        self._worker.start()
        self.get_logger().info(f"{self.p['algorithm']} planner ready (robot radius "
                               f"{self.p['robot_radius']:g} m + inflation {self.p['inflation']:g} m)")

    # ------------------------------------------------------------------ subscriptions
    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            grid = occupancy_grid_to_grid(msg, self.p['map_occupied_threshold'], self.p['map_topic'])
        except MapError as exc:
            self.get_logger().error(f'map ignored: {exc}')
            return
        layer = ObstacleLayer(grid, self.p['obstacle_mark_range'], self.p['obstacle_clear_range'],
                              self.p['obstacle_static_tolerance'])
        layer.blocked(self.p['robot_radius'] + self.p['inflation'], self.p['allow_unknown'])  # cache
        with self._lock:
            self._grid = grid
            self._layer = layer
            self._wake.notify()
        self.get_logger().info(f'map {grid.width} x {grid.height} at {grid.resolution:g} m')

    def _on_pose(self, msg) -> None:
        pose = pose_to_xyyaw(msg.pose.pose)
        with self._lock:
            self._pose = pose
            self._poses.append((time_to_sec(msg.header.stamp), pose))
            scan = self._pending_scan
        if scan is not None:
            self._on_scan(scan)

    def _pose_at(self, stamp: float) -> np.ndarray | None:
        """The robot pose at a scan's ``stamp`` [s] (see ``pose_at``)."""
        return pose_at(self._poses, stamp)

    def _on_goal(self, msg: PoseStamped) -> None:
        received = time.perf_counter()
        p, q = msg.pose.position, msg.pose.orientation
        frame = msg.header.frame_id
        yaw = None if quaternion_is_zero(q) else quaternion_to_yaw(q)
        reason = None
        if not _finite_xy(p.x, p.y, q.x, q.y, q.z, q.w) or (yaw is not None and not math.isfinite(yaw)):
            reason = 'goal has NaN or infinite coordinates'
        elif frame not in ('', self.p['global_frame'], 'odom'):
            reason = f"goal frame '{frame}' is not '{self.p['global_frame']}'"
        with self._lock:
            self._goal_id += 1
            goal = {'xy': (p.x, p.y), 'yaw': yaw, 'id': self._goal_id}
            self._goal = None if reason else goal
            self._plan = None
            self._replan_failures = 0
            if reason is None:
                self._request = {'goal': goal, 'trigger': 'goal', 'received': received}
                self._wake.notify()
        if reason is not None:
            self._reject({'xy': (p.x, p.y)}, reason, 'goal')
        else:
            self.get_logger().info(f'goal ({p.x:.2f}, {p.y:.2f})'
                                   + ('' if yaw is None else f' yaw {yaw:.2f}'))

    def _on_scan(self, msg: LaserScan) -> None:
        """Update the obstacle layer with the scan, seen from the pose of the scan's stamp (a
        newer pose would smear the hits off the walls); waits for that pose if needed."""
        stamp = time_to_sec(msg.header.stamp)
        with self._lock:
            layer, plan = self._layer, self._plan
            pose = self._pose_at(stamp)
            self._pending_scan = None
            if pose is None and self._poses and self._poses[-1][0] < stamp:
                self._pending_scan = msg                # its odometry is still on the way
            elif pose is None:
                return                                  # too old or no pose around it: skip
            if layer is None or pose is None:
                return
        a = laserscan_to_arrays(msg)
        angles = a['angle_min'] + a['angle_increment'] * np.arange(len(a['ranges']))
        with self._lock:
            new = layer.update(pose, a['ranges'], angles, a['range_min'], a['range_max'])
        if len(new) and plan is not None and self._plan_blocked(plan, pose, layer):
            self._request_replan('blocked_path')

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data).get('status')
        except (ValueError, AttributeError):
            return
        if status == 'blocked':
            self._request_replan('local_blocked', min_interval=0.0)
        elif status in ('reached', 'failed'):
            with self._lock:
                if self._request is None:     # a newer goal is not overridden by an old outcome
                    self._goal = None
                    self._plan = None

    def _on_replan_timer(self) -> None:
        self._request_replan('period', min_interval=0.0)

    # ------------------------------------------------------------------ helpers
    def _plan_blocked(self, plan: np.ndarray, pose: np.ndarray, layer: ObstacleLayer) -> bool:
        """True when a marked cell lies within the planning radius of the plan ahead."""
        marked = layer.marked_points()
        if not len(marked):
            return False
        k = int(np.argmin(np.hypot(*(plan - pose[:2]).T)))
        seg = np.diff(plan[k:], axis=0)
        ahead = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        pts = plan[k:][ahead <= self.p['path_check_distance']]
        radius = self.p['robot_radius'] + self.p['inflation'] + 0.5 * layer.grid.resolution
        dist, _ = cKDTree(marked).query(pts, k=1)
        return bool(np.min(dist) < radius)

    def _request_replan(self, trigger: str, min_interval: float | None = None) -> None:
        gap = self.p['replan_min_interval'] if min_interval is None else min_interval
        with self._lock:
            if self._goal is None or self._request is not None:
                return
            if time.monotonic() - self._last_plan_wall < gap:
                return
            self._request = {'goal': self._goal, 'trigger': trigger, 'received': time.perf_counter()}
            self._wake.notify()

    def _reject(self, goal: dict, reason: str, trigger: str) -> None:
        self.get_logger().warning(f'goal ({goal["xy"][0]:.2f}, {goal["xy"][1]:.2f}) rejected: {reason}')
        info = {'status': 'failed', 'reason': reason, 'trigger': trigger,
                'goal': [float(v) for v in goal['xy']], 'plan_id': self._plan_id}
        self.pub_info.publish(String(data=json.dumps(info)))
        self.pub_plan.publish(Path(header=self._header()))

    def _header(self):
        msg = Path()
        msg.header.frame_id = self.p['global_frame']
        msg.header.stamp = self.get_clock().now().to_msg()
        return msg.header

    # ------------------------------------------------------------------ worker
    def _warm_up(self) -> None:
        """Load (or compile) the numba search once, before the first real goal."""
        grid = GridMap(np.zeros((4, 4), np.int8), 1.0)
        for algorithm in ('adaptive', 'astar'):
            try:
                plan_path(grid, (0.5, 0.5), (3.5, 3.5), algorithm=algorithm)
            except FusionNavError:
                pass

    def _work(self) -> None:
        self._warm_up()
        self.pub_info.publish(String(data=json.dumps({'status': 'ready', 'reason': 'planner warmed up',
                                                      'plan_id': 0})))
        while True:
            with self._lock:
                while self._request is None and not self._stop:
                    self._wake.wait(timeout=0.5)
                if self._stop:
                    return
                req, self._request = self._request, None
                # a goal sent right after start-up may beat the map or the first pose: wait a bit
                deadline = time.monotonic() + self.p['input_wait']
                while (self._layer is None or self._pose is None) and not self._stop \
                        and self._request is None and time.monotonic() < deadline:
                    self._wake.wait(timeout=0.1)
                missing = ('no map received on ' + self.p['map_topic'] if self._layer is None else
                           f"no robot pose on {self.p['pose_topic']}" if self._pose is None else None)
                if self._stop:
                    return
                if self._request is not None:        # a newer goal came in while waiting
                    continue
                if missing:
                    self._goal = None
                else:
                    radius = self.p['robot_radius'] + self.p['inflation']
                    grid = self._layer.combined()
                    blocked = self._layer.blocked(radius, self.p['allow_unknown'])
                    pose = self._pose.copy()
            if missing:
                self._reject(req['goal'], missing + ' yet', req['trigger'])
                continue
            try:
                self._plan_once(req, grid, blocked, pose)
            except Exception as exc:  # a bug must not kill the worker silently
                self.get_logger().error(f'planning crashed: {type(exc).__name__}: {exc}')

    def _plan_once(self, req: dict, grid, blocked: np.ndarray, pose: np.ndarray) -> None:
        goal = req['goal']
        kwargs = dict(algorithm=self.p['algorithm'], heuristic=self.p['heuristic'],
                      corner_cutting=self.p['corner_cutting'],
                      robot_radius=self.p['robot_radius'] + self.p['inflation'],
                      goal_tolerance=self.p['goal_tolerance'], allow_unknown=self.p['allow_unknown'],
                      smoothing=self.p['smoothing'], blocked=blocked)
        if self.p['dp_threshold'] >= 0.0:
            kwargs['dp_threshold'] = self.p['dp_threshold']
        t0 = time.perf_counter()
        try:
            res = plan_path(grid, tuple(pose[:2]), goal['xy'], **kwargs)
        except FusionNavError as exc:
            with self._lock:
                current = self._goal is not None and self._goal['id'] == goal['id']
                keep = current and req['trigger'] != 'goal' and self._plan is not None
                if keep:
                    self._replan_failures += 1
                    keep = self._replan_failures < self.p['max_replan_failures']
                if current and not keep:
                    self._goal, self._plan = None, None
                self._last_plan_wall = time.monotonic()
            if keep:
                self.get_logger().warning(f'replan failed ({exc}); keeping the current plan')
            elif current:
                self._reject(goal, str(exc), req['trigger'])
            return
        plan_wall = time.perf_counter() - t0
        with self._lock:
            if self._goal is None or self._goal['id'] != goal['id']:
                return                                       # superseded while planning
            self._plan = np.asarray(res.path, float)
            self._plan_id += 1
            self._replan_failures = 0
            plan_id = self._plan_id
        header = self._header()
        path = thin_path(np.asarray(res.path, float), self.p['plan_spacing'])
        self.pub_plan.publish(array_to_path(path, header.stamp, header.frame_id, goal['yaw']))
        latency = time.perf_counter() - req['received']
        self._last_plan_wall = time.monotonic()
        self.pub_raw.publish(array_to_path(res.raw_path, header.stamp, header.frame_id))
        self.pub_keys.publish(array_to_path(res.key_points, header.stamp, header.frame_id))
        info = {k: v for k, v in res.to_dict().items() if not isinstance(v, list)}
        info.update(status='planned', reason='', plan_id=plan_id, trigger=req['trigger'],
                    goal=[float(v) for v in goal['xy']], start=[float(v) for v in pose],
                    latency_s=latency, plan_wall_s=plan_wall, key_points=len(res.key_points),
                    path_points=len(path),
                    stamp=time_to_sec(header.stamp), goal_yaw=goal['yaw'])
        self.pub_info.publish(String(data=json.dumps(info)))
        self.get_logger().info(
            f"plan {plan_id} ({req['trigger']}): {res.length_m:.2f} m, {res.expanded} nodes, "
            f"search {1e3 * res.search_time_s:.1f} ms, goal-to-plan {1e3 * latency:.1f} ms")

    def destroy_node(self) -> None:
        with self._lock:
            self._stop = True
            self._wake.notify()
        self._worker.join(timeout=10.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``global_planner``."""
    return run_node(GlobalPlanner, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
