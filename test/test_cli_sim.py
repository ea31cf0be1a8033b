"""``python -m fusion_nav sim``: exit codes, JSON output, errors (run as a subprocess)."""
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAP = str(ROOT / 'maps' / 'dwa_map2.yaml')


def sim(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'fusion_nav', 'sim', *args], cwd=ROOT,
                          env=os.environ.copy(), capture_output=True, text=True, timeout=timeout)


def test_reaches_and_prints_json(tmp_path):
    png = tmp_path / 'run.png'
    p = sim('--map', MAP, '--start', '0', '0', '0', '--goal', '10', '4', '--json',
            '--plot', str(png))
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for key in ('reached', 'collisions', 'travel_time_s', 'length_m', 'turning_angle_deg',
                'min_clearance_m', 'plan_time_s'):
        assert key in d
    assert d['reached'] is True and d['collisions'] == 0
    # the XQ-5 (v_max 0.4 m/s) drives about the planned length (12.06 m on dwa_map2)
    assert abs(d['length_m'] - 12.06) <= 0.1 * 12.06
    assert d['length_m'] / 0.4 <= d['travel_time_s'] <= 1.3 * d['length_m'] / 0.4
    assert png.stat().st_size > 1000


def test_not_reached_exits_1():
    p = sim('--map', MAP, '--start', '0', '0', '0', '--goal', '10', '4', '--timeout', '2',
            '--json')
    assert p.returncode == 1, p.stderr
    d = json.loads(p.stdout)
    assert d['reached'] is False and d['status'] == 'timeout'


@pytest.mark.parametrize('args', [
    ['--map', 'no/such/map.yaml', '--start', '0', '0', '0', '--goal', '10', '4'],
    ['--map', MAP, '--start', '0', 'x', '0', '--goal', '10', '4'],
    ['--map', MAP, '--start', '0', '0', '0', '--goal', '40', '4'],
    ['--map', MAP, '--start', '0', '0', '0', '--goal', '10', '4', '--obstacles', '-1'],
    ['--map', MAP, '--start', '0', '0', '0', '--goal', '10', '4', '--preset', 'nope'],
    ['--map', MAP, '--start', '0', '0', '0'],
])
def test_bad_input_exits_2_with_one_line(args):
    p = sim(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('fusion_nav sim: error: '), p.stderr
