"""The live Foxglove view: the stack's topics forwarded to a Foxglove WebSocket server.

Every topic of ``fusion_nav.bag.topics`` (the map, the scan, odometry, the plans, the local
plan, the ground truth's obstacles and robot footprint as a MarkerArray, TF) is subscribed
raw and forwarded as it came: CDR with its ``ros2msg`` schema, which the Foxglove app decodes
itself. Latched topics (the map, the plans, the static TF, ...) are sent again to a client
that subscribes later, so it sees the map at once. Without tf2_msgs (the PyPI wheels) ``/tf``
and ``/tf_static`` are derived from ``/odom`` as the recorder does. The ground truth is also
sent as a Foxglove scene on ``/scene`` (the obstacles and the robot's footprint as boxes and
cylinders). The launcher runs it in
its own process (``--foxglove [PORT]``, ``--foxglove-host``); ``python -m
fusion_nav.nodes.foxglove_bridge --ros-args -p port:=8765`` runs it as a node.
"""
from __future__ import annotations

import threading

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from fusion_nav.bag.cdr import read_odometry, tf_message
from fusion_nav.bag.topics import TOPICS, absolute
from fusion_nav.core.errors import RecordingError
from fusion_nav.core.sim.frames import Frames, dynamic_transforms, static_transforms
from fusion_nav.nodes.raw_topics import message_class, subscription_qos
from fusion_nav.viewer import DEFAULT_PORT, check_port, scene_update

NAME = 'foxglove_bridge'
PARAMS = {
    'host': ('127.0.0.1', 'address the WebSocket server listens on (0.0.0.0: every interface)'),
    'port': (DEFAULT_PORT, 'WebSocket port (ws://host:port in the Foxglove app)'),
    'map_frame': ('map', 'global frame of the derived TF (without tf2_msgs)'),
    'scan_frame': ('base_scan', 'lidar frame of the derived static TF (without tf2_msgs)'),
}


class Latch:
    """The server's listener: the last message of every latched channel, sent again to a
    client that subscribes later (from a thread, a moment after the subscription)."""

    def __init__(self) -> None:
        self.last: dict[int, tuple[object, bytes, int]] = {}
        self._pending: set[int] = set()
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._resend, name='foxglove_latch', daemon=True)
        self._thread.start()

    def keep(self, channel, data: bytes, t_ns: int) -> None:
        with self._lock:
            self.last[channel.id()] = (channel, data, t_ns)

    def on_subscribe(self, client, channel) -> None:  # noqa: ARG002 - ServerListener API
        with self._lock:
            self._pending.add(channel.id)
        self._wake.set()

    def _resend(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            self._stop.wait(0.05)              # let the server finish the subscription
            with self._lock:
                ids, self._pending = self._pending, set()
                entries = [self.last[i] for i in ids if i in self.last]
            for channel, data, t_ns in entries:
                channel.log(data, log_time=t_ns)

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)


def start_server(host: str = '127.0.0.1', port: int = DEFAULT_PORT):
    """(server, latch): a Foxglove WebSocket server on host:port; RecordingError when the
    port is taken or the address cannot be used."""
    check_port(host, port)
    import foxglove
    latch = Latch()
    try:
        server = foxglove.start_server(name='fusion_nav', host=host, port=int(port),
                                       server_listener=latch)
    except Exception as exc:  # noqa: BLE001 - the SDK raises its own runtime errors
        latch.stop()
        raise RecordingError(f'Foxglove view: cannot listen on {host}:{port}: {exc}') from None
    return server, latch


class FoxgloveBridge(Node):
    """Raw subscriptions -> Foxglove channels (CDR, ros2msg schemas)."""

    def __init__(self, server=None, latch: Latch | None = None, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        for name, (default, text) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        p = {name: self.get_parameter(name).value for name in PARAMS}
        self._own_server = server is None
        if server is None:
            from fusion_nav.core.errors import ConfigError
            try:
                server, latch = start_server(p['host'], p['port'])
            except RecordingError as exc:
                raise ConfigError(str(exc)) from None
        self.server, self.latch = server, latch
        self.map_frame, self.scan_frame = p['map_frame'], p['scan_frame']
        import foxglove
        import foxglove.channels

        from fusion_nav.bag.writer import typestore
        ts = typestore()
        ns = self.get_namespace()
        self.channels = {}
        self.latched = {t.name for t in TOPICS if t.qos.transient_local}
        self.derive_tf = False
        self.forwarded = {t.name: 0 for t in TOPICS}
        for topic in TOPICS:
            msgdef, _ = ts.generate_msgdef(topic.msgtype, ros_version=2)
            self.channels[topic.name] = foxglove.Channel(
                absolute(topic.name, ns), message_encoding='cdr',
                schema=foxglove.Schema(name=topic.msgtype, encoding='ros2msg',
                                       data=msgdef.encode()))
            cls = message_class(topic.msgtype)
            if cls is None:
                self.derive_tf = self.derive_tf or topic.name in ('tf', 'tf_static')
                continue
            self.create_subscription(cls, topic.name, self._callback(topic.name),
                                     subscription_qos(topic.qos, 10), raw=True)
        self.scene = foxglove.channels.SceneUpdateChannel(absolute('scene', ns))
        self._ts = ts
        self._frames = None
        self.get_logger().info(f'Foxglove view on ws://{p["host"]}:{p["port"]} (open it in the '
                               f'Foxglove app: Open connection -> Foxglove WebSocket)')

    def _send(self, name: str, data: bytes, t_ns: int) -> None:
        channel = self.channels[name]
        channel.log(data, log_time=t_ns)
        self.forwarded[name] += 1
        if name in self.latched and self.latch is not None:
            self.latch.keep(channel, data, t_ns)

    def _callback(self, name: str):
        clock = self.get_clock()

        def on_message(data: bytes) -> None:
            t_ns = clock.now().nanoseconds
            self._send(name, data, t_ns)
            if self.derive_tf and name == 'odom':
                self._send_tf(data, t_ns)
            elif name == 'sim/obstacles':
                markers = self._ts.deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray')
                self.scene.log(scene_update(markers), log_time=t_ns)
        return on_message

    def _send_tf(self, data: bytes, t_ns: int) -> None:
        stamp_ns, odom_frame, base_frame, pose = read_odometry(data)
        if self._frames is None or self._frames[0] != (odom_frame, base_frame):
            self._frames = ((odom_frame, base_frame),
                            Frames(self.map_frame, odom_frame, base_frame, self.scan_frame))
            self._send('tf_static', tf_message(static_transforms(self._frames[1]), stamp_ns),
                       t_ns)
        self._send('tf', tf_message(dynamic_transforms(self._frames[1], pose), stamp_ns), t_ns)

    def destroy_node(self) -> None:
        if self._own_server:
            self.latch.stop()
            self.server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``foxglove_bridge``."""
    from fusion_nav.nodes import run_node
    return run_node(FoxgloveBridge, NAME, args, events_executor=True)


if __name__ == '__main__':
    raise SystemExit(main())
