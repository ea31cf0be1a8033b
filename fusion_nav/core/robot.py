"""The differential-drive robot model (paper Section 3.1.1) and the robot presets.

``RobotConfig`` holds the velocity space, the acceleration limits and the control period;
``step`` is the kinematic model of eq. 6; ``load_preset`` reads ``config/preset_<name>.yaml``
(or any YAML file of the same layout) into a ``(RobotConfig, DWAConfig)`` pair.
"""
from __future__ import annotations

import ast
import math
import operator
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from .dwa import DWAConfig


def _check_number(name: str, value: Any, *, positive: bool = False,
                  non_negative: bool = False) -> float:
    """Return ``value`` as a finite float or raise ConfigError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f'{name} must be a number, got {value!r}')
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f'{name} must be finite, got {value!r}')
    if positive and out <= 0.0:
        raise ConfigError(f'{name} must be > 0, got {value!r}')
    if non_negative and out < 0.0:
        raise ConfigError(f'{name} must be >= 0, got {value!r}')
    return out


@dataclass(frozen=True)
class RobotConfig:
    """Kinematic limits of a differential-drive base (units in brackets).

    The velocity space (eq. 7) is v in [v_min, v_max] [m/s], w in [-w_max, w_max] [rad/s];
    the dynamic window (eq. 8) is +/- acc * dt around the current velocity, sampled every
    ``v_resolution`` [m/s] / ``w_resolution`` [rad/s]. ``dt`` [s] is the control period,
    ``predict_time`` [s] the default DWA horizon, ``radius`` [m] the disc footprint.
    """

    v_max: float = 1.0
    w_max: float = 2.0 * math.pi
    v_min: float = 0.0
    v_resolution: float = 0.03
    w_resolution: float = math.pi / 24.0
    acc_v_max: float = 0.4
    acc_w_max: float = 5.0 * math.pi
    dt: float = 0.1
    predict_time: float = 3.0
    radius: float = 0.25
    name: str = 'custom'

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == 'name':
                continue
            positive = f.name != 'v_min'
            value = _check_number(f.name, getattr(self, f.name), positive=positive)
            object.__setattr__(self, f.name, value)
        if not isinstance(self.name, str):
            raise ConfigError(f'name must be a string, got {self.name!r}')
        if self.v_min > self.v_max:
            raise ConfigError(f'v_min ({self.v_min}) must not exceed v_max ({self.v_max})')
        if self.v_resolution > 2.0 * self.acc_v_max * self.dt:
            raise ConfigError(
                f'v_resolution ({self.v_resolution}) is larger than the dynamic window '
                f'2*acc_v_max*dt = {2.0 * self.acc_v_max * self.dt:.6g} m/s')
        if self.w_resolution > 2.0 * self.acc_w_max * self.dt:
            raise ConfigError(
                f'w_resolution ({self.w_resolution}) is larger than the dynamic window '
                f'2*acc_w_max*dt = {2.0 * self.acc_w_max * self.dt:.6g} rad/s')
        if self.predict_time < self.dt:
            raise ConfigError(f'predict_time ({self.predict_time}) must be >= dt ({self.dt})')

    @property
    def w_min(self) -> float:
        """Lower angular velocity limit [rad/s] (the range is symmetric)."""
        return -self.w_max


def step(pose: Any, v: Any, w: Any, dt: float) -> np.ndarray:
    """Eq. 6: advance pose(s) (..., 3) = (x [m], y [m], yaw [rad]) by (v [m/s], w [rad/s]) for dt [s].

    Position moves along the previous heading, then the heading turns by w*dt (the yaw is not
    wrapped). Pure: returns a new float64 array; broadcasts over arrays of poses and commands.
    """
    p = np.asarray(pose, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ConfigError(f'pose must have shape (..., 3), got {p.shape}')
    v = np.asarray(v, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    x, y, yaw = p[..., 0], p[..., 1], p[..., 2]
    return np.stack(np.broadcast_arrays(x + v * dt * np.cos(yaw), y + v * dt * np.sin(yaw),
                                        yaw + w * dt), axis=-1)


def wrap_angle(a: Any) -> Any:
    """Wrap angle(s) [rad] to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


