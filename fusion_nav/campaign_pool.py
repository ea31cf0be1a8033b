"""Several campaign JSON files as one campaign: ``scripts/campaign_pool.py``.

    python scripts/campaign_pool.py out/s12.json out/s13.json ... [--without corridor_14x3]

The sim rows of every file are pooled and summarised with the campaign's own definitions
(``campaign.summarise``, and ``campaign.baseline_summary`` for runs made with ``--baseline``:
the ratio of the median travel times over the runs reached with and without moving discs).
Resampling the pooled runs with replacement (``--draws``, fixed ``--seed``) gives the 90 %
interval of the share of runs with contact and of the travel-time ratio, and how often a
campaign of ``--campaign-runs`` runs drawn from them lands above ``--ratio-target``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from fusion_nav.campaign import (
    CampaignError,
    baseline_summary,
    format_baseline,
    format_summary,
    reached_both_ways,
    read_runs,
    summarise,
)
from fusion_nav.cli.args import StrictParser, bounded, count, fail

PROG = 'campaign_pool'


def paired_times(rows: Sequence[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per counted row: travel time with discs, without them (NaN unless the run reached
    both ways, ``campaign.reached_both_ways``) and that mask, as arrays for resampling."""
    both = np.array([reached_both_ways(r) for r in rows], dtype=bool)
    with_d = np.array([float(r['travel_time_s']) if b else np.nan for r, b in zip(rows, both)])
    without = np.array([float(r['baseline_travel_time_s']) if b else np.nan
                        for r, b in zip(rows, both)])
    return with_d, without, both


def resample(rows: Sequence[dict], draws: int, seed: int, size: int | None = None) -> dict:
    """Contact shares and travel-time ratios (ratio of medians - 1) of ``draws`` resamples
    of ``size`` rows (default: as many as there are)."""
    rng = np.random.default_rng(seed)
    n = len(rows)
    size = n if size is None else size
    contact = np.array([bool(r['collisions']) for r in rows])
    with_d, without, both = paired_times(rows)
    shares, ratios = np.empty(draws), np.full(draws, np.nan)
    for k in range(draws):
        idx = rng.integers(0, n, size)
        shares[k] = contact[idx].mean()
        sel = idx[both[idx]]
        if sel.size:
            ratios[k] = np.median(with_d[sel]) / np.median(without[sel]) - 1.0
    return {'contact': shares, 'ratio': ratios}


def build_parser() -> StrictParser:
    p = StrictParser(prog=PROG, description=__doc__.split('\n\n')[0])
    p.add_argument('campaign', nargs='+', type=Path,
                   help='campaign JSON file(s) written by scripts/campaign.py --json')
    p.add_argument('--without', nargs='+', default=[], metavar='MAP',
                   help='leave out the runs on these map names')
    p.add_argument('--draws', type=count(0, 100000, 'resamples'), default=2000,
                   help='resamples for the intervals (default 2000; 0: none)')
    p.add_argument('--seed', type=count(0, 2 ** 31, 'seed'), default=0)
    p.add_argument('--campaign-runs', type=count(1, 100000, 'runs'), default=60,
                   help='runs of one drawn campaign (default 60)')
    p.add_argument('--ratio-target', type=bounded(0.0, 10.0), default=0.15,
                   help='travel-time ratio target (default 0.15: +15 %%)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        rows = read_runs(args.campaign)
    except CampaignError as exc:
        return fail(PROG, exc)
    try:
        sim = [r for r in rows if r['mode'] == 'sim' and r['map_name'] not in args.without]
        summary = summarise(sim)
        counted = [r for r in sim if r['outcome'] != 'skipped']
        based = baseline_summary(counted)
    except KeyError as exc:
        return fail(PROG, f'a campaign row lacks the field {exc}')
    print('\n'.join(format_summary(f'sim, {len(args.campaign)} file(s)', summary)))
    if based['runs']:
        print('\n'.join(format_baseline(based)))
    if args.draws and counted:
        full = resample(counted, args.draws, args.seed)
        lo, hi = np.nanquantile(full['contact'], [0.05, 0.95]) * 100.0
        line = f'resampled ({args.draws} draws, 90 %): runs with contact {lo:.1f}-{hi:.1f} %'
        if based['compared']:
            rlo, rhi = np.nanquantile(full['ratio'], [0.05, 0.95]) * 100.0
            small = resample(counted, args.draws, args.seed + 1, args.campaign_runs)['ratio']
            above = 100.0 * np.mean(small[np.isfinite(small)] > args.ratio_target)
            line += (f'; travel time {rlo:+.1f} to {rhi:+.1f} %; campaigns of '
                     f'{args.campaign_runs} runs above {100.0 * args.ratio_target:+.0f} %: '
                     f'{above:.0f} %')
        print(line)
    return 0
