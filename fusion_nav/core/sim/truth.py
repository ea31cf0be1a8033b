"""The simulator's ground truth as drawable shapes: what sim_base publishes as a MarkerArray
on ``sim/obstacles`` and what the recordings and the Foxglove view show."""
from __future__ import annotations

from typing import NamedTuple

CUBE, CYLINDER = 1, 3                      # visualization_msgs/Marker types
UNKNOWN_RGBA = (0.9, 0.5, 0.1, 0.9)
MOVING_RGBA = (0.8, 0.1, 0.1, 0.9)
ROBOT_RGBA = (0.1, 0.4, 0.9, 0.8)
HEIGHT = 0.5                               # [m] drawn height of every shape


class Shape(NamedTuple):
    ns: str
    id: int
    type: int                              # CUBE | CYLINDER
    x: float
    y: float
    size_x: float
    size_y: float
    rgba: tuple[float, float, float, float]


def ground_truth_shapes(world, robots) -> list[Shape]:
    """Unknown boxes and discs, moving discs (now) and the footprints of ``robots``, an
    iterable of robot discs (x, y, radius)."""
    out = []
    for k, (x0, y0, x1, y1) in enumerate(world.box_array):
        out.append(Shape('unknown', k, CUBE, (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0,
                         UNKNOWN_RGBA))
    for k, (x, y, r) in enumerate(world.circle_array):
        out.append(Shape('unknown', 1000 + k, CYLINDER, x, y, 2 * r, 2 * r, UNKNOWN_RGBA))
    for k, (x, y, r) in enumerate(world.moving_circles()):
        out.append(Shape('moving', k, CYLINDER, x, y, 2 * r, 2 * r, MOVING_RGBA))
    for k, (x, y, r) in enumerate(robots):
        out.append(Shape('robot', k, CYLINDER, x, y, 2 * r, 2 * r, ROBOT_RGBA))
    return [s._replace(x=float(s.x), y=float(s.y), size_x=float(s.size_x),
                       size_y=float(s.size_y)) for s in out]
