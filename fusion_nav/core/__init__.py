"""The ROS-free core: map I/O, grid model, planners, DWA and the simulator.

Nothing under this package imports rclpy or any ROS message package.
"""
from .errors import (ConfigError, FusionNavError, InvalidEndpointError, MapError,
                     NoPathError, PlanningError)
from .grid import FREE, OCCUPIED, UNKNOWN, GridMap
from .map_io import load_map, save_map
from .planner import PlanResult, plan_path
from .robot import RobotConfig, load_preset, step
from .dwa import DWAConfig, DWAPlanner, DWAResult
from .scan import scan_to_points
from .controller import ControllerConfig, ControlOutput, FusionController, NavStatus
from .world import BoxObstacle, CircleObstacle, MovingObstacle, World
from .lidar import Lidar, LidarConfig
from .sim import NavResult, Simulator, run_navigation

__all__ = [
    'ConfigError', 'FusionNavError', 'InvalidEndpointError', 'MapError', 'NoPathError',
    'PlanningError', 'FREE', 'OCCUPIED', 'UNKNOWN', 'GridMap',
    'load_map', 'save_map', 'PlanResult', 'plan_path',
    'RobotConfig', 'load_preset', 'step', 'DWAConfig', 'DWAPlanner', 'DWAResult',
    'scan_to_points', 'ControllerConfig', 'ControlOutput', 'FusionController', 'NavStatus',
    'BoxObstacle', 'CircleObstacle', 'MovingObstacle', 'World', 'Lidar', 'LidarConfig',
    'NavResult', 'Simulator', 'run_navigation',
]
