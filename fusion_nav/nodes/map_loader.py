"""map_loader: a Nav2-style map server.

Loads a Nav2 map YAML (``yaml_filename``) with ``core.load_map``, publishes it as
nav_msgs/OccupancyGrid on ``/map`` (reliable, transient-local, depth 1: a node started later
still gets it), serves nav_msgs/srv/GetMap on ``service_name`` (Nav2: ``/map_server/map``)
and reloads the map when ``yaml_filename`` is set at run time (``ros2 param set``); a bad
new file is refused and the old map stays. A missing or malformed map at start-up: one error
line and exit status 1.
"""
from __future__ import annotations

from nav_msgs.srv import GetMap
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from fusion_nav.core.errors import FusionNavError, MapError
from fusion_nav.core.maps.map_io import load_map
from fusion_nav.nodes import resolve_data_file, run_node
from fusion_nav.nodes.convert import grid_to_occupancy_grid
from fusion_nav.nodes.qos import MAP_QOS

NAME = 'map_loader'


class MapLoader(Node):
    """Publishes a map file on /map (latched) and serves it through GetMap."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        self.declare_parameter('yaml_filename', '', ParameterDescriptor(
            description='Nav2 map YAML to load; set at run time to reload'))
        self.declare_parameter('frame_id', 'map', ParameterDescriptor(
            description='frame of the published map'))
        self.declare_parameter('topic_name', 'map', ParameterDescriptor(
            description='topic of the latched OccupancyGrid', read_only=True))
        self.declare_parameter('service_name', 'map_server/map', ParameterDescriptor(
            description='nav_msgs/srv/GetMap service', read_only=True))
        self._frame = self.get_parameter('frame_id').value
        self._msg = self._load(self.get_parameter('yaml_filename').value)
        self._pub = self.create_publisher(type(self._msg), self.get_parameter('topic_name').value,
                                          MAP_QOS)
        self._srv = self.create_service(GetMap, self.get_parameter('service_name').value,
                                        self._on_get_map)
        self._pending = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._publish()

    def _load(self, path: str):
        """Load ``path`` and convert it; raises MapError with a clear message."""
        if not path:
            raise MapError('parameter yaml_filename is empty: give a Nav2 map YAML '
                           '(-p yaml_filename:=maps/paper_30x30.yaml)')
        grid = load_map(resolve_data_file(path))
        return grid_to_occupancy_grid(grid, self.get_clock().now().to_msg(), self._frame)

    def _publish(self) -> None:
        self._msg.header.stamp = self.get_clock().now().to_msg()
        self._pub.publish(self._msg)
        info = self._msg.info
        self.get_logger().info(
            f'published map {info.width} x {info.height} cells at {info.resolution:g} m '
            f'(origin {info.origin.position.x:g}, {info.origin.position.y:g}) on '
            f'{self._pub.topic_name}')

    def _on_get_map(self, request: GetMap.Request, response: GetMap.Response) -> GetMap.Response:
        response.map = self._msg
        return response

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate a new yaml_filename by loading it; the old map stays if it fails."""
        for p in params:
            if p.name == 'yaml_filename':
                try:
                    self._pending = self._load(p.value)
                except FusionNavError as exc:
                    self.get_logger().error(f'map not reloaded: {exc}')
                    return SetParametersResult(successful=False, reason=str(exc))
            elif p.name == 'frame_id':
                return SetParametersResult(successful=False,
                                           reason='frame_id is read-only at run time')
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        if self._pending is not None:
            self._msg, self._pending = self._pending, None
            self._publish()


def main(args: list[str] | None = None) -> int:
    """Entry point ``map_loader``."""
    return run_node(MapLoader, NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
