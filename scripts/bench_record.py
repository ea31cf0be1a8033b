#!/usr/bin/env python3
"""Recorder cost and completeness: a paper-map run of the ROS stack at --rtf 4, recorded.

Prints, per topic, what the bag holds against what the simulator sent (odometry every
1/odom_rate s and a scan every 1/scan_rate s of simulated time, so a missing stamp is a lost
message; the commands a second subscriber received, found in order in the bag), the
recorder's own dropped counts, and its CPU time over the run as a share of one core.

    python scripts/bench_record.py [--rtf 4] [--timeout 90] [--json out.json]
"""
from __future__ import annotations

import json
from pathlib import Path
import sys
import tempfile

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fusion_nav.cli.args import (  # noqa: E402
    MAX_RTF,
    MAX_SIM_TIME,
    StrictParser,
    positive,
    run_main,
)

PROG = 'bench_record.py'


def stamps(bag: Path, topic: str) -> np.ndarray:
    """Header stamps [s] of a stamped topic."""
    from rosbags.rosbag2 import Reader

    from fusion_nav.bag.writer import typestore
    ts = typestore()
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for c, _, raw in reader.messages(connections=conns):
            m = ts.deserialize_cdr(raw, c.msgtype)
            out.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
    return np.array(out)


def commands(bag: Path) -> list[tuple[float, float]]:
    """(v, w) of every /cmd_vel in the bag, in order."""
    from rosbags.rosbag2 import Reader

    from fusion_nav.bag.writer import typestore
    ts = typestore()
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == '/cmd_vel']
        return [(m.linear.x, m.angular.z) for m in
                (ts.deserialize_cdr(raw, c.msgtype) for c, _, raw in
                 reader.messages(connections=conns))]


def main(argv=None) -> int:
    ap = StrictParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument('--rtf', type=positive(MAX_RTF), default=4.0)
    ap.add_argument('--timeout', type=positive(MAX_SIM_TIME, 's'), default=150.0,
                    help='simulated seconds to reach the goal (about 90 s at the XQ-5 speed)')
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    from fusion_nav.bag.writer import read_stats
    from fusion_nav.launcher import DomainLock, LaunchOptions, Stack
    work = Path(tempfile.mkdtemp(prefix='bench_record_'))
    bag = work / 'run'
    lock = DomainLock()
    import os
    env = dict(os.environ, ROS_DOMAIN_ID=str(lock.domain_id))
    opts = LaunchOptions(map=str(REPO / 'maps' / 'paper_30x30.yaml'), goal=(23.0, 25.0),
                         rtf=args.rtf, timeout=args.timeout, log_dir=str(work / 'logs'),
                         record=str(bag))
    stack = Stack(opts, env=env)
    probe = []
    try:
        stack.start()
        from geometry_msgs.msg import Twist
        import rclpy

        from fusion_nav.bag.topics import BY_NAME
        from fusion_nav.nodes.raw_topics import subscription_qos
        node = rclpy.create_node('cmd_probe', context=stack.context)
        node.create_subscription(Twist, 'cmd_vel',
                                 lambda m: probe.append((m.linear.x, m.angular.z)),
                                 subscription_qos(BY_NAME['cmd_vel'].qos, 100))
        stack.executor.add_node(node)
        stack.send_goal(23.0, 25.0)
        outcome = stack.wait_outcome(args.timeout)
    finally:
        stack.close()
        lock.release()
    stats = read_stats(bag)
    rows = {}
    for topic, dt in (('odom', 1 / 50.0), ('scan', 1 / 10.0)):
        t = stamps(bag, f'/{topic}')
        expected = int(round((t[-1] - t[0]) / dt)) + 1
        rows[topic] = {'in_bag': len(t), 'sent': expected, 'lost': expected - len(t),
                       'span_s': round(float(t[-1] - t[0]), 2)}
    sent = commands(bag)
    n = len(probe)
    at = next((i for i in range(len(sent) - n + 1) if sent[i:i + n] == probe), None)
    rows['cmd_vel'] = {'in_bag': len(sent), 'probe': n, 'probe_sequence_in_bag': at is not None,
                       'lost': 0 if at is not None else None}
    for name, r in rows.items():
        r['recorder_dropped'] = stats['topics'][name]['dropped']
    dropped = {n: s['dropped'] for n, s in stats['topics'].items() if s['dropped']}
    out = {'outcome': outcome, 'rtf': args.rtf, 'topics': rows, 'dropped': dropped,
           'messages': sum(s['written'] for s in stats['topics'].values()),
           'recorder_cpu_s': stats['cpu_s'], 'recorder_wall_s': stats['wall_s'],
           'recorder_cpu_percent_of_one_core': round(100 * stats['cpu_fraction'], 1),
           'bag': str(bag)}
    print(f'paper map at --rtf {args.rtf:g}: {outcome}, {out["messages"]} messages in {bag}')
    for name in ('odom', 'scan'):
        r = rows[name]
        print(f'  /{name:8s} {r["in_bag"]:6d} in the bag of {r["sent"]:6d} sent over '
              f'{r["span_s"]:.1f} s sim (lost {r["lost"]}, recorder dropped '
              f'{r["recorder_dropped"]})')
    r = rows['cmd_vel']
    print(f'  /cmd_vel  {r["in_bag"]:6d} in the bag; the {r["probe"]} a second subscriber got '
          f'are in it in order: {r["probe_sequence_in_bag"]} (recorder dropped '
          f'{r["recorder_dropped"]})')
    print(f'  recorder CPU {stats["cpu_s"]:.2f} s over {stats["wall_s"]:.1f} s wall = '
          f'{out["recorder_cpu_percent_of_one_core"]:.1f} % of one core (target < 10 %); '
          f'dropped {dropped or "none"}')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
