"""Recordings (fusion_nav.bag): the hand-rolled CDR against rosbags, bad output paths, and a
``fusion_nav sim`` run written with simulated timestamps and read back with rosbags."""
from __future__ import annotations

import math
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip('rosbags')

from rosbags.interfaces import QosDurability, QosReliability  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402

from fusion_nav.bag import messages  # noqa: E402
from fusion_nav.bag.cdr import read_odometry, tf_message  # noqa: E402
from fusion_nav.bag.topics import TOPICS, recording_gaps  # noqa: E402
from fusion_nav.bag.writer import check_output, read_stats, typestore  # noqa: E402
from fusion_nav.core.errors import RecordingError  # noqa: E402
from fusion_nav.core.sim.frames import Frames, Transform2D  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PAPER = str(REPO / 'maps' / 'paper_30x30.yaml')


def read_bag(path) -> tuple[dict, dict]:
    """({topic: connection}, {topic: [(t_ns, message)]}) of a bag, decoded by rosbags."""
    ts = typestore()
    with Reader(path) as reader:
        conns = {c.topic: c for c in reader.connections}
        msgs: dict = {t: [] for t in conns}
        for c, t, raw in reader.messages():
            msgs[c.topic].append((t, ts.deserialize_cdr(raw, c.msgtype)))
    return conns, msgs


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def assert_topics_and_qos(conns: dict, namespace: str = '') -> None:
    for topic in TOPICS:
        name = f'{namespace}/{topic.name}'
        assert name in conns, name
        c = conns[name]
        assert c.msgtype == topic.msgtype
        [qos] = c.ext.offered_qos_profiles
        assert (qos.reliability == QosReliability.RELIABLE) == topic.qos.reliable, name
        assert (qos.durability == QosDurability.TRANSIENT_LOCAL) == topic.qos.transient_local
        assert qos.depth == topic.qos.depth


@pytest.mark.parametrize('odom_frame, base_frame', [('odom', 'base_link'), ('o', 'b1'),
                                                    ('odometry_frame', 'robot_12345')])
def test_cdr_reads_odometry_and_writes_tf_as_rosbags_does(odom_frame, base_frame):
    ts = typestore()
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, yaw = rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-math.pi, math.pi)
        t_ns = int(rng.integers(0, 10**12))
        odom = messages.odometry(t_ns, (x, y, yaw), (0.3, -0.2), Frames('map', odom_frame,
                                                                         base_frame, 'scan'))
        raw = ts.serialize_cdr(odom, 'nav_msgs/msg/Odometry')
        st, f, c, pose = read_odometry(raw)
        assert (st, f, c) == (t_ns, odom_frame, base_frame)
        assert pose == pytest.approx((x, y, yaw), abs=1e-12)
        tfs = [Transform2D('map', odom_frame, 0.0, 0.0, 0.0),
               Transform2D(odom_frame, base_frame, x, y, yaw)]
        mine = ts.deserialize_cdr(tf_message(tfs, t_ns), 'tf2_msgs/msg/TFMessage')
        ref = messages.tf_message(tfs, t_ns)
        assert mine == ref


@pytest.mark.parametrize('status, shown, gaps', [
    # nothing matched yet: every topic with a publisher on the graph is a gap
    ({'odom': {'publishers': 0, 'received': False}, 'plan': {'publishers': 0, 'received': False}},
     {'odom': 1, 'plan': 1}, ['odom', 'plan']),
    # a latched topic matched is heard without a message; a stream needs one
    ({'odom': {'publishers': 1, 'received': False}, 'plan': {'publishers': 1, 'received': False},
      'scan': {'publishers': 1, 'received': False}}, {'odom': 1, 'plan': 1, 'scan': 1},
     ['odom', 'scan']),
    ({'odom': {'publishers': 1, 'received': True}, 'scan': {'publishers': 1, 'received': True},
      'plan': {'publishers': 1, 'received': False}}, {'odom': 1, 'scan': 1, 'plan': 1}, []),
    # two publishers on the graph, one matched
    ({'cmd_vel': {'publishers': 1, 'received': True}}, {'cmd_vel': 2}, ['cmd_vel']),
    # no publisher on the graph: nothing to wait for, stream or not
    ({'scan': {'publishers': 0, 'received': False}, 'goal_pose': {'publishers': 0}}, {}, []),
    # more matched than the graph shows yet (the graph lags): heard
    ({'goal_pose': {'publishers': 1, 'received': False}}, {'goal_pose': 0}, []),
])
def test_recording_gaps_names_the_topics_the_recorder_does_not_hear(status, shown, gaps):
    assert recording_gaps(status, shown) == gaps


def test_bad_output_paths_are_refused(tmp_path):
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'file').write_text('x')
    with pytest.raises(RecordingError, match='exists'):
        check_output(tmp_path / 'taken')
    with pytest.raises(RecordingError, match='not a directory'):
        check_output(tmp_path / 'file' / 'bag')
    with pytest.raises(RecordingError, match='cannot write'):
        check_output('/proc/fusion_nav_no/bag')
    assert check_output(tmp_path / 'new' / 'bag') == tmp_path / 'new' / 'bag'
    assert not (tmp_path / 'new').exists()                # checking creates nothing


