"""The simulated XQ-5 base: eq. 6 kinematics with limits, odometry, lidar and contacts.

``Simulator`` is the whole physical side (the ROS node ``sim_base`` wraps it): it takes
(v, w) commands, applies the base's velocity and acceleration limits, integrates eq. 6 in
sub-steps, moves the world's moving obstacles, detects the robot disc's contacts with the
world and casts the lidar. ``core.sim.run.run_navigation`` drives the navigator against it.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..control.robot import RobotConfig, step, wrap_angle
from ..errors import ConfigError
from .lidar import Lidar, LidarConfig
from .world import World, circle_distance

CONTACT_EPS = 1e-6       # [m] a disc this close to an obstacle touches it
CONTACT_RELEASE = 0.02   # [m] a contact ends once the disc has backed off this far


class Simulator:
    """A differential-drive disc robot in ``world``.

    Commands are clipped to the base's limits: |v| <= v_max (the base can reverse; the DWA's
    own velocity space is ``robot.v_min``..``v_max``), |w| <= w_max, and changed by at most
    acc_v_max·dt / acc_w_max·dt per step. ``step`` integrates eq. 6 in sub-steps of at most
    ``max_substep`` [s]. With ``blocking`` (default) a sub-step that would push the disc into an
    obstacle keeps the position (the robot may still turn) and zeroes v: the robot stops at
    the obstacle instead of passing through. A *contact* is counted each time the robot goes
    from free to touching (blocked or overlapping, e.g. hit by a moving obstacle); it lasts
    until the disc has moved ``CONTACT_RELEASE`` farther away than it was at the contact, so
    creeping at a wall is one contact. ``clearance``
    is the distance from the disc's edge to the nearest obstacle [m]. Odometry is exact and
    its frame coincides with the map frame. The lidar sits at the robot's centre.
    ``peers`` (optional) returns the discs (K, 3) = (x, y, r) of the other robots sharing the
    world (``core.sim.fleet.FleetSimulator`` sets it): they block, touch and show in the scan
    like any obstacle. ``step`` is ``begin_step``, per sub-step ``world.advance`` + ``move`` +
    ``observe``, then ``end_step``; the fleet interleaves those parts over its robots.
    """

    def __init__(self, world: World, robot: RobotConfig, lidar_cfg: LidarConfig | None = None,
                 seed: int = 0, initial_pose=(0.0, 0.0, 0.0), max_substep: float = 0.1,
                 blocking: bool = True,
                 peers: Callable[[], np.ndarray] | None = None) -> None:
        if not isinstance(world, World):
            raise ConfigError(f'world must be a World, got {type(world).__name__}')
        if not isinstance(robot, RobotConfig):
            raise ConfigError(f'robot must be a RobotConfig, got {type(robot).__name__}')
        pose = np.asarray(initial_pose, float).reshape(-1)
        if pose.shape != (3,) or not np.isfinite(pose).all():
            raise ConfigError(f'initial_pose must be three finite numbers (x, y, yaw), '
                              f'got {initial_pose!r}')
        if not (isinstance(max_substep, (int, float)) and math.isfinite(max_substep)
                and max_substep > 0.0):
            raise ConfigError(f'max_substep must be a finite number > 0, got {max_substep!r}')
        self.world = world
        self.robot = robot
        self.seed = int(seed)
        self._lidar_cfg = lidar_cfg
        self.max_substep = float(max_substep)
        self.blocking = bool(blocking)
        self.peers = peers
        self.reset(pose)

    def reset(self, initial_pose=None) -> None:
        """Start over: the robot at ``initial_pose`` (default: where it started) at rest, the
        clock, counters, moving obstacles and the lidar's noise stream as at construction."""
        if initial_pose is not None:
            pose = np.asarray(initial_pose, float).reshape(-1)
            if pose.shape != (3,) or not np.isfinite(pose).all():
                raise ConfigError(f'initial_pose must be three finite numbers (x, y, yaw), '
                                  f'got {initial_pose!r}')
            self.initial_pose = np.array([pose[0], pose[1], float(wrap_angle(pose[2]))])
        self.world.reset()
        self.lidar = Lidar(self._lidar_cfg, seed=self.seed)
        self._pose = self.initial_pose.copy()
        self._vel = np.zeros(2)
        self.time = 0.0
        self.collisions = 0
        self.steps = 0
        self._v, self._w, self._touching = 0.0, 0.0, False
        self.blocked_at = None
        self.recheck()

    def recheck(self) -> None:
        """Contact state and clearance at the current pose, from scratch (the start)."""
        d = float(self.distance(self._pose[:2])[0])
        self._d_old = d
        self.in_collision = d < self.robot.radius + CONTACT_EPS
        if self.in_collision:
            self.collisions = 1
        self._contact_clearance = d - self.robot.radius
        self.clearance = d - self.robot.radius
        self.min_clearance = self.clearance

    @property
    def lidar_cfg(self) -> LidarConfig:
        """The lidar's beam layout and limits (for LaserScan messages)."""
        return self.lidar.cfg

    @property
    def pose(self) -> np.ndarray:
        """Odometry pose (x [m], y [m], yaw [rad] in [-pi, pi)) in the map frame."""
        return self._pose.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Odometry velocity (v [m/s], w [rad/s]) actually applied in the last step."""
        return self._vel.copy()

    def limit(self, v_cmd: float, w_cmd: float, dt: float) -> tuple[float, float]:
        """The velocity the base reaches within ``dt`` [s] from the current one (eq. 7-8 limits).
        A non-finite command is treated as a stop command."""
        r = self.robot
        try:
            v_cmd, w_cmd = float(v_cmd), float(w_cmd)
        except (TypeError, ValueError):
            raise ConfigError(f'a command must be two numbers (v, w), '
                              f'got {v_cmd!r}, {w_cmd!r}') from None
        v_cmd = v_cmd if math.isfinite(v_cmd) else 0.0
        w_cmd = w_cmd if math.isfinite(w_cmd) else 0.0
        v_lo = min(r.v_min, -r.v_max)
        v = min(max(v_cmd, v_lo), r.v_max)
        w = min(max(w_cmd, -r.w_max), r.w_max)
        v0, w0 = self._vel
        dv, dw = r.acc_v_max * dt, r.acc_w_max * dt
        return min(max(v, v0 - dv), v0 + dv), min(max(w, w0 - dw), w0 + dw)

    def distance(self, points) -> np.ndarray:
        """Distance [m] from points (N, 2) to the nearest obstacle this robot can touch: the
        world's and the other robots' discs (``peers``)."""
        p = np.asarray(points, float).reshape(-1, 2)
        d = self.world.distance(p)
        if self.peers is not None:
            others = self.peers()
            if len(others):
                d = np.minimum(d, circle_distance(p, others))
        return d

    def step(self, v_cmd: float, w_cmd: float, dt: float) -> None:
        """Apply the command (v [m/s], w [rad/s]) for ``dt`` [s] and advance the world."""
        n, h = self.substeps(dt)
        self.begin_step(v_cmd, w_cmd, dt)
        for _ in range(n):
            self.world.advance(h)
            self.observe(self.move(h))
        self.end_step(dt)

    def substeps(self, dt: float) -> tuple[int, float]:
        """How many sub-steps of which length [s] one ``step`` of ``dt`` [s] takes."""
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f'dt must be a finite number > 0, got {dt!r}')
        n = max(1, math.ceil(dt / self.max_substep - 1e-9))
        return n, dt / n

    def begin_step(self, v_cmd: float, w_cmd: float, dt: float) -> None:
        """The first part of ``step``: the limited command for this step."""
        self._v, self._w = self.limit(v_cmd, w_cmd, dt)
        self._touching = False
        self._d_old = float(self.distance(self._pose[:2])[0])

    def move(self, h: float) -> float:
        """One sub-step of ``h`` [s] of eq. 6 (blocked at an obstacle); the new distance [m]."""
        radius = self.robot.radius
        new = step(self._pose, self._v, self._w, h)
        d_new = float(self.distance(new[:2])[0])
        self.blocked_at = None
        if self.blocking and d_new < radius + CONTACT_EPS and d_new < self._d_old:
            self.blocked_at = new[:2].copy()
            new[:2] = self._pose[:2]                       # blocked: turn only
            d_new = float(self.distance(new[:2])[0])
            self._v = 0.0
            self._touching = True
        self._pose = np.array([new[0], new[1], float(wrap_angle(new[2]))])
        return d_new

    def touch(self) -> None:
        """Count the current step as touching (another robot ran into this one)."""
        self._touching = True

    def observe(self, d: float) -> None:
        """Record the distance ``d`` [m] to the nearest obstacle after a sub-step."""
        self._touching |= d < self.robot.radius + CONTACT_EPS
        self._d_old = d
        self.clearance = d - self.robot.radius
        self.min_clearance = min(self.min_clearance, self.clearance)

    def end_step(self, dt: float) -> None:
        """The last part of ``step``: contacts, the applied velocity, the clock."""
        if self._touching:
            if not self.in_collision:
                self.collisions += 1
                self.in_collision = True
                self._contact_clearance = self.clearance
            self._contact_clearance = min(self._contact_clearance, self.clearance)
        elif self.in_collision and self.clearance > self._contact_clearance + CONTACT_RELEASE:
            self.in_collision = False
        self._vel = np.array([self._v, self._w])
        self.time += dt
        self.steps += 1

    def scan(self) -> np.ndarray:
        """A lidar scan (B,) [m] from the current pose (+inf no return, -inf too close); the
        other robots' discs (``peers``) are seen at their current poses."""
        others = self.peers() if self.peers is not None else None
        return self.lidar.scan(self.world, self._pose, others)
