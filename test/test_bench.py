"""fusion_nav.bench: the Table 1 rows that `make demo` and scripts/bench_planners.py print."""
import math

import numpy as np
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


def test_scaling_maps_and_far_corner_pair():
    """The far-corner pair against a brute-force search of the largest region (argwhere);
    the random map drawn in row blocks equals one draw of the whole map."""
    from scipy import ndimage

    from fusion_nav.bench import far_corner_pair, office_blocked, random_blocked
    size = 300
    rng = np.random.default_rng(0)
    whole = rng.random((size, size)) < 0.2
    whole[:3, :3] = whole[-3:, -3:] = False
    assert np.array_equal(random_blocked(size, 0.2, 0), whole)
    dense = np.random.default_rng(1).random((size, size)) < 0.45
    hook = np.ones((size, size), dtype=bool)       # (15, 15) is near the corner by rows and
    hook[0, 20:] = hook[:, -1] = hook[40, 15:] = False   # columns but (20, 0) is nearer
    hook[np.arange(15, 41), np.arange(15, 41)] = False
    hook[-3:, -3:] = False
    for blocked in (whole, office_blocked(size, 0), dense, hook):
        label, _ = ndimage.label(~blocked, structure=np.ones((3, 3), bool))
        sizes = np.bincount(label.ravel())
        sizes[0] = 0
        cells = np.argwhere(label == np.argmax(sizes))
        a, b = far_corner_pair(blocked)
        assert a[0] + a[1] == cells.sum(axis=1).min()
        assert label[a[1], a[0]] == label[b[1], b[0]] == np.argmax(sizes)
        assert (size - 1 - b[0]) + (size - 1 - b[1]) == (2 * (size - 1) - cells.sum(axis=1)).min()


def test_scaling_plot_names_every_search_in_its_panel(tmp_path):
    """A search drawn only on the office maps (jps here) is named in that panel's legend."""
    import importlib.util
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / 'scripts' / 'bench_planners.py'
    spec = importlib.util.spec_from_file_location('bench_planners_script', script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    drawn = {'random': ('alt', 'astar', 'tcod'), 'office': ('alt', 'jps', 'astar', 'tcod')}
    rows = [{'map': kind, 'pairs': pairs, 'algorithm': a, 'cells': size * size,
             'median_ms': float(size + k)}
            for kind, names in drawn.items() for k, a in enumerate(names)
            for pairs in ('random pairs', 'far corner') for size in (500, 1000)]
    fig = module.plot_scaling(rows, str(tmp_path / 'scaling.png'))
    assert (tmp_path / 'scaling.png').stat().st_size > 0
    for ax, kind in zip(fig.axes, ('random', 'office')):
        legend = ax.get_legend()
        assert legend is not None
        assert sorted(t.get_text() for t in legend.get_texts()) == sorted(drawn[kind])
