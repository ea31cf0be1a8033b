"""`colcon build` of the package into a temporary workspace, and one installed node answering.

The build, install and log trees go to tmp_path; the repository is not written to.
"""
from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

import pytest
from ros_fixtures import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]
EXECUTABLES = ('map_loader', 'global_planner', 'local_planner', 'sim_base')


def _colcon() -> str:
    exe = Path(sys.executable).with_name('colcon')
    if exe.exists():
        return str(exe)
    found = shutil.which('colcon')
    if not found:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    return found


@pytest.fixture(scope='module')
def install_base(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp('colcon_ws')
    env = os.environ.copy()
    # keep the venv (rclpy's packages) in the ament index next to the new install
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (env.get('AMENT_PREFIX_PATH'), sys.prefix) if p)
    env['COLCON_LOG_PATH'] = str(ws / 'log')
    env['COLCON_HOME'] = str(ws / 'colcon_home')
    before = sorted(p.name for p in REPO.iterdir())
    proc = subprocess.run(
        [_colcon(), 'build', '--base-paths', str(REPO), '--build-base', str(ws / 'build'),
         '--install-base', str(ws / 'install'), '--event-handlers', 'console_direct+'],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert sorted(p.name for p in REPO.iterdir()) == before, 'colcon wrote into the repository'
    return ws / 'install'


def test_install_layout(install_base):
    lib = install_base / 'fusion_nav' / 'lib' / 'fusion_nav'
    for exe in EXECUTABLES:
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), exe
    share = install_base / 'fusion_nav' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'fusion_nav').is_file()
    assert (share / 'fusion_nav' / 'package.xml').is_file()
    assert (share / 'fusion_nav' / 'maps' / 'paper_30x30.yaml').is_file()
    assert any((share / 'fusion_nav' / 'config').glob('*.yaml'))
    assert (share / 'fusion_nav' / 'launch' / 'fusion_nav.launch.py').is_file()


def test_installed_nodes_start_from_the_installed_params_file(install_base, children,
                                                             rclpy_context, tmp_path):
    """As `ros2 run fusion_nav map_loader --ros-args --params-file <share>/config/...`: the
    installed copy runs, finds its map and preset in the share directory and answers."""
    from nav_msgs.msg import OccupancyGrid, Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fusion_nav.nodes.qos import DEFAULT_QOS, MAP_QOS

    prefix = install_base / 'fusion_nav'
    site = next(prefix.glob('lib/python3*/site-packages'))
    children.env['PYTHONPATH'] = os.pathsep.join(
        p for p in (str(site), children.env.get('PYTHONPATH')) if p)
    children.env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in (str(prefix), children.env.get('AMENT_PREFIX_PATH'), sys.prefix) if p)
    which = subprocess.run([sys.executable, '-c',
                            'import fusion_nav; print(fusion_nav.__file__)'],
                           env=children.env, cwd=tmp_path, capture_output=True, text=True,
                           timeout=60)
    assert str(site) in which.stdout, which.stdout + which.stderr
    params = prefix / 'share' / 'fusion_nav' / 'config' / 'fusion_nav.yaml'
    lib = prefix / 'lib' / 'fusion_nav'
    loader = children.start('map_loader', [str(lib / 'map_loader'), '--ros-args', '--params-file',
                                           str(params)], cwd=tmp_path)
    sim = children.start('sim_base', [str(lib / 'sim_base'), '--ros-args', '--params-file',
                                      str(params)], cwd=tmp_path)
    node = rclpy.create_node('colcon_probe', context=rclpy_context)
    maps, odom = [], []
    node.create_subscription(OccupancyGrid, '/map', maps.append, MAP_QOS)
    node.create_subscription(Odometry, '/odom', odom.append, DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while not (maps and odom) and time.monotonic() < deadline \
                and loader.proc.poll() is None and sim.proc.poll() is None:
            executor.spin_once(timeout_sec=0.2)
    finally:
        executor.shutdown()
        node.destroy_node()
    logs = children.log_tail(loader, 10) + '\n' + children.log_tail(sim, 10)
    assert maps and odom, logs
    assert (maps[0].info.width, maps[0].info.height) == (30, 30)
    # initial_pose of the file
    assert odom[-1].pose.pose.position.x == pytest.approx(5.0, abs=0.1)
