"""The ideal robot in a campaign's scenarios (``scripts/campaign_ideal.py CAMPAIGN.json``).

For every counted sim run with moving discs of a campaign JSON (``scripts/campaign.py --json``)
the scenario's world is built again from its row (map, start, goal, seed, discs and speed, the
same ``build_world`` call as the run), with and without the discs, and handed to
``core.sim.oracle.ideal_run`` for the robot preset's radius and v_max, the discs widened by
``--margin`` [m]. The summary says which runs an ideal robot that knows the discs' future
cannot pass at all within the timeout, where it would be caught whatever it did, and how much
of the travel-time increase is unavoidable: the ratio of the ideal robot's median times with
and without discs, against the campaign's own ratio (``--baseline``), and, run by run, by how
much the robot's delay (with discs against without) exceeds the ideal robot's (``excess``:
quantiles, total, the maps with most of it), and whether any run of the robot is faster than
the ideal robot. The robot's runs are not repeated; the rows gain ``ideal_*`` fields
(``--json``).
"""
from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import functools
import json
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from fusion_nav.cli.args import StrictParser, bounded, count, fail, run_main

PROG = 'campaign_ideal'


@functools.lru_cache(maxsize=None)
def _robot(preset: str):
    """The preset's RobotConfig, read once per process."""
    from fusion_nav.core.control.presets import load_preset
    return load_preset(preset)[0]


def row_world(row: dict, radius: float, with_discs: bool = True):
    """The world of a campaign row's run (``build_world`` as ``run_navigation`` calls it),
    or the same without its moving discs."""
    from fusion_nav.campaign import _grid
    from fusion_nav.core.sim.scenario import ScenarioSpec, build_world
    spec = ScenarioSpec(obstacles=row['obstacles'], moving=row['moving'] if with_discs else 0,
                        moving_speed=row['moving_speed'])
    return build_world(_grid(row['map_path']), row['start'][:2], row['goal'], spec,
                       row['seed'], radius).world


def ideal_of_row(row: dict, preset: str, margin: float) -> dict:
    """``ideal_travel_time_s`` (None: cannot arrive), ``ideal_trapped_s`` (None: never
    caught) and ``ideal_baseline_s`` (without discs) of one campaign row."""
    from fusion_nav.core.sim.oracle import ideal_run
    robot = _robot(preset)
    out = {}
    for with_discs in (True, False):
        out[with_discs] = ideal_run(row_world(row, robot.radius, with_discs), row['start'],
                                    row['goal'], robot.radius, robot.v_max, row['timeout_s'],
                                    margin=margin if with_discs else 0.0)
    return {'ideal_margin_m': margin, 'ideal_travel_time_s': out[True].arrival_s,
            'ideal_trapped_s': out[True].trapped_s, 'ideal_baseline_s': out[False].arrival_s}


def counted(rows: Sequence[dict]) -> list[dict]:
    """The sim rows with moving discs that ran (not skipped)."""
    return [r for r in rows if r.get('mode') == 'sim' and r.get('moving')
            and r.get('outcome') not in ('skipped', None)]


def _ratio_of_medians(a: list[float], b: list[float]) -> float | None:
    return float(np.median(a) / np.median(b)) if a and b else None


def _robot_ratio(rows: Sequence[dict]) -> float | None:
    """The robot's ratio of medians with and without discs, as the campaign reports it
    (``campaign.baseline_summary``)."""
    from fusion_nav.campaign import baseline_summary
    return baseline_summary(rows)['ratio_of_medians']


def excess_s(row: dict) -> float | None:
    """By how much [s] the robot's delay from the discs (travel time with them less without)
    exceeds the ideal robot's in the same scenario; None unless both robots arrived both ways."""
    if not (row.get('reached') and row.get('baseline_travel_time_s')
            and row.get('ideal_travel_time_s') is not None and row.get('ideal_baseline_s')):
        return None
    return ((row['travel_time_s'] - row['baseline_travel_time_s'])
            - (row['ideal_travel_time_s'] - row['ideal_baseline_s']))


def _excess(rows: Sequence[dict]) -> dict:
    """Quantiles and total [s] of ``excess_s`` over the rows that have it, and per map."""
    pairs = [(r['map_name'], e) for r in rows if (e := excess_s(r)) is not None]
    values = np.array([e for _, e in pairs])
    by_map: dict[str, float] = {}
    for name, e in pairs:
        by_map[name] = by_map.get(name, 0.0) + e
    q = [float(v) for v in np.percentile(values, [25, 50, 75, 90])] if len(values) \
        else [None] * 4
    return {'runs': len(values), 'p25': q[0], 'median': q[1], 'p75': q[2], 'p90': q[3],
            'total': float(values.sum()), 'by_map': by_map}


