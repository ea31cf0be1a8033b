"""``python -m fusion_nav plan``: exit codes, JSON output, one-line errors, --plot."""
from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from fusion_nav.core import GridMap, save_map

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / 'maps' / 'paper_30x30.yaml'
FIELDS = ('raw_path', 'key_points', 'path', 'expanded', 'search_time_s', 'raw_length_m',
          'length_m', 'turning_angle_deg', 'turning_points', 'raw_turning_angle_deg',
          'raw_turning_points')


def plan(*args, timeout: float = 120.0, process: bool = False) -> subprocess.CompletedProcess:
    """The command's exit status, stdout and stderr: as a process (``process``), else through
    its ``main`` in this process (the same code from the parsed arguments on; no interpreter
    start and kernel loading per call)."""
    argv = ['plan', *map(str, args)]
    if process:
        return subprocess.run([sys.executable, '-m', 'fusion_nav', *argv], capture_output=True,
                              text=True, timeout=timeout, env=os.environ.copy(), cwd=ROOT)
    from fusion_nav.__main__ import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def assert_one_line_error(out: subprocess.CompletedProcess, status: int) -> str:
    assert out.returncode == status, (out.returncode, out.stdout, out.stderr)
    lines = out.stderr.splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith('fusion_nav plan: error: ')
    assert out.stdout == ''
    assert 'Traceback' not in out.stderr
    return lines[0]


