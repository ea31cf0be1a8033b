"""Multi-robot campaign: robots exchanging positions, seeded, in the ROS-free sim and the
ROS stack (``scripts/campaign.py --robots 2 3 4 ...``).

Run ``i`` of ``--runs N`` (per robot count) puts ``n`` robots (cycling through ``--robots``)
on the map with ``fleet_scenario.exchange_positions(grid, n, layout, seed)`` (``circle``: on
a circle, each to the point opposite; ``corridor``: 2 robots swap ends), ``seed = 1000 x
campaign seed + i``. ``sim`` runs ``fleet_run.run_fleet``; ``ros`` runs ``scripts/launch.py
--robots n --exchange layout --seed s`` (the same core call gives the same starts and goals),
each worker on its own ROS_DOMAIN_ID. A run succeeds when every robot reached its goal and
no robot touched anything; the summary gives that rate per robot count, with the command of
every failed run.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
import json
import os
from pathlib import Path
import shlex
import statistics
import sys
import tempfile
import threading
import time
from typing import NoReturn, Sequence

from fusion_nav.cli.args import (
    MAX_RTF,
    MAX_SIM_TIME,
    SEED_MAX,
    StrictParser,
    count,
    fail,
    positive,
    seed,
)

PROG = 'campaign'
MAX_RUNS = 10000                  # runs per robot count
RUN_SEED_STEP = 1000              # run i of campaign seed s has the seed 1000 s + i
ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MAP = ROOT / 'maps' / 'room_10x10.yaml'
EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130


@dataclass(frozen=True)
class FleetRun:
    """One multi-robot scenario of the campaign."""

    index: int
    robots: int
    seed: int
    map_path: str
    layout: str
    timeout_s: float | None

    def sim_command(self) -> str:
        return (f'python -m fusion_nav sim --map {shlex.quote(_rel(self.map_path))} '
                f'--robots {self.robots} --exchange {self.layout} --seed {self.seed}')

    def launch_argv(self, rtf: float, metrics: str | None = None,
                    log_dir: str | None = None) -> list[str]:
        argv = ['--map', self.map_path, '--robots', str(self.robots), '--exchange',
                self.layout, '--seed', str(self.seed), '--rtf', f'{rtf:g}', '--lockstep']
        if self.timeout_s is not None:
            argv += ['--timeout', f'{self.timeout_s:g}']
        if metrics:
            argv += ['--metrics', metrics]
        if log_dir:
            argv += ['--log-dir', log_dir]
        return argv

    def ros_command(self, rtf: float) -> str:
        argv = [a if a != self.map_path else _rel(a) for a in self.launch_argv(rtf)]
        return 'python scripts/launch.py ' + ' '.join(shlex.quote(a) for a in argv)


def _rel(path: str) -> str:
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def make_runs(counts: Sequence[int], runs: int, seed: int, map_path: str, layout: str,
              timeout_s: float | None) -> list[FleetRun]:
    """``runs`` scenarios per robot count, interleaved."""
    out = []
    for i in range(runs * len(counts)):
        out.append(FleetRun(i, counts[i % len(counts)], RUN_SEED_STEP * seed + i, map_path,
                            layout, timeout_s))
    return out


def _row(mode: str, run: FleetRun) -> dict:
    return {'mode': mode, 'index': run.index, 'robots': run.robots, 'seed': run.seed,
            'map': _rel(run.map_path), 'layout': run.layout}


def run_sim(run: FleetRun) -> dict:
    """One scenario through ``run_fleet``: the row (outcome, per-robot figures)."""
    from fusion_nav.core.errors import FusionNavError
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.fleet_run import run_fleet
    from fusion_nav.core.sim.fleet_scenario import exchange_positions
    row = _row('sim', run)
    grid = load_map(run.map_path)
    try:
        starts, goals = exchange_positions(grid, run.robots, run.layout, run.seed)
        res = run_fleet(grid, starts, goals, seed=run.seed, timeout_s=run.timeout_s)
    except FusionNavError as exc:
        return dict(row, outcome='error', reason=str(exc), command=run.sim_command())
    d = res.to_dict()
    t = d['total']
    row.update(outcome='success' if res.success else 'failure', reached=t['reached'],
               collisions=t['collisions'], makespan_s=t['makespan_s'],
               min_clearance_m=t['min_clearance_m'], wall_time_s=res.wall_time_s,
               statuses=[r.status for r in res.robots],
               reasons=[r.reason for r in res.robots if r.status != 'reached'])
    if not res.success:
        row['command'] = run.sim_command()
    return row


def run_ros(run: FleetRun, domain_id: int, rtf: float, pool, work_dir: Path) -> dict:
    """One scenario through ``scripts/launch.py --robots``: the row."""
    row = _row('ros', run)
    run_dir = work_dir / f'run{run.index:04d}'
    run_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = run_dir / 'metrics.json'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    argv = [sys.executable, str(ROOT / 'scripts' / 'launch.py'),
            *run.launch_argv(rtf, str(metrics_path), str(run_dir / 'nodes'))]
    t0 = time.monotonic()
    proc = pool.start(argv, env, run_dir / 'launcher.log')
    timeout = run.timeout_s if run.timeout_s is not None else 300.0
    code = pool.wait(proc, 240.0 + 6.0 * timeout / rtf)
    if pool.stopping.is_set():
        raise KeyboardInterrupt
    m = None
    if metrics_path.is_file():
        try:
            m = json.loads(metrics_path.read_text())
        except ValueError:
            m = None
    row.update(exit_code=code, wall_time_s=time.monotonic() - t0, domain_id=domain_id,
               log_dir=str(run_dir))
    if m is None:
        tail = (run_dir / 'launcher.log').read_text(errors='replace').strip().splitlines()[-3:] \
            if (run_dir / 'launcher.log').is_file() else []
        return dict(row, outcome='error', reason=' | '.join(tail) or f'exit {code}',
                    command=run.ros_command(rtf))
    t = m['total']
    per = list(m['per_robot'].values())
    row.update(outcome='success' if t['success'] else 'failure', reached=t['reached'],
               collisions=t['collisions'], makespan_s=t['makespan_s'],
               min_clearance_m=t['min_clearance_m'], statuses=[r['outcome'] for r in per],
               reasons=[r['reason'] for r in per if r['outcome'] != 'reached'])
    if not t['success']:
        row['command'] = run.ros_command(rtf)
    return row


def _sim_job(run: FleetRun) -> dict:
    return run_sim(run)


def run_sim_mode(runs: Sequence[FleetRun], workers: int, out) -> list[dict]:
    rows = []
    if workers == 1 or len(runs) == 1:
        it = map(_sim_job, runs)
        pool = None
    else:
        import multiprocessing as mp

        from fusion_nav.campaign import _sim_worker_init
        pool = mp.get_context('fork').Pool(min(workers, len(runs)), _sim_worker_init)
        it = pool.imap_unordered(_sim_job, runs, chunksize=1)
    try:
        for row in it:
            rows.append(row)
            print(format_row(row), file=out, flush=True)
        if pool is not None:
            pool.close()
    except BaseException:
        if pool is not None:
            pool.terminate()
        raise
    finally:
        if pool is not None:
            pool.join()
    return sorted(rows, key=lambda r: r['index'])


def run_ros_mode(runs: Sequence[FleetRun], workers: int, rtf: float, out) -> list[dict]:
    from concurrent.futures import ThreadPoolExecutor, as_completed
    import shutil

    from fusion_nav.campaign import LauncherPool
    from fusion_nav.launcher import DomainLock
    workers = min(workers, len(runs))
    locks = [DomainLock(preferred=99 + k, lo=1, hi=101) for k in range(workers)]
    free_ids = [lock.domain_id for lock in locks]
    ids_lock = threading.Lock()
    pool = LauncherPool()
    work_dir = Path(tempfile.mkdtemp(prefix='fusion_nav_fleet_campaign_'))
    rows: list[dict] = []

    def job(run: FleetRun) -> dict:
        with ids_lock:
            domain = free_ids.pop(0)
        try:
            return run_ros(run, domain, rtf, pool, work_dir)
        finally:
            with ids_lock:
                free_ids.append(domain)

    executor = ThreadPoolExecutor(max_workers=workers)
    try:
        for fut in as_completed([executor.submit(job, r) for r in runs]):
            rows.append(fut.result())
            print(format_row(rows[-1]), file=out, flush=True)
    except BaseException:
        pool.stop_all()
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        executor.shutdown(wait=True)
        for lock in locks:
            lock.release()
    for r in rows:                         # keep the logs of the runs that did not succeed
        if r['outcome'] == 'success' and r.get('log_dir'):
            shutil.rmtree(r['log_dir'], ignore_errors=True)
            r['log_dir'] = None
    return sorted(rows, key=lambda r: r['index'])


def format_row(r: dict) -> str:
    text = (f"[{r['mode']}] #{r['index']} {r['robots']} robots seed {r['seed']}: "
            f"{r['outcome']}")
    if 'reached' in r:
        text += f", {r['reached']}/{r['robots']} reached, {r['collisions']} contacts"
    if r['outcome'] != 'success':
        why = r.get('reason') or '; '.join(r.get('reasons') or ()) or ''
        text += (f' ({why})' if why else '') + f"\n    {r.get('command', '')}"
    return text


def summarise(rows: Sequence[dict]) -> dict:
    """Per robot count and over all: runs, success (every robot reached, no contact) rate,
    all-reached rate, contact-free rate, median makespan of the successes."""
    def block(rs):
        n = len(rs)
        ok = [r for r in rs if r['outcome'] == 'success']
        done = [r for r in rs if 'reached' in r]
        return {'runs': n, 'success': len(ok), 'success_rate': len(ok) / n if n else None,
                'all_reached': sum(r['reached'] == r['robots'] for r in done),
                'contact_free': sum(r['collisions'] == 0 for r in done),
                'errors': n - len(done),
                'median_makespan_s': statistics.median(r['makespan_s'] for r in ok)
                if ok else None}
    counts = sorted({r['robots'] for r in rows})
    return {'by_robots': {str(c): block([r for r in rows if r['robots'] == c]) for c in counts},
            'all': block(list(rows))}


def format_summary(mode: str, s: dict) -> list[str]:
    lines = [f'{mode}: every robot reached, no contact']
    for key, b in list(s['by_robots'].items()) + [('all', s['all'])]:
        label = f'{key} robots' if key != 'all' else 'all'
        rate = '-' if b['success_rate'] is None else f"{100 * b['success_rate']:.1f} %"
        mk = '-' if b['median_makespan_s'] is None else f"{b['median_makespan_s']:.1f} s"
        lines.append(f"  {label:9s} {b['success']}/{b['runs']} = {rate}  (all reached "
                     f"{b['all_reached']}, contact-free {b['contact_free']}, errors "
                     f"{b['errors']}; median makespan {mk})")
    return lines


class _Parser(StrictParser):
    def error(self, message: str) -> NoReturn:          # one line under PROG, exit 2
        sys.exit(fail(PROG, message, EXIT_BAD_INPUT))


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog='campaign.py --robots', description=(
        'Multi-robot campaign: robots exchanging positions, seeded, in the sim and/or the '
        'ROS stack; the rate of runs in which every robot reached without contact.'))
    # the cap on a robot count is the core's check_robot_count, after parsing (it imports numba)
    p.add_argument('--robots', type=count(1), nargs='+', required=True, metavar='N',
                   help='robot counts, cycled over the runs (e.g. 2 3 4)')
    p.add_argument('--mode', choices=('sim', 'ros', 'both'), default='sim')
    p.add_argument('--runs', type=count(1, MAX_RUNS, 'runs per robot count'), default=30,
                   help='runs per robot count (default 30)')
    p.add_argument('--seed', type=seed, default=0, help='campaign seed (>= 0)')
    p.add_argument('--map', default=str(DEFAULT_MAP), help='map YAML (default room_10x10)')
    p.add_argument('--layout', choices=('circle', 'corridor'), default='circle')
    p.add_argument('--workers', type=count(1, 2, 'parallel runs'), default=2,
                   help='parallel runs (default 2, max 2)')
    p.add_argument('--timeout', type=positive(MAX_SIM_TIME, 's'), default=None,
                   help='simulated seconds per robot')
    p.add_argument('--rtf', type=positive(MAX_RTF), default=4.0, help='ROS: real-time factor')
    p.add_argument('--json', default=None, metavar='OUT', help='write every run and the summary')
    return p


def main(argv: Sequence[str] | None = None, out=sys.stdout) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    last_seed = RUN_SEED_STEP * args.seed + args.runs * len(args.robots) - 1
    if last_seed > SEED_MAX:
        parser.error(f'--seed {args.seed} with {args.runs * len(args.robots)} runs gives run '
                     f'seeds ({RUN_SEED_STEP} x seed + run) beyond the 32-bit cap {SEED_MAX}')
    from fusion_nav.core.errors import FusionNavError
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.fleet_scenario import check_robot_count, exchange_positions
    try:
        grid = load_map(args.map)
        for n in args.robots:
            check_robot_count(n)
            exchange_positions(grid, n, args.layout, 0)
    except FusionNavError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    from fusion_nav.launcher import install_signal_handlers
    install_signal_handlers()
    runs = make_runs(args.robots, args.runs, args.seed, str(Path(args.map).resolve()),
                     args.layout, args.timeout)
    modes = ['sim', 'ros'] if args.mode == 'both' else [args.mode]
    rows: dict[str, list[dict]] = {}
    try:
        for mode in modes:
            rows[mode] = run_sim_mode(runs, args.workers, out) if mode == 'sim' else \
                run_ros_mode(runs, args.workers, args.rtf, out)
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted; every run started was stopped', file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = {mode: summarise(rows[mode]) for mode in modes}
    for mode in modes:
        print('\n'.join(format_summary(mode, summary[mode])), file=out, flush=True)
    if args.json:
        doc = {'settings': vars(args), 'runs': [r for m in modes for r in rows[m]],
               'summary': summary}
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1, default=str) + '\n')
        print(f'json written to {args.json}', file=out, flush=True)
    return EXIT_OK
