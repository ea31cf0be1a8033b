"""The ROS-free core: maps, planning, control, navigation and the simulator.

Subpackages name the architecture: ``maps`` (grid model, map I/O, MovingAI), ``planning``
(A*, Douglas-Peucker, B-spline, the planner, path metrics), ``control`` (robot model, DWA,
fusion controller, scans, presets), ``navigation`` (obstacle layer and the navigator that
turns goals, maps, poses and scans into plans and commands) and ``sim`` (world, lidar,
simulator, scenarios, runs). Nothing under this package imports rclpy or any ROS message
package.

The names below load their module on first use (PEP 562), so a command that only parses its
arguments or refuses bad input does not pay for numba, scipy and the compiled kernels.
"""
from __future__ import annotations

import importlib
from typing import Any

_WHERE = {  # name -> submodule that defines it
    'ControllerConfig': 'control.controller', 'ControlOutput': 'control.controller',
    'FusionController': 'control.controller', 'NavStatus': 'control.controller',
    'DWAConfig': 'control.dwa', 'DWAPlanner': 'control.dwa', 'DWAResult': 'control.dwa',
    'load_preset': 'control.presets', 'RobotConfig': 'control.robot', 'step': 'control.robot',
    'scan_to_points': 'control.scan',
    'ConfigError': 'errors', 'FusionNavError': 'errors', 'InvalidEndpointError': 'errors',
    'MapError': 'errors', 'NoPathError': 'errors', 'PlanningError': 'errors',
    'FREE': 'maps.grid', 'OCCUPIED': 'maps.grid', 'UNKNOWN': 'maps.grid', 'GridMap': 'maps.grid',
    'load_map': 'maps.map_io', 'save_map': 'maps.map_io',
    'PlanResult': 'planning.planner', 'plan_path': 'planning.planner',
    'Lidar': 'sim.lidar', 'LidarConfig': 'sim.lidar',
    'NavResult': 'sim.run', 'run_navigation': 'sim.run',
    'Scenario': 'sim.scenario', 'ScenarioError': 'sim.scenario', 'ScenarioSpec': 'sim.scenario',
    'build_world': 'sim.scenario', 'Simulator': 'sim.simulator',
    'BoxObstacle': 'sim.world', 'CircleObstacle': 'sim.world', 'MovingObstacle': 'sim.world',
    'World': 'sim.world',
}
__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{where}'), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
