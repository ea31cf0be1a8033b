"""Robot model: eq. 6 kinematics, RobotConfig validation, presets (Tables 3 and 5)."""
import math

import numpy as np
import pytest

from fusion_nav.core.control.presets import config_dirs, load_preset
from fusion_nav.core.control.robot import RobotConfig, step
from fusion_nav.core.errors import ConfigError


def test_step_moves_along_the_previous_heading_then_turns():
    p = step([1.0, 2.0, math.pi / 2], 0.5, 0.3, 0.2)
    assert p == pytest.approx([1.0, 2.1, math.pi / 2 + 0.06])


def test_step_is_pure_and_returns_a_new_array():
    pose = np.array([0.0, 0.0, 0.0])
    out = step(pose, 1.0, 1.0, 0.1)
    assert pose.tolist() == [0.0, 0.0, 0.0]
    assert out is not pose and out == pytest.approx([0.1, 0.0, 0.1])


def test_step_is_vectorised_over_poses_and_commands():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, math.pi]])
    out = step(poses, np.array([1.0, 2.0]), np.array([0.0, -1.0]), 0.5)
    assert out.shape == (2, 3)
    assert out[0] == pytest.approx([0.5, 0.0, 0.0])
    assert out[1] == pytest.approx([0.0, 1.0, math.pi - 0.5])
    # one pose, many commands
    many = step([0.0, 0.0, 0.0], np.linspace(0, 1, 5), 0.0, 1.0)
    assert many.shape == (5, 3) and many[:, 0] == pytest.approx(np.linspace(0, 1, 5))


def test_repeated_steps_integrate_a_circle():
    pose = np.zeros(3)
    for _ in range(1000):                       # v = 1, w = 1: unit circle, 2*pi seconds
        pose = step(pose, 1.0, 1.0, 2 * math.pi / 1000)
    assert np.hypot(pose[0], pose[1]) < 0.01 and pose[2] == pytest.approx(2 * math.pi)


def test_step_rejects_bad_pose_shape():
    with pytest.raises(ConfigError):
        step([1.0, 2.0], 0.1, 0.1, 0.1)


@pytest.mark.parametrize('field, value', [
    ('v_max', 0.0), ('v_max', -1.0), ('w_max', 0.0), ('acc_v_max', -0.4), ('acc_w_max', 0.0),
    ('dt', 0.0), ('predict_time', -3.0), ('radius', 0.0), ('v_resolution', 0.0),
    ('w_resolution', -0.1), ('v_max', float('nan')), ('dt', float('inf')), ('radius', 'big'),
    ('w_max', True),
])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        RobotConfig(**{field: value})


def test_min_above_max_is_rejected():
    with pytest.raises(ConfigError, match='v_min'):
        RobotConfig(v_min=0.5, v_max=0.4)


def test_resolution_larger_than_the_window_is_rejected():
    # window 2 * 0.4 m/s^2 * 0.1 s = 0.08 m/s
    RobotConfig(v_resolution=0.08)
    with pytest.raises(ConfigError, match='v_resolution'):
        RobotConfig(v_resolution=0.09)
    with pytest.raises(ConfigError, match='w_resolution'):
        RobotConfig(acc_w_max=1.0, w_resolution=0.3)


def test_negative_v_min_is_allowed():
    assert RobotConfig(v_min=-0.2).v_min == -0.2


def test_paper_preset_matches_table_3():
    robot, dwa = load_preset('paper')
    assert robot.v_max == 1.0 and robot.w_max == pytest.approx(2 * math.pi)
    assert robot.v_resolution == pytest.approx(0.03)
    assert robot.w_resolution == pytest.approx(math.pi / 24)
    assert robot.acc_v_max == pytest.approx(0.4) and robot.acc_w_max == pytest.approx(5 * math.pi)
    assert robot.dt == pytest.approx(0.1)
    assert (dwa.alpha, dwa.beta, dwa.gamma, dwa.theta) == pytest.approx((0.06, 0.20, 0.25, 2.0))


def test_xq5_preset_matches_table_5():
    robot, dwa = load_preset('xq5')
    assert robot.v_max == pytest.approx(0.4) and robot.w_max == pytest.approx(math.pi / 6)
    assert robot.dt == pytest.approx(0.3)
    assert 0.2 <= robot.radius <= 0.35
    # Table 5 gives only the kinematics; beta, gamma and theta are the paper's tuned weights
    # (Section 4.1.2), alpha is the XQ-5's own heading weight (see config/preset_xq5.yaml)
    assert (dwa.beta, dwa.gamma, dwa.theta) == pytest.approx((0.20, 0.25, 2.0))
    assert dwa.alpha == pytest.approx(0.15)


def test_preset_by_path_and_expressions(tmp_path):
    f = tmp_path / 'mine.yaml'
    f.write_text('robot:\n  v_max: 0.5\n  w_max: pi/2\n  radius: 0.2\ndwa:\n  theta: 0\n')
    robot, dwa = load_preset(f)
    assert robot.w_max == pytest.approx(math.pi / 2) and robot.v_max == 0.5
    assert dwa.theta == 0.0
    assert load_preset(str(f))[0] == robot


@pytest.mark.parametrize('text, needle', [
    ('robot:\n  v_maxx: 1.0\n', 'robot.v_maxx'),
    ('dwa:\n  alpha: -1\n', 'alpha'),
    ('robot:\n  dt: fast\n', 'dt'),
    ('robot:\n  dt: .nan\n', 'dt'),
    ('other:\n  a: 1\n', 'other'),
    ('- 1\n- 2\n', 'mapping'),
    ('robot: [1, 2]\n', 'robot'),
    ('robot: {v_max: 1\n', 'cannot read'),
])
def test_bad_preset_files_name_file_and_field(tmp_path, text, needle):
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_preset(f)
    assert needle in str(exc.value) and 'bad.yaml' in str(exc.value)


def test_unknown_preset_and_missing_file():
    with pytest.raises(ConfigError, match='unknown preset'):
        load_preset('nosuchpreset')
    with pytest.raises(ConfigError, match='does not exist'):
        load_preset('/nonexistent/preset.yaml')


def test_presets_are_found_in_the_source_tree():
    assert (config_dirs()[0] / 'preset_paper.yaml').is_file()
