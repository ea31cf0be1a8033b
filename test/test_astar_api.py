"""The search entry point around the compiled kernels: every algorithm's cost against a
Dijkstra written here, the endpoint and option checks with their messages, the padded mask,
and the landmark tables' checks."""
from __future__ import annotations

import math

from grid_oracles import shortest_length
import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError, NoPathError
from fusion_nav.core.planning.astar import (
    ALGORITHMS,
    astar_search,
    pad_blocked,
    warm_up,
)
from fusion_nav.core.planning.landmarks import build_landmarks


def path_cost(cells: np.ndarray) -> float:
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps) <= 1).all() and (np.abs(steps).sum(axis=1) > 0).all()
    return float(np.hypot(steps[:, 0], steps[:, 1]).sum())


def grid(seed: int, shape=(14, 18), density: float = 0.25) -> np.ndarray:
    blocked = np.random.default_rng(seed).random(shape) < density
    blocked[1, 1] = blocked[-2, -2] = False
    return blocked


@pytest.mark.parametrize('corner_cutting', [False, True])
@pytest.mark.parametrize('algorithm', ALGORITHMS)
def test_every_algorithm_finds_a_valid_path_of_the_cost_it_reports(algorithm, corner_cutting):
    found = 0
    for seed in range(12):
        blocked = grid(seed)
        start, goal = (1, 1), (blocked.shape[1] - 2, blocked.shape[0] - 2)
        best = shortest_length(blocked, start, goal, corner_cutting)
        if not math.isfinite(best):
            with pytest.raises(NoPathError, match=r'no path from cell \(1, 1\) to cell'):
                astar_search(blocked, start, goal, algorithm=algorithm,
                             corner_cutting=corner_cutting)
            continue
        found += 1
        r = astar_search(blocked, start, goal, algorithm=algorithm, heuristic='octile',
                         corner_cutting=corner_cutting, resolution=0.05)
        assert r.cells[0].tolist() == list(start) and r.cells[-1].tolist() == list(goal)
        assert not blocked[r.cells[:, 1], r.cells[:, 0]].any()
        if not corner_cutting:
            d = np.diff(r.cells, axis=0)
            diag = np.flatnonzero((d[:, 0] != 0) & (d[:, 1] != 0))
            a = r.cells[diag]
            assert not blocked[a[:, 1], a[:, 0] + d[diag, 0]].any()
            assert not blocked[a[:, 1] + d[diag, 1], a[:, 0]].any()
        assert r.cost_m == pytest.approx(0.05 * path_cost(r.cells), rel=1e-9)
        if algorithm in ('astar', 'jps', 'alt'):
            assert r.cost_m == pytest.approx(0.05 * best, rel=1e-9)
        else:
            assert r.cost_m >= 0.05 * best - 1e-9
        assert r.expanded >= 1 and r.generated >= 1
    assert found >= 6


def test_the_heuristic_changes_the_search_but_not_the_optimal_cost():
    blocked = grid(3, (30, 30), 0.2)
    runs = {h: astar_search(blocked, (1, 1), (28, 28), heuristic=h) for h in
            ('euclidean', 'octile')}
    assert runs['euclidean'].cost_m == pytest.approx(runs['octile'].cost_m)
    # the octile distance is the tighter bound on an 8-connected grid: fewer cells closed
    assert runs['octile'].expanded < runs['euclidean'].expanded


def test_start_equal_to_goal_and_the_grid_edges():
    blocked = np.zeros((3, 4), dtype=bool)
    r = astar_search(blocked, (3, 2), (3, 2))
    assert r.cells.tolist() == [[3, 2]] and r.cost_m == 0.0
    r = astar_search(blocked, (0, 0), (3, 2), resolution=2.0)
    assert r.cost_m == pytest.approx(2.0 * (2 * math.sqrt(2.0) + 1.0))


@pytest.mark.parametrize('cell, message', [
    ((4, 0), r'start cell \(4, 0\) is outside the 4x3 grid'),
    ((0, 3), r'start cell \(0, 3\) is outside the 4x3 grid'),
    ((-1, 0), r'start cell \(-1, 0\) is outside the 4x3 grid'),
    ((0, -1), r'start cell \(0, -1\) is outside the 4x3 grid'),
    ((1, 2), r'start cell \(1, 2\) is blocked')])
