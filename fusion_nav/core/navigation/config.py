"""The navigator's settings: frozen, validated dataclasses, one default per setting.

Every field carries its unit and meaning in ``metadata['doc']``; the ROS nodes declare their
parameters from these classes (``fusion_nav.nodes.params``), so a default lives only here.
Each class checks its values in ``__post_init__`` and raises ``ConfigError`` naming the field.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from typing import Any

import numpy as np

from ..errors import ConfigError

RECOVERIES = ('clear_layer', 'replan', 'backup', 'rotate', 'wait')


def doc(default: Any, text: str) -> Any:
    """A dataclass field with ``default`` whose ``metadata['doc']`` is ``text`` (the ROS
    parameter description)."""
    return field(default=default, metadata={'doc': text})


def check_fields(obj: Any, *, non_negative: tuple[str, ...] = (), positive: tuple[str, ...] = (),
                 integers: tuple[str, ...] = (), flags: tuple[str, ...] = (),
                 choices: dict[str, tuple[str, ...]] | None = None) -> None:
    """Validate and normalise the named fields of a frozen dataclass instance in place."""
    name = type(obj).__name__
    for f in fields(obj):
        value = getattr(obj, f.name)
        if f.name in flags:
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f'{name}.{f.name} must be true or false, got {value!r}')
            object.__setattr__(obj, f.name, bool(value))
        elif f.name in integers:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ConfigError(f'{name}.{f.name} must be an integer >= 0, got {value!r}')
            object.__setattr__(obj, f.name, int(value))
        elif choices and f.name in choices:
            if value not in choices[f.name]:
                raise ConfigError(f'{name}.{f.name} must be one of {", ".join(choices[f.name])}, '
                                  f'got {value!r}')
        elif f.name in non_negative or f.name in positive:
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                                 np.floating)):
                raise ConfigError(f'{name}.{f.name} must be a number, got {value!r}')
            value = float(value)
            if not math.isfinite(value) or value < 0.0 or (f.name in positive and value == 0.0):
                bound = '> 0' if f.name in positive else '>= 0'
                raise ConfigError(f'{name}.{f.name} must be a finite number {bound}, '
                                  f'got {value!r}')
            object.__setattr__(obj, f.name, value)


@dataclass(frozen=True)
class ObstacleLayerConfig:
    """The sensed-obstacle layer over the static map (Nav2's obstacle layer)."""

    mark_range: float = doc(6.0, 'laser returns closer than this are marked [m]')
    clear_range: float = doc(8.0, 'beams clear marked cells up to this far [m]')
    static_tolerance: float = doc(0.05, 'returns this close to a map obstacle are that '
                                        'obstacle, not a new one [m]')
    decay_time: float = doc(15.0, 'a mark not seen again for this long is forgotten [s]; '
                                  '0: marks stay until cleared by a beam')
    footprint_radius: float = doc(0.35, 'marks within this distance of the robot centre are '
                                        'cleared, as a costmap clears the footprint [m]')
    clear_around_radius: float = doc(2.0, 'the clear_layer recovery forgets marks within this '
                                          'distance of the robot [m]')
    skip_moving: bool = doc(True, 'returns on tracked moving obstacles (the tracker of '
                                  'TrackerConfig) are not marked and marks under them are '
                                  'forgotten: the local planner avoids them where they will '
                                  'be, a plan around where one is now is a detour')
    moving_margin: float = doc(0.1, 'a return this close to the disc of a moving track '
                                    'counts as that track [m]')

    def __post_init__(self) -> None:
        check_fields(self, flags=('skip_moving',),
                     non_negative=('static_tolerance', 'decay_time', 'footprint_radius',
                                   'clear_around_radius', 'moving_margin'),
                     positive=('mark_range', 'clear_range'))


@dataclass(frozen=True)
class PlannerConfig:
    """How the global navigator calls ``plan_path``."""

    algorithm: str = doc('adaptive', 'adaptive (the paper) | astar (traditional baseline: '
                                     'follows the raw grid path) | jps (optimal, fast on open '
                                     'maps) | alt (optimal, fast on big maps; landmark tables '
                                     'built per map) | adaptive_jps')
    heuristic: str = doc('euclidean', 'euclidean (the paper) | octile')
    corner_cutting: bool = doc(False, 'allow diagonal steps past a blocked corner')
    inflation: float = doc(0.05, 'clearance added to the robot radius for planning [m]')
    allow_unknown: bool = doc(False, 'plan through unknown (-1) cells')
    dp_threshold: float = doc(-1.0, 'Douglas-Peucker threshold [m]; < 0: the core default')
    smoothing: bool = doc(True, 'cubic B-spline smoothing of the key points (adaptive)')
    goal_tolerance: float = doc(0.5, 'an occupied goal moves to the nearest free cell within '
                                     'this [m]')
    plan_spacing: float = doc(0.1, 'the followed path keeps about one point per this many '
                                   'metres (0: every sample) [m]')

    def __post_init__(self) -> None:
        from ..planning.algorithms import ALGORITHMS, HEURISTICS
        check_fields(self, flags=('corner_cutting', 'allow_unknown', 'smoothing'),
                     non_negative=('inflation', 'goal_tolerance', 'plan_spacing'),
                     choices={'algorithm': tuple(ALGORITHMS), 'heuristic': tuple(HEURISTICS)})
        if isinstance(self.dp_threshold, bool) or not isinstance(
                self.dp_threshold, (int, float, np.integer, np.floating)) \
                or not math.isfinite(self.dp_threshold):
            raise ConfigError(f'PlannerConfig.dp_threshold must be a finite number, '
                              f'got {self.dp_threshold!r}')
        object.__setattr__(self, 'dp_threshold', float(self.dp_threshold))


@dataclass(frozen=True)
class NavigatorConfig:
    """When the global navigator plans, replans and gives up."""

    replan_period: float = doc(2.0, 'look for a shorter route every this many seconds while '
                                    'a goal is active; 0: never [s]')
    shortcut_gain: float = doc(1.0, 'a periodic replan is followed only when it is at least '
                                    'this much shorter than the rest of the current plan [m]')
    replan_min_interval: float = doc(2.0, 'at least this long between replans triggered by '
                                          'sensed obstacles on the path [s]')
    path_check_distance: float = doc(4.0, 'a sensed obstacle this far ahead along the plan '
                                          'triggers a replan [m]')
    max_replan_failures: int = doc(3, 'failed replans in a row (keeping the old plan) before '
                                      'the goal is given up')
    input_wait: float = doc(20.0, 'a goal waits this long for the map and the first pose [s]')

    def __post_init__(self) -> None:
        check_fields(self, non_negative=('replan_period', 'replan_min_interval',
                                         'input_wait', 'shortcut_gain'),
                     positive=('path_check_distance',), integers=('max_replan_failures',))


@dataclass(frozen=True)
class SupervisorConfig:
    """The local supervisor: plan activation, staleness, progress and the recovery ladder.

    Recovery runs the ``recoveries`` in order, one per failure (Nav2's order): forget the
    sensed layer around the robot and replan, replan, back up, rotate in place toward the
    path, wait; then the goal is given up with the last reason. Getting ``reset_distance``
    closer to the goal starts the ladder over; ``max_recoveries`` bounds it per goal.
    """

    recoveries: tuple = doc(RECOVERIES, 'recovery actions in order (clear_layer, replan, '
                                        'backup, rotate, wait)')
    odom_timeout: float = doc(0.5, 'stop when the pose is older than this [s]')
    scan_timeout: float = doc(1.0, 'stop when the scan is older than this [s]')
    plan_wait: float = doc(10.0, 'a requested plan that has not come after this long counts '
                                 'as a failed recovery [s]')
    progress_window: float = doc(30.0, 'no progress (progress_step toward the goal or '
                                       'along a plan) for this long is a failure [s]')
    progress_step: float = doc(0.5, 'progress means at least this far toward the goal or '
                                    'along a plan [m]')
    circling_angle: float = doc(2.0 * math.pi, 'turning this much without progress is '
                                               'circling [rad]')
    circling_window: float = doc(15.0, 'the window in which circling is judged [s]')
    reset_distance: float = doc(1.0, 'getting this much closer to the goal than ever before '
                                     'the last failure starts the recovery ladder over [m]')
    max_recoveries: int = doc(12, 'recovery actions per goal before it is given up')
    backup_distance: float = doc(0.3, 'the backup recovery drives back this far [m]')
    backup_speed: float = doc(0.1, 'at this speed [m/s]')
    rotate_tolerance: float = doc(0.3, 'the rotate recovery turns until the path direction is '
                                       'within this [rad]')
    wait_time: float = doc(3.0, 'the wait recovery stands still this long [s]')
    recovery_timeout: float = doc(8.0, 'a backup or rotate recovery ends after this long [s]')

    def __post_init__(self) -> None:
        rec = self.recoveries
        if isinstance(rec, str):
            rec = tuple(r.strip() for r in rec.split(',') if r.strip())
        try:
            rec = tuple(rec)
        except TypeError:
            raise ConfigError(f'SupervisorConfig.recoveries must be a list of names, '
                              f'got {self.recoveries!r}') from None
        for name in rec:
            if name not in RECOVERIES:
                raise ConfigError(f'SupervisorConfig.recoveries: unknown recovery {name!r} '
                                  f'(allowed: {", ".join(RECOVERIES)})')
        object.__setattr__(self, 'recoveries', rec)
        check_fields(self, positive=('odom_timeout', 'scan_timeout', 'plan_wait',
                                     'progress_window', 'progress_step', 'circling_angle',
                                     'circling_window', 'backup_speed', 'rotate_tolerance',
                                     'recovery_timeout'),
                     non_negative=('reset_distance', 'backup_distance', 'wait_time'),
                     integers=('max_recoveries',))


@dataclass(frozen=True)
class TrackerConfig:
    """The moving-obstacle tracker (``core.navigation.tracker``) and how the DWA uses it.

    Scan points that the static map does not explain are split into clusters along the scan,
    each cluster's centre (a circle fit, or the centroid) is associated with the tracks by
    Mahalanobis gating and tracked with a constant-velocity Kalman filter. A track is
    confirmed after ``confirm_hits`` associations and dropped after ``max_missed_time``
    unseen; a confirmed track faster than ``moving_speed`` is moving: the DWA checks its
    predicted disc pose by pose instead of its points.
    """

    enabled: bool = doc(True, 'track moving obstacles and let the DWA look ahead in time')
    max_range: float = doc(6.0, 'scan points farther than this from the robot are not '
                                'tracked [m]')
    static_tolerance: float = doc(0.15, 'points this close to an occupied map cell are the '
                                        'map, not an obstacle [m]')
    cluster_gap: float = doc(0.25, 'neighbouring scan points farther apart than this start '
                                   'a new cluster [m]')
    min_points: int = doc(3, 'clusters with fewer points are ignored')
    max_extent: float = doc(1.2, 'clusters wider than this (walls, large boxes) are not '
                                 'tracked [m]')
    split_extent: float = doc(0.7, 'clusters wider than this are split where touching '
                                   'obstacles meet [m]')
    split_depth: float = doc(0.03, 'at a point this much farther from the robot than the '
                                   'cluster on both sides of it [m]')
    meas_std: float = doc(0.05, 'standard deviation of a cluster centre [m]')
    accel_std: float = doc(0.3, 'process noise: standard deviation of the acceleration '
                                '[m/s^2]')
    gate: float = doc(3.5, 'Mahalanobis gate of an association [standard deviations]')
    maneuver_gate: float = doc(2.0, 'an association farther than this from the prediction '
                                    "(a turn, a bounce) resets the velocity's confidence "
                                    '[standard deviations]')
    max_speed: float = doc(1.5, 'associations implying a faster obstacle are refused '
                                '(a jump starts a new track) [m/s]')
    confirm_hits: int = doc(3, 'associations before a track is confirmed')
    max_missed_time: float = doc(1.0, 'a track not seen for this long is dropped [s]')
    occluded_time: float = doc(3.0, 'a track hidden behind something nearer is kept (and a '
                                    'moving one handed on) for up to this long since it was '
                                    'last seen [s]; 0: hidden counts as unseen')
    coast_time: float = doc(0.4, 'a moving track not seen for this long is no longer handed '
                                 'to the DWA (it is kept for re-association) [s]')
    moving_speed: float = doc(0.15, 'a confirmed track faster than this is moving [m/s]')
    moving_hold: float = doc(0.5, 'a moving track stays moving this long while its velocity '
                                  'is unsure (after a turn or a bounce) [s]')
    min_radius: float = doc(0.1, 'smallest radius given to a tracked obstacle [m]')
    fit_window: int = doc(6, 'a track measured this many times since its last turn or bounce '
                             'judges its velocity by a straight-line fit through them')
    fit_sigma_floor: float = doc(0.05, 'the velocity standard deviation from that fit is at '
                                       'least this [m/s]')
    margin_sigmas: float = doc(1.0, 'the DWA keeps this many standard deviations of the '
                                    'predicted position as an extra margin')
    max_margin: float = doc(0.4, 'at most this extra margin [m]')
    horizon: float = doc(2.0, 'predicted positions are checked this far ahead [s]')
    slow_distance: float = doc(0.0, 'while a moving obstacle is predicted within this distance '
                                    'of the robot in the horizon, drive at most slow_speed '
                                    '[m]; 0: never')
    slow_speed: float = doc(0.25, 'that speed [m/s]')
    bounces: bool = doc(True, 'moving obstacles bounce off the static map (in the tracking '
                              'model) and off the static points too (in the predictions)')
    bounce_margin: float = doc(0.1, 'extra margin from a predicted bounce on [m]')
    bounce_each_other: bool = doc(True, 'the predicted moving obstacles bounce off each other '
                                        'too (as solid discs)')
    guard_horizon: float = doc(5.0, 'the escape guard keeps a way out of every predicted '
                                    'moving obstacle this long [s]')
    guard_margin: float = doc(0.05, "the escape guard's margin around a moving obstacle [m]")
    guard_sigmas: float = doc(1.0, 'plus this many standard deviations of its predicted '
                                   'position')
    guard_measured: bool = doc(True, "those deviations from the velocity uncertainty the "
                                     "track's own centres show (fit_window, as the DWA's); "
                                     "False: from the Kalman filter's")
    guard_hold: float = doc(0.9, 'the escape guard judges a command as if it were held this '
                                 'long before the escape (whole control periods, at least '
                                 'one): it turns away that much before the last moment [s]')
    passage_horizon: float = doc(15.0, 'the controller times its way past the moving obstacles '
                                       'on the way ahead this far [s] (a space-time '
                                       'wavefront, core.control.passage); 0: never')
    passage_ahead: float = doc(4.0, 'the way ahead it times [m]')
    passage_lead: float = doc(1.0, 'the DWA heads for where that way is this long from now [s]')
    passage_delay: float = doc(1.0, 'only when the moving obstacles hold the robot up at least '
                                    'this long on it [s]')
    free_lag: float = doc(0.5, 'a track becomes moving only once some of its points lie where '
                               'the scan this long before saw free space [s]; 0: no such test')
    free_margin: float = doc(0.08, 'that much nearer than the earlier return on their bearing '
                                   '[m]')
    free_points: int = doc(3, 'at least this many such points')

    def __post_init__(self) -> None:
        check_fields(self, flags=('enabled', 'bounces', 'bounce_each_other', 'guard_measured'),
                     integers=('min_points', 'confirm_hits', 'fit_window', 'free_points'),
                     positive=('max_range', 'cluster_gap', 'max_extent', 'split_extent',
                               'split_depth', 'meas_std',
                               'accel_std', 'gate', 'maneuver_gate', 'max_speed',
                               'max_missed_time', 'min_radius', 'horizon', 'guard_horizon',
                               'passage_ahead', 'passage_lead'),
                     non_negative=('static_tolerance', 'moving_speed', 'moving_hold',
                                   'coast_time', 'occluded_time',
                                   'margin_sigmas', 'max_margin', 'slow_distance', 'slow_speed',
                                   'bounce_margin', 'guard_margin', 'guard_sigmas',
                                   'guard_hold', 'passage_horizon', 'passage_delay',
                                   'fit_sigma_floor', 'free_lag', 'free_margin'))
        if self.confirm_hits < 1 or self.min_points < 1:
            raise ConfigError('TrackerConfig.confirm_hits and min_points must be >= 1, got '
                              f'{self.confirm_hits!r}, {self.min_points!r}')