def ideal_summary(rows: Sequence[dict]) -> dict:
    """Counts over the rows with ``ideal_*`` fields (see the module docstring)."""
    rows = [r for r in rows if 'ideal_travel_time_s' in r]
    blocked = [r for r in rows if r['ideal_travel_time_s'] is None]
    passable = [r for r in rows if r['ideal_travel_time_s'] is not None]
    both = [r for r in passable if r['ideal_baseline_s']]
    clean = [r for r in passable if r['reached'] and not r['collisions']]

    def group(items: list[dict]) -> dict:
        return {'runs': len(items), 'contact': sum(1 for r in items if r['collisions']),
                'reached': sum(1 for r in items if r['reached'])}

    by_map: dict[str, dict] = {}
    for r in rows:
        m = by_map.setdefault(r['map_name'], {'runs': 0, 'ideal_blocked': 0})
        m['runs'] += 1
        m['ideal_blocked'] += r['ideal_travel_time_s'] is None
    return {
        'runs': len(rows),
        'margin_m': rows[0]['ideal_margin_m'] if rows else None,
        'ideal_blocked': group(blocked),
        'ideal_trapped': sum(1 for r in rows if r['ideal_trapped_s'] is not None),
        'ideal_passable': group(passable),
        'ideal_ratio_of_medians': _ratio_of_medians(
            [r['ideal_travel_time_s'] for r in both], [r['ideal_baseline_s'] for r in both]),
        'ideal_compared': len(both),
        'ratio_of_medians': _robot_ratio(rows),
        'ratio_of_medians_passable': _robot_ratio(passable),
        'by_map': by_map,
        'excess': _excess(rows),
        'clean': len(clean),
        'faster_than_ideal': sum(1 for r in clean
                                 if r['travel_time_s'] < r['ideal_travel_time_s'] - 1e-9),
    }


def _pct(a: int, b: int) -> str:
    return f'{a}/{b} ({100.0 * a / b:.1f} %)' if b else f'{a}/0'


def _plus(x: float | None) -> str:
    return 'n/a' if x is None else f'{100.0 * (x - 1.0):+.1f} %'


def format_ideal(s: dict) -> list[str]:
    if not s['runs']:
        return ['no counted sim run with moving discs']
    b, p = s['ideal_blocked'], s['ideal_passable']
    lines = [f'ideal robot (knows the discs\' future, discs widened by {s["margin_m"]:g} m), '
             f'{s["runs"]} run(s) with discs:',
             f'  cannot arrive within the timeout: {_pct(b["runs"], s["runs"])}; caught whatever '
             f'it does: {s["ideal_trapped"]}',
             f'  the robot in those runs: contact {_pct(b["contact"], b["runs"])}, '
             f'reached {_pct(b["reached"], b["runs"])}',
             f'  the robot in the others: contact {_pct(p["contact"], p["runs"])}, '
             f'reached {_pct(p["reached"], p["runs"])}',
             f'  travel time with discs vs without (ratio of medians): ideal robot '
             f'{_plus(s["ideal_ratio_of_medians"])} over {s["ideal_compared"]} run(s); the robot '
             f'{_plus(s["ratio_of_medians"])}, {_plus(s["ratio_of_medians_passable"])} in the '
             'runs the ideal robot passes']
    e = s['excess']
    if e['runs']:
        top = sorted(e['by_map'].items(), key=lambda kv: -kv[1])[:3]
        lines.append(f'  the robot\'s delay beyond the ideal robot\'s, per run ({e["runs"]} '
                     f'run(s) both reached both ways): p25 {e["p25"]:.1f} s, median '
                     f'{e["median"]:.1f} s, p75 {e["p75"]:.1f} s, p90 {e["p90"]:.1f} s; total '
                     f'{e["total"]:.0f} s, most on ' + ', '.join(f'{n} {v:.0f} s' for n, v in top))
    lines.append(f'  runs of the robot faster than the ideal robot: {s["faster_than_ideal"]} of '
                 f'{s["clean"]} reached without contact')
    for name, m in sorted(s['by_map'].items()):
        if m['ideal_blocked']:
            lines.append(f'  {name}: {_pct(m["ideal_blocked"], m["runs"])} cannot be passed')
    return lines


def _one(job: tuple[dict, str, float]) -> dict:
    row, preset, margin = job
    return ideal_of_row(row, preset, margin)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = StrictParser(prog=PROG, description=__doc__.split('\n\n')[0])
    p.add_argument('campaign', nargs='+', type=Path,
                   help='campaign JSON file(s) written by scripts/campaign.py --json')
    p.add_argument('--margin', type=bounded(0.0, 1.0, unit='m'), default=0.05,
                   help='widen every disc by this much for the ideal robot [m] (default 0.05)')
    p.add_argument('--preset', default='xq5', help='robot preset (default xq5)')
    p.add_argument('--workers', type=count(1, 64, 'processes'), default=2,
                   help='processes (default 2)')
    p.add_argument('--json', type=Path, help='write the rows with their ideal_* fields here')
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    from fusion_nav.campaign import CampaignError, read_runs
    try:
        rows = read_runs(args.campaign)
    except CampaignError as exc:
        return fail(PROG, exc)
    from fusion_nav.core.errors import FusionNavError
    todo = counted(rows)
    jobs = [(r, args.preset, args.margin) for r in todo]
    try:
        if args.workers > 1 and len(jobs) > 1:
            with ProcessPoolExecutor(args.workers) as ex:
                found = list(ex.map(_one, jobs, chunksize=4))
        else:
            found = [_one(j) for j in jobs]
    except FusionNavError as exc:       # a row's map gone, a world that cannot be built
        return fail(PROG, exc)
    except KeyError as exc:
        return fail(PROG, f'a campaign row lacks the field {exc}')
    for r, extra in zip(todo, found):
        r.update(extra)
    print('\n'.join(format_ideal(ideal_summary(todo))))
    if args.json is not None:
        args.json.write_text(json.dumps({'runs': todo}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(run_main(PROG, main))
