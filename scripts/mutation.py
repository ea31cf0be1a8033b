#!/usr/bin/env python3
"""Mutation testing of the algorithm modules with mutmut, then a score per module.

``make mutation`` (long: hours on 2 cores; not part of ``make test``). mutmut's settings are in
setup.cfg ([mutmut]); this script runs it on the modules asked for and reads the results from
``mutants/<module>.meta``: killed / (killed + survived + timeout), "no tests" counted as
survived. mutmut does not mutate decorated functions, so the numba kernels (@njit) are outside
its reach: ``scripts/seeded_bugs.py`` puts known bugs into those.
"""
from __future__ import annotations

from collections import Counter
import json
from pathlib import Path
import subprocess
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fusion_nav.cli.args import StrictParser  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODULES = ('fusion_nav/core/planning/astar.py', 'fusion_nav/core/planning/douglas_peucker.py',
           'fusion_nav/core/planning/bspline.py', 'fusion_nav/core/control/dwa.py',
           'fusion_nav/core/control/controller.py', 'fusion_nav/core/maps/map_io.py',
           'fusion_nav/core/navigation/obstacle_layer.py')
STATUS = {1: 'killed', 3: 'killed', 0: 'survived', 5: 'no tests', 33: 'no tests',
          36: 'timeout', 24: 'timeout', -24: 'timeout', 152: 'timeout', None: 'not checked'}


def score(meta: Path) -> Counter:
    codes = json.loads(meta.read_text())['exit_code_by_key'].values()
    return Counter(STATUS.get(code, 'suspicious') for code in codes)


def main(argv: list[str] | None = None) -> int:
    parser = StrictParser(prog='mutation.py', description=__doc__.splitlines()[0])
    parser.add_argument('modules', nargs='*', default=list(MODULES), metavar='MODULE.py',
                        help='files to mutate (default: the algorithm modules)')
    parser.add_argument('--max-children', type=int, default=2, help='parallel mutants')
    parser.add_argument('--report-only', action='store_true',
                        help='print the scores of an earlier run without running mutmut')
    args = parser.parse_args(argv)
    for module in args.modules:
        if not (ROOT / module).is_file():
            parser.error(f'no such module: {module}')
    if not args.report_only:
        names = [module.removesuffix('.py').replace('/', '.') + '*' for module in args.modules]
        run = subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children',
                              str(args.max_children), *names], cwd=ROOT)
        if run.returncode not in (0, 1):
            print(f'mutation.py: error: mutmut ended with status {run.returncode}',
                  file=sys.stderr)
            return 2
    print(f'{"module":46s} {"killed":>7s} {"survived":>8s} {"no tests":>8s} {"timeout":>7s} '
          f'{"score":>6s}')
    for module in args.modules:
        meta = ROOT / 'mutants' / f'{module}.meta'
        if not meta.is_file():
            print(f'{module:46s} (not run)')
            continue
        c = score(meta)
        judged = c['killed'] + c['survived'] + c['no tests'] + c['timeout']
        pct = 100.0 * (c['killed'] + c['timeout']) / judged if judged else float('nan')
        print(f'{module:46s} {c["killed"]:7d} {c["survived"]:8d} {c["no tests"]:8d} '
              f'{c["timeout"]:7d} {pct:5.1f}%' + (f'  ({c["not checked"]} not checked)'
                                                  if c['not checked'] else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
