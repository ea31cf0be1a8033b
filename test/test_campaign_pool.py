"""scripts/campaign_pool.py: campaign JSON files pooled, against figures worked out by hand."""
from __future__ import annotations

import json

from fusion_nav.campaign_pool import main


def _row(map_name, reached, t, base_t, collisions=0, outcome=None):
    outcome = outcome or ('success' if reached and not collisions else
                          'collision' if collisions else 'timeout')
    return {'mode': 'sim', 'map_name': map_name, 'outcome': outcome, 'reason': '',
            'reached': reached, 'collisions': collisions, 'travel_time_s': t,
            'efficiency': 0.8 if reached else None, 'plan_time_s': 0.01, 'step_time_s': 0.001,
            'wall_time_s': 1.0, 'moving': 2, 'baseline_outcome': 'success',
            'baseline_travel_time_s': base_t, 'reason_time_s': {},
            'baseline_reason_time_s': {}}


def _write(path, rows):
    path.write_text(json.dumps({'runs': rows}))
    return str(path)


def test_pooled_figures_match_the_hand_worked_ones(tmp_path, capsys):
    """Two files: with discs 10, 20, 30 s and one not reached; without 10, 10, 20 and 10 s.
    Ratio of medians over the three reached both ways: 20 / 10 = +100 %; one of the four runs
    has contact; the skipped row and the left-out map count nowhere."""
    a = _write(tmp_path / 'a.json', [_row('m', True, 10.0, 10.0), _row('m', True, 20.0, 10.0),
                                     {'mode': 'sim', 'map_name': 'm', 'outcome': 'skipped',
                                      'reason': 'x', 'reached': False, 'collisions': 0}])
    b = _write(tmp_path / 'b.json', [_row('m', True, 30.0, 20.0, collisions=1),
                                     _row('m', False, None, 10.0),
                                     _row('corridor', True, 99.0, 1.0, collisions=3)])
    assert main([a, b, '--without', 'corridor', '--draws', '200']) == 0
    out = capsys.readouterr().out
    assert 'sim, 2 file(s): 5 runs, 1 skipped, 4 counted' in out
    assert 'collisions                 1 run(s), 1 contact(s)' in out
    assert 'median 20.0 s vs 10.0 s (+100.0 %) over 3 run(s) reached in both' in out
    # every resample of 4 runs holds 0 to 4 with contact: the interval lies in [0, 100] %
    line = next(x for x in out.splitlines() if x.startswith('resampled'))
    lo, hi = (float(v) for v in line.split('contact ')[1].split(' %')[0].split('-'))
    assert 0.0 <= lo <= 25.0 <= hi <= 100.0


def test_all_runs_with_contact_resample_to_exactly_all(tmp_path, capsys):
    a = _write(tmp_path / 'a.json', [_row('m', True, 10.0, 10.0, collisions=1)] * 5)
    assert main([a, '--draws', '50']) == 0
    assert 'runs with contact 100.0-100.0 %; travel time +0.0 to +0.0 %' in capsys.readouterr().out


def test_a_file_that_is_not_a_campaign_is_one_error_line(tmp_path, capsys):
    bad = tmp_path / 'bad.json'
    bad.write_text('{"summary": {}}')
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'bad.json' in err[0] and 'not a campaign JSON' in err[0]
    assert main([str(tmp_path / 'missing.json')]) == 2
    row = tmp_path / 'row.json'
    row.write_text(json.dumps({'runs': [{'mode': 'sim'}]}))
    assert main([str(row)]) == 2
    assert 'lacks the field' in capsys.readouterr().err
