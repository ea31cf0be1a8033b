"""Every bad input on the command line: exit 2, one line on stderr starting with the program's
name, nothing on stdout, no traceback. Run in-process (an exception escaping would fail the
test); a few cases also as real processes, where a traceback would show on stderr."""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

from fusion_nav.__main__ import main as fusion_nav_main

ROOT = Path(__file__).resolve().parents[1]
MAP = str(ROOT / 'maps' / 'dwa_map2.yaml')
PAPER = str(ROOT / 'maps' / 'paper_30x30.yaml')
SIM = ['sim', '--map', MAP, '--start', '0', '0', '0', '--goal', '10', '4']
PLAN = ['plan', '--map', PAPER, '--start', '5', '2', '--goal', '23', '25']


def write_map(folder: Path, resolution: str = '0.05', size: tuple[int, int] = (20, 20),
              extra: str = '') -> str:
    (folder / 'm.pgm').write_bytes(b'P5\n%d %d\n255\n' % size + bytes([254]) * (size[0] * size[1]))
    (folder / 'm.yaml').write_text(f'image: m.pgm\nresolution: {resolution}\n'
                                   f'origin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n'
                                   f'free_thresh: 0.196\n{extra}')
    return str(folder / 'm.yaml')


CASES = {
    # argv, the program named on the line, a word the message must hold
    'no sub-command': ([], 'python -m fusion_nav', 'required'),
    'unknown sub-command': (['bogus'], 'python -m fusion_nav', 'invalid choice'),
    'sim unknown option': (SIM + ['--bogus'], 'fusion_nav sim', '--bogus'),
    'sim missing arguments': (['sim', '--bogus'], 'fusion_nav sim', 'required'),
    'sim negative seed': (SIM + ['--seed', '-1'], 'fusion_nav sim', '--seed'),
    'sim huge seed': (SIM + ['--seed', str(2 ** 40)], 'fusion_nav sim', 'cap'),
    'sim seed not a number': (SIM + ['--seed', 'x'], 'fusion_nav sim', 'integer'),
    'sim negative obstacles': (SIM + ['--obstacles', '-3'], 'fusion_nav sim', '--obstacles'),
    'sim huge obstacles': (SIM + ['--obstacles', '1000000'], 'fusion_nav sim', 'cap'),
    'sim huge moving': (SIM + ['--moving', '100000'], 'fusion_nav sim', 'cap'),
    'sim nan start': (['sim', '--map', MAP, '--start', 'nan', '0', '0', '--goal', '1', '1'],
                      'fusion_nav sim', 'finite'),
    'sim inf goal': (['sim', '--map', MAP, '--start', '0', '0', '0', '--goal', 'inf', '1'],
                     'fusion_nav sim', 'finite'),
    'sim huge timeout': (SIM + ['--timeout', '1e300'], 'fusion_nav sim', 'cap'),
    'sim zero timeout': (SIM + ['--timeout', '0'], 'fusion_nav sim', '--timeout'),
    'sim negative theta': (SIM + ['--theta', '-1'], 'fusion_nav sim', '--theta'),
    'sim unknown preset': (SIM + ['--preset', 'bogus'], 'fusion_nav sim', 'preset'),
    'sim missing map': (['sim', '--map', '/nonexistent/m.yaml', '--start', '0', '0', '0',
                         '--goal', '1', '1'], 'fusion_nav sim', 'not found'),
    'sim start in a wall': (['sim', '--map', PAPER, '--start', '0.0', '0.0', '0', '--goal',
                             '23', '25'], 'fusion_nav sim', 'start'),
    'sim goal off the map': (['sim', '--map', MAP, '--start', '0', '0', '0', '--goal', '500',
                              '4'], 'fusion_nav sim', 'goal'),
    'plan unknown option': (PLAN + ['--bogus'], 'fusion_nav plan', '--bogus'),
    'plan nan goal': (['plan', '--map', PAPER, '--start', '5', '2', '--goal', 'nan', '1'],
                      'fusion_nav plan', 'finite'),
    'plan negative radius': (PLAN + ['--robot-radius', '-1'], 'fusion_nav plan', 'radius'),
    'plan unknown algorithm': (PLAN + ['--algorithm', 'dijkstra'], 'fusion_nav plan',
                               'invalid choice'),
    'plan start in a wall': (['plan', '--map', PAPER, '--start', '0.0', '0.0', '--goal', '23',
                              '25'], 'fusion_nav plan', 'start'),
}


def run_in_process(argv, capsys) -> tuple[int, str, str]:
    try:
        code = fusion_nav_main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_line(code, out, err, prog, word) -> None:
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert out == '', out
    assert len(lines) == 1, err
    assert lines[0].startswith(f'{prog}: error: '), lines[0]
    assert word.lower() in lines[0].lower(), lines[0]
    assert 'Traceback' not in err


@pytest.mark.parametrize('case', sorted(CASES))
def test_bad_input_is_one_line_and_exit_2(case, capsys):
    argv, prog, word = CASES[case]
    assert_one_line(*run_in_process(argv, capsys), prog, word)


@pytest.mark.parametrize('case, resolution, size, word', [
    ('huge resolution', '1.0e+300', (20, 20), 'resolution'),
    ('tiny resolution', '1e-9', (20, 20), 'resolution'),
    ('resolution as text', 'fine', (20, 20), 'resolution'),
    ('map smaller than the robot', '0.05', (1, 1), 'start'),
])
def test_bad_maps_are_one_line_and_exit_2(tmp_path, capsys, case, resolution, size, word):
    path = write_map(tmp_path, resolution, size)
    argv = ['sim', '--map', path, '--start', '0.02', '0.02', '0', '--goal', '0.03', '0.03']
    assert_one_line(*run_in_process(argv, capsys), 'fusion_nav sim', word)


def test_start_equal_to_goal_is_reached_at_once(capsys):
    code, out, err = run_in_process(['sim', '--map', MAP, '--start', '1', '1', '0', '--goal',
                                     '1', '1', '--json'], capsys)
    assert code == 0, err
    assert '"reached": true' in out and '"collisions": 0' in out


@pytest.mark.parametrize('argv, prog', [
    (SIM + ['--seed', '-1'], 'fusion_nav sim'),
    (SIM + ['--timeout', '1e300'], 'fusion_nav sim'),
    (['bogus'], 'python -m fusion_nav'),
])
def test_as_a_process_no_traceback(argv, prog):
    p = subprocess.run([sys.executable, '-m', 'fusion_nav', *argv], cwd=ROOT, capture_output=True,
                       text=True, timeout=120, env=os.environ.copy())
    assert p.returncode == 2 and p.stdout == ''
    assert 'Traceback' not in p.stderr
    assert p.stderr.strip().splitlines() == [p.stderr.strip()]
    assert p.stderr.startswith(f'{prog}: error: ')
