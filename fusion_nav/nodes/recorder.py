"""recorder: the stack's topics into a rosbag2 MCAP file (``--record PATH`` of the launcher).

Subscribes every topic of ``fusion_nav.bag.topics`` (relative names, so in a namespace they
are that namespace's) raw: the serialised bytes go into the bag as they came, no decoding.
Callbacks only queue; a writer thread writes, so a slow disk never stalls the subscriptions.
Timestamps are the receive time on the node's clock (simulated time under use_sim_time).
Without tf2_msgs (the PyPI wheels) ``/tf`` and ``/tf_static`` are derived from ``/odom``
and the frame parameters (``core.sim.frames``: the transforms sim_base broadcasts with tf2). At
exit the counts (received, written, dropped per topic) and the recorder's CPU time are logged
and stored in the bag's metadata (``bag.writer.read_stats``). While it runs it publishes on
``recorder/status`` (latched JSON, on change) how many publishers each subscription has matched
and whether it has received a message: the launcher sends no goal before the recorder hears
the stack (``bag.topics.recording_gaps``).
"""
from __future__ import annotations

import json
import queue
import resource
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from fusion_nav.bag.cdr import read_odometry, tf_message
from fusion_nav.bag.topics import BY_NAME, RECORDER_STATUS, TOPICS
from fusion_nav.bag.writer import BagWriter
from fusion_nav.core.errors import ConfigError, RecordingError
from fusion_nav.core.sim.frames import Frames, dynamic_transforms, static_transforms
from fusion_nav.nodes import run_node
from fusion_nav.nodes.qos import STATUS_QOS
from fusion_nav.nodes.raw_topics import message_class, subscription_qos

