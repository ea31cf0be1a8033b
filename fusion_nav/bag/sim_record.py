"""A ``python -m fusion_nav sim`` run as a rosbag2 MCAP file with simulated timestamps.

``SimRecording(path)`` is an observer for ``core.sim.run.run_navigation``: it writes what the
ROS stack would publish at the same instants (the same topics, types and QoS as the ROS
stack's recorder, ``bag.topics``): ``/map``, ``/goal_pose``, the plans and ``/plan_info`` at
every plan, ``/odom`` and ``/tf`` at every physics step, ``/scan`` at every lidar scan,
``/cmd_vel``, ``/local_plan`` and ``/navigation_status`` every control period, the ground
truth (``/sim/obstacles`` at ``truth_rate``, ``/sim/collisions`` when it changes,
``/sim/world``, ``/sim/status``). ``close()`` finishes the file (also after an error).
"""
from __future__ import annotations

import json

from fusion_nav.bag import messages as m
from fusion_nav.bag.writer import BagWriter, build
from fusion_nav.core.sim.frames import Frames, dynamic_transforms, static_transforms
from fusion_nav.core.sim.truth import HEIGHT, ground_truth_shapes


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


class SimRecording:
    """Observer writing one run; ``counts`` holds the messages written per topic."""

    def __init__(self, path, frames: Frames | None = None, truth_rate: float = 5.0) -> None:
        self.bag = BagWriter(path)
        self.frames = frames or Frames()
        self.truth_period = 1.0 / truth_rate
        self._next_truth = 0.0
        self._collisions = -1
        self._status = None
        self._lidar = None
        self._radius = 0.0

    @property
    def counts(self) -> dict:
        return self.bag.counts

    def __call__(self, kind: str, t: float, data: dict) -> None:
        getattr(self, f'_on_{kind}')(_ns(t), t, **data)

    def close(self) -> None:
        self.bag.close({'topics': {n: {'received': c, 'written': c, 'dropped': 0}
                                   for n, c in self.bag.counts.items()}, 'source': 'sim'})

    # ------------------------------------------------------------------ events
    def _on_start(self, t_ns, t, sim, grid, goal, goal_yaw, lidar) -> None:
        f, b = self.frames, self.bag
        self._lidar, self._radius = lidar, sim.robot.radius
        b.write('map', t_ns, m.occupancy_grid(t_ns, grid, f.map))
        b.write('tf_static', t_ns, m.tf_message(static_transforms(f), t_ns))
        world = sim.world.describe()
        world.update(initial_pose=[float(v) for v in sim.pose], robot_radius=sim.robot.radius)
        b.write('sim/world', t_ns, build('std_msgs/msg/String', data=json.dumps(world)))
        yaw = 0.0 if goal_yaw is None else goal_yaw
        b.write('goal_pose', t_ns, build('geometry_msgs/msg/PoseStamped',
                                         header=m.header(t_ns, f.map),
                                         pose=m.pose(goal[0], goal[1], yaw)))

    def _on_plan(self, t_ns, t, plan) -> None:
        f, b = self.frames, self.bag
        b.write('plan', t_ns, m.path(t_ns, plan.path, f.map))
        b.write('plan_raw', t_ns, m.path(t_ns, plan.raw_path, f.map))
        b.write('plan_key_points', t_ns, m.path(t_ns, plan.key_points, f.map))
        info = {'status': 'planned', 'stamp': float(t), 'plan_id': int(plan.plan_id),
                'goal': [float(v) for v in plan.goal], 'trigger': plan.trigger}
        b.write('plan_info', t_ns, build('std_msgs/msg/String', data=json.dumps(info)))

    def _on_state(self, t_ns, t, sim, ranges) -> None:
        f, b = self.frames, self.bag
        b.write('odom', t_ns, m.odometry(t_ns, sim.pose, sim.velocity, f))
        b.write('tf', t_ns, m.tf_message(dynamic_transforms(f, sim.pose), t_ns))
        if ranges is not None:
            c = self._lidar
            b.write('scan', t_ns, m.laserscan(t_ns, ranges, c.angle_min, c.increment,
                                              c.range_min, c.range_max, c.period, f.scan))
        if sim.collisions != self._collisions:
            self._collisions = sim.collisions
            b.write('sim/collisions', t_ns, build('std_msgs/msg/UInt32', data=int(sim.collisions)))
        if t >= self._next_truth - 1e-9:
            self._next_truth = t + self.truth_period
            b.write('sim/obstacles', t_ns, self._markers(t_ns, sim))
            b.write('sim/status', t_ns, build('std_msgs/msg/String', data=json.dumps({
                't': float(t), 'collisions': int(sim.collisions),
                'in_collision': bool(sim.in_collision), 'clearance_m': float(sim.clearance),
                'min_clearance_m': float(sim.min_clearance),
                'pose': [float(v) for v in sim.pose]})))

    def _on_command(self, t_ns, t, cmd, status, reason) -> None:
        b = self.bag
        b.write('cmd_vel', t_ns, build('geometry_msgs/msg/Twist', linear={'x': cmd.v},
                                       angular={'z': cmd.w}))
        if cmd.dwa is not None and len(cmd.dwa.trajectory):
            b.write('local_plan', t_ns, m.path(t_ns, cmd.dwa.trajectory[:, :2], self.frames.map))
        if (status, reason) != self._status:
            self._status = (status, reason)
            b.write('navigation_status', t_ns, build('std_msgs/msg/String', data=json.dumps(
                {'status': status, 'reason': reason})))

    def _markers(self, t_ns, sim):
        h = m.header(t_ns, self.frames.map)
        return build('visualization_msgs/msg/MarkerArray', markers=[
            {'header': h, 'ns': s.ns, 'id': s.id, 'type': s.type, 'action': 0,
             'pose': m.pose(s.x, s.y, 0.0),
             'scale': {'x': s.size_x, 'y': s.size_y, 'z': HEIGHT},
             'color': dict(zip('rgba', s.rgba))}
            for s in ground_truth_shapes(sim.world,
                                         [(sim.pose[0], sim.pose[1], self._radius)])])
