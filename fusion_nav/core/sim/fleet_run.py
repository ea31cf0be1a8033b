"""Several robots navigating in one simulated world: ``run_fleet`` and ``FleetResult``.

Each robot is a ``run.RobotRun`` (its own global navigator and local supervisor, as one
namespace of the ROS stack runs them) on its body in a ``FleetSimulator``; ``run.drive`` is
the one loop for one robot and for many. Every robot sees the others in its scan and
contacts between robots count for both.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

from ..control.controller import ControllerConfig
from ..maps.grid import GridMap
from ..navigation.config import NavigatorConfig, ObstacleLayerConfig, SupervisorConfig
from ..planning.astar import warm_up
from .fleet import FleetSimulator
from .fleet_scenario import FleetScenario, build_fleet
from .lidar import LidarConfig
from .run import (
    NavResult,
    RobotRun,
    _check_run_args,
    _planner_config,
    _resolve_preset,
    _supervisor_config,
    drive,
)
from .scenario import ScenarioSpec


@dataclass(frozen=True, eq=False)
class FleetResult:
    """The runs of every robot of one fleet scenario, and their totals."""

    robots: tuple[NavResult, ...]
    scenario: FleetScenario
    wall_time_s: float
    sim_time_s: float

    @property
    def all_reached(self) -> bool:
        return all(r.reached for r in self.robots)

    @property
    def collisions(self) -> int:
        """Contacts summed over the robots (a robot–robot contact counts for both)."""
        return sum(r.collisions for r in self.robots)

    @property
    def success(self) -> bool:
        """Every robot reached its goal and none touched anything."""
        return self.all_reached and self.collisions == 0

    def to_dict(self) -> dict:
        """JSON-able: per robot (``NavResult.to_dict``) and in total."""
        times = [r.travel_time_s for r in self.robots]
        clear = [r.min_clearance_m for r in self.robots]
        total = {'robots': len(self.robots), 'reached': sum(r.reached for r in self.robots),
                 'all_reached': self.all_reached, 'collisions': self.collisions,
                 'success': self.success, 'makespan_s': max(times),
                 'sum_travel_time_s': float(sum(times)),
                 'sum_length_m': float(sum(r.length_m for r in self.robots)),
                 'min_clearance_m': float(min(clear)) if math.isfinite(min(clear)) else None,
                 'sim_time_s': self.sim_time_s, 'wall_time_s': self.wall_time_s,
                 'seed': self.scenario.seed}
        return {'total': total, 'per_robot': [r.to_dict() for r in self.robots],
                'scenario': self.scenario.describe()}


def run_fleet(grid: GridMap, starts, goals, planner: str = 'adaptive', preset='xq5',
              theta: float | None = None, scenario: ScenarioSpec | None = None, seed: int = 0,
              timeout_s: float | None = None, world_grid: GridMap | None = None,
              replan: bool = True, controller_cfg: ControllerConfig | None = None,
              lidar_cfg: LidarConfig | None = None, plan_kwargs: dict | None = None,
              navigator_cfg: NavigatorConfig | None = None,
              layer_cfg: ObstacleLayerConfig | None = None,
              supervisor_cfg: SupervisorConfig | None = None, scan_rate: float = 10.0,
              robots: int | None = None) -> FleetResult:
    """Navigate N robots from ``starts`` (N, 3) to ``goals`` (N, 2) at once in one world.

    The arguments are those of ``run_navigation`` (one preset for every robot); ``robots``,
    when given, must match the number of starts and goals. The world comes from
    ``fleet_scenario.build_fleet`` (ScenarioError for a count that does not fit, an end in a
    wall or off the map, overlapping starts or goals). Each robot stops at its own reached /
    failed / timeout (default per robot: 3 x its planned length / v_max + 30 s) and stays in
    the world as an obstacle for the others. PlanningError if a robot's first plan fails.
    """
    wall0 = time.perf_counter()
    robot, dwa_cfg = _resolve_preset(preset, theta)
    _check_run_args(timeout_s, scan_rate)
    pcfg = _planner_config(planner, plan_kwargs)
    sup_cfg = _supervisor_config(supervisor_cfg, replan)
    truth = world_grid if world_grid is not None else grid
    scen = build_fleet(truth, starts, goals, scenario, seed, robot.radius, robots)
    cfg = lidar_cfg if lidar_cfg is not None else LidarConfig()
    fleet = FleetSimulator(scen.world, robot, scen.starts, cfg, seed=seed)
    agents = [RobotRun(sim, grid, robot, dwa_cfg, pcfg, sup_cfg, cfg, start, goal,
                       timeout_s=timeout_s, scan_rate=scan_rate, controller_cfg=controller_cfg,
                       navigator_cfg=navigator_cfg, layer_cfg=layer_cfg)
               for sim, start, goal in zip(fleet.sims, scen.starts, scen.goals)]
    warm_up()
    for agent in agents:
        agent.plan_first()
    loop_time = drive(agents, lambda cmds, h: fleet.step(cmds, h))
    wall = time.perf_counter() - wall0
    return FleetResult(tuple(a.result(seed, wall, loop_time) for a in agents), scen, wall,
                       fleet.time)


def fleet_summary(result: FleetResult) -> str:
    """Human-readable lines: one per robot, then the totals."""
    lines = []
    for k, r in enumerate(result.robots):
        lines.append(f'robot{k + 1}: {r.status} ({r.reason}); collisions {r.collisions}, '
                     f'travel {r.travel_time_s:.1f} s, length {r.length_m:.2f} m, '
                     f'min clearance {r.min_clearance_m:.2f} m, replans {r.replans}')
    t = result.to_dict()['total']
    lines.append(f'total: {t["reached"]}/{t["robots"]} reached, collisions {t["collisions"]}, '
                 f'makespan {t["makespan_s"]:.1f} s, {result.wall_time_s:.1f} s wall')
    return '\n'.join(lines)
