"""Path metrics (Table 1 columns) on hand-computed paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_nav.core.errors import ConfigError
from fusion_nav.core.planning.metrics import (
    heading_changes,
    path_length,
    path_metrics,
    turning_angle_deg,
    turning_points,
)


def test_l_shape():
    path = [(0, 0), (2, 0), (2, 3)]
    assert path_length(path) == pytest.approx(5.0)
    assert turning_angle_deg(path) == pytest.approx(90.0)
    assert turning_points(path) == 1


def test_straight_line_with_collinear_points_has_no_turn():
    path = np.column_stack([np.linspace(0, 3, 7), np.linspace(1, 7, 7)])
    assert path_length(path) == pytest.approx(math.hypot(3, 6))
    assert turning_angle_deg(path) == pytest.approx(0.0, abs=1e-9)
    assert turning_points(path) == 0


def test_grid_staircase():
    # diagonal, straight, diagonal, straight: three 45-degree turns
    path = [(0, 0), (1, 1), (2, 1), (3, 2), (4, 2)]
    assert path_length(path) == pytest.approx(2 + 2 * math.sqrt(2))
    assert turning_angle_deg(path) == pytest.approx(135.0)
    assert turning_points(path) == 3


def test_left_and_right_turns_add_up_and_reversal_is_180():
    zigzag = [(0, 0), (1, 0), (1, 1), (2, 1)]  # left 90, right 90
    assert turning_angle_deg(zigzag) == pytest.approx(180.0)
    assert turning_points(zigzag) == 2
    back = [(0, 0), (1, 0), (0, 0)]
    assert turning_angle_deg(back) == pytest.approx(180.0)


def test_wraparound_heading():
    # headings 170 deg then -170 deg: a 20 deg turn, not 340
    a = math.radians(170)
    b = math.radians(-170)
    mid = (math.cos(a), math.sin(a))
    path = [(0, 0), mid, (mid[0] + math.cos(b), mid[1] + math.sin(b))]
    assert turning_angle_deg(path) == pytest.approx(20.0)


def test_repeated_points_and_tolerance():
    path = [(0, 0), (1, 0), (1, 0), (2, 0), (2, 1)]
    assert heading_changes(path) == pytest.approx([0.0, math.pi / 2])
    assert turning_points(path) == 1
    tiny = [(0, 0), (1, 0), (2, math.tan(math.radians(0.05)))]  # a 0.05 deg kink
    assert turning_points(tiny) == 0
    assert turning_points(tiny, tol_deg=0.01) == 1
    with pytest.raises(ConfigError):
        turning_points(tiny, tol_deg=-1)


def test_degenerate_and_bad_paths():
    assert path_metrics([(1.0, 2.0)]) == {'length_m': 0.0, 'turning_angle_deg': 0.0,
                                          'turning_points': 0}
    assert path_metrics(np.zeros((0, 2))) == {'length_m': 0.0, 'turning_angle_deg': 0.0,
                                              'turning_points': 0}
    with pytest.raises(ConfigError):
        path_length([1.0, 2.0, 3.0])
    with pytest.raises(ConfigError):
        path_length([(0.0, 0.0), (np.inf, 1.0)])
