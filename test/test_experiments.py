"""scripts/run_experiments.py: the paper's DWA experiment (Table 2, Figs 11-14) drives the DWA
alone along the straight line from start to goal, as the paper does: no planner may replace
that line while the robot drives."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _experiments():
    spec = importlib.util.spec_from_file_location('run_experiments_under_test',
                                                  ROOT / 'scripts' / 'run_experiments.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_dwa_alone_follows_only_the_straight_line():
    """map 1, theta 2: the one plan of the run is the two-point line start -> goal (a periodic
    shortcut replan of the navigator finds a planned route there and would switch to it)."""
    rx = _experiments()
    spec = next(s for s in rx.table2_specs((2.0,)) if s['tag'][:2] == ('dwa', 'map1'))
    out = rx.job(spec)
    assert out['reached']
    line = np.array([spec['start'][:2], spec['goal']], float)
    assert len(out['plans']) == 1, [len(p) for p in out['plans']]
    np.testing.assert_allclose(np.asarray(out['plans'][0]), line, atol=1e-3)
