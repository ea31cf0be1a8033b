#!/usr/bin/env python3
"""Put known, plausible bugs into a copy of the package one at a time and check that the tests
catch each one (a test fails). Part of ``make mutation``; exit 1 if any bug survives.

Each bug is a one-line edit (exact text -> replacement) with the tests expected to catch it.
The copy is made from the files git tracks, so the working tree is never touched."""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fusion_nav.cli.args import StrictParser  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

BUGS = {
    'adaptive cost from the parent g': (
        'fusion_nav/core/planning/astar.py',
        'f = adaptive_cost(ng, h, 1.0) if adaptive else traditional_cost(ng, h)',
        'f = adaptive_cost(gc, h, 1.0) if adaptive else traditional_cost(ng, h)',
        ['test/test_oracles.py', 'test/test_astar.py']),
    'Douglas-Peucker corner rule and instead of or': (
        'fusion_nav/core/planning/douglas_peucker.py',
        '                                       or _cell_blocked(blocked, i, j + sj)):',
        '                                       and _cell_blocked(blocked, i, j + sj)):',
        ['test/test_oracles.py', 'test/test_postprocess.py', 'test/test_properties.py']),
    'trajcost counts points after the first collision': (
        'fusion_nav/core/control/dwa.py',
        'if first_hit[s] < 0:    # points from the first collision on are unreachable: 0',
        'if True:    # points from the first collision on are unreachable: 0',
        ['test/test_oracles_dwa.py', 'test/test_dwa.py']),
    'map threshold > instead of >=': (
        'fusion_nav/core/maps/map_io.py',
        '    values[p >= occupied_thresh] = OCCUPIED',
        '    values[p > occupied_thresh] = OCCUPIED',
        ['test/test_properties.py', 'test/test_map_io.py']),
    'corner cutting allowed in the search': (
        'fusion_nav/core/planning/astar.py',
        'if not corner_cutting and (blocked_pad[cur + off_x[k]]',
        'if corner_cutting and (blocked_pad[cur + off_x[k]]',
        ['test/test_oracles.py', 'test/test_properties.py']),
}


def tracked_copy(dest: Path) -> None:
    files = subprocess.run(['git', 'ls-files', '-z'], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split('\0')
    for name in filter(None, files):
        src, dst = ROOT / name, dest / name
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(src.read_bytes())


def check(name: str, work: Path) -> tuple[bool, str]:
    path, old, new, tests = BUGS[name]
    target = work / path
    text = target.read_text()
    if text.count(old) != 1:
        return False, f'the line to change is not in {path} (the code moved: update {name!r})'
    target.write_text(text.replace(old, new))
    try:
        env = dict(os.environ, PYTHONPATH=str(work))
        run = subprocess.run([sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider',
                              *tests], cwd=work, env=env, capture_output=True, text=True)
    finally:
        target.write_text(text)
    lines = run.stdout.strip().splitlines()
    return run.returncode != 0, lines[-1] if lines else run.stderr.strip()[-200:]


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog='seeded_bugs.py', description=__doc__.splitlines()[0])
    parser.add_argument('--only', choices=sorted(BUGS), action='append',
                        help='check just this bug (repeatable)')
    args = parser.parse_args(argv)
    names = args.only or list(BUGS)
    survived = 0
    with tempfile.TemporaryDirectory(prefix='fusion_nav_bugs_') as tmp:
        work = Path(tmp)
        tracked_copy(work)
        for name in names:
            caught, summary = check(name, work)
            survived += not caught
            print(f'{"caught  " if caught else "SURVIVED"}  {name}: {summary}', flush=True)
    print(f'{len(names) - survived} of {len(names)} seeded bugs caught')
    return 1 if survived else 0


if __name__ == '__main__':
    sys.exit(main())
