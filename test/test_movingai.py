"""MovingAI .map/.scen parsing, and A* optimality against the benchmark's optimal lengths."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fusion_nav.core import GridMap, MapError
from fusion_nav.core.maps.movingai import (
    load_movingai_map,
    load_scenarios,
    scen_to_cells,
    scen_to_world,
    scenario_endpoints,
)

SHARED = Path(__file__).resolve().parents[1].parent / 'shared'
MOVINGAI = SHARED / 'benchmarks' / 'movingai'
MAPS = ['arena', 'Berlin_1_256', 'maze512-1-0', 'random512-25-0']


def need_shared() -> None:
    if not MOVINGAI.is_dir():
        pytest.skip(f'MovingAI benchmark files not found at {MOVINGAI} '
                    '(they live beside the repository only in the project workspace)')


SMALL = 'type octile\nheight 3\nwidth 4\nmap\n.@GS\nOTW.\n....\n'


def test_small_map_characters_and_flip(tmp_path):
    path = tmp_path / 'small.map'
    path.write_text(SMALL)
    grid = load_movingai_map(path)
    assert isinstance(grid, GridMap)
    assert grid.data.shape == (3, 4) and grid.resolution == 1.0 and grid.origin == (0.0, 0.0, 0.0)
    # MovingAI row 0 (top) is the last grid row
    assert grid.data[2].tolist() == [0, 100, 0, 0]
    assert grid.data[1].tolist() == [100, 100, 100, 0]
    assert grid.data[0].tolist() == [0, 0, 0, 0]
    # MovingAI (x=1, y=0) is '@': grid cell (1, 2), centre (1.5, 2.5)
    assert scen_to_cells(3, [1], [0]).tolist() == [[1, 2]]
    np.testing.assert_allclose(scen_to_world(grid, [1, 3], [0, 2]), [[1.5, 2.5], [3.5, 0.5]])
    i, j = grid.world_to_cell(np.array([1.5, 2.5]))
    assert grid.data[j, i] == 100


def test_crlf_and_missing_final_newline(tmp_path):
    lf, crlf = tmp_path / 'lf.map', tmp_path / 'crlf.map'
    lf.write_text(SMALL)
    crlf.write_bytes(SMALL.rstrip('\n').replace('\n', '\r\n').encode())
    np.testing.assert_array_equal(load_movingai_map(lf).data, load_movingai_map(crlf).data)


@pytest.mark.parametrize('text, hint', [
    ('type octile\nheight 3\nwidth 4\n.@GS\nOTW.\n....\n', 'map'),
    ('type octile\nheight x\nwidth 4\nmap\n.@GS\nOTW.\n....\n', 'height'),
    ('type octile\nwidth 4\nmap\n.@GS\nOTW.\n....\n', 'height'),
    ('type octile\nheight 3\nwidth 0\nmap\n', 'width'),
    ('type octile\nheight 3\nwidth 4\nmap\n.@GS\nOTW.\n', 'height'),
    ('type octile\nheight 3\nwidth 4\nmap\n.@GS\nOTW\n....\n', 'width'),
    ('type octile\nheight 3\nwidth 4\nmap\n.@GS\nOTX.\n....\n', "'X'"),
    ('type hex\nheight 3\nwidth 4\nmap\n.@GS\nOTW.\n....\n', 'type'),
])
def test_malformed_maps(tmp_path, text, hint):
    path = tmp_path / 'bad.map'
    path.write_text(text)
    with pytest.raises(MapError, match=hint) as info:
        load_movingai_map(path)
    assert str(path) in str(info.value)


def test_missing_files(tmp_path):
    with pytest.raises(MapError, match='not found'):
        load_movingai_map(tmp_path / 'none.map')
    with pytest.raises(MapError, match='not found'):
        load_scenarios(tmp_path / 'none.map.scen')


def test_scenarios_parse(tmp_path):
    path = tmp_path / 's.scen'
    path.write_text('version 1\n0\tmaps/x.map\t4\t3\t0\t0\t3\t2\t3.82842712\n\n'
                    '1 maps/x.map 4 3 3 2 0 0 3.82842712\n')
    scen = load_scenarios(path)
    assert len(scen) == 2 and scen['bucket'].tolist() == [0, 1]
    assert scen['map'][0] == 'maps/x.map'
    assert scen['start_x'].tolist() == [0, 3] and scen['goal_y'].tolist() == [2, 0]
    assert scen['optimal_length'][1] == pytest.approx(2 * math.sqrt(2) + 1, abs=1e-6)
    small = tmp_path / 'x.map'
    small.write_text(SMALL)
    start, goal = scenario_endpoints(load_movingai_map(small), scen)
    np.testing.assert_allclose(start, [[0.5, 2.5], [3.5, 0.5]])
    np.testing.assert_allclose(goal, [[3.5, 0.5], [0.5, 2.5]])
    other = tmp_path / 'y.map'
    other.write_text('type octile\nheight 1\nwidth 1\nmap\n.\n')
    with pytest.raises(MapError, match='another size'):
        scenario_endpoints(load_movingai_map(other), scen)


@pytest.mark.parametrize('text, hint', [
    ('version 1\n0 m.map 4 3 0 0 3 2\n', '9 fields'),
    ('version 1\n0 m.map 4 3 0 0 3 x 1.0\n', 'non-numeric'),
    ('version 1\n0 m.map 4 3 0 0 4 2 1.0\n', 'outside'),
    ('version 1\n0 m.map 4 3 0 0 3 2 nan\n', 'optimal_length'),
    ('version 1\n\n', 'no scenarios'),
])
def test_malformed_scenarios(tmp_path, text, hint):
    path = tmp_path / 'bad.scen'
    path.write_text(text)
    with pytest.raises(MapError, match=hint):
        load_scenarios(path)


@pytest.mark.parametrize('name', MAPS)
def test_shared_maps_parse(name):
    need_shared()
    path = MOVINGAI / f'{name}.map'
    lines = path.read_bytes().decode().splitlines()
    h, w = int(lines[1].split()[1]), int(lines[2].split()[1])
    body = lines[4:4 + h]
    blocked_chars = sum(row.count(c) for row in body for c in '@OTW')
    grid = load_movingai_map(path)
    assert grid.data.shape == (h, w)
    assert int((grid.data == 100).sum()) == blocked_chars
    assert int((grid.data == 0).sum()) == h * w - blocked_chars
    # spot-check the flip on the first blocked character of the top row that has one
    y = next(r for r, row in enumerate(body) if '@' in row or 'T' in row)
    x = max(body[y].find('@'), body[y].find('T'))
    assert grid.data[h - 1 - y, x] == 100
    scen = load_scenarios(MOVINGAI / f'{name}.map.scen')
    assert (scen['width'] == w).all() and (scen['height'] == h).all()
    start, goal = scenario_endpoints(grid, scen)
    for pts in (start, goal):
        ij = grid.world_to_cell(pts)
        assert (grid.data[ij[:, 1], ij[:, 0]] == 0).all()     # every endpoint is passable


def sample(scen: np.ndarray, count: int) -> np.ndarray:
    """Scenarios evenly spread over the buckets, always including the longest ones."""
    idx = np.unique(np.r_[np.linspace(0, len(scen) - 1, count).astype(int), len(scen) - 2])
    return scen[idx]


def check_connected_and_free(grid: GridMap, raw_path: np.ndarray) -> None:
    ij = grid.world_to_cell(raw_path)
    steps = np.abs(np.diff(ij, axis=0))
    assert (steps.max(axis=1) == 1).all(), 'raw path is not 8-connected'
    assert (grid.data[ij[:, 1], ij[:, 0]] == 0).all(), 'raw path crosses a blocked cell'
    diag = ij[:-1][(steps == 1).all(axis=1)], ij[1:][(steps == 1).all(axis=1)]
    assert (grid.data[diag[0][:, 1], diag[1][:, 0]] == 0).all(), 'corner cut'
    assert (grid.data[diag[1][:, 1], diag[0][:, 0]] == 0).all(), 'corner cut'


@pytest.mark.parametrize('name, count', [('arena', 16), ('Berlin_1_256', 14),
                                         ('maze512-1-0', 10), ('random512-25-0', 14)])
def test_traditional_astar_is_optimal_on_benchmark_scenarios(name, count):
    need_shared()
    from fusion_nav.core import plan_path
    grid = load_movingai_map(MOVINGAI / f'{name}.map')
    scen = sample(load_scenarios(MOVINGAI / f'{name}.map.scen'), count)
    starts, goals = scenario_endpoints(grid, scen)
    blocked = grid.blocked_mask()
    for s, g, row in zip(starts, goals, scen):
        res = plan_path(grid, s, g, algorithm='astar', corner_cutting=False, postprocess=False,
                        blocked=blocked)
        optimal = float(row['optimal_length'])
        assert res.raw_length_m == pytest.approx(optimal, rel=1e-5, abs=1e-3), (
            f'{name} bucket {row["bucket"]}: {res.raw_length_m} vs optimal {optimal}')
        np.testing.assert_allclose(res.raw_path[0], s)
        np.testing.assert_allclose(res.raw_path[-1], g)
        check_connected_and_free(grid, res.raw_path)
