#!/usr/bin/env python3
"""ROS benchmark: goal-to-first-/plan latency, and the full stack at two real-time factors.

Part 1 starts map_loader, sim_base (the robot parked at the start) and global_planner on a
map, then publishes the same goal on /goal_pose ``--repeats`` times and takes the wall time
until the /plan for it arrives (a new goal replaces the old one, so every goal is a fresh
plan). The /plan subscription takes the serialized message (``raw=True``): the time is the
planner's, up to the message on the wire, not this script's Python deserialization of a few
thousand poses. Median and max on the paper map with the paper's adaptive A* and on
maps/warehouse.yaml (2000 x 1200 cells) with the planner's ``algorithm`` set to ``alt`` (the
fast optimal search; its landmark tables are built when the map arrives, before the first
goal is timed; ``--warehouse-algorithm`` to change it); target < 100 ms for both.
Part 2 runs the launcher (all four nodes) from (5, 2) to (23, 25) on the paper map at
``--rtf`` values (default 1 and 5) and compares the outcomes.

    python scripts/bench_ros.py [--repeats 15] [--rtf 1 5] [--skip-latency] [--skip-rtf] [--json F]

Runs on ROS_DOMAIN_ID if set, else on a free one it reserves; LOCALHOST discovery.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import statistics
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fusion_nav.cli.args import MAX_RTF, StrictParser, count, positive  # noqa: E402
from fusion_nav.launcher import (  # noqa: E402
    ChildProcesses,
    DomainLock,
    LaunchOptions,
    Stack,
    default_params_file,
    node_command,
)

CASES = {  # map, start, goal, target [ms], planner algorithm
    'paper': ('maps/paper_30x30.yaml', (5.0, 2.0, 1.57), (23.0, 25.0), 100.0, 'adaptive'),
    'warehouse': ('maps/warehouse.yaml', (3.0, 3.0, 0.0), (96.0, 56.0), 100.0, 'alt'),
}


def pose_count(raw: bytes) -> int:
    """The number of poses of a serialized nav_msgs/Path (CDR: 4-byte encapsulation, stamp,
    frame_id as length + bytes, then the pose count aligned to 4)."""
    length = int.from_bytes(raw[12:16], 'little')
    at = 4 + (12 + length + 3) // 4 * 4
    return int.from_bytes(raw[at:at + 4], 'little')


def measure_latency(name: str, repeats: int, log_dir: Path, algorithm: str | None = None) -> dict:
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from fusion_nav.nodes.qos import DEFAULT_QOS, STATUS_QOS

    map_yaml, start, goal, target, default_algorithm = CASES[name]
    algorithm = algorithm or default_algorithm
    map_yaml = str(REPO / map_yaml)
    params = default_params_file()
    procs = ChildProcesses(log_dir=log_dir / name)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_ros', context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        procs.start('map_loader', node_command('map_loader', params, {'yaml_filename': map_yaml}))
        procs.start('sim_base', node_command('sim_base', params, {
            'map_yaml': map_yaml, 'initial_pose': list(start), 'real_time_factor': 1.0}))
        procs.start('global_planner', node_command('global_planner', params, {
            'use_sim_time': True, 'algorithm': algorithm}))
        arrivals: list[float] = []
        node.create_subscription(PathMsg, '/plan', lambda m: arrivals.append(time.perf_counter())
                                 if pose_count(m) else None, STATUS_QOS, raw=True)
        pub = node.create_publisher(PoseStamped, '/goal_pose', DEFAULT_QOS)

        def spin_until(cond, timeout):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.02)
                dead = procs.crashed()
                if dead:
                    raise RuntimeError(f'{dead.name} died:\n{procs.log_tail(dead, 10)}')
                if cond():
                    return True
            return False

        def send(timeout=30.0):
            msg = PoseStamped()
            msg.header.frame_id = 'map'
            msg.pose.position.x, msg.pose.position.y = goal
            msg.pose.orientation.w = 1.0
            t0 = time.perf_counter()
            n = len(arrivals)
            pub.publish(msg)
            if not spin_until(lambda: len(arrivals) > n, timeout):
                raise RuntimeError(f'no /plan within {timeout:g} s')
            return arrivals[n] - t0

        if not spin_until(lambda: pub.get_subscription_count() > 0, 60.0):
            raise RuntimeError('global_planner did not subscribe to /goal_pose')
        spin_until(lambda: False, 3.0)          # let /map, /odom and the numba cache settle
        # the first goal waits for the map's preparation (inflation, alt's landmark tables:
        # tens of seconds on a big map and a loaded machine), then two more warm-up goals
        first = send(timeout=600.0)
        for _ in range(2):
            spin_until(lambda: False, 0.3)
            send()
        spin_until(lambda: False, 0.3)
        lat = []
        for _ in range(repeats):
            lat.append(send())
            spin_until(lambda: False, 0.3)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        procs.stop_all()
    med = statistics.median(lat)
    return {'map': name, 'algorithm': algorithm, 'median_ms': 1e3 * med,
            'max_ms': 1e3 * max(lat), 'min_ms': 1e3 * min(lat),
            'p90_ms': 1e3 * statistics.quantiles(lat, n=10)[-1] if len(lat) > 1 else 1e3 * med,
            'first_goal_ms': 1e3 * first,
            'repeats': repeats, 'target_ms': target, 'ok': 1e3 * med < target}


def run_rtf(rtf: float, log_dir: Path) -> dict:
    opts = LaunchOptions(map=str(REPO / 'maps/paper_30x30.yaml'), start=(5.0, 2.0, 1.57),
                         goal=(23.0, 25.0), rtf=rtf, timeout=400.0,
                         log_dir=str(log_dir / f'rtf{rtf:g}'))
    t0 = time.monotonic()
    with Stack(opts) as stack:
        stack.start()
        stack.send_goal(23.0, 25.0)
        outcome = stack.wait_outcome(opts.timeout)
        m = stack.metrics(outcome)
    keep = ('reached', 'collisions', 'travel_time_s', 'length_m', 'turning_angle_deg', 'plans')
    return dict({k: m[k] for k in keep}, rtf=rtf, wall_s=time.monotonic() - t0)


def main(argv=None) -> int:
    ap = StrictParser(prog='bench_ros.py', description=__doc__.split('\n')[0])
    ap.add_argument('--repeats', type=count(1, 1000, 'goals per latency case'), default=15)
    ap.add_argument('--rtf', type=positive(MAX_RTF), nargs='+', default=[1.0, 5.0])
    ap.add_argument('--skip-latency', action='store_true')
    ap.add_argument('--skip-rtf', action='store_true')
    ap.add_argument('--json', default=None)
    ap.add_argument('--warehouse-algorithm', default=None,
                    help='planner algorithm on the warehouse map (default alt)')
    ap.add_argument('--cases', nargs='+', choices=tuple(CASES), default=list(CASES))
    args = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(DomainLock().domain_id)   # held until exit
    log_dir = Path(tempfile.mkdtemp(prefix='bench_ros_'))
    from fusion_nav.progress import progress
    out = {'latency': [], 'rtf': []}
    bar = progress(total=(0 if args.skip_latency else len(args.cases))
                   + (0 if args.skip_rtf else len(args.rtf)), desc='bench_ros', unit='case')
    if not args.skip_latency:
        print('goal on /goal_pose -> first /plan (wall time, robot parked at the start)')
        for name in args.cases:
            r = measure_latency(name, args.repeats, log_dir,
                                args.warehouse_algorithm if name == 'warehouse' else None)
            bar.update()
            out['latency'].append(r)
            print(f"  {name:10s} {r['algorithm']:9s} median {r['median_ms']:7.1f} ms  "
                  f"min {r['min_ms']:7.1f}  p90 {r['p90_ms']:7.1f}  "
                  f"max {r['max_ms']:7.1f}  (target < {r['target_ms']:.0f} ms: "
                  f"{'ok' if r['ok'] else 'MISSED'}; first goal, waiting for any map "
                  f"preparation left: {r['first_goal_ms'] / 1e3:.1f} s)", flush=True)
    if not args.skip_rtf:
        print('full stack, paper map (5, 2) -> (23, 25), XQ-5 preset')
        for rtf in args.rtf:
            r = run_rtf(rtf, log_dir)
            bar.update()
            out['rtf'].append(r)
            print(f"  rtf {rtf:4g}: reached={r['reached']} collisions={r['collisions']} "
                  f"travel {r['travel_time_s']:.1f} s sim, length {r['length_m']:.2f} m, "
                  f"turning {r['turning_angle_deg']:.0f} deg, {r['plans']} plan(s), "
                  f"wall {r['wall_s']:.1f} s", flush=True)
    bar.close()
    print(f'node logs in {log_dir}')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
