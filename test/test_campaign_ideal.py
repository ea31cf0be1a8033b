"""scripts/campaign_ideal.py: the ideal robot in campaign rows, its summary, bad input."""
import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from fusion_nav import campaign, campaign_ideal
from fusion_nav.core import load_preset, run_navigation

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / 'maps' / 'paper_30x30.yaml')
ROBOT = load_preset('xq5')[0]


def test_no_run_of_the_robot_beats_the_ideal_robot_in_the_same_world():
    """Physics: the ideal robot of a campaign row (rebuilt from the row alone) is at least as
    fast as the robot was in that row's run, with the discs and without (within one step of
    the ideal search, its cells' few centimetres). The run's discs move at 0.55 m/s."""
    info = campaign.prepare_map(PAPER, ROBOT.radius + campaign.EXTRA_CLEARANCE)
    sc = campaign.make_scenario(10, 3, [info], [0], [2], ROBOT.v_max, moving_speed=(0.55, 0.55))
    row = campaign.run_sim(sc, 'xq5', ROBOT.v_max)
    assert row['outcome'] == 'success' and not row['collisions']
    ideal = campaign_ideal.ideal_of_row(row, 'xq5', 0.0)
    step = 0.05 / ROBOT.v_max
    assert ideal['ideal_trapped_s'] is None
    assert 0.0 < ideal['ideal_baseline_s'] <= ideal['ideal_travel_time_s']
    assert ideal['ideal_travel_time_s'] <= row['travel_time_s'] + step
    # the straight line at v_max bounds the ideal robot from below (the octagon's 6 %)
    straight = (row['distance_m'] - 0.25) / (1.061 * ROBOT.v_max)
    assert ideal['ideal_baseline_s'] >= straight - step


def test_the_rows_world_is_the_one_its_run_drove_in():
    """The run's own world, read from the simulator at its first state, against the world
    rebuilt from the campaign row alone: the same discs where they started, the same static
    obstacles."""
    info = campaign.prepare_map(PAPER, ROBOT.radius + campaign.EXTRA_CLEARANCE)
    sc = campaign.make_scenario(4, 5, [info], [2], [4], ROBOT.v_max)
    seen = []

    def observe(kind, t, data):
        if kind == 'state' and not seen:
            w = data['sim'].world
            seen.append((w.moving.copy(), w.box_array.copy(), w.circle_array.copy()))

    run_navigation(campaign._grid(sc.map_path), sc.start, sc.goal, preset='xq5',
                   obstacles=sc.obstacles, moving=sc.moving, seed=sc.seed, timeout_s=0.5,
                   moving_speed=sc.moving_speed, observer=observe)
    row = campaign._base_row('sim', sc)
    world = campaign_ideal.row_world(row, ROBOT.radius)
    moving, boxes, circles = seen[0]
    assert len(moving) == 4 and len(boxes) == 2
    np.testing.assert_allclose(world.moving, moving, atol=0.05 * 0.6)   # one 0.05 s step
    np.testing.assert_array_equal(world.box_array, boxes)
    np.testing.assert_array_equal(world.circle_array, circles)
    assert not len(campaign_ideal.row_world(row, ROBOT.radius, with_discs=False).moving)


def _row(name, ideal, base, trapped=None, reached=True, contact=0, t=None, t0=None):
    return {'mode': 'sim', 'moving': 2, 'outcome': 'success' if reached else 'timeout',
            'map_name': name, 'reached': reached, 'collisions': contact,
            'travel_time_s': t, 'baseline_outcome': 'success', 'baseline_travel_time_s': t0,
            'ideal_margin_m': 0.05,
            'ideal_travel_time_s': ideal, 'ideal_baseline_s': base, 'ideal_trapped_s': trapped}


def test_summary_against_hand_counts():
    rows = [_row('a', 10.0, 10.0, t=12.0, t0=11.0),
            _row('a', 12.0, 10.0, t=15.0, t0=10.0),
            _row('b', None, 9.0, reached=False, contact=1),
            _row('b', None, 9.0, trapped=4.0, contact=1, t=30.0, t0=10.0),
            _row('b', 20.0, 10.0, t=20.0, t0=12.0)]
    s = campaign_ideal.ideal_summary(rows)
    assert s['runs'] == 5 and s['ideal_trapped'] == 1
    assert s['ideal_blocked'] == {'runs': 2, 'contact': 2, 'reached': 1}
    assert s['ideal_passable'] == {'runs': 3, 'contact': 0, 'reached': 3}
    assert s['ideal_ratio_of_medians'] == pytest.approx(12.0 / 10.0)       # 10 12 20 / 10 10 10
    assert s['ratio_of_medians'] == pytest.approx(17.5 / 10.5)             # 4 reached runs
    assert s['ratio_of_medians_passable'] == pytest.approx(15.0 / 11.0)
    assert s['by_map'] == {'a': {'runs': 2, 'ideal_blocked': 0},
                           'b': {'runs': 3, 'ideal_blocked': 2}}
    text = '\n'.join(campaign_ideal.format_ideal(s))
    assert 'cannot arrive within the timeout: 2/5 (40.0 %)' in text
    assert 'b: 2/3 (66.7 %) cannot be passed' in text
    skipped = dict(rows[0], outcome='skipped')
    assert campaign_ideal.counted([skipped, dict(rows[0], moving=0), rows[0]]) == [rows[0]]


