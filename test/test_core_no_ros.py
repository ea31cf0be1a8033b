"""fusion_nav.core must never import rclpy or a ROS message package."""
from __future__ import annotations

import ast
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

CORE = Path(__file__).resolve().parents[1] / 'fusion_nav' / 'core'
ROS_NAMES = ('rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'rcl_interfaces', 'builtin_interfaces')


def is_ros(module: str) -> bool:
    top = module.split('.')[0]
    return top in ROS_NAMES or top.endswith('_msgs') or top.endswith('_srvs')


def imported_names(tree: ast.AST) -> list[tuple[int, str]]:
    """Every module an import statement or a literal importlib/__import__ call names."""
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append((node.lineno, node.module))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, 'id', '')
            if called in ('import_module', '__import__') and isinstance(node.args[0].value, str):
                names.append((node.lineno, node.args[0].value))
    return names


def test_checker_catches_ros_imports():
    source = ('import rclpy\nfrom nav_msgs.msg import OccupancyGrid\nimport numpy\n'
              'import importlib\nimportlib.import_module("sensor_msgs.msg")\n'
              'def f():\n    from rclpy.node import Node\n')
    bad = [name for _, name in imported_names(ast.parse(source)) if is_ros(name)]
    assert bad == ['rclpy', 'nav_msgs.msg', 'sensor_msgs.msg', 'rclpy.node']


def test_no_core_file_imports_ros():
    files = sorted(CORE.rglob('*.py'))
    assert len(files) >= 4, f'expected the core modules under {CORE}'
    offenders = []
    for path in files:
        tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
        offenders += [f'{path.relative_to(CORE.parent)}:{line}: {name}'
                      for line, name in imported_names(tree) if is_ros(name)]
    assert not offenders, 'ROS imports in fusion_nav/core:\n' + '\n'.join(offenders)


def test_importing_every_core_module_loads_no_ros():
    code = (
        'import importlib, json, pkgutil, sys\n'
        'import fusion_nav.core as core\n'
        'for m in pkgutil.walk_packages(core.__path__, "fusion_nav.core."):\n'
        '    importlib.import_module(m.name)\n'
        'print(json.dumps(sorted(sys.modules)))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, env=os.environ.copy(), cwd=CORE.parents[1])
    assert out.returncode == 0, out.stderr
    modules = json.loads(out.stdout.strip().splitlines()[-1])
    assert 'fusion_nav.core' in modules
    loaded = [m for m in modules if is_ros(m)]
    assert not loaded, f'importing fusion_nav.core loaded ROS modules: {loaded}'


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
