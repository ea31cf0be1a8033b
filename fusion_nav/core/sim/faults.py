"""Injected sensor faults of the simulator: windows of simulated time in which a sensor is
silent (used to test that the navigation stops on stale input and resumes after it)."""
from __future__ import annotations

from dataclasses import dataclass
import math

from ..errors import ConfigError


@dataclass(frozen=True)
class SensorDropout:
    """The sensor publishes nothing for ``duration`` simulated seconds from ``start`` [s]
    (``duration`` 0: never silent). ``name`` names the parameter in error messages."""

    start: float = 0.0
    duration: float = 0.0
    name: str = 'scan_dropout'

    def __post_init__(self) -> None:
        for label, value in (('start', self.start), ('duration', self.duration)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ConfigError(f'{self.name}: {label} must be a finite number >= 0 [s], '
                                  f'got {value!r}')
        object.__setattr__(self, 'start', float(self.start))
        object.__setattr__(self, 'duration', float(self.duration))

    @classmethod
    def from_list(cls, values, name: str = 'scan_dropout') -> 'SensorDropout':
        """From ``[t_start, duration]`` (an empty list: off)."""
        values = list(values)
        if not values:
            return cls(name=name)
        if len(values) != 2:
            raise ConfigError(f'{name} needs [t_start, duration] in simulated seconds, got '
                              f'{values!r}')
        return cls(values[0], values[1], name)

    @property
    def enabled(self) -> bool:
        return self.duration > 0.0

    def silent(self, t: float) -> bool:
        """Whether the sensor is quiet at simulated time ``t`` [s]: start <= t < start +
        duration."""
        return self.start <= t < self.start + self.duration