# --- presets -----------------------------------------------------------------------------

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow}


def _eval_expr(text: str) -> float:
    """Evaluate a tiny arithmetic expression such as ``2*pi`` or ``pi/24`` (no names but pi)."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == 'pi':
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            val = ev(node.operand)
            return -val if isinstance(node.op, ast.USub) else val
        raise ValueError(text)
    return ev(ast.parse(text.strip(), mode='eval'))


def config_dirs() -> list[Path]:
    """Where presets are looked up: the source tree's ``config/``, then the installed share
    directory of an install prefix above this file (colcon: ``install/fusion_nav``), then
    ``sys.prefix/share`` (pip)."""
    here = Path(__file__).resolve()
    dirs = [here.parents[2] / 'config']
    dirs += [p / 'share' / 'fusion_nav' / 'config' for p in here.parents[3:]
             if (p / 'share' / 'fusion_nav' / 'config').is_dir()]
    dirs.append(Path(sys.prefix) / 'share' / 'fusion_nav' / 'config')
    return list(dict.fromkeys(dirs))


def _resolve_preset(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    looks_like_path = isinstance(name_or_path, Path) or '/' in text or text.endswith(('.yaml', '.yml'))
    if looks_like_path:
        path = Path(text).expanduser()
        if not path.is_file():
            raise ConfigError(f'preset file {path} does not exist')
        return path
    if not text.replace('_', '').replace('-', '').isalnum():
        raise ConfigError(f'preset name {text!r} is not a plain name')
    tried = []
    for d in config_dirs():
        cand = d / f'preset_{text}.yaml'
        if cand.is_file():
            return cand
        tried.append(str(cand))
    raise ConfigError(f'unknown preset {text!r}; looked for {", ".join(tried)}')


def _section(path: Path, doc: dict, key: str, cls: type) -> Any:
    raw = doc.get(key, {}) or {}
    if not isinstance(raw, dict):
        raise ConfigError(f'{path}: section {key!r} must be a mapping, got {raw!r}')
    allowed = {f.name for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for field_name, value in raw.items():
        if field_name not in allowed:
            raise ConfigError(f'{path}: unknown field {key}.{field_name} '
                              f'(allowed: {", ".join(sorted(allowed))})')
        if isinstance(value, str) and (any(c.isdigit() for c in value) or 'pi' in value):
            try:
                value = _eval_expr(value)
            except (ValueError, SyntaxError, ZeroDivisionError, OverflowError):
                pass  # left as a string; the dataclass reports it if a number was needed
        kwargs[field_name] = value
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {key}: {exc}') from None
    except TypeError as exc:
        raise ConfigError(f'{path}: {key}: {exc}') from None


def load_preset(name_or_path: str | Path) -> tuple[RobotConfig, 'DWAConfig']:
    """Read ``preset_<name>.yaml`` (or a YAML path) with sections ``robot:`` and ``dwa:``.

    Numbers may be written as simple expressions of ``pi`` (``2*pi``, ``pi/24``). Unknown
    keys, bad values or a malformed file raise ConfigError naming the file and the field.
    """
    import yaml

    from .dwa import DWAConfig

    path = _resolve_preset(name_or_path)
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f'{path}: cannot read preset: {exc}') from None
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: a preset must be a mapping with robot: and dwa: sections')
    for key in doc:
        if key not in ('robot', 'dwa'):
            raise ConfigError(f'{path}: unknown section {key!r} (allowed: robot, dwa)')
    robot = _section(path, doc, 'robot', RobotConfig)
    dwa = _section(path, doc, 'dwa', DWAConfig)
    return robot, dwa
