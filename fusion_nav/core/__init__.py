"""The ROS-free core: maps, planning, control, navigation and the simulator.

Subpackages name the architecture: ``maps`` (grid model, map I/O, MovingAI), ``planning``
(A*, Douglas-Peucker, B-spline, the planner, path metrics), ``control`` (robot model, DWA,
fusion controller, scans, presets), ``navigation`` (obstacle layer and the navigator that
turns goals, maps, poses and scans into plans and commands) and ``sim`` (world, lidar,
simulator, scenarios, runs). Nothing under this package imports rclpy or any ROS message
package.
"""
from .control.controller import ControllerConfig, ControlOutput, FusionController, NavStatus
from .control.dwa import DWAConfig, DWAPlanner, DWAResult
from .control.presets import load_preset
from .control.robot import RobotConfig, step
from .control.scan import scan_to_points
from .errors import (
                     ConfigError,
                     FusionNavError,
                     InvalidEndpointError,
                     MapError,
                     NoPathError,
                     PlanningError,
)
from .maps.grid import FREE, OCCUPIED, UNKNOWN, GridMap
from .maps.map_io import load_map, save_map
from .planning.planner import PlanResult, plan_path
from .sim.lidar import Lidar, LidarConfig
from .sim.run import NavResult, run_navigation
from .sim.scenario import Scenario, ScenarioError, ScenarioSpec, build_world
from .sim.simulator import Simulator
from .sim.world import BoxObstacle, CircleObstacle, MovingObstacle, World

__all__ = [
    'ConfigError', 'FusionNavError', 'InvalidEndpointError', 'MapError', 'NoPathError',
    'PlanningError', 'FREE', 'OCCUPIED', 'UNKNOWN', 'GridMap',
    'load_map', 'save_map', 'PlanResult', 'plan_path',
    'RobotConfig', 'load_preset', 'step', 'DWAConfig', 'DWAPlanner', 'DWAResult',
    'scan_to_points', 'ControllerConfig', 'ControlOutput', 'FusionController', 'NavStatus',
    'BoxObstacle', 'CircleObstacle', 'MovingObstacle', 'World', 'Lidar', 'LidarConfig',
    'NavResult', 'Simulator', 'run_navigation', 'Scenario', 'ScenarioError', 'ScenarioSpec',
    'build_world',
]
