"""Many seeded navigation scenarios on many maps, one table (``scripts/campaign.py``).

A campaign draws, for run ``i`` of ``--runs N``, a map (``maps[i % M]``), an unknown-box count
and a moving-disc count (cycled so that every map meets every combination), and a start/goal
pair 4-20 m apart (straight line) in the largest free connected component of the map, free
for a disc of the robot radius + 0.15 m, with a random start yaw. Everything of run ``i`` comes
from ``(seed, i)`` alone, and each failed run prints the equivalent one-run command.

``sim`` runs the ROS-free ``run_navigation`` in worker processes; ``ros`` runs the four-node
stack through ``scripts/launch.py`` per scenario, each worker on its own ``ROS_DOMAIN_ID`` with
LOCALHOST discovery; ``both`` runs both and compares the outcomes. The summary counts the
runs reached without collision, collisions, failures grouped by reason (numbers stripped),
skipped scenarios (no path on the first plan, scenario not buildable) and the efficiency
(planned length / v_max divided by the travel time) of the runs that reached the goal.
``--baseline`` runs every counted sim run that has moving discs once more without them (same
scenario otherwise) and compares the travel times of the runs reached in both.
"""
from __future__ import annotations

import argparse
from collections import deque
from dataclasses import asdict, dataclass, replace
import json
import math
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from types import SimpleNamespace
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from scipy import ndimage

from fusion_nav.cli.args import (
    MAX_MOVING_SPEED,
    MAX_RTF,
    MAX_SIM_TIME,
    StrictParser,
    bounded,
    count,
    positive,
    seed,
    workers,
)

PROG = 'campaign'
ROOT = Path(__file__).resolve().parents[1]
EXTRA_CLEARANCE = 0.15            # [m] added to the robot radius for start and goal cells
MIN_DIST, MAX_DIST = 4.0, 20.0    # [m] straight-line start-goal distance
EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130
SHEET_MAX_PANELS = 48


class CampaignError(Exception):
    """Bad input: reported as one ``campaign:`` line on stderr, exit status 2."""


# ============================================================================ maps, scenarios
def default_maps(root: Path = ROOT) -> list[Path]:
    """Every map YAML in ``maps/``, then the ROS maps in ``../shared/benchmarks/rosmaps/*/``
    when that folder exists."""
    out = sorted((root / 'maps').glob('*.yaml'))
    ros = root.parent / 'shared' / 'benchmarks' / 'rosmaps'
    if ros.is_dir():
        out += sorted(ros.glob('*/*.yaml'))
    return out


def free_component(grid: Any, clearance: float) -> np.ndarray:
    """Mask (H, W) of the largest 4-connected component of cells whose centre has a disc of
    ``clearance`` [m] clear of every non-free (occupied or unknown) cell and of the map edge.

    The test is conservative: the nearest non-free cell centre must be more than
    ``clearance + resolution / sqrt(2)`` away (a cell's farthest corner is that far from its
    centre). 4-connectivity is the planner's without corner cutting.
    """
    nonfree = np.pad(np.asarray(grid.data) != 0, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~nonfree)[1:-1, 1:-1] * grid.resolution
    free = dist > clearance + grid.resolution / math.sqrt(2.0)
    labels, n = ndimage.label(free)
    if n == 0:
        return free
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(sizes.argmax())


def _diameter(xy: np.ndarray) -> float:
    """Largest distance between two of the points (N, 2)."""
    if len(xy) < 2:
        return 0.0
    try:
        from scipy.spatial import ConvexHull
        pts = xy[ConvexHull(xy).vertices]
    except Exception:                     # collinear or too few points: every point is a vertex
        pts = xy
    if len(pts) > 4000:                   # a hull this large: two far-point sweeps suffice
        a = pts[np.argmax(np.hypot(*(pts - pts[0]).T))]
        return float(np.hypot(*(pts - a).T).max())
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d ** 2).sum(-1)).max())


@dataclass
class MapInfo:
    """A campaign map: its free cells (world coordinates, rounded as the scenarios use them)."""

    path: str
    name: str
    grid: Any
    cells_xy: np.ndarray          # (K, 2) centres of the largest free component [m]
    usable: bool
    reason: str = ''

    @property
    def free_area_m2(self) -> float:
        return float(len(self.cells_xy) * self.grid.resolution ** 2)


def map_name(path: str | Path) -> str:
    """A short label: the YAML's stem, with its folder when the stem is just 'map'."""
    p = Path(path)
    return f'{p.parent.name}/{p.stem}' if p.stem == 'map' else p.stem


def prepare_map(path: str | Path, clearance: float, grid: Any | None = None) -> MapInfo:
    """Load ``path`` (``MapError`` if it cannot be) and find where pairs can be drawn."""
    from fusion_nav.core import load_map
    if grid is None:
        grid = load_map(str(path))
    mask = free_component(grid, clearance)
    rows, cols = np.nonzero(mask)
    xy = np.round(grid.cell_to_world(np.stack([cols, rows], axis=1)), 4)
    usable, reason = True, ''
    if len(xy) == 0:
        usable, reason = False, f'no cell is free for a disc of {clearance:g} m'
    else:
        diam = _diameter(xy)
        if diam < MIN_DIST:
            usable = False
            reason = (f'largest free component ({len(xy) * grid.resolution ** 2:.1f} m^2, '
                      f'{diam:.1f} m across) cannot hold a {MIN_DIST:g}-{MAX_DIST:g} m pair')
    return MapInfo(str(path), map_name(path), grid, xy, usable, reason)


def sample_pair(cells_xy: np.ndarray, rng: np.random.Generator, min_dist: float = MIN_DIST,
                max_dist: float = MAX_DIST, tries: int = 200):
    """A start and a goal (2,), (2,) among ``cells_xy`` (K, 2) with min_dist <= |goal - start|
    <= max_dist, or None when ``tries`` random starts find none."""
    k = len(cells_xy)
    if k < 2:
        return None
    for _ in range(tries):
        s = cells_xy[rng.integers(k)]
        d = np.hypot(cells_xy[:, 0] - s[0], cells_xy[:, 1] - s[1])
        ok = np.flatnonzero((d >= min_dist) & (d <= max_dist))
        if ok.size:
            return s.copy(), cells_xy[ok[rng.integers(ok.size)]].copy()
    return None


@dataclass(frozen=True)
class Scenario:
    """One run of the campaign: everything comes from (campaign seed, index)."""

    index: int
    map_path: str
    map_name: str
    seed: int                            # of run_navigation / the launcher's sim_base
    start: tuple[float, float, float]
    goal: tuple[float, float]
    distance_m: float
    obstacles: int
    moving: int
    timeout_s: float
    moving_speed: float = 0.3            # [m/s] of every moving disc of the run