NAME = 'recorder'
PARAMS = {
    'output': ('', 'bag directory to create (rosbag2, MCAP)'),
    'topics': ([''], 'relative topic names to record (empty: every fusion_nav topic)'),
    'queue_size': (100000, 'messages waiting for the writer thread before any is dropped'),
    'depth': (1000, 'history depth of every subscription: how far the callbacks may fall '
              'behind (1000 odometry samples are 2.5 s at 8x real time)'),
    'map_frame': ('map', 'global frame of the derived TF (without tf2_msgs)'),
    'scan_frame': ('base_scan', 'lidar frame of the derived static TF (without tf2_msgs)'),
}


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class Recorder(Node):
    """Raw subscriptions -> queue -> writer thread -> rosbag2 MCAP."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMS}
        names = [n for n in p['topics'] if n] or [t.name for t in TOPICS]
        unknown = [n for n in names if n not in BY_NAME]
        if unknown:
            raise ConfigError(f'parameter topics: unknown topic(s) {unknown}; known: '
                              f'{sorted(BY_NAME)}')
        if not p['output']:
            raise ConfigError('parameter output is empty: give the bag directory to create')
        if p['queue_size'] < 1 or p['depth'] < 1:
            raise ConfigError(f"parameters queue_size and depth must be >= 1, got "
                              f"{p['queue_size']} and {p['depth']}")
        self.map_frame, self.scan_frame = p['map_frame'], p['scan_frame']
        self._frames = None                # ((odom frame, base frame), Frames) of /odom
        try:
            self.bag = BagWriter(p['output'], self.get_namespace(),
                                 tuple(BY_NAME[n] for n in names))
        except RecordingError as exc:
            raise ConfigError(str(exc)) from None
        self.queue: queue.Queue = queue.Queue(maxsize=int(p['queue_size']))
        self.received = {n: 0 for n in names}
        self.dropped = {n: 0 for n in names}
        self.write_error: str | None = None  # the bag could not be written (disk full, ...)
        self.derive_tf = False
        self._subs = {}
        for name in names:
            topic = BY_NAME[name]
            cls = message_class(topic.msgtype)
            if cls is None and name in ('tf', 'tf_static'):
                self.derive_tf = 'odom' in names
                continue
            if cls is None:
                self.get_logger().warning(f'{topic.msgtype} is not installed: {name} not recorded')
                continue
            self._subs[name] = self.create_subscription(
                cls, name, self._callback(name), subscription_qos(topic.qos, int(p['depth'])),
                raw=True)
        if self.derive_tf:
            self.get_logger().info('tf2_msgs is not installed: /tf and /tf_static in the bag are '
                                   'derived from /odom')
        self._status_pub = self.create_publisher(String, RECORDER_STATUS, STATUS_QOS)
        self._reported: dict | None = None
        # wall time: the report must come before the first /clock too
        self.create_timer(0.2, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._thread = threading.Thread(target=self._write_loop, name='bag_writer', daemon=True)
        self._cpu0, self._wall0 = _cpu_s(), time.monotonic()
        self._thread.start()
        self._closed = False
        self.get_logger().info(f'recording {len(names)} topics to {p["output"]}')

    def _callback(self, name: str):
        put, received, dropped = self.queue.put_nowait, self.received, self.dropped
        clock = self.get_clock()

        def on_message(data: bytes) -> None:
            received[name] += 1
            try:
                put((name, clock.now().nanoseconds, data))
            except queue.Full:
                dropped[name] += 1
        return on_message

    def _report(self) -> None:
        status = {n: {'publishers': sub.get_publisher_count(), 'received': self.received[n] > 0}
                  for n, sub in self._subs.items()}
        if status != self._reported:
            self._reported = status
            self._status_pub.publish(String(data=json.dumps(status)))

    # ------------------------------------------------------------------ writer thread
    def _write_loop(self) -> None:
        while True:
            item = self.queue.get()
            if item is None:
                return
            name, t_ns, data = item
            if self.write_error is not None:
                self.dropped[name] += 1
                continue
            try:
                self.bag.write_raw(name, t_ns, data)
                if self.derive_tf:
                    self._derive_tf(name, t_ns, data)
            except Exception as exc:  # noqa: BLE001 - keep draining, report at the end
                self.write_error = f'{type(exc).__name__}: {exc}'
                self.dropped[name] += 1
                self.get_logger().error(f'cannot write {self.bag.path}: {self.write_error}; '
                                        f'counting every further message as dropped')

    def _derive_tf(self, name: str, t_ns: int, data: bytes) -> None:
        if name != 'odom':
            return
        stamp_ns, odom_frame, base_frame, pose = read_odometry(data)
        if self._frames is None or self._frames[0] != (odom_frame, base_frame):
            self._frames = ((odom_frame, base_frame),
                            Frames(self.map_frame, odom_frame, base_frame, self.scan_frame))
        frames = self._frames[1]
        if self.bag.counts.get('tf_static') == 0:
            self.bag.write_raw('tf_static', t_ns, tf_message(static_transforms(frames), stamp_ns))
        if 'tf' in self.bag.counts:
            self.bag.write_raw('tf', t_ns, tf_message(dynamic_transforms(frames, pose), stamp_ns))

    # ------------------------------------------------------------------ the end
    def stats(self) -> dict:
        cpu, wall = _cpu_s() - self._cpu0, time.monotonic() - self._wall0
        derived = ('tf', 'tf_static') if self.derive_tf else ()
        return {'topics': {n: {'received': self.received.get(n, 0), 'written': c,
                               'dropped': self.dropped.get(n, 0), 'derived': n in derived}
                           for n, c in self.bag.counts.items()},
                'cpu_s': round(cpu, 3), 'wall_s': round(wall, 3),
                'cpu_fraction': round(cpu / wall, 4) if wall > 0 else None}

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.queue.put(None)
        self._thread.join()
        stats = self.stats()
        if self.write_error is not None:
            stats['write_error'] = self.write_error
        try:
            self.bag.close(stats)
        except Exception as exc:  # noqa: BLE001 - the summary line still says what happened
            self.get_logger().error(f'cannot finish {self.bag.path}: {exc}')
        dropped = {n: s['dropped'] for n, s in stats['topics'].items() if s['dropped']}
        total = sum(s['written'] for s in stats['topics'].values())
        log = self.get_logger().warning if dropped else self.get_logger().info
        log(f'{total} messages written to {self.bag.path}; '
            + (f'DROPPED per topic {dropped}' if dropped else 'none dropped')
            + f'; CPU {stats["cpu_s"]:.2f} s in {stats["wall_s"]:.1f} s '
              f'({100 * (stats["cpu_fraction"] or 0):.1f} % of one core)')

    def finish(self) -> None:
        """The bag completed first at exit (``run_node``), before rclpy's teardown."""
        self.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``recorder``."""
    return run_node(Recorder, NAME, args, events_executor=True)


if __name__ == '__main__':
    raise SystemExit(main())
