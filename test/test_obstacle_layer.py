"""The global planner's obstacle layer (fusion_nav.core.navigation.obstacle_layer): ROS-free."""
from __future__ import annotations

import math

from grid_oracles import exact_ranges
import numpy as np
import pytest

from fusion_nav.core.maps.grid import GridMap
from fusion_nav.core.navigation.config import ObstacleLayerConfig


def test_obstacle_layer_marks_hits_and_clears_along_beams():
    from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
    data = np.zeros((20, 20), np.int8)
    data[:, 19] = 100                                  # a static wall at x = 19
    layer = ObstacleLayer(GridMap(data, 1.0, (-0.5, -0.5, 0.0)),
                          ObstacleLayerConfig(mark_range=15.0, clear_range=15.0))
    pose = (2.0, 10.0, 0.0)
    angles = np.array([0.0, np.pi / 2])
    new = layer.update(0.0, pose, [5.5, np.inf], angles, 0.1, 15.0)   # a return at x = 7.5 ahead
    # nudged into the cell behind the edge
    np.testing.assert_allclose(new, [[8.0, 10.0]])
    assert layer.combined().data[10, 8] == 100
    # not new again
    assert layer.update(0.0, pose, [5.5, np.inf], angles, 0.1, 15.0).shape == (0, 2)
    # the obstacle went away: a longer beam clears it; static walls are never marked nor cleared
    assert layer.update(0.0, pose, [16.5, np.inf], angles, 0.1, 17.0).shape == (0, 2)
    assert not layer.marked.any()
    assert layer.combined().data[10, 19] == 100


def test_obstacle_layer_blocked_matches_full_inflation():
    from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
    rng = np.random.default_rng(5)
    data = np.where(rng.random((40, 50)) < 0.05, 100, 0).astype(np.int8)
    data[3, 4] = -1
    grid = GridMap(data, 0.1, (0.0, 0.0, 0.0))
    layer = ObstacleLayer(grid)
    layer.marked[20, 30] = layer.marked[21, 30] = layer.marked[5, 45] = True
    for radius, unknown in ((0.0, False), (0.25, False), (0.35, True)):
        expected = layer.combined().blocked_mask(radius, unknown)
        np.testing.assert_array_equal(layer.blocked(radius, unknown), expected)


def test_pose_at_matches_stamps_and_interpolates_gaps():
    from fusion_nav.core.navigation.obstacle_layer import pose_at
    poses = [(0.0, (0.0, 0.0, 3.0)), (0.1, (1.0, 0.0, -3.0)), (2.0, (5.0, 5.0, 0.0))]
    np.testing.assert_allclose(pose_at(poses, 0.1), [1.0, 0.0, -3.0])
    mid = pose_at(poses, 0.05)                        # yaw interpolated across +-pi
    assert mid[0] == pytest.approx(0.5) and math.cos(mid[2]) == pytest.approx(-1.0, abs=1e-3)
    assert pose_at(poses, 1.0) is None                # the poses around it are 1.9 s apart
    assert pose_at(poses, 2.5) is None                # no newer pose yet
    assert pose_at([], 0.0) is None


def test_obstacle_layer_never_marks_the_robots_own_cell():
    from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
    layer = ObstacleLayer(GridMap(np.zeros((10, 10), np.int8), 1.0, (-0.5, -0.5, 0.0)),
                          ObstacleLayerConfig(footprint_radius=0.0))
    pose = (4.6, 5.0, 0.0)
    # a return 0.25 m ahead lands (nudged 0.2 cell along the beam) in the robot's own 1 m
    # cell; one 2 m to the side does not
    layer.update(0.0, pose, [0.25, 2.0], np.array([0.0, np.pi / 2]), 0.1, 12.0)
    assert not layer.marked[5, 5]
    assert layer.marked[7, 5]
    assert not layer.blocked(0.25)[5, 5]


@pytest.mark.parametrize('skip', [True, False])
def test_a_moving_disc_leaves_no_marks_a_still_box_does(skip):
    """A disc crossing 2.5 m ahead of a still robot at 0.5 m/s and a still box: with
    skip_moving the layer ends with marks only on the box (the disc is tracked as moving) and
    forgets a mark under the disc; without, the disc's last position is marked too."""
    from fusion_nav.core.navigation.obstacle_layer import ObstacleLayer
    grid = GridMap(np.zeros((120, 120), np.int8), 0.05, (-3.0, -3.0, 0.0))
    layer = ObstacleLayer(grid, ObstacleLayerConfig(skip_moving=skip))
    angles = -math.pi + np.arange(360) * 2.0 * math.pi / 360
    box = (-2.0, -0.4, -1.6, 0.4)
    for k in range(21):
        t = 0.1 * k
        disc = (2.5, -1.5 + 0.5 * t, 0.3)
        layer.update(t, (0.0, 0.0, 0.0), exact_ranges((0.0, 0.0), angles, [disc], [box]), angles,
                     0.05, 6.0)
    pts = layer.marked_points()
    on_box = (pts[:, 0] >= box[0] - 0.1) & (pts[:, 0] <= box[2] + 0.1) \
        & (np.abs(pts[:, 1]) <= 0.5)
    assert on_box.sum() >= 10
    near_disc = np.hypot(pts[:, 0] - disc[0], pts[:, 1] - disc[1]) <= disc[2] + 0.1
    assert (near_disc.sum() == 0) if skip else (near_disc.sum() >= 5)
    assert skip == (len(pts) == on_box.sum())
    # a mark inside the disc, where no beam reaches: forgotten under a moving track only
    disc = (2.5, -1.5 + 0.5 * 2.1, 0.3)
    ij = grid.world_to_cell(np.array(disc[:2]))
    layer.marked[int(ij[1]), int(ij[0])] = True
    layer.seen[int(ij[1]), int(ij[0])] = 2.0
    layer.update(2.1, (0.0, 0.0, 0.0), exact_ranges((0.0, 0.0), angles, [disc], [box]), angles,
                 0.05, 6.0)
    assert layer.marked[int(ij[1]), int(ij[0])] == (not skip)
