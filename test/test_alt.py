"""The 'alt' search (A* with landmark distances): landmark tables against an independent
Dijkstra, optimal lengths against Dijkstra and the MovingAI optima, tables reused on masks with
more obstacles, the workspace across many searches, the planner, the navigator and the CLI."""
from __future__ import annotations

import json
import math
import subprocess
import sys

from grid_oracles import distances, shortest_length
import numpy as np
import pytest
from test_jps import PAPER_MAP, ROOT, check_path, load_shared, random_case

from fusion_nav.core import GridMap, plan_path
from fusion_nav.core.errors import NoPathError
from fusion_nav.core.navigation.config import PlannerConfig
from fusion_nav.core.planning import planner as planner_mod
from fusion_nav.core.planning.astar import astar_search, pad_blocked
from fusion_nav.core.planning.landmarks import UNREACHED, build_landmarks


def landmarks_of(blocked: np.ndarray, corner_cutting: bool):
    return build_landmarks(pad_blocked(blocked).reshape(-1), blocked.shape[1] + 2,
                           corner_cutting)


@pytest.mark.parametrize('corner_cutting', [False, True])
def test_landmark_tables_hold_exact_distances(corner_cutting):
    rng = np.random.default_rng(5 + corner_cutting)
    blocked = rng.random((30, 45)) < 0.3
    blocked[:, 20] = True
    blocked[3, 20] = False
    lm = landmarks_of(blocked, corner_cutting)
    assert len(lm.cells) == 4 and len(set(lm.cells)) == 4
    w = blocked.shape[1] + 2
    for j, cell in enumerate(lm.cells):
        src = (cell % w - 1, cell // w - 1)
        oracle = distances(blocked, src, corner_cutting)
        steps = lm.table.reshape(blocked.shape[0] + 2, w, -1)[1:-1, 1:-1, 2 * j:2 * j + 2]
        for (i, r), d in oracle.items():
            a, b = steps[r, i]
            assert a + b * math.sqrt(2.0) == pytest.approx(d, abs=1e-9)
        reached = steps[..., 0] != UNREACHED
        assert reached.sum() == len(oracle)
    # farthest-point selection: the second landmark is the cell farthest from the first
    first = (lm.cells[0] % w - 1, lm.cells[0] // w - 1)
    far = distances(blocked, first, corner_cutting)
    second = (lm.cells[1] % w - 1, lm.cells[1] // w - 1)
    assert far[second] == pytest.approx(max(far.values()), abs=1e-9)


@pytest.mark.parametrize('corner_cutting', [False, True])
def test_alt_optimal_on_random_grids_and_with_tables_of_fewer_obstacles(corner_cutting):
    """Tables built on the mask itself, and on a mask with fewer obstacles (what sensed
    obstacles on top of the static map give): optimal lengths either way. 150 searches on grids
    of one size also run the workspace's generation counter past its wrap (127)."""
    rng = np.random.default_rng(17 + corner_cutting)
    found = unreachable = 0
    for _ in range(150):
        case = random_case(rng)
        if case is None:
            continue
        blocked, start, goal = case
        fewer = blocked & (rng.random(blocked.shape) < 0.7)
        best = shortest_length(blocked, start, goal, corner_cutting)
        for lm in (landmarks_of(blocked, corner_cutting), landmarks_of(fewer, corner_cutting)):
            if not math.isfinite(best):
                with pytest.raises(NoPathError):
                    astar_search(blocked, start, goal, algorithm='alt',
                                 corner_cutting=corner_cutting, landmarks=lm)
                continue
            res = astar_search(blocked, start, goal, algorithm='alt',
                               corner_cutting=corner_cutting, landmarks=lm)
            length = check_path(res.cells, blocked, start, goal, corner_cutting)
            assert length == pytest.approx(best, abs=1e-9)
            assert res.cost_m == pytest.approx(length, abs=1e-9)
            assert 1 <= res.expanded <= res.generated
        found += math.isfinite(best)
        unreachable += not math.isfinite(best)
    assert found >= 60 and unreachable >= 5


def test_alt_on_one_size_across_generations():
    """More than 127 searches on one grid size: each as the first one (no state left over)."""
    rng = np.random.default_rng(2)
    blocked = rng.random((50, 50)) < 0.15
    blocked[:2, :2] = blocked[-2:, -2:] = False
    lm = landmarks_of(blocked, False)
    first = astar_search(blocked, (0, 0), (49, 49), algorithm='alt', landmarks=lm)
    assert first.cost_m == pytest.approx(shortest_length(blocked, (0, 0), (49, 49), False))
    free = np.argwhere(~blocked)
    for k in range(140):
        a, b = free[rng.choice(len(free), 2)]
        try:
            astar_search(blocked, (int(a[1]), int(a[0])), (int(b[1]), int(b[0])),
                         algorithm='alt', landmarks=lm)
        except NoPathError:
            pass
    again = astar_search(blocked, (0, 0), (49, 49), algorithm='alt', landmarks=lm)
    assert np.array_equal(first.cells, again.cells)
    assert (first.expanded, first.generated) == (again.expanded, again.generated)


def test_alt_closes_far_fewer_nodes_than_astar_on_a_cluttered_far_pair():
    rng = np.random.default_rng(0)
    blocked = rng.random((300, 300)) < 0.2
    blocked[:3, :3] = blocked[-3:, -3:] = False
    lm = landmarks_of(blocked, True)
    a = astar_search(blocked, (0, 0), (299, 299), heuristic='octile', corner_cutting=True)
    f = astar_search(blocked, (0, 0), (299, 299), algorithm='alt', corner_cutting=True,
                     landmarks=lm)
    assert f.cost_m == pytest.approx(a.cost_m, abs=1e-9)
    assert 10 * f.expanded < a.expanded


def test_landmarks_that_do_not_fit_are_refused():
    from fusion_nav.core.errors import ConfigError
    blocked = np.zeros((10, 12), dtype=bool)
    with pytest.raises(ConfigError, match='do not fit'):
        astar_search(blocked, (0, 0), (5, 5), algorithm='alt',
                     landmarks=landmarks_of(np.zeros((12, 10), bool), False))
    with pytest.raises(ConfigError, match='corner_cutting'):
        astar_search(blocked, (0, 0), (5, 5), algorithm='alt', corner_cutting=True,
                     landmarks=landmarks_of(blocked, False))


def test_plan_path_reuses_the_static_tables_for_a_mask_with_more_obstacles(monkeypatch):
    data = np.zeros((40, 60), dtype=np.int8)
    data[:30, 30] = 100
    grid = GridMap(data, 0.5)
    calls = []
    real = planner_mod.build_landmarks
    monkeypatch.setattr(planner_mod, 'build_landmarks',
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    a = plan_path(grid, (1.0, 1.0), (29.0, 1.0), algorithm='alt', robot_radius=0.5)
    layer = grid.blocked_mask(0.5)
    layer[30:37, 28:33] = True                 # a sensed obstacle narrows the gap
    b = plan_path(grid, (1.0, 1.0), (29.0, 1.0), algorithm='alt', robot_radius=0.5,
                  blocked=layer, postprocess=False)
    assert len(calls) == 1
    best = shortest_length(layer, b.start_cell, b.goal_cell, False)
    assert b.raw_length_m == pytest.approx(0.5 * best, abs=1e-9)
    freed = grid.blocked_mask(0.5)
    freed[:, 30] = False                       # a mask with fewer obstacles: no tables
    c = plan_path(grid, (1.0, 1.0), (29.0, 1.0), algorithm='alt', robot_radius=0.5,
                  blocked=freed, postprocess=False)
    assert len(calls) == 1
    assert c.raw_length_m == pytest.approx(
        0.5 * shortest_length(freed, c.start_cell, c.goal_cell, False), abs=1e-9)
    assert a.smoothed and a.length_m > 0


def test_alt_matches_movingai_optimal_lengths():
    from fusion_nav.core.maps.movingai import scenario_endpoints
    for name in ('Berlin_1_256', 'random512-25-0'):
        grid, scen = load_shared(name)
        idx = np.unique(np.r_[np.linspace(0, len(scen) - 1, 30).astype(int), len(scen) - 1])
        scen = scen[idx]
        starts, goals = scenario_endpoints(grid, scen)
        for s, g, row in zip(starts, goals, scen):
            res = plan_path(grid, s, g, algorithm='alt', postprocess=False)
            optimal = float(row['optimal_length'])
            assert res.raw_length_m == pytest.approx(optimal, rel=1e-5, abs=1e-3), (
                f'{name} bucket {row["bucket"]}: {res.raw_length_m} vs optimal {optimal}')


def test_alt_is_a_planner_config_choice():
    assert PlannerConfig(algorithm='alt').algorithm == 'alt'


def test_cli_algorithm_alt():
    out = subprocess.run([sys.executable, '-m', 'fusion_nav', 'plan', '--map', str(PAPER_MAP),
                          '--start', '5', '2', '--goal', '23', '25', '--algorithm', 'alt',
                          '--json'], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d['algorithm'] == 'alt' and d['generated'] >= d['expanded'] >= 1
    assert d['raw_length_m'] == pytest.approx(34.80, abs=0.01)