def default_timeout(distance_m: float, v_max: float) -> float:
    """3 x the straight distance at v_max + 60 s, rounded up to 0.1 s."""
    return math.ceil((3.0 * distance_m / v_max + 60.0) * 10.0) / 10.0


def make_scenario(index: int, seed: int, maps: Sequence[MapInfo], obstacle_counts: Sequence[int],
                  moving_counts: Sequence[int], v_max: float,
                  timeout_s: float | None = None,
                  moving_speed: tuple[float, float] = (0.3, 0.6)) -> Scenario | None:
    """Run ``index`` of the campaign ``seed`` on the usable ``maps`` (None: no pair found).

    The map is ``maps[index % M]``, the box count ``obstacle_counts[(index // M) % A]`` and
    the disc count ``moving_counts[(index // (M A)) % B]``, so M x A x B runs meet every
    combination once. The discs' speed is drawn from ``moving_speed`` (lo, hi) [m/s] after
    everything else, so that the same index gives the same start, goal and boxes whatever
    the disc count.
    """
    m, a = len(maps), len(obstacle_counts)
    info = maps[index % m]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))
    run_seed = int(rng.integers(0, 2 ** 31 - 1))
    pair = sample_pair(info.cells_xy, rng)
    if pair is None:
        return None
    s, g = pair
    yaw = round(float(rng.uniform(-math.pi, math.pi)), 4)
    dist = float(np.hypot(*(g - s)))
    speed = round(float(rng.uniform(*moving_speed)), 3)
    timeout = timeout_s if timeout_s is not None else default_timeout(dist, v_max)
    return Scenario(index=index, map_path=info.path, map_name=info.name, seed=run_seed,
                    start=(float(s[0]), float(s[1]), yaw), goal=(float(g[0]), float(g[1])),
                    distance_m=round(dist, 4), obstacles=int(obstacle_counts[(index // m) % a]),
                    moving=int(moving_counts[(index // (m * a)) % len(moving_counts)]),
                    timeout_s=float(timeout), moving_speed=speed)


# ============================================================================ commands
def _num(v: float) -> str:
    return repr(float(v)) if not float(v).is_integer() else f'{float(v):.1f}'


def _rel(path: str | Path) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return rel if not rel.startswith('..' + os.sep + '..') else str(path)


def _python() -> str:
    rel = os.path.relpath(sys.executable)
    return rel if not rel.startswith('..') else sys.executable


def sim_command(sc: Scenario, preset: str) -> str:
    """The ``python -m fusion_nav sim`` call that repeats this scenario's sim run."""
    return ' '.join([_python(), '-m fusion_nav sim', '--map', _rel(sc.map_path), '--start',
                     *map(_num, sc.start), '--goal', *map(_num, sc.goal), '--preset', preset,
                     '--obstacles', str(sc.obstacles), '--moving', str(sc.moving),
                     *_speed_args(sc), '--seed', str(sc.seed), '--timeout', _num(sc.timeout_s)])


def _speed_args(sc: Scenario) -> list[str]:
    """``--moving-speed V`` of a run with moving discs (none without: the speed is moot)."""
    return ['--moving-speed', _num(sc.moving_speed)] if sc.moving else []


def launch_argv(sc: Scenario, rtf: float, metrics: str | None = None,
                log_dir: str | None = None) -> list[str]:
    """The ``scripts/launch.py`` arguments of this scenario's ROS run."""
    argv = ['--map', str(sc.map_path), '--start', *map(_num, sc.start), '--goal',
            *map(_num, sc.goal), '--obstacles', str(sc.obstacles), '--moving', str(sc.moving),
            *_speed_args(sc), '--seed', str(sc.seed), '--rtf', _num(rtf),
            '--timeout', _num(sc.timeout_s)]
    if metrics:
        argv += ['--metrics', metrics]
    if log_dir:
        argv += ['--log-dir', log_dir]
    return argv


def ros_command(sc: Scenario, rtf: float) -> str:
    argv = launch_argv(sc, rtf)
    argv[1] = _rel(argv[1])
    return ' '.join([_python(), _rel(ROOT / 'scripts' / 'launch.py'), *argv])


# ============================================================================ rows
def classify(reached: bool, collisions: int, status: str) -> str:
    """'success' (reached without collision), 'collision', or the final status."""
    if reached and collisions == 0:
        return 'success'
    if collisions > 0:
        return 'collision'
    return status if status != 'reached' else 'failed'


def efficiency(planned_length_m: float | None, travel_time_s: float | None, v_max: float,
               reached: bool) -> float | None:
    """(planned length / v_max) / travel time of a run that reached the goal, else None."""
    if not reached or not planned_length_m or not travel_time_s or travel_time_s <= 0.0:
        return None
    return float(planned_length_m / v_max / travel_time_s)


def _base_row(mode: str, sc: Scenario) -> dict:
    row = {'mode': mode}
    row.update(asdict(sc))
    row['start'], row['goal'] = list(sc.start), list(sc.goal)
    return row


def _skipped(row: dict, reason: str) -> dict:
    row.update(outcome='skipped', reason=reason, reached=False, collisions=0,
               travel_time_s=None, planned_length_m=None, efficiency=None, replans=None,
               plan_time_s=None, step_time_s=None, wall_time_s=None)
    return row


def _failure_reason(outcome: str, status: str, reason: str, collisions: int) -> str:
    if outcome == 'collision':
        then = 'reached' if status == 'reached' else f'{status}: {reason}'
        return f'{collisions} collision(s), then {then}'
    return reason


_GRIDS: dict[str, Any] = {}      # map path -> GridMap (filled before the workers fork)


def _grid(path: str) -> Any:
    if path not in _GRIDS:
        from fusion_nav.core import load_map
        _GRIDS[path] = load_map(path)
    return _GRIDS[path]


def run_sim(sc: Scenario, preset: str, v_max: float, predictive: bool = True) -> dict:
    """One scenario through ``run_navigation``; a world that cannot be built or a first plan
    that fails is 'skipped' with its reason, an unexpected exception an 'error'.
    ``predictive=False`` turns the moving-obstacle tracker off (the DWA sees still walls)."""
    from fusion_nav.core import ConfigError, FusionNavError, PlanningError, run_navigation
    from fusion_nav.core.navigation.config import TrackerConfig
    row = _base_row('sim', sc)
    try:
        res = run_navigation(_grid(sc.map_path), sc.start, sc.goal, preset=preset,
                             obstacles=sc.obstacles, moving=sc.moving, seed=sc.seed,
                             timeout_s=sc.timeout_s, moving_speed=sc.moving_speed,
                             tracker_cfg=TrackerConfig(enabled=predictive))
    except ConfigError as exc:
        return _skipped(row, f'scenario not buildable: {exc}')
    except PlanningError as exc:
        return _skipped(row, f'first plan failed: {exc}')
    except FusionNavError as exc:
        return _skipped(row, f'{type(exc).__name__}: {exc}')
    except Exception as exc:          # a bug in the stack: counted as a failed run, not hidden
        row.update(outcome='error', reason=f'{type(exc).__name__}: {exc}', reached=False,
                   collisions=0, travel_time_s=None, planned_length_m=None, efficiency=None,
                   replans=None, plan_time_s=None, step_time_s=None, wall_time_s=None)
        return row
    outcome = classify(res.reached, res.collisions, res.status)
    row.update(outcome=outcome, status=res.status,
               reason=_failure_reason(outcome, res.status, res.reason, res.collisions),
               reached=bool(res.reached), collisions=int(res.collisions),
               travel_time_s=float(res.travel_time_s),
               planned_length_m=float(res.planned_length_m),
               efficiency=efficiency(res.planned_length_m, res.travel_time_s, v_max, res.reached),
               replans=int(res.replans), recoveries=int(getattr(res, 'recoveries', 0)),
               plan_time_s=float(res.plan_time_s),
               step_time_s=(float(res.wall_time_s - res.plan_time_s) / res.steps
                            if res.steps else None),
               wall_time_s=float(res.wall_time_s),
               track_velocity_error_mps=res.to_dict()['track_velocity_error_mps'],
               emergencies=sum(1 for e in res.events if e[2].startswith('emergency')),
               reason_time_s=reason_times(res.events, res.travel_time_s))
    if outcome != 'success':          # what the sheet draws
        mt = np.asarray(res.moving_track)
        row.update(track=np.asarray(res.track)[:, :2].round(3).tolist(),
                   plans=[np.asarray(p).round(3).tolist() for p in res.plans],
                   world=res.obstacles,
                   moving_track=mt[::5].round(3).tolist() if mt.ndim == 3 and mt.shape[1] else [])
    return row


# ---------------------------------------------------------------------------- ROS runs
class LauncherPool:
    """The launcher processes this campaign started: each in its own session, ended by PID
    (SIGINT, which makes the launcher stop its nodes, then SIGTERM, then SIGKILL) and reaped."""

    def __init__(self) -> None:
        self._procs: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self.stopping = threading.Event()

    def start(self, argv: list[str], env: dict, log_path: Path) -> subprocess.Popen:
        with self._lock:
            if self.stopping.is_set():
                raise KeyboardInterrupt
            with open(log_path, 'ab') as log:
                proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=log,
                                        stderr=subprocess.STDOUT, start_new_session=True)
            self._procs.add(proc)
        return proc

    def wait(self, proc: subprocess.Popen, timeout: float) -> int | None:
        """The exit status, or None when ``timeout`` [s] passed or the campaign is stopping
        (the process is then stopped)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                code = proc.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if self.stopping.is_set() or time.monotonic() > deadline:
                    self.stop(proc)
                    code = None
                    break
        with self._lock:
            self._procs.discard(proc)
        return code

    @staticmethod
    def stop(proc: subprocess.Popen) -> None:
        for sig, grace in ((signal.SIGINT, 15.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if proc.poll() is not None:
                return
            try:
                os.kill(proc.pid, sig)
            except ProcessLookupError:
                return
            try:
                proc.wait(timeout=grace)
                return
            except subprocess.TimeoutExpired:
                continue

    def stop_all(self) -> None:
        self.stopping.set()
        with self._lock:
            procs = list(self._procs)
        threads = [threading.Thread(target=self.stop, args=(p,)) for p in procs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()


def _log_tail(path: Path) -> str:
    """What the launcher said about its end: its 'launch:' line and the last line of the
    log (a crashed node's exception, when there is one)."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return ''
    said = [ln for ln in lines if ln.startswith('launch:')]
    picked = said[-1:] + ([lines[-1]] if lines and (not said or lines[-1] != said[-1]) else [])
    return ' | '.join(picked)


def ros_row(sc: Scenario, code: int | None, metrics: dict | None, log_tail: str,
            v_max: float) -> dict:
    """A campaign row from the launcher's exit status and metrics JSON (None if absent)."""
    row = _base_row('ros', sc)
    if metrics is None:
        if code is None:
            reason = 'launcher did not finish in time (stopped)'
        else:
            reason = f'launcher exit {code}' + (f': {log_tail}' if log_tail else '')
        if code is not None and re.search(r'ConfigError|ScenarioError|random_obstacles', log_tail):
            return _skipped(row, f'scenario not buildable: {log_tail}')
        row.update(outcome='error', reason=reason, reached=False, collisions=0,
                   travel_time_s=None, planned_length_m=None, efficiency=None, replans=None,
                   plan_time_s=None, step_time_s=None, wall_time_s=None)
        return row
    status = str(metrics.get('outcome') or 'failed')
    if status == 'failed' and not metrics.get('plans'):
        return _skipped(row, f'first plan failed: {metrics.get("reason", "")}')
    reached = bool(metrics.get('reached'))
    collisions = int(metrics.get('collisions') or 0)
    outcome = classify(reached, collisions, status)
    planned = metrics.get('plan_length_m')
    travel = metrics.get('travel_time_s')
    row.update(outcome=outcome, status=status,
               reason=_failure_reason(outcome, status, metrics.get('reason') or
                                      ('no arrival in time' if status == 'timeout' else ''),
                                      collisions),
               reached=reached, collisions=collisions, travel_time_s=travel,
               planned_length_m=planned, efficiency=efficiency(planned, travel, v_max, reached),
               replans=metrics.get('replans'), plan_time_s=metrics.get('plan_time_s'),
               step_time_s=None, wall_time_s=metrics.get('wall_time_s'))
    if outcome != 'success':
        world = metrics.get('world') or {}
        moving = world.get('moving') or []
        plans = [p for p in (metrics.get('plan_first'), metrics.get('plan_last')) if p]
        row.update(track=metrics.get('track') or [], plans=plans[:1] if len(plans) == 2 and
                   plans[0] == plans[1] else plans,
                   world={k: world.get(k, []) for k in ('circles', 'boxes', 'moving')},
                   moving_track=[[m[:2] for m in moving]] if moving else [])
    return row


def unbuildable(sc: Scenario, radius: float) -> str:
    """Why the scenario builder cannot make this scenario's world ('' when it can): the same
    core call ``sim_base`` makes, so a ROS run is skipped as the sim run is."""
    from fusion_nav.core import ConfigError
    from fusion_nav.core.sim.scenario import ScenarioSpec, build_world
    try:
        build_world(_grid(sc.map_path), sc.start[:2], sc.goal,
                    ScenarioSpec(obstacles=sc.obstacles, moving=sc.moving), sc.seed, radius)
    except ConfigError as exc:
        return str(exc)
    return ''


def run_ros(sc: Scenario, domain_id: int, rtf: float, pool: LauncherPool, work_dir: Path,
            v_max: float, radius: float = 0.25) -> dict:
    """One scenario through ``scripts/launch.py`` on ``domain_id`` (LOCALHOST discovery)."""
    why = unbuildable(sc, radius)
    if why:
        return _skipped(_base_row('ros', sc), f'scenario not buildable: {why}')
    run_dir = work_dir / f'run{sc.index:04d}'
    run_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = run_dir / 'metrics.json'
    log_path = run_dir / 'launcher.log'
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    argv = [sys.executable, str(ROOT / 'scripts' / 'launch.py'),
            *launch_argv(sc, rtf, str(metrics_path), str(run_dir / 'nodes'))]
    t0 = time.monotonic()
    proc = pool.start(argv, env, log_path)
    # the launcher's own limits: 90 s to come up, 60 s + 4 x the simulated timeout / rtf
    code = pool.wait(proc, 200.0 + 4.0 * sc.timeout_s / rtf)
    if pool.stopping.is_set():
        raise KeyboardInterrupt
    metrics = None
    if metrics_path.is_file():
        try:
            metrics = json.loads(metrics_path.read_text())
        except ValueError:
            metrics = None
    if metrics is not None:
        metrics['wall_time_s'] = time.monotonic() - t0
    row = ros_row(sc, code, metrics, _log_tail(log_path), v_max)
    row['domain_id'] = domain_id
    row['log_dir'] = str(run_dir)
    return row


# ============================================================================ summary
_NUMBER = re.compile(r'[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?')


def reason_class(text: str) -> str:
    """A reason with its numbers replaced by '#', so that like failures group together."""
    return re.sub(r'\s+', ' ', _NUMBER.sub('#', text or '')).strip()


def reason_times(events: Sequence, end_s: float) -> dict[str, float]:
    """Seconds [s] spent under each reason (``reason_class``) of a run's ``events``
    ((t [s], status, reason) at every change, in time order) up to ``end_s`` [s], rounded to
    0.01 s; the last reason lasts until ``end_s``."""
    out: dict[str, float] = {}
    for k, (t0, _status, why) in enumerate(events):
        t1 = events[k + 1][0] if k + 1 < len(events) else end_s
        key = reason_class(why)
        out[key] = out.get(key, 0.0) + max(float(t1) - float(t0), 0.0)
    return {k: round(v, 2) for k, v in sorted(out.items(), key=lambda kv: -kv[1])}


def extra_time_by_reason(rows: Sequence[dict], top: int = 6) -> list[tuple[str, float]]:
    """Over the runs reached with and without their discs (``--baseline``) that carry
    ``reason_time_s`` both ways: the seconds [s] each reason gained with the discs, summed
    over those runs, largest first (``top`` of them)."""
    total: dict[str, float] = {}
    for r in rows:
        if not (r.get('reached') and r.get('baseline_travel_time_s')):
            continue
        with_d, without = r.get('reason_time_s'), r.get('baseline_reason_time_s')
        if with_d is None or without is None:
            continue
        for key in set(with_d) | set(without):
            total[key] = total.get(key, 0.0) + with_d.get(key, 0.0) - without.get(key, 0.0)
    ranked = sorted(total.items(), key=lambda kv: -kv[1])
    return [(k, round(v, 1)) for k, v in ranked[:top]]


def _stat(values: Iterable[float | None], fn: Callable) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return float(fn(np.asarray(vals))) if vals else None


def summarise(rows: Sequence[dict]) -> dict:
    """The figures of one mode's rows (see the module docstring); percentages of the runs
    that were not skipped."""
    skipped = [r for r in rows if r['outcome'] == 'skipped']
    counted = [r for r in rows if r['outcome'] != 'skipped']
    success = [r for r in counted if r['outcome'] == 'success']
    failed = [r for r in counted if r['outcome'] != 'success']
    reached = [r for r in counted if r['reached']]
    collided = [r for r in counted if r['collisions']]

    def groups(items: Sequence[dict], with_outcome: bool) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in items:
            key = reason_class(r['reason'])
            key = f"{r['outcome']}: {key}" if with_outcome else key
            out[key] = out.get(key, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))

    effs = [r['efficiency'] for r in reached]
    return {
        'runs': len(rows),
        'skipped': len(skipped),
        'skipped_reasons': groups(skipped, False),
        'counted': len(counted),
        'success': len(success),
        'success_pct': 100.0 * len(success) / len(counted) if counted else None,
        'reached': len(reached),
        'collision_runs': len(collided),
        'collisions': int(sum(r['collisions'] for r in counted)),
        'failures': groups(failed, True),
        'outcomes': {k: sum(1 for r in counted if r['outcome'] == k)
                     for k in sorted({r['outcome'] for r in counted})},
        'efficiency_median': _stat(effs, np.median),
        'efficiency_p10': _stat(effs, lambda a: np.percentile(a, 10)),
        'travel_time_median_s': _stat((r['travel_time_s'] for r in reached), np.median),
        'plan_time_median_s': _stat((r['plan_time_s'] for r in counted), np.median),
        'plan_time_max_s': _stat((r['plan_time_s'] for r in counted), np.max),
        'step_time_median_s': _stat((r['step_time_s'] for r in counted), np.median),
        'step_time_max_s': _stat((r['step_time_s'] for r in counted), np.max),
        'wall_time_median_s': _stat((r['wall_time_s'] for r in counted), np.median),
        'collision_runs_pct': 100.0 * len(collided) / len(counted) if counted else None,
        'reached_pct': 100.0 * len(reached) / len(counted) if counted else None,
        'track_velocity_error_median_mps': _stat(
            (r.get('track_velocity_error_mps') for r in counted), np.median),
        'emergency_runs': sum(1 for r in counted if r.get('emergencies')),
    }


def agreement(sim_rows: Sequence[dict], ros_rows: Sequence[dict]) -> dict:
    """Same outcome per scenario (both not skipped) and the ROS / sim travel time ratio of the
    scenarios reached in both."""
    ros = {r['index']: r for r in ros_rows}
    pairs = [(s, ros[s['index']]) for s in sim_rows if s['index'] in ros
             and s['outcome'] != 'skipped' and ros[s['index']]['outcome'] != 'skipped']
    same = [s['index'] for s, r in pairs if s['outcome'] == r['outcome']]
    ratios = [r['travel_time_s'] / s['travel_time_s'] for s, r in pairs
              if s['reached'] and r['reached'] and s['travel_time_s'] and r['travel_time_s']]
    return {'compared': len(pairs), 'same_outcome': len(same),
            'same_outcome_pct': 100.0 * len(same) / len(pairs) if pairs else None,
            'differ': [s['index'] for s, r in pairs if s['outcome'] != r['outcome']],
            'travel_time_ratio_median': _stat(ratios, np.median),
            'travel_time_ratio_min': _stat(ratios, np.min),
            'travel_time_ratio_max': _stat(ratios, np.max)}


def reached_both_ways(row: dict) -> bool:
    """A ``--baseline`` row whose run reached the goal with its moving discs and without."""
    return bool(row['reached'] and row['travel_time_s'] and row.get('baseline_travel_time_s'))


def read_runs(paths: Sequence[str | Path]) -> list[dict]:
    """The rows ('runs') of every campaign JSON in ``paths`` (as ``--json`` writes them);
    CampaignError names the file that cannot be read or is not a campaign JSON."""
    rows: list[dict] = []
    for path in paths:
        try:
            data = json.loads(Path(path).read_text())
            rows += [dict(r) for r in data['runs']]
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise CampaignError(f'{path}: not a campaign JSON with "runs" ({exc})') from None
    return rows


def baseline_summary(rows: Sequence[dict]) -> dict:
    """Travel times of the sim runs with moving discs against the same scenarios without
    them (``--baseline``), over the runs reached in both: the ratio of the two medians and
    the median and mean of the per-run ratios; ``baseline_failed`` counts the runs without
    discs that did not reach."""
    based = [r for r in rows if 'baseline_outcome' in r]
    both = [r for r in based if reached_both_ways(r)]
    with_discs = [float(r['travel_time_s']) for r in both]
    without = [float(r['baseline_travel_time_s']) for r in both]
    ratios = [a / b for a, b in zip(with_discs, without)]
    med, base_med = _stat(with_discs, np.median), _stat(without, np.median)
    return {'runs': len(based), 'compared': len(both),
            'travel_time_median_s': med, 'baseline_travel_time_median_s': base_med,
            'ratio_of_medians': med / base_med if med is not None and base_med else None,
            'per_run_ratio_median': _stat(ratios, np.median),
            'per_run_ratio_mean': _stat(ratios, np.mean),
            'baseline_failed': sum(1 for r in based if r['baseline_travel_time_s'] is None),
            'extra_time_by_reason_s': extra_time_by_reason(both)}


def format_baseline(b: dict) -> list[str]:
    if not b['compared']:
        return ['travel time vs the same scenarios without moving discs: no run reached in '
                f'both ({b["runs"]} run(s) with discs; {b["baseline_failed"]} without discs '
                'did not reach)']
    lines = ['travel time vs the same scenarios without moving discs: median '
             f'{b["travel_time_median_s"]:.1f} s vs {b["baseline_travel_time_median_s"]:.1f} s '
             f'({100.0 * (b["ratio_of_medians"] - 1.0):+.1f} %) over {b["compared"]} run(s) '
             f'reached in both; per-run ratio median {b["per_run_ratio_median"]:.2f}, '
             f'mean {b["per_run_ratio_mean"]:.2f}']
    if b['baseline_failed']:
        lines.append(f'  {b["baseline_failed"]} of {b["runs"]} run(s) without discs did not '
                     'reach')
    extra = b.get('extra_time_by_reason_s')
    if extra:
        lines.append('  time the discs added, by reason (summed over those runs): '
                     + ', '.join(f'{k} {v:+.1f} s' for k, v in extra))
    return lines


def _f(v: float | None, fmt: str, unit: str = '') -> str:
    return '-' if v is None else f'{v:{fmt}}{unit}'


def format_row(r: dict) -> str:
    """The one-line table entry of a run."""
    sx, sy, syaw = r['start']
    gx, gy = r['goal']
    head = (f"{r['mode']:<3} {r['map_name']:<14.14} #{r['index']:<3d} seed {r['seed']:<10d} "
            f"start ({sx:7.2f}, {sy:7.2f}, {syaw:5.2f}) goal ({gx:7.2f}, {gy:7.2f}) "
            f"obs {r['obstacles']} mov {r['moving']}  ")
    if r['outcome'] == 'skipped':
        return head + f"skipped: {r['reason']}"
    tail = (f"{r['outcome']:<9} {_f(r['travel_time_s'], '6.1f', ' s'):>8}  "
            f"eff {_f(r['efficiency'], '.2f'):>4}  replans {_f(r['replans'], 'd')}")
    if r['outcome'] != 'success':
        tail += f"  ({r['reason']})"
    if 'baseline_outcome' in r:
        base = r['baseline_outcome']
        tail += (f"  | no discs {base} {_f(r['baseline_travel_time_s'], '.1f', ' s')}"
                 if base == 'success' else
                 f"  | no discs {base} ({r.get('baseline_reason', '')})")
    return head + tail


def format_summary(mode: str, s: dict) -> list[str]:
    pct = _f(s['success_pct'], '.1f', ' %')
    lines = [f'== {mode}: {s["runs"]} runs, {s["skipped"]} skipped, {s["counted"]} counted',
             f'reached without collision  {s["success"]}/{s["counted"]} ({pct})',
             f'collisions                 {s["collision_runs"]} run(s), '
             f'{s["collisions"]} contact(s)']
    for key, n in s['skipped_reasons'].items():
        lines.append(f'  skipped {n:3d} x {key}')
    for key, n in s['failures'].items():
        lines.append(f'  failed  {n:3d} x {key}')
    lines.append(f'efficiency (reached)       median {_f(s["efficiency_median"], ".3f")}, '
                 f'p10 {_f(s["efficiency_p10"], ".3f")} over {s["reached"]} run(s)')
    lines.append(f'travel time (reached)      median {_f(s["travel_time_median_s"], ".1f", " s")}')

    def ms(v):
        return None if v is None else 1e3 * v

    lines.append('plan time                  median '
                 f'{_f(ms(s["plan_time_median_s"]), ".1f", " ms")}, '
                 f'max {_f(ms(s["plan_time_max_s"]), ".1f", " ms")}')
    if s['step_time_median_s'] is not None:
        lines.append(f'step time (wall / steps)   median {ms(s["step_time_median_s"]):.2f} ms, '
                     f'max {ms(s["step_time_max_s"]):.2f} ms')
    lines.append(f'wall time per run          median {_f(s["wall_time_median_s"], ".1f", " s")}')
    if s.get('track_velocity_error_median_mps') is not None:
        lines.append("tracking velocity error    median of the runs' medians "
                     f'{s["track_velocity_error_median_mps"]:.3f} m/s; '
                     f'{s["emergency_runs"]} run(s) with an emergency stop')
    return lines


def format_agreement(a: dict) -> list[str]:
    pct = _f(a['same_outcome_pct'], '.1f', ' %')
    lines = [f'== sim vs ros: same outcome {a["same_outcome"]}/{a["compared"]} ({pct})']
    if a['differ']:
        lines.append(f'  differ in runs {", ".join(map(str, a["differ"]))}')
    if a['travel_time_ratio_median'] is not None:
        lines.append(f'  travel time ros/sim median {a["travel_time_ratio_median"]:.3f} '
                     f'(min {a["travel_time_ratio_min"]:.3f}, '
                     f'max {a["travel_time_ratio_max"]:.3f})')
    return lines


# ============================================================================ the sheet
def save_sheet(path: str | Path, rows: Sequence[dict], grids: dict[str, Any],
               ncols: int = 4) -> Path | None:
    """A PNG of the failed runs (map, planned path, track, obstacles), each panel zoomed on
    its run; None when no run failed."""
    from fusion_nav.sim_plotting import _pyplot, _save, draw_run
    failed = [r for r in rows if r['outcome'] not in ('success', 'skipped') and 'track' in r]
    if not failed:
        return None
    failed = failed[:SHEET_MAX_PANELS]
    plt = _pyplot()
    ncols = min(ncols, len(failed))
    nrows = (len(failed) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.6 * nrows), squeeze=False)
    for ax, r in zip(axes.ravel(), failed):
        mt = np.asarray(r.get('moving_track') or [], float)
        result = SimpleNamespace(obstacles=r['world'], track=np.asarray(r['track'], float),
                                 plans=[np.asarray(p, float) for p in r['plans']],
                                 goal=tuple(r['goal']), moving_track=mt if mt.ndim == 3 else None)
        title = (f"{r['mode']} {r['map_name']} #{r['index']} seed {r['seed']}\n"
                 f"{r['outcome']}: {r['reason'][:60]}")
        draw_run(ax, grids[r['map_path']], result, title)
        pts = [np.asarray(r['start'][:2], float).reshape(1, 2),
               np.asarray(r['goal'], float).reshape(1, 2)]
        pts += [a.reshape(-1, 2) for a in [result.track[:, :2], *result.plans] if a.size]
        pts = np.vstack(pts)
        grid = grids[r['map_path']]
        ox, oy, _ = grid.origin
        w, h = grid.size_m
        lo = np.maximum(pts.min(axis=0) - 2.0, (ox, oy))        # the run's region of the map
        hi = np.minimum(pts.max(axis=0) + 2.0, (ox + w, oy + h))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    for ax in axes.ravel()[len(failed):]:
        ax.axis('off')
    return _save(plt, fig, path, 100)


# ============================================================================ the command line
class _Parser(StrictParser):
    def error(self, message: str) -> None:              # one line, exit 2
        raise CampaignError(message)


def build_parser() -> argparse.ArgumentParser:
    from fusion_nav.core.sim.limits import MAX_MOVING, MAX_OBSTACLES
    p = _Parser(prog='campaign.py', description=(
        'Many seeded start/goal scenarios on many maps through the ROS-free simulation '
        '(--mode sim), the ROS 2 stack (--mode ros) or both; one line per run, then a '
        'summary. Exit 0 when the campaign ran, 2 on bad input.'))
    p.add_argument('--mode', choices=('sim', 'ros', 'both'), default='sim')
    p.add_argument('--runs', type=count(1, 100000, 'runs per mode'), default=60,
                   help='runs per mode (default 60)')
    p.add_argument('--seed', type=seed, default=0, help='campaign seed (>= 0)')
    p.add_argument('--maps', nargs='+', default=None, metavar='YAML',
                   help='map YAMLs (default: maps/*.yaml and ../shared/benchmarks/rosmaps/*/)')
    p.add_argument('--workers', type=workers, default=2, help='parallel runs (default 2)')
    p.add_argument('--preset', default='xq5', help='robot preset: xq5, paper or a YAML file')
    p.add_argument('--obstacles', type=count(0, MAX_OBSTACLES, 'random boxes per run'),
                   nargs='+', default=[0, 2, 4], metavar='N',
                   help='unknown box counts to cycle over (default 0 2 4)')
    p.add_argument('--moving', type=count(0, MAX_MOVING, 'moving discs per run'), nargs='+',
                   default=[0, 2], metavar='N',
                   help='moving disc counts to cycle over (default 0 2; 0 for none)')
    p.add_argument('--moving-speed', type=bounded(0.0, MAX_MOVING_SPEED, unit='m/s'), nargs=2,
                   default=[0.3, 0.6],
                   metavar=('LO', 'HI'), help='moving disc speed drawn per run in [LO, HI] '
                   'm/s (default 0.3 0.6)')
    p.add_argument('--static-dwa', action='store_true',
                   help='sim mode: no moving-obstacle tracking (the DWA treats every scan '
                   'point as a still wall), for comparison')
    p.add_argument('--baseline', action='store_true',
                   help='sim runs: run every counted run with moving discs again without them '
                   '(same scenario otherwise) and compare the travel times')
    p.add_argument('--timeout', type=positive(MAX_SIM_TIME, 's'), default=None,
                   help='simulated seconds per run (default 3 x distance / v_max + 60 s)')
    p.add_argument('--rtf', type=positive(MAX_RTF), default=4.0,
                   help='real-time factor of ROS runs (default 4)')
    p.add_argument('--json', default=None, metavar='OUT', help='write every run and the summary')
    p.add_argument('--sheet', default=None, metavar='OUT.png', help='PNG of the failed runs')
    return p


@dataclass
class Settings:
    mode: str
    runs: int
    seed: int
    maps: list[MapInfo]
    skipped_maps: list[MapInfo]
    workers: int
    preset: str
    v_max: float
    radius: float
    obstacles: list[int]
    moving: list[int]
    timeout: float | None
    rtf: float
    json: str | None
    sheet: str | None
    moving_speed: tuple[float, float] = (0.3, 0.6)
    predictive: bool = True
    baseline: bool = False


def _check_out(path: str | None, what: str, suffix: str | None = None) -> None:
    if path is None:
        return
    p = Path(path)
    if suffix and p.suffix.lower() != suffix:
        raise CampaignError(f'{what} must end with {suffix}, got {path}')
    if p.is_dir():
        raise CampaignError(f'{what} {path} is a directory')
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CampaignError(f'{what}: cannot create {p.parent}: {exc.strerror}') from None
    if not os.access(p.parent, os.W_OK):
        raise CampaignError(f'{what}: {p.parent} is not writable')


def parse_settings(argv: Sequence[str] | None) -> Settings:
    """Parse and check everything (maps loaded, preset read) before any run."""
    from fusion_nav.core import FusionNavError, load_preset
    args = build_parser().parse_args(argv)
    lo, hi = args.moving_speed
    if not lo <= hi:
        raise CampaignError(f'--moving-speed needs 0 <= LO <= HI, got {lo} {hi}')
    if args.baseline and args.mode == 'ros':
        raise CampaignError('--baseline compares sim runs: give --mode sim or --mode both')
    try:
        robot, _ = load_preset(args.preset)
    except (FusionNavError, OSError) as exc:
        raise CampaignError(f'--preset: {exc}') from None
    paths = [Path(m) for m in args.maps] if args.maps else default_maps()
    if not paths:
        raise CampaignError('no map YAML found in maps/; give --maps')
    clearance = robot.radius + EXTRA_CLEARANCE
    infos = []
    for path in paths:
        try:
            infos.append(prepare_map(path, clearance))
        except (FusionNavError, OSError) as exc:
            raise CampaignError(f'map {path}: {exc}') from None
    usable = [m for m in infos if m.usable]
    if not usable:
        raise CampaignError(f'no map can hold a start/goal pair {MIN_DIST:g}-{MAX_DIST:g} m '
                            f'apart for a {clearance:g} m disc: '
                            + '; '.join(f'{m.name}: {m.reason}' for m in infos))
    _check_out(args.json, '--json')
    _check_out(args.sheet, '--sheet', '.png')
    return Settings(mode=args.mode, runs=args.runs, seed=args.seed, maps=usable,
                    skipped_maps=[m for m in infos if not m.usable], workers=args.workers,
                    preset=args.preset, v_max=float(robot.v_max), radius=float(robot.radius),
                    obstacles=list(args.obstacles),
                    moving=list(args.moving), timeout=args.timeout, rtf=float(args.rtf),
                    json=args.json, sheet=args.sheet, moving_speed=(float(lo), float(hi)),
                    predictive=not args.static_dwa, baseline=args.baseline)


def _progress(total: int, desc: str):
    """A tqdm bar on a terminal's stderr, else (or without tqdm) a silent stand-in."""
    from fusion_nav.progress import progress
    return progress(total=total, desc=desc, unit='run')


def row_scenario(row: dict) -> Scenario:
    """The scenario a result row was run on (its fields are in the row)."""
    return Scenario(**{k: (tuple(row[k]) if k in ('start', 'goal') else row[k])
                       for k in Scenario.__dataclass_fields__})


class _Printer:
    """Prints rows in index order as they come in (runs finish out of order)."""

    def __init__(self, settings: Settings, bar, order: Sequence[int]) -> None:
        self.settings = settings
        self.bar = bar
        self.order = list(order)
        self.pending: dict[int, dict] = {}
        self.next = 0

    def _out(self, text: str) -> None:
        if getattr(self.bar, 'write', None):
            self.bar.write(text, file=sys.stdout)
        else:
            print(text, flush=True)

    def add(self, row: dict) -> None:
        self.pending[row['index']] = row
        while self.next < len(self.order) and self.order[self.next] in self.pending:
            r = self.pending.pop(self.order[self.next])
            self._out(format_row(r))
            if r['outcome'] not in ('success', 'skipped'):
                sc = row_scenario(r)
                cmd = (sim_command(sc, self.settings.preset) if r['mode'] == 'sim'
                       else ros_command(sc, self.settings.rtf))
                self._out(f'    rerun: {cmd}')
                if r.get('log_dir'):
                    self._out(f'    logs: {r["log_dir"]}')
            if r.get('baseline_outcome') not in (None, 'success', 'skipped'):
                self._out(f'    rerun without discs: '
                          f'{sim_command(no_discs(row_scenario(r)), self.settings.preset)}')
            self.next += 1


def _sim_worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # the campaign ends its workers itself
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def _sim_job(args: tuple) -> tuple[str, dict]:
    kind, sc, preset, v_max, predictive = args
    return kind, run_sim(sc, preset, v_max, predictive)


def no_discs(sc: Scenario) -> Scenario:
    """The same scenario without moving discs: same index, seed, start, goal, boxes (drawn
    before the discs, see ``build_world``) and timeout."""
    return replace(sc, moving=0)


def needs_baseline(row: dict) -> bool:
    """A counted sim run whose scenario has moving discs."""
    return row['mode'] == 'sim' and row['outcome'] != 'skipped' and bool(row.get('moving'))


def attach_baseline(row: dict, base: dict) -> dict:
    """``row`` with the outcome and travel time (None unless reached) of its run without
    moving discs, ``base``."""
    row.update(baseline_outcome=base['outcome'], baseline_reason=base.get('reason', ''),
               baseline_travel_time_s=(base['travel_time_s'] if base['reached'] else None),
               baseline_reason_time_s=base.get('reason_time_s'))
    return row


def run_sim_mode(scenarios: Sequence[Scenario], settings: Settings) -> list[dict]:
    """Every scenario through ``run_sim`` on ``settings.workers`` processes; with
    ``settings.baseline`` each counted run with moving discs is followed, on the same pool,
    by its scenario without discs, and its row is printed once both are in."""
    bar = _progress(len(scenarios), 'sim')
    printer = _Printer(settings, bar, [sc.index for sc in scenarios])
    by_index = {sc.index: sc for sc in scenarios}
    rows: list[dict] = []
    waiting: dict[int, dict] = {}         # index -> row whose baseline run is under way

    def job(kind: str, sc: Scenario) -> tuple:
        return (kind, sc, settings.preset, settings.v_max, settings.predictive)

    def take(kind: str, row: dict) -> tuple | None:
        """Book a finished run; the baseline job to start next, if any."""
        if kind == 'run' and settings.baseline and needs_baseline(row):
            waiting[row['index']] = row
            return job('baseline', no_discs(by_index[row['index']]))
        if kind == 'baseline':
            row = attach_baseline(waiting.pop(row['index']), row)
        rows.append(row)
        printer.add(row)
        bar.update(1)
        return None

    # a baseline job goes to the front: a row is printed once its baseline is in, and the
    # rows are printed in index order
    jobs = deque(job('run', sc) for sc in scenarios)
    try:
        if settings.workers == 1 or len(jobs) == 1:
            while jobs:
                nxt = take(*_sim_job(jobs.popleft()))
                if nxt is not None:
                    jobs.appendleft(nxt)
        else:
            import multiprocessing as mp
            import queue
            done: queue.Queue = queue.Queue()
            slots = min(settings.workers, len(jobs))
            pool = mp.get_context('fork').Pool(slots, _sim_worker_init)
            try:
                running = 0
                while jobs or running:
                    while jobs and running < slots:     # as many jobs as workers in the pool
                        pool.apply_async(_sim_job, (jobs.popleft(),), callback=done.put,
                                         error_callback=done.put)
                        running += 1
                    res = done.get()
                    running -= 1
                    if isinstance(res, BaseException):
                        raise res
                    nxt = take(*res)
                    if nxt is not None:
                        jobs.appendleft(nxt)
                pool.close()
            except BaseException:
                pool.terminate()
                raise
            finally:
                pool.join()
    finally:
        bar.close()
    return sorted(rows, key=lambda r: r['index'])


def run_ros_mode(scenarios: Sequence[Scenario], settings: Settings) -> list[dict]:
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from fusion_nav.launcher import DomainLock
    workers = min(settings.workers, len(scenarios))
    # one ROS_DOMAIN_ID per worker, 100 + worker index when free; the locks keep other
    # cooperating processes (tests, benchmarks) off them for the whole campaign
    locks = [DomainLock(preferred=99 + k, lo=1, hi=101) for k in range(workers)]
    free_ids = [lock.domain_id for lock in locks]
    ids_lock = threading.Lock()
    pool = LauncherPool()
    work_dir = Path(tempfile.mkdtemp(prefix='fusion_nav_campaign_'))
    bar = _progress(len(scenarios), 'ros')
    printer = _Printer(settings, bar, [sc.index for sc in scenarios])
    rows: list[dict] = []

    def job(sc: Scenario) -> dict:
        with ids_lock:
            domain = free_ids.pop(0)
        try:
            return run_ros(sc, domain, settings.rtf, pool, work_dir, settings.v_max,
                           settings.radius)
        finally:
            with ids_lock:
                free_ids.append(domain)

    executor = ThreadPoolExecutor(max_workers=workers)
    try:
        futures = [executor.submit(job, sc) for sc in scenarios]
        for fut in as_completed(futures):
            row = fut.result()
            rows.append(row)
            printer.add(row)
            bar.update(1)
    except BaseException:
        pool.stop_all()
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        bar.close()
        executor.shutdown(wait=True)
        for lock in locks:
            lock.release()
    for r in rows:                        # keep the logs of the runs that did not succeed
        if r['outcome'] in ('success', 'skipped') and r.get('log_dir'):
            shutil.rmtree(r['log_dir'], ignore_errors=True)
        if r['outcome'] in ('success', 'skipped'):
            r['log_dir'] = None
    if not any(work_dir.iterdir()):
        work_dir.rmdir()
    return sorted(rows, key=lambda r: r['index'])


def _jsonable(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def main(argv: Sequence[str] | None = None) -> int:
    """The campaign; returns the exit status (0 ran, 2 bad input, 130 interrupted).
    ``--robots N ...`` runs the multi-robot campaign (``fusion_nav.campaign_fleet``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a == '--robots' or a.startswith('--robots=') for a in argv):
        from fusion_nav.campaign_fleet import main as fleet_main
        return fleet_main(argv)
    try:
        settings = parse_settings(argv)
    except CampaignError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    from fusion_nav.launcher import install_signal_handlers
    install_signal_handlers()
    for info in settings.maps:
        _GRIDS[info.path] = info.grid               # the workers inherit them when they fork
    for info in settings.skipped_maps:
        print(f'map {info.name} skipped: {info.reason}', flush=True)
    scenarios, no_pair = [], []
    for i in range(settings.runs):
        sc = make_scenario(i, settings.seed, settings.maps, settings.obstacles, settings.moving,
                           settings.v_max, settings.timeout, settings.moving_speed)
        if sc is None:
            no_pair.append(i)
            print(f'run #{i} on {settings.maps[i % len(settings.maps)].name} skipped: '
                  'no start/goal pair drawn', flush=True)
        else:
            scenarios.append(sc)
    modes = ['sim', 'ros'] if settings.mode == 'both' else [settings.mode]
    rows: dict[str, list[dict]] = {}
    try:
        for mode in modes:
            runner = run_sim_mode if mode == 'sim' else run_ros_mode
            rows[mode] = runner(scenarios, settings) if scenarios else []
            for i in no_pair:                     # a draw that found no pair: skipped too
                info = settings.maps[i % len(settings.maps)]
                rows[mode].append(_skipped(
                    {'mode': mode, 'index': i, 'map_path': info.path, 'map_name': info.name,
                     'seed': None, 'start': None, 'goal': None, 'obstacles': None,
                     'moving': None}, 'no start/goal pair drawn'))
            rows[mode].sort(key=lambda r: r['index'])
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted; every run started was stopped', file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = {mode: summarise(rows[mode]) for mode in modes}
    if settings.baseline:
        summary['sim']['baseline'] = baseline_summary(rows['sim'])
    for mode in modes:
        print('\n'.join(format_summary(mode, summary[mode])), flush=True)
        if mode == 'sim' and settings.baseline:
            print('\n'.join(format_baseline(summary['sim']['baseline'])), flush=True)
    if settings.mode == 'both':
        summary['agreement'] = agreement(rows['sim'], rows['ros'])
        print('\n'.join(format_agreement(summary['agreement'])), flush=True)
    if settings.json:
        doc = {'settings': {'mode': settings.mode, 'runs': settings.runs, 'seed': settings.seed,
                            'workers': settings.workers, 'preset': settings.preset,
                            'v_max': settings.v_max, 'obstacles': settings.obstacles,
                            'moving': settings.moving, 'timeout': settings.timeout,
                            'rtf': settings.rtf, 'moving_speed': list(settings.moving_speed),
                            'predictive': settings.predictive,
                            'baseline': settings.baseline},
               'maps': [{'path': m.path, 'name': m.name, 'usable': m.usable, 'reason': m.reason,
                         'free_area_m2': m.free_area_m2}
                        for m in settings.maps + settings.skipped_maps],
               'runs': [r for mode in modes for r in rows[mode]],
               'summary': summary}
        Path(settings.json).write_text(json.dumps(_jsonable(doc), indent=1) + '\n')
        print(f'json written to {settings.json}', flush=True)
    if settings.sheet:
        grids = {m.path: m.grid for m in settings.maps}
        out = save_sheet(settings.sheet, [r for mode in modes for r in rows[mode]], grids)
        print(f'sheet written to {settings.sheet}' if out else
              'no failed run with a track: no sheet written', flush=True)
    return EXIT_OK