@pytest.mark.parametrize('prog', [[sys.executable, '-m', 'fusion_nav', 'sim', '--map', PAPER,
                                   '--start', '5', '2', '1.57', '--goal', '23', '25'],
                                  [sys.executable, str(REPO / 'scripts' / 'launch.py'),
                                   '--goal', '23', '25']])
def test_cli_refuses_a_bag_path_that_exists_before_running(tmp_path, prog):
    (tmp_path / 'old').mkdir()
    proc = subprocess.run(prog + ['--record', str(tmp_path / 'old')], capture_output=True,
                          text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'exists' in lines[0] and 'Traceback' not in proc.stderr
    assert 'starting' not in proc.stdout                  # no node was started
    assert list((tmp_path / 'old').iterdir()) == []


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory):
    """One recorded ``run_navigation`` (a box on the path), with what the run saw: (bag
    path, result, scans [(t, ranges)], number of commands)."""
    from fusion_nav.bag.sim_record import SimRecording
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.run import run_navigation

    path = tmp_path_factory.mktemp('sim') / 'run'
    rec = SimRecording(path)
    seen = {'scan': [], 'command': 0}

    def tee(kind, t, data):
        rec(kind, t, data)
        if kind == 'state' and data['ranges'] is not None:
            seen['scan'].append((t, np.array(data['ranges'], np.float32)))
        elif kind == 'command':
            seen['command'] += 1
    try:
        result = run_navigation(load_map(PAPER), (5.0, 2.0, 1.57), (23.0, 25.0), obstacles=1,
                                seed=1, observer=tee)
    finally:
        rec.close()
    return path, result, seen


def test_sim_run_recorded_with_simulated_time_reads_back(sim_bag):
    bag, result, seen = sim_bag
    assert result.reached
    conns, msgs = read_bag(bag)
    assert_topics_and_qos(conns)
    # one odometry per physics step, at the poses of the run's own track, stamped in sim time
    odom = msgs['/odom']
    assert len(odom) == len(result.track)
    got = np.array([[o.pose.pose.position.x, o.pose.pose.position.y] for _, o in odom])
    assert np.allclose(got, result.track[:, :2])
    t = np.array([stamp_s(o) for _, o in odom])
    assert t[-1] == pytest.approx(result.travel_time_s, abs=1e-6)
    assert np.allclose(np.diff(t), t[1] - t[0]) and t[1] - t[0] > 0
    assert len(msgs['/tf']) == len(odom) and len(msgs['/tf_static']) == 1
    # the plans are the run's plans, the scans the ranges the run saw
    plans = [np.array([[p.pose.position.x, p.pose.position.y] for p in m.poses])
             for _, m in msgs['/plan']]
    assert len(plans) == len(result.plans) >= 2           # the box made it replan
    for mine, ref in zip(plans, result.plans):
        assert np.allclose(mine, ref)
    assert len(msgs['/scan']) == len(seen['scan'])
    for (_, scan), (ts, ranges) in zip(msgs['/scan'], seen['scan']):
        assert stamp_s(scan) == pytest.approx(ts, abs=1e-9)
        assert np.array_equal(scan.ranges, ranges)
        assert scan.header.frame_id == 'base_scan'
    assert len(msgs['/cmd_vel']) == seen['command']
    # bag time is simulated time, and it runs forward
    times = sorted(t for topic in msgs.values() for t, _ in topic)
    with Reader(bag) as reader:
        order = [t for _, t, _ in reader.messages()]
    assert order == sorted(order) and times[-1] == pytest.approx(result.travel_time_s * 1e9)
    assert msgs['/map'][0][1].info.width == 30
    assert msgs['/sim/obstacles'] and read_stats(bag)['source'] == 'sim'


def test_replayed_view_places_the_scan_on_the_walls_through_tf(sim_bag, tmp_path):
    """The bag alone (map, /tf chain, /scan) puts the lidar's returns on occupied cells or on
    the ground-truth obstacles: the transforms are right and consistent."""
    from fusion_nav.bag.view import render
    from fusion_nav.core.maps.map_io import load_map

    bag, result, _ = sim_bag
    grid = load_map(PAPER)
    boxes = np.asarray(result.obstacles['boxes'], float).reshape(-1, 4)
    occupied = grid.occupied_mask()
    for at in (10.0, 40.0, 70.0):
        scene = render(bag, tmp_path / f'view_{at:g}.png', at)
        assert (tmp_path / f'view_{at:g}.png').stat().st_size > 10_000
        pts = scene['scan_xy']
        assert len(pts) > 50 and scene['scan_root_frame'] == 'map'
        ij = grid.world_to_cell(pts)
        near_wall = np.zeros(len(pts), bool)
        for di in (-1, 0, 1):                              # within one cell of a wall
            for dj in (-1, 0, 1):
                k = ij + np.array([di, dj])
                inside = grid.in_bounds(k)
                near_wall[inside] |= occupied[k[inside, 1], k[inside, 0]]
        dx = np.maximum(np.maximum(boxes[:, None, 0] - pts[:, 0], pts[:, 0] - boxes[:, None, 2]),
                        0)
        dy = np.maximum(np.maximum(boxes[:, None, 1] - pts[:, 1], pts[:, 1] - boxes[:, None, 3]),
                        0)
        near_box = (np.hypot(dx, dy) < 0.05).any(axis=0)
        assert (near_wall | near_box).mean() > 0.98, at
