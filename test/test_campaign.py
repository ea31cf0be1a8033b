"""scripts/campaign.py: the start/goal sampler, the summary arithmetic, a tiny sim campaign
end to end and the bad-input cases (ROS-free)."""
import dataclasses
import json
import math
import os
from pathlib import Path
import statistics
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

from fusion_nav import campaign
from fusion_nav.core import GridMap, load_map, load_preset, save_map

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / 'maps' / 'paper_30x30.yaml')
RADIUS = load_preset('xq5')[0].radius
CLEARANCE = RADIUS + 0.15
V_MAX = load_preset('xq5')[0].v_max


def two_rooms() -> GridMap:
    """30 m x 12 m at 0.1 m: a 20 m room (with a box and an unknown patch) and, behind a
    wall, a 10 m room; the first is the largest free component."""
    data = np.zeros((120, 300), np.int8)
    data[:, 200:203] = 100                # the wall between the rooms
    data[40:60, 80:100] = 100             # a box in the big room
    data[90:110, 20:60] = -1              # unknown in the big room
    return GridMap(data, 0.1, (-3.0, 2.0, 0.0))


def disc_clearance(grid: GridMap, xy) -> float:
    """Brute force: distance [m] from xy to the nearest non-free cell square or map edge."""
    x, y = xy
    ox, oy, _ = grid.origin
    res = grid.resolution
    rows, cols = np.nonzero(grid.data != 0)
    x0, y0 = ox + cols * res, oy + rows * res
    dx = np.maximum(np.maximum(x0 - x, x - (x0 + res)), 0.0)
    dy = np.maximum(np.maximum(y0 - y, y - (y0 + res)), 0.0)
    w, h = grid.size_m
    edge = min(x - ox, ox + w - x, y - oy, oy + h - y)
    return float(min(np.hypot(dx, dy).min(initial=np.inf), edge))


def largest_label(grid: GridMap):
    """The test's own component labels: centre farther than the clearance plus half a cell
    from every non-free centre (looser than the sampler's), 8-connected."""
    nonfree = np.pad(grid.data != 0, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~nonfree)[1:-1, 1:-1] * grid.resolution
    labels, n = ndimage.label(dist > CLEARANCE + grid.resolution / 2,
                              structure=np.ones((3, 3), int))
    assert n >= 1
    return labels, int(np.bincount(labels.ravel())[1:].argmax()) + 1


