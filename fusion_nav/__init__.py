"""fusion_nav: adaptive A* global planning fused with an improved DWA (ROS 2 Jazzy).

The algorithms and the simulator live in :mod:`fusion_nav.core` (no ROS imports);
:mod:`fusion_nav.nodes` holds the thin rclpy wrappers.
"""

__version__ = '0.1.0'
