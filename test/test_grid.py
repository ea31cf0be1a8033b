"""GridMap: validation, world <-> cell conversion and inflation."""
import numpy as np
import pytest

from fusion_nav.core import ConfigError, GridMap


def make_grid(h=10, w=12, res=0.5, origin=(-1.0, 2.0, 0.0)):
    return GridMap(np.zeros((h, w), np.int8), res, origin)


def test_cell_centres_round_trip():
    g = make_grid()
    cells = np.array([[0, 0], [11, 9], [3, 7]])
    xy = g.cell_to_world(cells)
    np.testing.assert_allclose(xy[0], (-0.75, 2.25))
    np.testing.assert_array_equal(g.world_to_cell(xy), cells)


def test_world_to_cell_floors_and_bounds():
    g = make_grid()
    cells = g.world_to_cell([[-1.01, 2.0], [4.99, 6.99], [5.0, 2.0]])
    np.testing.assert_array_equal(cells, [[-1, 0], [11, 9], [12, 0]])
    np.testing.assert_array_equal(g.in_bounds(cells), [False, True, False])


def test_rotated_origin_round_trip():
    g = make_grid(origin=(1.0, 1.0, np.pi / 2))
    # With a 90 degree origin yaw the map's +x axis points along world +y.
    np.testing.assert_allclose(g.cell_to_world([0, 0]), (1.0 - 0.25, 1.25), atol=1e-12)
    pts = g.cell_to_world([[2, 3], [5, 1]])
    np.testing.assert_array_equal(g.world_to_cell(pts), [[2, 3], [5, 1]])


@pytest.mark.parametrize('kwargs, field', [
    (dict(resolution=0.0), 'resolution'),
    (dict(resolution=float('nan')), 'resolution'),
    (dict(origin=(0.0, float('inf'), 0.0)), 'origin'),
    (dict(origin=(0.0, 0.0)), 'origin'),
])
def test_invalid_geometry_names_the_field(kwargs, field):
    args = dict(data=np.zeros((3, 3), np.int8), resolution=1.0, origin=(0.0, 0.0, 0.0))
    args.update(kwargs)
    with pytest.raises(ConfigError, match=field):
        GridMap(**args)


def test_invalid_values_rejected():
    with pytest.raises(ConfigError):
        GridMap(np.full((3, 3), 50, np.int8), 1.0)
    with pytest.raises(ConfigError):
        GridMap(np.zeros((0, 3), np.int8), 1.0)


def test_data_is_read_only():
    g = make_grid()
    with pytest.raises(ValueError):
        g.data[0, 0] = 100


def test_inflation_blocks_centres_within_radius():
    data = np.zeros((21, 21), np.int8)
    data[10, 10] = 100
    g = GridMap(data, 0.1)
    blocked = g.blocked_mask(robot_radius=0.3)
    jj, ii = np.nonzero(blocked)
    dist = np.hypot(ii - 10, jj - 10) * 0.1
    assert dist.max() <= 0.3 + 1e-9
    # every cell within the radius is blocked, and only those
    all_j, all_i = np.indices(data.shape)
    expected = np.hypot(all_i - 10, all_j - 10) * 0.1 <= 0.3 + 1e-9
    np.testing.assert_array_equal(blocked, expected)


def test_unknown_policy():
    data = np.zeros((5, 5), np.int8)
    data[2, 2] = -1
    g = GridMap(data, 1.0)
    assert g.blocked_mask()[2, 2]
    assert not g.blocked_mask(allow_unknown=True)[2, 2]
    # unknown cells are not inflated
    assert g.blocked_mask(robot_radius=1.5).sum() == 1


def test_bad_radius():
    with pytest.raises(ConfigError, match='robot_radius'):
        make_grid().blocked_mask(robot_radius=-1.0)