def test_bad_start_cells_are_refused(cell, message):
    blocked = np.zeros((3, 4), dtype=bool)
    blocked[2, 1] = True
    with pytest.raises(ConfigError, match=message):
        astar_search(blocked, cell, (0, 0))
    with pytest.raises(ConfigError, match=message.replace('start', 'goal')):
        astar_search(blocked, (0, 0), cell)


@pytest.mark.parametrize('kwargs, message', [
    ({'algorithm': 'dijkstra'}, r"algorithm must be one of .*'alt'\), got 'dijkstra'"),
    ({'heuristic': 'manhattan'}, r"heuristic must be one of .*'octile'\), got 'manhattan'"),
    ({'resolution': 0.0}, 'resolution must be a positive number of metres, got 0.0'),
    ({'resolution': -1.0}, 'resolution must be a positive number of metres, got -1.0'),
    ({'resolution': math.nan}, 'resolution must be a positive number of metres, got nan'),
    ({'padded': np.zeros((4, 5), np.uint8)},
     r'padded mask shape \(4, 5\) does not fit the grid \(3, 4\)')])
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        astar_search(np.zeros((3, 4), dtype=bool), (0, 0), (3, 2), **kwargs)


def test_a_given_padded_mask_is_used_as_it_is():
    blocked = np.zeros((3, 5), dtype=bool)
    padded = pad_blocked(blocked)
    assert padded.dtype == np.uint8 and padded.shape == (5, 7)
    assert padded[1:-1, 1:-1].sum() == 0 and padded.sum() == 5 * 7 - 3 * 5
    # a wall in the padded copy only: the search must see it (it trusts ``padded``)
    padded[1:4, 3] = 1
    with pytest.raises(NoPathError):
        astar_search(blocked, (0, 0), (4, 0), padded=padded)
    # a bool or non-contiguous padded mask is converted, not misread
    wall = padded.astype(bool)
    with pytest.raises(NoPathError):
        astar_search(blocked, (0, 0), (4, 0), padded=wall)
    wide = np.zeros((5, 14), dtype=np.uint8)
    wide[:, ::2] = padded
    with pytest.raises(NoPathError):
        astar_search(blocked, (0, 0), (4, 0), padded=wide[:, ::2])
    assert astar_search(blocked, (0, 0), (4, 0)).cost_m == pytest.approx(4.0)


@pytest.mark.parametrize('mask', [np.zeros((0, 3)), np.zeros(4), np.zeros((2, 2, 2))])
def test_pad_refuses_masks_that_are_not_grids(mask):
    with pytest.raises(ConfigError, match='blocked mask must be a non-empty 2-D array'):
        pad_blocked(mask)


def test_landmarks_must_fit_the_grid_and_the_corner_rule():
    blocked = grid(5, (12, 12), 0.2)
    flat = pad_blocked(blocked).reshape(-1)
    lm = build_landmarks(flat, 14, False)
    r = astar_search(blocked, (1, 1), (10, 10), algorithm='alt', landmarks=lm)
    assert r.cost_m == pytest.approx(shortest_length(blocked, (1, 1), (10, 10), False))
    with pytest.raises(ConfigError, match='landmarks built with corner_cutting=False used '
                                          'with corner_cutting=True'):
        astar_search(blocked, (1, 1), (10, 10), algorithm='alt', landmarks=lm,
                     corner_cutting=True)
    other = build_landmarks(pad_blocked(np.zeros((12, 13), bool)).reshape(-1), 15, False)
    with pytest.raises(ConfigError, match=r'landmarks for a grid 13 cells wide \(210 padded '
                                          r'cells\) do not fit this grid'):
        astar_search(blocked, (1, 1), (10, 10), algorithm='alt', landmarks=other)
    # the same number of padded cells (14 x 14 = 7 x 28) in another shape: refused too
    flat_tall = pad_blocked(np.zeros((5, 26), bool)).reshape(-1)
    assert flat_tall.shape == flat.shape
    with pytest.raises(ConfigError, match=r'landmarks for a grid 26 cells wide'):
        astar_search(blocked, (1, 1), (10, 10), algorithm='alt',
                     landmarks=build_landmarks(flat_tall, 28, False))


