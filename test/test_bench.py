"""fusion_nav.bench: the Table 1 rows that `make demo` and scripts/bench_planners.py print."""
import math

import pytest

from fusion_nav import bench


@pytest.fixture(scope='module')
def rows():
    return bench.table1(repeats=2, warmup=1)


def test_rows_cover_every_variant(rows):
    assert [r['name'] for r in rows] == [name for name, *_ in bench.ROWS]
    # the paper map's Table 1 figures, pinned (test_oracles derives them independently)
    expect = {'traditional A* (raw)': (284, 34.80, 11), 'adaptive A* (raw)': (148, 35.63, 9),
              bench.PAPER_ROW: (148, 34.11, 6)}
    by = {r['name']: r for r in rows}
    for name, (nodes, length, points) in expect.items():
        assert (by[name]['nodes'], round(by[name]['length_m'], 2),
                by[name]['turning_points']) == (nodes, length, points)
    for r in rows:
        assert r['search_time_ms'] > 0.0 and math.isfinite(r['search_time_ms'])


def test_paper_row_searches_fewer_nodes_and_turns_less(rows):
    by = {r['name']: r for r in rows}
    base, paper = by[bench.BASELINE], by[bench.PAPER_ROW]
    assert paper['nodes'] <= 0.6 * base['nodes']          # the issue's >= 40 % target
    assert paper['turning_angle_deg'] < base['turning_angle_deg']
    assert paper['turning_points'] < base['turning_points']
    # DP only removes points: the pruned path is never longer than its raw A* path
    assert by['traditional A* + DP']['length_m'] <= base['length_m'] + 1e-9


def test_reductions_and_format_agree(rows):
    red = bench.reductions(rows)
    # 284 -> 148 nodes, 11 -> 6 turning points: the README's -47.9 % and -45.5 %
    assert red['nodes'] == pytest.approx(-47.887, abs=1e-3)
    assert red['turning_points'] == pytest.approx(-45.455, abs=1e-3)
    text = bench.format_table1(rows)
    assert bench.PAPER_ROW in text and '  -47.9%' in text and '  -45.5%' in text


def test_bad_repeats():
    with pytest.raises(ValueError, match='repeats'):
        bench.table1(repeats=0)
