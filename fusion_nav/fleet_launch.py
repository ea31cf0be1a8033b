"""Several robots in one ROS world: one sim_base serving every robot, one planner pair each.

``FleetStack`` starts ``sim_base`` once in the root namespace (``robots`` = robot1..robotN:
it publishes ``robotK/odom``, ``robotK/scan``, ... and the one ``/clock``) and, per robot,
``map_loader``, ``global_planner`` and ``local_planner`` with ``--ros-args -r
__ns:=/robotK``: every name in those nodes is relative, so each stack talks only to its own
robot. Each namespace has its own map_loader (the same map file): a namespace is then a
whole navigation stack as a single robot's is, and needs no remapping; the cost is one idle
process per robot. The parameters are the stack description's (``fusion_nav.stack``), per
namespace; the params file's ``/**/<node>`` keys reach every namespace. One ``Monitor`` per
namespace sends that robot's goal and records its run; the metrics are per robot and in
total, and the exit status is 0 only if every robot reached its goal without any contact.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import json
from pathlib import Path
import sys

from fusion_nav import stack as stack_description
from fusion_nav.launcher import (
    EXIT_BAD_INPUT,
    EXIT_NOT_REACHED,
    EXIT_REACHED,
    LaunchError,
    LaunchOptions,
    Stack,
    launch_values,
    node_command,
)


def robot_names(n: int) -> list[str]:
    """robot1 .. robotN."""
    return [f'robot{k + 1}' for k in range(n)]


@dataclass
class FleetOptions:
    """A fleet run: the single-robot ``base`` options (map, params, seed, rtf, timeout, log
    directory, extra parameters) plus one start (x, y, yaw) and goal (x, y) per robot."""

    base: LaunchOptions
    starts: list = field(default_factory=list)
    goals: list = field(default_factory=list)

    @property
    def names(self) -> list[str]:
        return robot_names(len(self.starts))


def check_fleet(opts: FleetOptions) -> None:
    """The scenario check sim_base makes, before any node starts: LaunchError (exit 2)."""
    from fusion_nav.core.control.presets import load_preset
    from fusion_nav.core.errors import FusionNavError
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.fleet_scenario import build_fleet
    from fusion_nav.core.sim.scenario import ScenarioSpec
    from fusion_nav.nodes import resolve_preset
    b = opts.base
    try:
        grid = load_map(b.world or b.map)
        preset = b.extra.get('sim_base', {}).get('preset', 'xq5')
        robot, _ = load_preset(resolve_preset(preset))
        build_fleet(grid, opts.starts, opts.goals,
                    ScenarioSpec(obstacles=b.obstacles, moving=b.moving), b.seed, robot.radius)
    except FusionNavError as exc:
        raise LaunchError(str(exc), EXIT_BAD_INPUT) from None


class FleetStack(Stack):
    """The fleet's processes and monitors; ``start``, ``send_goals``, ``wait_outcomes``,
    ``metrics``, ``close`` (also on ``with``)."""

    def __init__(self, opts: FleetOptions, env: dict | None = None) -> None:
        super().__init__(opts.base, env)
        self.fleet = opts
        self.monitors: list = []

    def robot_options(self, k: int) -> LaunchOptions:
        """Robot k's single-stack options (its namespace, start and goal)."""
        f = self.fleet
        return replace(f.base, namespace=f.names[k], start=tuple(f.starts[k]),
                       goal=tuple(f.goals[k]))

    def start(self, ready_timeout: float = 120.0) -> None:
        from fusion_nav.core.errors import FusionNavError
        from fusion_nav.core.maps.map_io import load_map
        check_fleet(self.fleet)
        try:
            self.grid = load_map(self.opts.map)
        except FusionNavError as exc:
            raise LaunchError(str(exc), EXIT_BAD_INPUT) from None
        params = stack_description.params_file(launch_values(self.opts))
        if not params.is_file():
            raise LaunchError(f'params file {params} not found', EXIT_BAD_INPUT)
        f = self.fleet
        sim = stack_description.node_parameters(launch_values(self.robot_options(0)))['sim_base']
        sim.update(robots=f.names, initial_poses=[float(v) for s in f.starts for v in s],
                   obstacle_goals=[float(v) for g in f.goals for v in g[:2]])
        sim.pop('initial_pose', None)
        sim.pop('obstacle_goal', None)
        sim.update(self.opts.extra.get('sim_base', {}))
        self.children.start('sim_base', node_command('sim_base', params, sim))
        for k, name in enumerate(f.names):
            over = stack_description.node_parameters(launch_values(self.robot_options(k)))
            for node in ('map_loader', 'global_planner', 'local_planner'):
                p = dict(over[node], **self.opts.extra.get(node, {}))
                self.children.start(f'{name}.{node}',
                                    node_command(node, params, p, namespace=f'/{name}'))
        self._start_monitors()
        ok = self.spin(ready_timeout, lambda: all(m.stack_ready() for m in self.monitors))
        if not ok:
            missing = {n: m.missing() for n, m in zip(f.names, self.monitors) if m.missing()}
            raise LaunchError(f'the fleet did not come up within {ready_timeout:g} s: {missing}')

    def _start_monitors(self) -> None:
        from fusion_nav.nodes.monitor import Monitor
        self._start_context()
        for name in self.fleet.names:
            m = Monitor(context=self.context, use_sim_time=self.opts.use_sim_time,
                        namespace=f'/{name}')
            self.executor.add_node(m)
            self.monitors.append(m)

    def _destroy_monitors(self) -> None:
        if self.monitors and self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        for m in self.monitors:
            m.destroy_node()
        self.monitors = []
        super()._destroy_monitors()

    def send_goals(self) -> None:
        for m, g in zip(self.monitors, self.fleet.goals):
            m.send_goal(g[0], g[1], g[2] if len(g) > 2 else None)

    def wait_outcomes(self, sim_timeout: float, wall_timeout: float | None = None) -> list[str]:
        """'reached', 'failed' or 'timeout' per robot."""
        ms = self.monitors
        if wall_timeout is None:
            wall_timeout = 90.0 + 6.0 * sim_timeout / max(self.opts.real_time_factor, 0.1)
        t_goal = ms[0].goal_sim_time

        def done() -> bool:
            return all(m.outcome() is not None for m in ms) or \
                ms[0].sim_time() - t_goal > sim_timeout
        self.spin(wall_timeout, done)
        # odometry up to the outcomes (on a loaded machine this process takes it late)
        self.spin(60.0, lambda: all(m.caught_up() for m in ms))
        return [m.outcome() or 'timeout' for m in ms]

    def metrics(self, outcomes: list[str]) -> dict:
        """Per robot (the single-robot metrics) and in total."""
        per = {name: m.metrics(o, self.robot_options(k))
               for k, (name, m, o) in enumerate(zip(self.fleet.names, self.monitors, outcomes))}
        return {'total': fleet_totals(list(per.values())), 'per_robot': per}