def test_alt_without_landmarks_builds_them_and_copes_with_none_buildable():
    blocked = grid(6, (10, 10), 0.2)
    r = astar_search(blocked, (1, 1), (8, 8), algorithm='alt')
    assert r.cost_m == pytest.approx(shortest_length(blocked, (1, 1), (8, 8), False))
    one = np.ones((3, 3), dtype=bool)
    one[1, 1] = False
    assert astar_search(one, (1, 1), (1, 1), algorithm='alt').cells.tolist() == [[1, 1]]


def test_warm_up_runs_every_search_once():
    warm_up()
    warm_up()


def test_warm_up_runs_every_search_once_per_process(monkeypatch):
    from fusion_nav.core.planning import astar
    calls = []
    real = astar.astar_search

    def recording(blocked, start, goal, **kwargs):
        calls.append((np.asarray(blocked).tolist(), tuple(start), tuple(goal),
                      kwargs['algorithm'], kwargs['heuristic']))
        return real(blocked, start, goal, **kwargs)

    monkeypatch.setattr(astar, 'astar_search', recording)
    monkeypatch.setattr(astar, '_WARM', False)
    warm_up()
    free = [[False, False], [False, False]]
    assert calls == [(free, (0, 0), (1, 1), a, h) for a in ALGORITHMS
                     for h in ('euclidean', 'octile')]
    assert astar._WARM is True
    warm_up()
    assert len(calls) == 2 * len(ALGORITHMS)


def test_alt_uses_its_landmarks():
    """With landmark distances the bound is tighter than the octile distance: on a map with
    long walls 'alt' closes fewer cells than A* with the octile heuristic, same cost."""
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[5:35, 10] = blocked[5:35, 20] = blocked[5:35, 30] = True
    blocked[5, 10:31] = True
    octile = astar_search(blocked, (15, 20), (25, 38), heuristic='octile')
    alt = astar_search(blocked, (15, 20), (25, 38), algorithm='alt')
    assert alt.cost_m == pytest.approx(octile.cost_m)
    assert alt.cost_m == pytest.approx(shortest_length(blocked, (15, 20), (25, 38), False))
    assert alt.expanded < 0.5 * octile.expanded


def test_alt_on_a_map_too_long_for_its_tables_searches_without_landmarks():
    """Step counts over 65535 do not fit the uint16 tables: no landmarks are built and 'alt'
    is A* with the octile distance, still optimal."""
    corridor = np.zeros((1, 70000), dtype=bool)
    flat = pad_blocked(corridor).reshape(-1)
    assert build_landmarks(flat, 70002, False) is None
    r = astar_search(corridor, (0, 0), (69999, 0), algorithm='alt')
    assert r.cost_m == pytest.approx(69999.0)
    assert len(r.cells) == 70000


def test_the_jump_point_searches_get_their_weight_and_heuristic():
    """The adaptive weight (eq. 5) makes the jump point search greedier, the octile bound makes
    it tighter: each closes fewer jump points than plain JPS with the Euclidean distance."""
    from pathlib import Path

    from fusion_nav.core.maps.map_io import load_map
    grid = load_map(Path(__file__).resolve().parents[1] / 'maps' / 'paper_30x30.yaml')
    blocked = grid.occupied_mask()
    start, goal = tuple(grid.world_to_cell((5.0, 2.0))), tuple(grid.world_to_cell((23.0, 25.0)))
    jps = astar_search(blocked, start, goal, algorithm='jps')
    greedy = astar_search(blocked, start, goal, algorithm='adaptive_jps')
    assert jps.cost_m == pytest.approx(shortest_length(blocked, start, goal, False))
    assert greedy.expanded < jps.expanded
    walls = np.zeros((300, 400), dtype=bool)
    walls[50:250, 120] = walls[50:250, 280] = True
    walls[150, 120:281] = True
    runs = {h: astar_search(walls, (5, 5), (390, 290), algorithm='jps', heuristic=h)
            for h in ('euclidean', 'octile')}
    assert runs['octile'].cost_m == pytest.approx(runs['euclidean'].cost_m)
    assert runs['octile'].expanded < runs['euclidean'].expanded


def test_any_nonzero_mask_value_is_blocked():
    mask = np.array([[0.0, 0.5], [2.0, 0.0]])
    assert pad_blocked(mask)[1:-1, 1:-1].tolist() == [[0, 1], [1, 0]]
    with pytest.raises(ConfigError, match=r'goal cell \(1, 0\) is blocked'):
        astar_search(mask, (0, 0), (1, 0))
