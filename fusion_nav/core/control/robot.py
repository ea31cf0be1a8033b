"""The differential-drive robot model (paper Section 3.1.1).

``RobotConfig`` holds the velocity space, the acceleration limits and the control period;
``step`` is the kinematic model of eq. 6. Presets (robot + DWA settings from YAML) load in
``presets``, above this module and ``dwa``.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
import math
from typing import Any

import numpy as np

from ..errors import ConfigError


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
    """Eq. 6: advance pose(s) (..., 3) = (x [m], y [m], yaw [rad]) by (v [m/s], w [rad/s])
    for dt [s].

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