@pytest.fixture(scope='module')
def maps(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp('cli_maps')
    out = {}
    # a 10 m x 5 m room at 0.25 m with a wall at x = 5 m and a 1 m doorway at y 2..3 m
    room = np.zeros((20, 40), np.int8)
    room[:, 20] = 100
    room[8:12, 20] = 0
    out['door'] = d / 'door.yaml'
    save_map(GridMap(room, 0.25), out['door'])
    closed = room.copy()
    closed[:, 20] = 100
    out['closed'] = d / 'closed.yaml'
    save_map(GridMap(closed, 0.25), out['closed'])
    unknown = room.copy()
    unknown[:, 20] = -1
    out['unknown'] = d / 'unknown.yaml'
    save_map(GridMap(unknown, 0.25), out['unknown'])
    corner = np.zeros((2, 2), np.int8)
    corner[0, 1] = corner[1, 0] = 100                # only a diagonal connects (0,0)-(1,1)
    out['corner'] = d / 'corner.yaml'
    save_map(GridMap(corner, 1.0), out['corner'])
    out['bad'] = d / 'bad.yaml'
    out['bad'].write_text('image: door.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\n'
                          'occupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return out


def test_json_on_the_paper_map():
    out = plan('--map', PAPER, '--start', 5, 2, '--goal', 23, 25, '--json')
    assert out.returncode == 0, out.stderr
    assert out.stderr == ''
    assert len(out.stdout.strip().splitlines()) == 1
    res = json.loads(out.stdout)
    for field in FIELDS:
        assert field in res, field
    for key in ('raw_path', 'key_points', 'path'):
        pts = np.asarray(res[key], float)
        assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 2
    raw = np.asarray(res['raw_path'])
    np.testing.assert_allclose(raw[0], [5, 2])
    np.testing.assert_allclose(raw[-1], [23, 25])
    np.testing.assert_allclose(res['path'][0], [5, 2], atol=1e-9)
    np.testing.assert_allclose(res['path'][-1], [23, 25], atol=1e-9)
    # Table 1's paper row (adaptive A* + DP + B-spline), pinned
    assert res['expanded'] == 148 and res['search_time_s'] > 0.0
    assert res['raw_length_m'] == pytest.approx(13 + 16 * np.sqrt(2.0), abs=1e-9)
    assert res['length_m'] == pytest.approx(33.2371, abs=1e-4)
    assert res['length_m'] == pytest.approx(np.hypot(*np.diff(res['path'], axis=0).T).sum())


def test_options_reach_the_planner(maps):
    adaptive = json.loads(plan('--map', PAPER, '--start', 5, 2, '--goal', 23, 25,
                               '--json').stdout)
    astar = json.loads(plan('--map', PAPER, '--start', 5, 2, '--goal', 23, 25, '--json',
                            '--algorithm', 'astar', '--heuristic', 'octile',
                            '--no-postprocess').stdout)
    assert astar['expanded'] != adaptive['expanded']
    np.testing.assert_allclose(astar['path'], astar['raw_path'])       # no post-processing
    assert astar['length_m'] == pytest.approx(astar['raw_length_m'])


def test_human_summary():
    out = plan('--map', PAPER, '--start', 5, 2, '--goal', 23, 25)
    assert out.returncode == 0, out.stderr
    assert 'nodes expanded' in out.stdout and 'final path' in out.stdout
    with pytest.raises(json.JSONDecodeError):
        json.loads(out.stdout)


def test_robot_radius_and_no_path_exit_3(maps):
    ok = plan('--map', maps['door'], '--start', 1, 2.5, '--goal', 9, 2.5,
              '--robot-radius', 0.4, '--json')
    assert ok.returncode == 0, ok.stderr
    assert_one_line_error(plan('--map', maps['door'], '--start', 1, 2.5, '--goal', 9, 2.5,
                               '--robot-radius', 0.6), 3)
    assert_one_line_error(plan('--map', maps['closed'], '--start', 1, 2.5, '--goal', 9, 2.5,
                               '--json'), 3)


def test_allow_unknown(maps):
    args = ('--map', maps['unknown'], '--start', 1, 2.5, '--goal', 9, 2.5)
    assert_one_line_error(plan(*args), 3)
    assert plan(*args, '--allow-unknown').returncode == 0


def test_corner_cutting(maps):
    args = ('--map', maps['corner'], '--start', 0.5, 0.5, '--goal', 1.5, 1.5, '--no-postprocess')
    assert_one_line_error(plan(*args), 3)
    out = plan(*args, '--corner-cutting', '--json')
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)['raw_length_m'] == pytest.approx(np.sqrt(2))


def test_goal_tolerance(maps):
    args = ('--map', maps['door'], '--start', 1, 2.5, '--goal', 5.1, 0.5)     # goal in the wall
    assert_one_line_error(plan(*args), 2)
    out = plan(*args, '--goal-tolerance', 0.5, '--json')
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize('args', [
    ('--map', 'no/such/map.yaml', '--start', 1, 1, '--goal', 2, 2),
    ('--map', '{bad}', '--start', 1, 2.5, '--goal', 9, 2.5),
    ('--map', '{door}', '--start', -3, 2.5, '--goal', 9, 2.5),         # start off the map
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 99),           # goal off the map
    ('--map', '{door}', '--start', 'nan', 2.5, '--goal', 9, 2.5),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 'inf', 2.5),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 2.5, '--robot-radius', -1),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 2.5, '--robot-radius', 'nan'),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 2.5, '--algorithm', 'dijkstra'),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 2.5, '--bogus'),
    ('--map', '{door}', '--start', 1, '--goal', 9, 2.5),
    ('--start', 1, 2.5, '--goal', 9, 2.5),
    ('--map', '{door}', '--start', 1, 2.5, '--goal', 9, 2.5, '--plot', '/no/such/dir/x.png'),
], ids=['missing-map', 'bad-map', 'start-off', 'goal-off', 'nan', 'inf', 'neg-radius',
        'nan-radius', 'bad-algorithm', 'unknown-option', 'short-start', 'no-map', 'bad-plot'])
def test_bad_input_exit_2(maps, args):
    args = [str(a).format(**{k: str(v) for k, v in maps.items()}) for a in args]
    assert_one_line_error(plan(*args, process=True), 2)


def test_plot_writes_png(tmp_path):
    target = tmp_path / 'plan.png'
    out = plan('--map', PAPER, '--start', 5, 2, '--goal', 23, 25, '--plot', target,
               '--robot-radius', 0.3)
    assert out.returncode == 0, out.stderr
    assert target.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert target.stat().st_size > 5000
