"""Several robots in one world: N ``Simulator`` bodies sharing one ``World``.

``FleetSimulator`` steps every robot together: per sub-step the world's moving obstacles
advance once, then each robot moves (in index order, blocked by the world and by the other
robots' discs at their current poses), then every robot observes its clearance with all
robots in place, so a robot–robot contact counts as a contact for both (a robot blocked by
another makes the other count the contact too). Each robot's lidar
sees the other robots' discs. With one robot the fleet is exactly ``Simulator.step``.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..control.robot import RobotConfig
from ..errors import ConfigError
from .lidar import LidarConfig
from .simulator import CONTACT_EPS, Simulator
from .world import World


def robot_frames(frames, name: str):
    """Robot ``name``'s frames in a fleet: its odometry, base and lidar frames prefixed with
    ``name/`` (the Nav2 multi-robot convention), the map frame shared."""
    from .frames import Frames
    return Frames(frames.map, f'{name}/{frames.odom}', f'{name}/{frames.base}',
                  f'{name}/{frames.scan}')


def robot_seed(seed: int, index: int) -> int:
    """The lidar noise seed of robot ``index`` (0-based) in a fleet seeded ``seed``: robot 0
    keeps ``seed`` (a one-robot fleet is the one-robot simulation)."""
    if index == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


class FleetSimulator:
    """N robots (``robots``: one RobotConfig for all or one per robot) at ``initial_poses``
    (N, 3) in ``world``; ``sims[k]`` is robot k's ``Simulator`` (pose, scan, contacts)."""

    def __init__(self, world: World, robots: RobotConfig | Sequence[RobotConfig],
                 initial_poses, lidar_cfg: LidarConfig | None = None, seed: int = 0,
                 max_substep: float = 0.1, blocking: bool = True) -> None:
        poses = np.asarray(initial_poses, float)
        if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) < 1:
            raise ConfigError(f'initial_poses must be N >= 1 poses (x, y, yaw), got '
                              f'{np.shape(initial_poses)}')
        if isinstance(robots, RobotConfig):
            robots = [robots] * len(poses)
        robots = list(robots)
        if len(robots) != len(poses):
            raise ConfigError(f'{len(robots)} robot configs for {len(poses)} initial poses')
        self.world = world
        self.sims = [Simulator(world, r, lidar_cfg, seed=robot_seed(seed, k), initial_pose=p,
                               max_substep=max_substep, blocking=blocking)
                     for k, (r, p) in enumerate(zip(robots, poses))]
        if len(self.sims) > 1:
            for k, sim in enumerate(self.sims):
                sim.peers = self._peers_of(k)
                sim.recheck()

    def _peers_of(self, k: int):
        def peers() -> np.ndarray:
            return np.array([(*s._pose[:2], s.robot.radius)
                             for j, s in enumerate(self.sims) if j != k], float).reshape(-1, 3)
        return peers

    def __len__(self) -> int:
        return len(self.sims)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.sims[0].time

    def discs(self) -> np.ndarray:
        """Every robot's disc (N, 3) = (x, y, r) [m] at its current pose."""
        return np.array([(*s.pose[:2], s.robot.radius) for s in self.sims], float)

    def _touch_blockers(self, k: int, xy: np.ndarray) -> None:
        """Robot k was blocked trying to move to ``xy``: every robot it would have touched
        there counts the contact too."""
        rk = self.sims[k].robot.radius
        for j, other in enumerate(self.sims):
            if j != k and math.hypot(*(xy - other.pose[:2])) < rk + other.robot.radius + \
                    CONTACT_EPS:
                other.touch()

    def step(self, commands, dt: float) -> None:
        """Apply ``commands`` (N, 2) = (v, w) per robot for ``dt`` [s]; advance the world."""
        cmds = np.asarray(commands, float).reshape(-1, 2)
        if len(cmds) != len(self.sims):
            raise ConfigError(f'{len(cmds)} commands for {len(self.sims)} robots')
        n, h = self.sims[0].substeps(dt)
        for sim, (v, w) in zip(self.sims, cmds):
            sim.begin_step(v, w, dt)
        if len(self.sims) == 1:
            sim = self.sims[0]
            for _ in range(n):
                self.world.advance(h)
                sim.observe(sim.move(h))
        else:
            for _ in range(n):
                self.world.advance(h)
                for k, sim in enumerate(self.sims):
                    sim.move(h)
                    if sim.blocked_at is not None:
                        self._touch_blockers(k, sim.blocked_at)
                for sim in self.sims:
                    sim.observe(float(sim.distance(sim._pose[:2])[0]))
        for sim in self.sims:
            sim.end_step(dt)