@pytest.mark.parametrize('grid', [two_rooms(), load_map(PAPER)], ids=['two_rooms', 'paper'])
def test_sampler_pairs_in_largest_component_at_range(grid):
    info = campaign.prepare_map('m.yaml', CLEARANCE, grid=grid)
    assert info.usable
    labels, big = largest_label(grid)
    for index in range(40):
        sc = campaign.make_scenario(index, 7, [info], [0, 2, 4], [0, 2], V_MAX)
        assert sc is not None
        start, goal = np.array(sc.start[:2]), np.array(sc.goal)
        assert 4.0 <= math.hypot(*(goal - start)) <= 20.0
        assert -math.pi <= sc.start[2] <= math.pi
        for p in (start, goal):
            i, j = grid.world_to_cell(p)
            assert labels[j, i] == big, (index, p)
            assert disc_clearance(grid, p) >= CLEARANCE - 1e-9, (index, p)
        assert sc.obstacles == [0, 2, 4][index % 3] and sc.moving == [0, 2][(index // 3) % 2]
        assert sc.timeout_s == pytest.approx(3 * sc.distance_m / V_MAX + 60.0, abs=0.11)


def test_sampler_is_deterministic_per_seed_and_index():
    info = campaign.prepare_map('m.yaml', CLEARANCE, grid=two_rooms())
    a = [campaign.make_scenario(i, 3, [info], [0], [0], V_MAX) for i in range(10)]
    b = [campaign.make_scenario(i, 3, [info], [0], [0], V_MAX) for i in reversed(range(10))]
    assert a == b[::-1]                                     # a run does not depend on others
    c = [campaign.make_scenario(i, 4, [info], [0], [0], V_MAX) for i in range(10)]
    assert all(x.start != y.start for x, y in zip(a, c))
    assert len({x.seed for x in a}) == 10


def test_small_map_is_unusable():
    data = np.zeros((30, 30), np.int8)                      # 3 m x 3 m
    info = campaign.prepare_map('small.yaml', CLEARANCE, grid=GridMap(data, 0.1))
    assert not info.usable and 'cannot hold' in info.reason


def row(outcome='success', eff=None, reason='', collisions=0, reached=None, plan=0.01,
        index=0, travel=None):
    reached = outcome in ('success', 'collision') if reached is None else reached
    return {'mode': 'sim', 'index': index, 'outcome': outcome, 'reason': reason,
            'reached': reached, 'collisions': collisions, 'efficiency': eff,
            'travel_time_s': travel, 'plan_time_s': plan, 'step_time_s': None,
            'wall_time_s': 1.0}


def test_summary_arithmetic():
    rows = [row(eff=0.5), row(eff=0.9), row(eff=0.7), row(eff=0.8, plan=0.05),
            row('collision', eff=0.6, collisions=3, reason='3 collision(s), then reached'),
            row('timeout', reason='no arrival within 103.2 s'),
            row('timeout', reason='no arrival within 55 s'),
            row('blocked', reason='no path around the sensed obstacles: goal (1.5, -2) cut off'),
            row('skipped', reason='first plan failed: no path from (1.0, 2.0) to (3.0, 4.0)',
                plan=None),
            row('skipped', reason='first plan failed: no path from (5.5, 6.0) to (7.0, 8.5)',
                plan=None)]
    s = campaign.summarise(rows)
    assert (s['runs'], s['skipped'], s['counted'], s['success']) == (10, 2, 8, 4)
    assert s['success_pct'] == pytest.approx(50.0)
    assert (s['reached'], s['collision_runs'], s['collisions']) == (5, 1, 3)
    # efficiencies of the 5 reached runs, sorted 0.5 0.6 0.7 0.8 0.9: median 0.7,
    # 10th percentile 0.4 of the way from 0.5 to 0.6
    assert s['efficiency_median'] == pytest.approx(0.7)
    assert s['efficiency_p10'] == pytest.approx(0.54)
    blocked = 'blocked: no path around the sensed obstacles: goal (#, #) cut off'
    assert s['failures'] == {'timeout: no arrival within # s': 2, blocked: 1,
                             'collision: # collision(s), then reached': 1}
    assert s['skipped_reasons'] == {'first plan failed: no path from (#, #) to (#, #)': 2}
    assert s['plan_time_median_s'] == pytest.approx(0.01)
    assert s['plan_time_max_s'] == pytest.approx(0.05)


def test_reason_class_and_efficiency():
    assert campaign.reason_class('at -1.5e-3, 2 and 30.25  m') == 'at #, # and # m'
    assert campaign.efficiency(10.0, 50.0, 0.4, True) == pytest.approx(0.5)
    assert campaign.efficiency(10.0, 50.0, 0.4, False) is None
    assert campaign.classify(True, 0, 'reached') == 'success'
    assert campaign.classify(True, 2, 'reached') == 'collision'
    assert campaign.classify(False, 0, 'timeout') == 'timeout'


def test_agreement():
    sim = [row(index=0, travel=40.0), row('timeout', index=1), row(index=2, travel=20.0),
           row('skipped', index=3)]
    ros = [row(index=0, travel=44.0), row(index=1, travel=30.0), row(index=2, travel=30.0),
           row(index=3, travel=10.0)]
    a = campaign.agreement(sim, ros)
    assert (a['compared'], a['same_outcome'], a['differ']) == (3, 2, [1])
    assert a['same_outcome_pct'] == pytest.approx(200 / 3)
    assert a['travel_time_ratio_median'] == pytest.approx(1.3)      # of 1.1 and 1.5


def test_baseline_summary_against_hand_computation():
    def based(travel, base, outcome='success', base_outcome='success', index=0):
        r = row(outcome, travel=travel, index=index)
        r.update(moving=2, baseline_outcome=base_outcome, baseline_travel_time_s=base)
        return r

    rows = [based(30.0, 25.0), based(40.0, 20.0), based(22.0, 22.0), based(35.0, 28.0),
            based(50.0, None, base_outcome='timeout'),          # no baseline arrival
            based(60.0, None, base_outcome='blocked'),
            based(None, 30.0, outcome='timeout'),               # no arrival with discs
            row(travel=10.0), row('skipped')]                   # no discs, skipped: no baseline
    b = campaign.baseline_summary(rows)
    pairs = [(30.0, 25.0), (40.0, 20.0), (22.0, 22.0), (35.0, 28.0)]
    med = statistics.median(a for a, _ in pairs)                # 32.5
    base_med = statistics.median(c for _, c in pairs)           # 23.5
    ratios = [a / c for a, c in pairs]
    assert b['runs'] == 7 and b['compared'] == 4 and b['baseline_failed'] == 2
    assert b['travel_time_median_s'] == pytest.approx(med)
    assert b['baseline_travel_time_median_s'] == pytest.approx(base_med)
    assert b['ratio_of_medians'] == pytest.approx(med / base_med)
    assert b['per_run_ratio_median'] == pytest.approx(statistics.median(ratios))
    assert b['per_run_ratio_mean'] == pytest.approx(statistics.mean(ratios))
    line = campaign.format_baseline(b)[0]
    assert f'median {med:.1f} s vs {base_med:.1f} s ({100 * (med / base_med - 1):+.1f} %)' \
        in line and 'over 4 run(s)' in line
    assert '2 of 7 run(s) without discs did not reach' in campaign.format_baseline(b)[1]
    # which runs get a baseline run: counted sim runs with discs only
    assert [campaign.needs_baseline(dict(r, moving=m)) for r, m in
            ((row(), 2), (row('timeout'), 1), (row('error'), 4), (row(), 0),
             (row('skipped'), 2), (dict(row(), mode='ros'), 2))] == \
        [True, True, True, False, False, False]


def test_time_by_reason_against_hand_counts():
    events = [(0.0, 'following', 'following path'),
              (2.5, 'following', 'emergency: escaping from moving obstacle 3'),
              (3.1, 'following', 'emergency: escaping from moving obstacle 7'),
              (4.0, 'following', 'following path'),
              (9.0, 'following', 'turning in place toward the path')]
    got = campaign.reason_times(events, 10.5)
    # by hand: following 2.5 + 5.0, escaping (any obstacle) 0.6 + 0.9, turning 1.5
    assert got == {'following path': 7.5, 'emergency: escaping from moving obstacle #': 1.5,
                   'turning in place toward the path': 1.5}
    assert list(got)[0] == 'following path'                  # largest first
    assert campaign.reason_times([], 3.0) == {}

    def based(with_d, without, reached=True, base=20.0):
        r = row(travel=30.0 if reached else None)
        r.update(reached=reached, moving=2, baseline_outcome='success',
                 baseline_travel_time_s=base, reason_time_s=with_d,
                 baseline_reason_time_s=without)
        return r

    rows = [based({'a': 10.0, 'b': 4.0}, {'a': 12.0}),
            based({'a': 5.0, 'c': 3.5}, {'a': 5.0, 'b': 1.0}),
            based({'c': 50.0}, {'a': 1.0}, reached=False),           # not reached: left out
            based({'c': 50.0}, {'a': 1.0}, base=None),               # no baseline arrival
            based({'c': 50.0}, None)]                                # no baseline reasons
    # by hand over the first two: a -2 + 0, b +4 - 1, c +3.5
    assert campaign.extra_time_by_reason(rows) == [('c', 3.5), ('b', 3.0), ('a', -2.0)]
    assert campaign.extra_time_by_reason(rows, top=1) == [('c', 3.5)]
    b = campaign.baseline_summary(rows[:2])
    assert 'c +3.5 s, b +3.0 s, a -2.0 s' in campaign.format_baseline(b)[-1]


def script(*args, timeout=300):
    return subprocess.run([sys.executable, str(ROOT / 'scripts' / 'campaign.py'), *args],
                          cwd=ROOT, env=os.environ.copy(), capture_output=True, text=True,
                          timeout=timeout)


def test_tiny_sim_campaign_end_to_end(tmp_path):
    out = tmp_path / 'c.json'
    p = script('--mode', 'sim', '--maps', PAPER, '--runs', '2', '--workers', '1',
               '--json', str(out), '--sheet', str(tmp_path / 'c.png'))
    assert p.returncode == 0, p.stderr
    assert 'Traceback' not in p.stderr
    doc = json.loads(out.read_text())
    assert len(doc['runs']) == 2 and [r['index'] for r in doc['runs']] == [0, 1]
    assert doc['summary']['sim']['runs'] == 2
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith('sim paper_30x30')]
    assert len(lines) == 2
    for r in doc['runs']:
        assert r['outcome'] in ('success', 'collision', 'timeout', 'blocked', 'failed',
                                'skipped')
        if r['outcome'] not in ('success', 'skipped'):
            assert 'rerun: ' in p.stdout
    assert 'reached without collision' in p.stdout


def test_rerun_line_repeats_a_run_with_moving_discs():
    """Ground truth: the campaign's own run of a scenario whose discs move at the speed it
    drew (0.55 m/s, not the simulator's 0.3 m/s default). The rerun line it prints, run
    as a user would, gives the same arrival, contacts and travel time."""
    info = campaign.prepare_map(PAPER, CLEARANCE)
    sc = campaign.make_scenario(10, 3, [info], [0], [2], V_MAX, moving_speed=(0.55, 0.55))
    assert sc.moving == 2 and sc.moving_speed == 0.55
    row = campaign.run_sim(sc, 'xq5', V_MAX)
    assert row['outcome'] != 'skipped'
    module, *args = campaign.sim_command(sc, 'xq5').split(' -m ', 1)[1].split()
    p = subprocess.run([sys.executable, '-m', module, *args, '--json'], cwd=os.getcwd(),
                       env=os.environ.copy(), capture_output=True, text=True, timeout=300)
    assert p.returncode in (0, 1), p.stderr
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert (got['reached'], got['collisions']) == (row['reached'], row['collisions'])
    assert got['travel_time_s'] == pytest.approx(row['travel_time_s'], abs=0.01)


def test_launch_argv_carries_the_disc_speed_to_sim_base():
    from fusion_nav.launcher import build_parser, node_overrides, options_from_args
    sc = dataclasses.replace(scenario(), moving=2, moving_speed=0.45)
    opts = options_from_args(build_parser().parse_args(campaign.launch_argv(sc, 4.0)))
    sim_base = node_overrides(opts)['sim_base']
    assert (sim_base['random_moving'], sim_base['moving_speed']) == (2, 0.45)


def test_map_without_pair_exits_2_via_script(tmp_path):
    save_map(GridMap(np.zeros((20, 20), np.int8), 0.1), tmp_path / 'small.yaml')
    p = script('--maps', str(tmp_path / 'small.yaml'), '--runs', '1', timeout=60)
    assert p.returncode == 2
    assert p.stdout == ''
    assert p.stderr.startswith('campaign: no map can hold') and p.stderr.count('\n') == 1
    assert 'Traceback' not in p.stderr


@pytest.fixture
def bad_yaml(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('image: nowhere.pgm\nresolution: -1\n')
    return str(path)


@pytest.mark.parametrize('args', [
    ['--runs', '0'], ['--runs', '-3'], ['--runs', 'many'], ['--workers', '0'],
    ['--obstacles', '-1'], ['--moving', '0', '-2'], ['--obstacles', '100000'], ['--seed', '-1'],
    ['--timeout', 'nan'], ['--timeout', '0'], ['--rtf', '0'], ['--rtf', 'inf'], ['--mode', 'fly'],
    ['--sheet', 'out.jpg'], ['--preset', 'no_such_preset'], ['--maps', 'no/such/map.yaml'],
    ['--maps', 'BAD'], ['--maps'], ['--bogus']
])
def test_bad_input_exits_2(args, bad_yaml, capsys):
    args = [bad_yaml if a == 'BAD' else a for a in args]
    if '--maps' not in args:
        args += ['--maps', PAPER]
    code = campaign.main(args)
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ''
    assert err.startswith('campaign: ') and err.count('\n') == 1, err
    assert 'Traceback' not in err


def test_baseline_with_ros_mode_alone_exits_2(tmp_path, capsys):
    # on this room no box fits (see the test below): were the flag accepted, the ROS runs
    # would be skipped without a launch and the campaign would end at once with status 0
    data = np.full((24, 64), 100, np.int8)
    data[2:-2, 2:-2] = 0
    save_map(GridMap(data, 0.1), tmp_path / 'narrow.yaml')
    code = campaign.main(['--mode', 'ros', '--baseline', '--maps', str(tmp_path / 'narrow.yaml'),
                          '--runs', '1', '--obstacles', '2', '--workers', '1'])
    out, err = capsys.readouterr()
    assert code == 2 and out == ''
    assert err.startswith('campaign: --baseline') and err.count('\n') == 1, err


def test_missing_map_exits_2_before_running():
    p = script('--maps', PAPER, 'no/such/map.yaml', '--runs', '2', timeout=60)
    assert p.returncode == 2 and p.stdout == ''
    assert p.stderr.startswith('campaign: map no/such/map.yaml') and 'Traceback' not in p.stderr


def scenario():
    return campaign.Scenario(index=3, map_path=PAPER, map_name='paper_30x30', seed=12345,
                             start=(5.0, 2.5, -1.2345), goal=(23.0, 25.0), distance_m=29.6,
                             obstacles=2, moving=0, timeout_s=282.1)


def test_launch_argv_parses_as_the_launcher_reads_it():
    from fusion_nav.launcher import build_parser, options_from_args
    sc = scenario()
    a = build_parser().parse_args(campaign.launch_argv(sc, 4.0, 'm.json'))
    opts = options_from_args(a)
    assert (opts.map, opts.start, opts.goal) == (PAPER, sc.start, sc.goal)
    assert (a.obstacles, a.moving, a.seed, a.rtf, a.timeout, a.metrics) == \
        (2, 0, 12345, 4.0, 282.1, 'm.json')


def test_ros_row_from_metrics():
    sc = scenario()
    ok = campaign.ros_row(sc, 0, {'outcome': 'reached', 'reached': True, 'collisions': 0,
                                  'travel_time_s': 100.0, 'plan_length_m': 30.0, 'plans': 1,
                                  'replans': 0, 'plan_time_s': 0.01}, '', 0.4)
    assert ok['outcome'] == 'success' and ok['efficiency'] == pytest.approx(0.75)
    no_plan = campaign.ros_row(sc, 1, {'outcome': 'failed', 'reached': False, 'plans': 0,
                                       'reason': 'no path'}, '', 0.4)
    assert no_plan['outcome'] == 'skipped' and 'no path' in no_plan['reason']
    hit = campaign.ros_row(sc, 1, {'outcome': 'timeout', 'reached': False, 'collisions': 2,
                                   'plans': 1, 'track': [[5.0, 2.5]], 'world': {}}, '', 0.4)
    assert hit['outcome'] == 'collision' and hit['track'] == [[5.0, 2.5]]
    crash = campaign.ros_row(sc, 3, None, 'launch: sim_base exited with status 1', 0.4)
    assert crash['outcome'] == 'error' and 'sim_base' in crash['reason']


def test_ros_mode_skips_unbuildable_scenarios_without_launching(tmp_path):
    # a 6 m x 2 m room: every 4-20 m pair is shorter than the 2 x 2.85 m a box needs clear of
    # both ends, so the builder refuses each scenario and no stack may be started for it
    data = np.full((24, 64), 100, np.int8)
    data[2:-2, 2:-2] = 0
    save_map(GridMap(data, 0.1), tmp_path / 'narrow.yaml')
    out = tmp_path / 'c.json'
    p = script('--mode', 'ros', '--maps', str(tmp_path / 'narrow.yaml'), '--runs', '2',
               '--obstacles', '2', '--workers', '1', '--json', str(out), timeout=120)
    assert p.returncode == 0, p.stderr
    assert 'Traceback' not in p.stderr
    doc = json.loads(out.read_text())
    assert [r['outcome'] for r in doc['runs']] == ['skipped', 'skipped']
    assert all('scenario not buildable' in r['reason'] for r in doc['runs'])
    assert all(r['wall_time_s'] is None for r in doc['runs'])          # never launched


def test_baseline_runs_each_moving_scenario_again_without_discs(tmp_path):
    # two workers: the baseline runs are scheduled on the pool with the others
    room = str(ROOT / 'maps' / 'room_10x10.yaml')
    out = tmp_path / 'c.json'
    p = script('--mode', 'sim', '--maps', room, '--runs', '2', '--moving', '1',
               '--obstacles', '0', '--workers', '2', '--baseline', '--json', str(out))
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    runs = doc['runs']
    assert [r['index'] for r in runs] == [0, 1]
    moving = [r for r in runs if r['outcome'] != 'skipped' and r['moving']]
    assert len(moving) == 2
    differs = False
    for r in moving:
        sc = campaign.Scenario(**{k: (tuple(r[k]) if k in ('start', 'goal') else r[k])
                                  for k in campaign.Scenario.__dataclass_fields__})
        direct = campaign.run_sim(dataclasses.replace(sc, moving=0), 'xq5', V_MAX)
        assert r['baseline_outcome'] == direct['outcome']
        if direct['reached']:
            assert r['baseline_travel_time_s'] == pytest.approx(direct['travel_time_s'])
        else:
            assert r['baseline_travel_time_s'] is None
        differs |= r['baseline_travel_time_s'] != r['travel_time_s']
    # on these seeds a disc changes some run's time, so a baseline that kept the discs shows
    assert differs
    b = doc['summary']['sim']['baseline']
    both = [r for r in moving if r['reached'] and r['baseline_travel_time_s'] is not None]
    assert b['compared'] == len(both)
    assert b['travel_time_median_s'] == pytest.approx(
        statistics.median(r['travel_time_s'] for r in both))
    assert 'travel time vs the same scenarios without moving discs: median' in p.stdout
