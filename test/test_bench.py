"""fusion_nav.bench: the Table 1 rows that `make demo` and scripts/bench_planners.py print."""
import pytest

from fusion_nav import bench


@pytest.fixture(scope='module')
def rows():
    return bench.table1(repeats=2, warmup=1)


def test_rows_cover_every_variant(rows):
    assert [r['name'] for r in rows] == [name for name, *_ in bench.ROWS]
    for r in rows:
        assert r['nodes'] > 0 and r['length_m'] > 0 and r['search_time_ms'] >= 0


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
    by = {r['name']: r for r in rows}
    expected = 100.0 * (by[bench.PAPER_ROW]['nodes'] - by[bench.BASELINE]['nodes']) \
        / by[bench.BASELINE]['nodes']
    assert red['nodes'] == pytest.approx(expected)
    text = bench.format_table1(rows)
    assert bench.PAPER_ROW in text and f'{red["nodes"]:+7.1f}%' in text


def test_bad_repeats():
    with pytest.raises(ValueError, match='repeats'):
        bench.table1(repeats=0)