def fleet_totals(rows: list[dict]) -> dict:
    """Totals over per-robot metrics dicts."""
    clear = [r['min_clearance_m'] for r in rows if r.get('min_clearance_m') is not None]
    reached = sum(bool(r['reached']) for r in rows)
    collisions = sum(int(r['collisions']) for r in rows)
    return {'robots': len(rows), 'reached': reached, 'all_reached': reached == len(rows),
            'collisions': collisions, 'success': reached == len(rows) and collisions == 0,
            'makespan_s': max(r['travel_time_s'] for r in rows),
            'sum_length_m': float(sum(r['length_m'] for r in rows)),
            'min_clearance_m': min(clear) if clear else None}


def format_fleet_summary(m: dict) -> str:
    lines = []
    for name, r in m['per_robot'].items():
        lines.append(f"{name}: {r['outcome']}" + (f" ({r['reason']})" if r.get('reason') else '')
                     + f", collisions {r['collisions']}, travel {r['travel_time_s']:.1f} s, "
                     f"length {r['length_m']:.2f} m")
    t = m['total']
    lines.append(f"total: {t['reached']}/{t['robots']} reached, collisions {t['collisions']}, "
                 f"makespan {t['makespan_s']:.1f} s")
    return '\n'.join(lines)


def run_fleet(opts: FleetOptions, env: dict | None = None, out=sys.stdout) -> int:
    """Start the fleet, send every robot its goal, report; the exit status."""
    stack = FleetStack(opts, env)
    try:
        print(f'starting sim_base and {len(opts.starts)} x (map_loader, global_planner, '
              f'local_planner) in {", ".join("/" + n for n in opts.names)} '
              f'(ROS_DOMAIN_ID={stack.children.env.get("ROS_DOMAIN_ID", "0")}, '
              f'{opts.base.real_time_factor:g}x real time)', file=out, flush=True)
        stack.start()
        stack.send_goals()
        outcomes = stack.wait_outcomes(opts.base.timeout)
        metrics = stack.metrics(outcomes)
    except LaunchError as exc:
        print(f'launch: {exc}', file=sys.stderr, flush=True)
        return exc.code
    except KeyboardInterrupt:
        print('launch: interrupted, stopping the nodes', file=sys.stderr, flush=True)
        return 130
    finally:
        stack.close()
    print(format_fleet_summary(metrics), file=out, flush=True)
    if stack.children.log_dir is not None:
        print(f'node logs in {stack.children.log_dir}', file=out, flush=True)
    if opts.base.metrics:
        Path(opts.base.metrics).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.base.metrics).write_text(json.dumps(metrics, indent=2) + '\n')
    return EXIT_REACHED if metrics['total']['success'] else EXIT_NOT_REACHED


def fleet_options(args, base: LaunchOptions) -> FleetOptions:
    """The fleet of parsed launcher arguments (``--robots`` with ``--start``/``--goal`` once
    per robot, ``--scenario`` or ``--exchange``); LaunchError (exit 2) when they do not fit."""
    from fusion_nav.core.errors import ConfigError, FusionNavError
    from fusion_nav.core.maps.map_io import load_map
    from fusion_nav.core.sim.fleet_scenario import (
        check_robot_count,
        exchange_positions,
        load_fleet_file,
    )
    try:
        if base.namespace:
            raise ConfigError('--namespace and --robots exclude each other: the robots run in '
                              '/robot1 .. /robotN')
        n = check_robot_count(args.robots) if args.robots is not None else None
        if args.exchange:
            if n is None:
                raise ConfigError('--exchange needs --robots N')
            starts, goals = exchange_positions(load_map(base.world or base.map), n,
                                               args.exchange, base.seed)
        elif args.scenario:
            doc = load_fleet_file(args.scenario)
            starts, goals = doc['starts'], doc['goals']
        else:
            starts, goals = list(args.start or []), list(args.goal or [])
        starts = [[float(v) for v in s] for s in starts]
        goals = [[float(v) for v in g] for g in goals]
        count = n if n is not None else len(starts)
        if len(starts) != count or len(goals) != count:
            raise ConfigError(f'robots = {count} needs {count} --start and {count} --goal, got '
                              f'{len(starts)} and {len(goals)}')
    except FusionNavError as exc:
        raise LaunchError(str(exc), EXIT_BAD_INPUT) from None
    return FleetOptions(base=base, starts=starts, goals=goals)
