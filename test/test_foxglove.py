"""The live Foxglove view (``--foxglove``): a WebSocket client sees the stack's channels
advertised, subscribes and receives ``/map`` and ``/scan`` as CDR that decodes to the map and
the scan the stack publishes (rosbags' Jazzy type store as the decoder)."""
from __future__ import annotations

import json
import socket
import struct
import threading
import time

import pytest
from ros_fixtures import REPO

pytest.importorskip('rclpy')
pytest.importorskip('foxglove')
websockets_sync = pytest.importorskip('websockets.sync.client')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from fusion_nav.bag.topics import TOPICS  # noqa: E402
from fusion_nav.bag.writer import typestore  # noqa: E402
from fusion_nav.launcher import LaunchOptions, Stack  # noqa: E402

PAPER = str(REPO / 'maps' / 'paper_30x30.yaml')


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def watch(port: int, wanted: tuple[str, ...], out: dict, timeout: float = 60.0) -> None:
    """Connect, collect the advertised channels, subscribe to ``wanted`` and keep the first
    message of each (payload and seconds after connecting) in ``out``."""
    with websockets_sync.connect(f'ws://127.0.0.1:{port}', open_timeout=20,
                                 subprotocols=['foxglove.sdk.v1']) as ws:
        t0 = time.monotonic()
        channels, subs = out['channels'], {}
        deadline = t0 + timeout
        while time.monotonic() < deadline and len(out['first']) < len(wanted):
            try:
                msg = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op.get('op') == 'advertise':
                    for ch in op['channels']:
                        channels[ch['topic']] = ch
                    new = [{'id': len(subs) + 1 + k, 'channelId': channels[t]['id']}
                           for k, t in enumerate(t for t in wanted if t in channels
                                                 and t not in subs.values())]
                    for s in new:
                        subs[s['id']] = next(t for t in wanted if channels.get(t, {}).get('id')
                                             == s['channelId'])
                    if new:
                        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': new}))
            elif msg[0] == 0x01:                         # message data
                sub_id, _log_time = struct.unpack_from('<IQ', msg, 1)
                topic = subs.get(sub_id)
                if topic is not None and topic not in out['first']:
                    out['first'][topic] = (bytes(msg[13:]), time.monotonic() - t0)


def test_client_sees_channels_and_receives_map_and_scan(ros_env, tmp_path):
    port = free_port()
    opts = LaunchOptions(map=PAPER, rtf=1.0, log_dir=str(tmp_path / 'logs'), foxglove=port)
    stack = Stack(opts, env=ros_env)
    out: dict = {'channels': {}, 'first': {}}
    try:
        stack.start()
        thread = threading.Thread(target=watch, args=(port, ('/map', '/scan', '/scene'), out))
        thread.start()
        while thread.is_alive():
            stack.spin(0.5)
        thread.join()
    finally:
        stack.close()
    channels = out['channels']
    assert set(out['first']) == {'/map', '/scan', '/scene'}, sorted(out['first'])
    assert channels['/scene']['schemaName'] == 'foxglove.SceneUpdate'
    for topic in TOPICS:
        ch = channels[f'/{topic.name}']
        assert ch['encoding'] == 'cdr' and ch['schemaEncoding'] == 'ros2msg'
        assert ch['schemaName'] == topic.msgtype
    ts = typestore()
    grid = ts.deserialize_cdr(out['first']['/map'][0], 'nav_msgs/msg/OccupancyGrid')
    assert (grid.info.width, grid.info.height) == (30, 30)
    assert sum(1 for v in grid.data if v == 100) > 100
    scan = ts.deserialize_cdr(out['first']['/scan'][0], 'sensor_msgs/msg/LaserScan')
    assert len(scan.ranges) == 360 and scan.header.frame_id == 'base_scan'
    print(f"first /map {out['first']['/map'][1]:.3f} s, first /scan "
          f"{out['first']['/scan'][1]:.3f} s after connecting")


def test_port_in_use_is_one_line_and_exit_2(tmp_path):
    import subprocess
    import sys
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        proc = subprocess.run([sys.executable, str(REPO / 'scripts' / 'launch.py'),
                               '--foxglove', str(port)], capture_output=True, text=True,
                              timeout=120, cwd=REPO)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(port) in lines[0] and 'in use' in lines[0], proc.stderr
    assert 'starting' not in proc.stdout


def test_ground_truth_scene_has_the_boxes_and_the_footprint():
    from fusion_nav.bag.writer import build
    from fusion_nav.viewer import scene_update

    def marker(ns, kind, x, y, sx, sy):
        return {'header': {'frame_id': 'map', 'stamp': {'sec': 3}}, 'ns': ns, 'type': kind,
                'pose': {'position': {'x': x, 'y': y}, 'orientation': {'w': 1.0}},
                'scale': {'x': sx, 'y': sy, 'z': 0.5}, 'color': {'r': 1.0, 'a': 1.0}}
    text = repr(scene_update(build('visualization_msgs/msg/MarkerArray', markers=[
        marker('unknown', 1, 1.0, 2.0, 0.5, 0.75), marker('robot', 3, 4.0, 5.0, 0.5, 0.5)])))
    assert text.count('SceneEntity') == 2 and 'id: "unknown"' in text and 'id: "robot"' in text
    assert 'CubePrimitive { pose: Some(Pose { position: Some(Vector3 { x: 1.0, y: 2.0' in text
    assert 'size: Some(Vector3 { x: 0.5, y: 0.75, z: 0.5 })' in text
    assert 'CylinderPrimitive { pose: Some(Pose { position: Some(Vector3 { x: 4.0, y: 5.0' in text
    assert text.count('frame_id: "map"') == 2
