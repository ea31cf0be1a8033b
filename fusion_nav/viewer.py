"""What the launcher checks before it starts a live Foxglove view (no rclpy needed)."""
from __future__ import annotations

import socket

from fusion_nav.core.errors import RecordingError

DEFAULT_PORT = 8765


def check_port(host: str, port: int) -> None:
    """RecordingError (one clear line) when ``host:port`` cannot be listened on: taken by
    another program, or an address this machine does not have."""
    if not 0 < int(port) < 65536:
        raise RecordingError(f'Foxglove view: port {port} is not in 1..65535')
    try:
        family = socket.AF_INET6 if ':' in host else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.bind((host, int(port)))
    except OSError as exc:
        raise RecordingError(f'Foxglove view: cannot listen on {host}:{port}: '
                             f'{exc.strerror or exc}') from None


def scene_update(markers) -> 'object':
    """The ground truth (a visualization_msgs/MarkerArray of ``sim/obstacles``, decoded) as a
    foxglove.SceneUpdate: one entity per marker namespace (unknown, moving, robot) with its
    boxes and discs, in the markers' frame."""
    from foxglove.messages import (
        Color,
        CubePrimitive,
        CylinderPrimitive,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Timestamp,
        Vector3,
    )

    from fusion_nav.core.sim.truth import CUBE
    groups: dict[str, dict] = {}
    for m in markers.markers:
        g = groups.setdefault(m.ns, {'frame': m.header.frame_id, 'stamp': m.header.stamp,
                                     'cubes': [], 'cylinders': []})
        q = m.pose.orientation
        prim = dict(pose=Pose(position=Vector3(x=m.pose.position.x, y=m.pose.position.y,
                                               z=m.scale.z / 2),
                              orientation=Quaternion(x=q.x, y=q.y, z=q.z, w=q.w)),
                    size=Vector3(x=m.scale.x, y=m.scale.y, z=m.scale.z),
                    color=Color(r=m.color.r, g=m.color.g, b=m.color.b, a=m.color.a))
        if m.type == CUBE:
            g['cubes'].append(CubePrimitive(**prim))
        else:
            g['cylinders'].append(CylinderPrimitive(bottom_scale=1.0, top_scale=1.0, **prim))
    return SceneUpdate(entities=[
        SceneEntity(timestamp=Timestamp(g['stamp'].sec, g['stamp'].nanosec),
                    frame_id=g['frame'], id=ns, cubes=g['cubes'], cylinders=g['cylinders'])
        for ns, g in groups.items()])