def test_excess_over_the_ideal_delay_and_faster_runs_against_hand_counts():
    """Per run, (robot with - robot without) - (ideal with - ideal without), only where both
    robots arrived both ways; quantiles by linear interpolation (hand-computed: -2, 1, 3 give
    p25 -0.5, median 1, p75 2, p90 2.6), totals per map; a run of the robot without contact
    faster than the ideal robot is counted (it would mean a broken oracle)."""
    rows = [_row('a', 10.0, 10.0, t=12.0, t0=11.0),              # 1 - 0 = 1
            _row('a', 12.0, 10.0, t=15.0, t0=10.0),              # 5 - 2 = 3
            _row('b', None, 9.0, t=30.0, t0=10.0),               # the ideal robot blocked
            _row('b', 20.0, 10.0, t=20.0, t0=12.0),              # 8 - 10 = -2
            _row('b', 20.0, 10.0, reached=False, t=None, t0=12.0),
            _row('c', 20.0, None, t=25.0, t0=12.0)]              # no ideal time without discs
    e = campaign_ideal.ideal_summary(rows)['excess']
    assert e['runs'] == 3
    assert (e['p25'], e['median'], e['p75'], e['p90']) == pytest.approx((-0.5, 1.0, 2.0, 2.6))
    assert e['total'] == pytest.approx(2.0)
    assert e['by_map'] == pytest.approx({'a': 4.0, 'b': -2.0})
    text = '\n'.join(campaign_ideal.format_ideal(campaign_ideal.ideal_summary(rows)))
    assert 'p25 -0.5 s, median 1.0 s, p75 2.0 s, p90 2.6 s; total 2 s, most on a 4 s' in text
    fast = [_row('a', 10.0, 8.0, t=9.5, t0=9.0), _row('a', 10.0, 8.0, t=9.5, t0=9.0, contact=1),
            _row('a', 10.0, 8.0, t=10.0, t0=9.0)]
    s = campaign_ideal.ideal_summary(fast)
    assert (s['faster_than_ideal'], s['clean']) == (1, 2)
    assert 'faster than the ideal robot: 1 of 2 reached without contact' in \
        '\n'.join(campaign_ideal.format_ideal(s))


@pytest.mark.parametrize('args, message', [
    (['missing.json'], 'not a campaign JSON'),
    (['{bad}', '--margin', '-1'], '--margin'),
    (['{bad}', '--workers', '0'], '--workers'),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, message):
    bad = tmp_path / 'bad.json'
    bad.write_text(json.dumps({'no runs': []}))
    argv = [a.replace('{bad}', str(bad)) for a in args]
    p = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'campaign_ideal.py'), *argv],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 2
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_main_adds_the_ideal_fields_and_prints_the_summary(tmp_path, capsys):
    """A campaign JSON of one counted run with discs and one skipped run: the counted row gets
    the ideal robot's figures (those of ideal_of_row on the same row), the skipped one is
    left out, and the summary names the run count."""
    info = campaign.prepare_map(PAPER, ROBOT.radius + campaign.EXTRA_CLEARANCE)
    sc = campaign.make_scenario(10, 3, [info], [0], [2], ROBOT.v_max)
    row = dict(campaign._base_row('sim', sc), outcome='success', reached=True, collisions=0,
               travel_time_s=40.0, baseline_travel_time_s=30.0)
    skipped = dict(row, outcome='skipped', index=11)
    src, out = tmp_path / 'c.json', tmp_path / 'ideal.json'
    src.write_text(json.dumps({'settings': {}, 'runs': [row, skipped]}))
    assert campaign_ideal.main([str(src), '--workers', '1', '--margin', '0.1',
                                '--json', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'discs widened by 0.1 m), 1 run(s) with discs' in text
    (got,) = json.loads(out.read_text())['runs']
    assert got['index'] == row['index']
    assert {k: got[k] for k in got if k.startswith('ideal_')} == \
        campaign_ideal.ideal_of_row(row, 'xq5', 0.1)


@pytest.mark.parametrize('change, message', [
    ({'map_path': 'gone/nowhere.yaml'}, 'nowhere.yaml'),
    ({'timeout_s': None, 'start': None}, 'lacks the field'),
])
def test_a_row_that_cannot_be_rebuilt_exits_2_with_one_line(tmp_path, change, message):
    """A counted row whose map file is gone, or without a field the world needs: one line
    naming it, exit 2, no traceback."""
    info = campaign.prepare_map(PAPER, ROBOT.radius + campaign.EXTRA_CLEARANCE)
    sc = campaign.make_scenario(10, 3, [info], [0], [2], ROBOT.v_max)
    row = dict(campaign._base_row('sim', sc), outcome='success', reached=True, collisions=0)
    row.update(change)
    for key in [k for k, v in change.items() if v is None]:
        del row[key]
    src = tmp_path / 'c.json'
    src.write_text(json.dumps({'runs': [row]}))
    p = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'campaign_ideal.py'), str(src),
                        '--workers', '1'], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1
