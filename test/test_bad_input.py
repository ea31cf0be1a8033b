"""Every bad input on the command line: exit 2, one line on stderr starting with the program's
name, nothing on stdout, no traceback. Run in-process (an exception escaping would fail the
test); a few cases also as real processes, where a traceback would show on stderr. Every
script in scripts/ refuses an unknown option, negative and non-finite numbers, counts beyond
their caps and out-of-range seeds as a real process, before any work (each case ends within
seconds; the scripts parse before importing numba or rclpy where they can)."""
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
    'sim negative moving speed': (SIM + ['--moving-speed', '-0.2'], 'fusion_nav sim',
                                  '--moving-speed'),
    'sim nan moving speed': (SIM + ['--moving-speed', 'nan'], 'fusion_nav sim', 'finite'),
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


SEED_MAX = 2 ** 32 - 1
CAMPAIGN, FLEET = 'campaign: ', 'campaign: error: '       # the campaign's own prefixes
FLEET_ARGS = ['--robots', '2']
SCRIPT_CASES = {
    # script, argv, the start of the line, a word the message must hold
    'demo unknown option': ('demo.py', ['--bogus'], 'demo.py: error: ', '--bogus'),
    'demo negative repeats': ('demo.py', ['--repeats', '-1'], 'demo.py: error: ', '--repeats'),
    'demo nan repeats': ('demo.py', ['--repeats', 'nan'], 'demo.py: error: ', 'integer'),
    'demo huge repeats': ('demo.py', ['--repeats', '1000000000'], 'demo.py: error: ', 'cap'),
    'make_dwa_maps unknown option': ('make_dwa_maps.py', ['--bogus', '1'],
                                     'make_dwa_maps.py: error: ', '--bogus'),
    'make_dwa_maps stray argument': ('make_dwa_maps.py', ['-1'], 'make_dwa_maps.py: error: ',
                                     'unrecognized'),
    'make_fleet_maps unknown option': ('make_fleet_maps.py', ['--bogus'],
                                       'make_fleet_maps.py: error: ', '--bogus'),
    'make_fleet_maps missing value': ('make_fleet_maps.py', ['--out-dir'],
                                      'make_fleet_maps.py: error: ', 'expected one argument'),
    'make_paper_map unknown option': ('make_paper_map.py', ['--bogus'],
                                      'make_paper_map.py: error: ', '--bogus'),
    'make_paper_map stray argument': ('make_paper_map.py', ['nan'],
                                      'make_paper_map.py: error: ', 'unrecognized'),
    'make_warehouse_map unknown option': ('make_warehouse_map.py', ['--bogus'],
                                          'make_warehouse_map.py: error: ', '--bogus'),
    'plot_bag unknown option': ('plot_bag.py', ['bag', 'out.png', '--bogus'],
                                'plot_bag.py: error: ', '--bogus'),
    'plot_bag missing arguments': ('plot_bag.py', [], 'plot_bag.py: error: ', 'required'),
    'plot_bag negative time': ('plot_bag.py', ['bag', 'out.png', '--at', '-1'],
                               'plot_bag.py: error: ', '--at'),
    'plot_bag nan time': ('plot_bag.py', ['bag', 'out.png', '--at', 'nan'],
                          'plot_bag.py: error: ', 'finite'),
    'plot_bag not a bag': ('plot_bag.py', ['/nonexistent/bag', 'out.png'],
                           'plot_bag.py: error: ', 'rosbag2'),
    'bench_record unknown option': ('bench_record.py', ['--bogus'], 'bench_record.py: error: ',
                                    '--bogus'),
    'bench_record negative timeout': ('bench_record.py', ['--timeout', '-1'],
                                      'bench_record.py: error: ', '--timeout'),
    'bench_record inf rtf': ('bench_record.py', ['--rtf', 'inf'], 'bench_record.py: error: ',
                             'finite'),
    'bench_record huge rtf': ('bench_record.py', ['--rtf', '1e9'], 'bench_record.py: error: ',
                              'cap'),
    'bench_record huge timeout': ('bench_record.py', ['--timeout', '1e300'],
                                  'bench_record.py: error: ', 'cap'),
    'bench_wiper unknown option': ('bench_wiper.py', ['--bogus'], 'bench_wiper.py: error: ',
                                   'unrecognized'),
    'bench_wiper negative speed': ('bench_wiper.py', ['--speeds', '0.3', '-0.5'],
                                   'bench_wiper.py: error: ', '> 0'),
    'bench_wiper nan width': ('bench_wiper.py', ['--width', 'nan'], 'bench_wiper.py: error: ',
                              'finite'),
    'bench_wiper narrow width': ('bench_wiper.py', ['--width', '1.0'],
                                 'bench_wiper.py: error: ', '>= 1.5'),
    'bench_wiper many speeds': ('bench_wiper.py', ['--speeds'] + ['0.3'] * 21,
                                'bench_wiper.py: error: ', 'cap'),
    'bench_dwa unknown option': ('bench_dwa.py', ['--bogus'], 'bench_dwa.py: error: ',
                                 '--bogus'),
    'bench_dwa negative tracks': ('bench_dwa.py', ['--tracks', '-1'], 'bench_dwa.py: error: ',
                                  '--tracks'),
    'bench_dwa too few steps': ('bench_dwa.py', ['--steps', '1'], 'bench_dwa.py: error: ',
                                '>= 2'),
    'bench_dwa nan steps': ('bench_dwa.py', ['--steps', 'nan'], 'bench_dwa.py: error: ',
                            'integer'),
    'bench_dwa huge trajectories': ('bench_dwa.py', ['--trajectories', '1000000000'],
                                    'bench_dwa.py: error: ', 'cap'),
    'run_experiments unknown option': ('run_experiments.py', ['--bogus'],
                                       'run_experiments.py: error: ', '--bogus'),
    'run_experiments negative seeds': ('run_experiments.py', ['--seeds', '-1'],
                                       'run_experiments.py: error: ', '--seeds'),
    'run_experiments inf seeds': ('run_experiments.py', ['--seeds', 'inf'],
                                  'run_experiments.py: error: ', 'integer'),
    'run_experiments huge seeds': ('run_experiments.py', ['--seeds', '100000'],
                                   'run_experiments.py: error: ', 'cap'),
    'run_experiments 3 workers': ('run_experiments.py', ['--workers', '3'],
                                  'run_experiments.py: error: ', 'cap'),
    'bench_planners unknown option': ('bench_planners.py', ['--bogus'],
                                      'bench_planners.py: error: ', '--bogus'),
    'bench_planners negative pairs': ('bench_planners.py', ['--scaling', '--pairs', '-1'],
                                      'bench_planners.py: error: ', '--pairs'),
    'bench_planners nan repeats': ('bench_planners.py', ['--repeats', 'nan'],
                                   'bench_planners.py: error: ', 'integer'),
    'bench_planners huge size': ('bench_planners.py', ['--scaling', '--sizes', '500', '100000'],
                                 'bench_planners.py: error: ', 'cap'),
    'bench_ros unknown option': ('bench_ros.py', ['--bogus'], 'bench_ros.py: error: ',
                                 '--bogus'),
    'bench_ros negative repeats': ('bench_ros.py', ['--repeats', '-1'], 'bench_ros.py: error: ',
                                   '--repeats'),
    'bench_ros nan rtf': ('bench_ros.py', ['--rtf', '1', 'nan'], 'bench_ros.py: error: ',
                          'finite'),
    'bench_ros huge rtf': ('bench_ros.py', ['--rtf', '1e6'], 'bench_ros.py: error: ', 'cap'),
    'bench_ros huge repeats': ('bench_ros.py', ['--repeats', '100000'], 'bench_ros.py: error: ',
                               'cap'),
    'campaign unknown option': ('campaign.py', ['--bogus'], CAMPAIGN, '--bogus'),
    'campaign negative runs': ('campaign.py', ['--runs', '-1'], CAMPAIGN, '--runs'),
    'campaign inf timeout': ('campaign.py', ['--timeout', 'inf'], CAMPAIGN, 'finite'),
    'campaign huge runs': ('campaign.py', ['--runs', '10000000'], CAMPAIGN, 'cap'),
    'campaign negative seed': ('campaign.py', ['--seed', '-1'], CAMPAIGN, '--seed'),
    'campaign nan moving speed': ('campaign.py', ['--moving-speed', '0.1', 'nan'], CAMPAIGN,
                                  'finite'),
    'fleet unknown option': ('campaign.py', FLEET_ARGS + ['--bogus'], FLEET, '--bogus'),
    'fleet negative runs': ('campaign.py', FLEET_ARGS + ['--runs', '-1'], FLEET, '--runs'),
    'fleet nan rtf': ('campaign.py', FLEET_ARGS + ['--rtf', 'nan'], FLEET, 'finite'),
    'fleet huge runs': ('campaign.py', FLEET_ARGS + ['--runs', '1000000'], FLEET, 'cap'),
    'fleet negative seed': ('campaign.py', FLEET_ARGS + ['--seed', '-1'], FLEET, '--seed'),
    # run seeds are 1000 x seed + run: the last one, 4294967000 + 999, is beyond 2**32 - 1
    'fleet run seeds beyond 32 bits': ('campaign.py', FLEET_ARGS + ['--seed', '4294967',
                                                                    '--runs', '1000'],
                                       FLEET, '32-bit'),
    'fleet negative robots': ('campaign.py', ['--robots', '2', '-1'], FLEET, '--robots'),
}


def script_env() -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '171'), PYTHONPATH=str(ROOT))
    return env


@pytest.mark.parametrize('case', sorted(SCRIPT_CASES))
def test_script_bad_input_is_one_line_and_exit_2(case, tmp_path):
    script, argv, start, word = SCRIPT_CASES[case]
    # cwd: a fresh folder, so a script that wrongly went on to write would leave files there
    p = subprocess.run([sys.executable, str(ROOT / 'scripts' / script), *argv], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60, env=script_env())
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert p.stdout == '', p.stdout
    assert 'Traceback' not in p.stderr
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith(start), lines[0]
    assert word.lower() in lines[0].lower(), lines[0]
    assert list(tmp_path.iterdir()) == []

