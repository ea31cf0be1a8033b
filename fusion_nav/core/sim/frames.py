"""The simulated robot's coordinate frames: ``map -> odom -> base_link -> base_scan``.

In simulation odometry is exact, so ``map -> odom`` is the identity and ``odom -> base_link``
is the robot's pose; the lidar sits at the robot centre (``base_link -> base_scan`` is a
static identity). The ROS node (``nodes/tf_publish``), the recordings and the Foxglove view
all take their transforms from here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from fusion_nav.core.errors import ConfigError


@dataclass(frozen=True)
class Frames:
    """Frame names (parameters of sim_base: map_frame, odom_frame, base_frame, scan_frame)."""

    map: str = 'map'
    odom: str = 'odom'
    base: str = 'base_link'
    scan: str = 'base_scan'

    def __post_init__(self) -> None:
        names = (self.map, self.odom, self.base, self.scan)
        for name in names:
            if not name or name.startswith('/') or ' ' in name:
                raise ConfigError(f'frame name {name!r}: must be non-empty, no leading / or '
                                  f'spaces')
        if len(set(names)) != len(names):
            raise ConfigError(f'frame names must differ, got {names}')


class Transform2D(NamedTuple):
    """``child`` in ``parent``: translation (x, y) [m] and yaw [rad]."""

    parent: str
    child: str
    x: float
    y: float
    yaw: float


def dynamic_transforms(frames: Frames, pose) -> list[Transform2D]:
    """``map -> odom`` (identity: exact odometry) and ``odom -> base_link`` (the pose
    (x, y, yaw) in the odometry frame) at one instant."""
    x, y, yaw = (float(v) for v in pose[:3])
    return [Transform2D(frames.map, frames.odom, 0.0, 0.0, 0.0),
            Transform2D(frames.odom, frames.base, x, y, yaw)]


def static_transforms(frames: Frames) -> list[Transform2D]:
    """``base_link -> base_scan``: the lidar at the robot centre."""
    return [Transform2D(frames.base, frames.scan, 0.0, 0.0, 0.0)]
