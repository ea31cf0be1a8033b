"""The occupancy grid model shared by the planners, the DWA and the simulator.

Conventions follow nav_msgs/OccupancyGrid: ``data[row, col]`` with row 0 at the map origin
(the smallest y), values 0 (free), 100 (occupied) and -1 (unknown). A cell ``(i, j)`` is
``(column, row)``; its centre in the world is ``origin + (i + 0.5, j + 0.5) * resolution``
(rotated by the origin yaw, which map_server allows and which is almost always 0).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..errors import ConfigError

FREE = 0
OCCUPIED = 100
UNKNOWN = -1
# Sane bounds on a map's geometry: 0.1 mm to 1 km cells, an origin within 10,000 km.
MIN_RESOLUTION, MAX_RESOLUTION = 1e-4, 1e3
MAX_COORDINATE = 1e7


@dataclass(frozen=True, eq=False)
class GridMap:
    """An occupancy grid: ``data`` (H, W) int8 of 0/100/-1, ``resolution`` [m/cell],
    ``origin`` (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0)."""

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.size == 0:
            raise ConfigError(f'grid data must be a non-empty 2-D array, got shape {data.shape}')
        if not np.isin(data, (FREE, OCCUPIED, UNKNOWN)).all():
            raise ConfigError('grid data may hold only 0 (free), 100 (occupied) and -1 (unknown)')
        res = float(self.resolution)
        if not (MIN_RESOLUTION <= res <= MAX_RESOLUTION):
            raise ConfigError(f'resolution must be {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} '
                              f'[m/cell], got {self.resolution!r}')
        origin = tuple(float(v) for v in self.origin)
        if len(origin) != 3 or not all(np.isfinite(origin)) \
                or max(abs(origin[0]), abs(origin[1])) > MAX_COORDINATE:
            raise ConfigError(f'origin must be three finite numbers [x, y, yaw], |x|, |y| <= '
                              f'{MAX_COORDINATE:g} m, got {self.origin!r}')
        data = np.ascontiguousarray(data, dtype=np.int8)
        data.setflags(write=False)
        object.__setattr__(self, 'data', data)
        object.__setattr__(self, 'resolution', res)
        object.__setattr__(self, 'origin', origin)

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the map [m]."""
        return self.width * self.resolution, self.height * self.resolution

    def to_map_frame(self, xy) -> np.ndarray:
        """World points (..., 2) [m] to the map frame (..., 2) [m]: relative to the origin,
        rotated by -yaw, so that cell (i, j) spans [i, i+1) x [j, j+1) times the resolution."""
        ox, oy, yaw = self.origin
        d = np.asarray(xy, dtype=float) - (ox, oy)
        if yaw == 0.0:
            return d
        c, s = np.cos(yaw), np.sin(yaw)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def world_to_cell(self, xy) -> np.ndarray:
        """World points (..., 2) [m] to integer cells (..., 2) as (col i, row j); no bounds
        check."""
        return np.floor(self.to_map_frame(xy) / self.resolution).astype(np.int64)

    def cell_to_world(self, ij) -> np.ndarray:
        """Cells (..., 2) as (col i, row j) to the world coordinates of their centres [m]."""
        local = (np.asarray(ij, dtype=float) + 0.5) * self.resolution
        ox, oy, yaw = self.origin
        if yaw != 0.0:
            c, s = np.cos(yaw), np.sin(yaw)
            local = np.stack([c * local[..., 0] - s * local[..., 1],
                              s * local[..., 0] + c * local[..., 1]], axis=-1)
        return local + (ox, oy)

    def in_bounds(self, ij) -> np.ndarray:
        """True where cells (..., 2) lie inside the grid."""
        ij = np.asarray(ij)
        return ((ij[..., 0] >= 0) & (ij[..., 0] < self.width)
                & (ij[..., 1] >= 0) & (ij[..., 1] < self.height))

    def contains(self, xy) -> np.ndarray:
        """True where world points (..., 2) lie on the map."""
        return self.in_bounds(self.world_to_cell(xy))

    def occupied_mask(self) -> np.ndarray:
        return self.data == OCCUPIED

    def blocked_mask(self, robot_radius: float = 0.0, allow_unknown: bool = False) -> np.ndarray:
        """Cells a robot of ``robot_radius`` [m] may not have its centre in.

        Occupied cells are inflated: a cell is blocked when its centre lies within
        ``robot_radius`` of an occupied cell's centre (Euclidean distance transform).
        Unknown cells are blocked unless ``allow_unknown``; they are not inflated.
        """
        if not np.isfinite(robot_radius) or robot_radius < 0.0:
            raise ConfigError(f'robot_radius must be a finite number >= 0, got {robot_radius!r}')
        occupied = self.occupied_mask()
        blocked = occupied.copy()
        if robot_radius > 0.0 and occupied.any():
            dist = ndimage.distance_transform_edt(~occupied, sampling=self.resolution)
            blocked |= dist <= robot_radius + 1e-9
        if not allow_unknown:
            blocked |= self.data == UNKNOWN
        return blocked

    def obstacle_distance(self) -> np.ndarray:
        """Distance [m] from each cell centre to the nearest occupied cell centre (inf if none)."""
        occupied = self.occupied_mask()
        if not occupied.any():
            return np.full(self.data.shape, np.inf)
        return ndimage.distance_transform_edt(~occupied, sampling=self.resolution)

    def with_data(self, data: np.ndarray) -> 'GridMap':
        """A copy of this map's geometry with other cell values."""
        return GridMap(data, self.resolution, self.origin, self.source)
