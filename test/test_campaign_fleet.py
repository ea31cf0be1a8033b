"""The multi-robot campaign (``scripts/campaign.py --robots ...``): seeded runs, the summary
rate, bad input."""
import io
import json
from pathlib import Path
import subprocess
import sys

import pytest

from fusion_nav.campaign_fleet import FleetRun, main, make_runs, summarise

ROOT = Path(__file__).resolve().parents[1]


def test_runs_cycle_the_robot_counts_and_seed_from_the_campaign_seed():
    runs = make_runs([2, 3, 4], 2, 5, 'm.yaml', 'circle', None)
    assert [r.robots for r in runs] == [2, 3, 4, 2, 3, 4]
    assert [r.seed for r in runs] == [5000, 5001, 5002, 5003, 5004, 5005]
    cmd = FleetRun(0, 2, 7, str(ROOT / 'maps' / 'room_10x10.yaml'), 'circle', None)
    assert cmd.sim_command() == ('python -m fusion_nav sim --map maps/room_10x10.yaml '
                                 '--robots 2 --exchange circle --seed 7')
    assert '--robots 2 --exchange circle --seed 7' in cmd.ros_command(4.0)


def test_summary_counts_a_run_as_success_only_when_every_robot_reached_untouched():
    rows = [{'robots': 2, 'outcome': 'success', 'reached': 2, 'collisions': 0, 'makespan_s': 20.0},
            {'robots': 2, 'outcome': 'failure', 'reached': 2, 'collisions': 2, 'makespan_s': 30.0},
            {'robots': 3, 'outcome': 'failure', 'reached': 2, 'collisions': 0, 'makespan_s': 90.0},
            {'robots': 3, 'outcome': 'error', 'reason': 'x'}]
    s = summarise(rows)
    assert s['by_robots']['2'] == {'runs': 2, 'success': 1, 'success_rate': 0.5,
                                   'all_reached': 2, 'contact_free': 1, 'errors': 0,
                                   'median_makespan_s': 20.0}
    assert s['by_robots']['3']['success'] == 0 and s['by_robots']['3']['errors'] == 1
    assert s['all']['runs'] == 4 and s['all']['success_rate'] == 0.25


def test_a_sim_campaign_writes_rows_and_summary(tmp_path):
    out = io.StringIO()
    path = tmp_path / 'c.json'
    assert main(['--robots', '2', '--runs', '1', '--workers', '1', '--seed', '0',
                 '--json', str(path)], out=out) == 0
    doc = json.loads(path.read_text())
    (row,) = doc['runs']
    assert row['robots'] == 2 and row['outcome'] in ('success', 'failure')
    assert doc['summary']['sim']['all']['runs'] == 1
    assert 'every robot reached, no contact' in out.getvalue()


@pytest.mark.parametrize('args', [['--robots', '0'], ['--robots', '3', '--layout', 'corridor'],
                                  ['--robots', '2', '--workers', '5'],
                                  ['--robots', '2', '--map', 'no/such.yaml']])
def test_bad_input_exits_2_with_one_line(args):
    p = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'campaign.py'), *args],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('campaign: error: '), p.stderr
