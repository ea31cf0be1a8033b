"""The one description of the fusion_nav ROS stack: its nodes, launch arguments and parameters.

``scripts/launch.py`` (``fusion_nav.launcher``) and ``launch/fusion_nav.launch.py`` (``ros2
launch``) both build their nodes from here, so the two cannot start different stacks: the
same four nodes, the same launch arguments with the same defaults, and the same parameters
computed by ``node_parameters`` from the argument values. Needs neither rclpy nor launch.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import sys

NODES = ('map_loader', 'sim_base', 'global_planner', 'local_planner')
# Never restarted: a new sim_base starts a new world (the robot back at its start, the clock
# at 0), a new recorder would find its bag directory taken.
NOT_RESPAWNED = ('sim_base', 'recorder')
DEFAULT_RESPAWNS = 3           # restarts per node of a bare --respawn


@dataclass(frozen=True)
class Argument:
    """One launch argument: ``name:=value`` for ``ros2 launch``, ``--name`` for the launcher."""

    name: str
    default: str           # as text, the way ros2 launch takes it
    kind: str              # 'str' | 'bool' | 'int' | 'float' | 'floats'
    option: str            # the launcher's (scripts/launch.py) option that sets it
    description: str

    def parse(self, text: str):
        """The typed value of ``text`` (a launch argument string)."""
        from fusion_nav.core.errors import ConfigError
        text = str(text).strip()
        try:
            if self.kind == 'str':
                return text
            if self.kind == 'bool':
                if text.lower() not in ('true', 'false', '1', '0'):
                    raise ValueError(text)
                return text.lower() in ('true', '1')
            if self.kind == 'int':
                return int(text)
            if self.kind == 'float':
                return float(text)
            items = text.strip('[]').replace(',', ' ').split()
            return [float(v) for v in items]
        except ValueError:
            raise ConfigError(f'launch argument {self.name}: expected {self.kind}, '
                              f'got {text!r}') from None


ARGUMENTS = (
    Argument('map', 'maps/paper_30x30.yaml', 'str', '--map', 'Nav2 map YAML of the planner'),
    Argument('params_file', '', 'str', '--params',
             'ROS params file (empty: config/fusion_nav.yaml of this package)'),
    Argument('use_sim_time', 'true', 'bool', '--use-sim-time',
             'simulated time: sim_base drives /clock, every node follows it'),
    Argument('namespace', '', 'str', '--namespace',
             'namespace of every node and topic (e.g. robot1)'),
    Argument('world', '', 'str', '--world', 'world map of the simulator (empty: the map)'),
    Argument('start', '[5.0, 2.0, 1.57]', 'floats', '--start',
             'initial pose x y yaw in the map frame'),
    Argument('obstacle_goal', '', 'floats', '--goal',
             'goal whose path the random obstacles are put on (empty: the start)'),
    Argument('obstacles', '0', 'int', '--obstacles', 'random unknown obstacles on the path'),
    Argument('moving', '0', 'int', '--moving', 'random moving obstacles'),
    Argument('moving_speed', '0.3', 'float', '--moving-speed',
             'speed of every random moving obstacle [m/s]'),
    Argument('seed', '0', 'int', '--seed', 'seed of the random obstacles and the lidar noise'),
    Argument('rtf', '1.0', 'float', '--rtf', 'real-time factor of the simulation'),
    Argument('record', '', 'str', '--record',
             'record the run to this new rosbag2 (MCAP) directory (empty: no recording)'),
    Argument('foxglove', '0', 'int', '--foxglove',
             'port of the live Foxglove view, ws://foxglove_host:port (0: no view)'),
    Argument('foxglove_host', '127.0.0.1', 'str', '--foxglove-host',
             'address the Foxglove view listens on (0.0.0.0: every interface)'),
    Argument('respawn', '0', 'int', '--respawn',
             'restart a node that dies at most this many times, with the same arguments (0: '
             'never; never sim_base, whose restart would reset the world and the run)'),
)
ARGUMENT_NAMES = tuple(a.name for a in ARGUMENTS)


def defaults() -> dict:
    """Every argument's typed default value."""
    return {a.name: a.parse(a.default) for a in ARGUMENTS}


def parse_arguments(texts: dict[str, str]) -> dict:
    """Typed values from launch argument strings (missing ones take their default)."""
    by_name = {a.name: a for a in ARGUMENTS}
    unknown = set(texts) - set(by_name)
    if unknown:
        from fusion_nav.core.errors import ConfigError
        raise ConfigError(f'unknown launch argument(s): {", ".join(sorted(unknown))}')
    return {a.name: a.parse(texts.get(a.name, a.default)) for a in ARGUMENTS}


def default_params_file() -> Path:
    """config/fusion_nav.yaml of the source tree, else of the installed share directory."""
    here = Path(__file__).resolve().parents[1] / 'config' / 'fusion_nav.yaml'
    if here.is_file():
        return here
    from fusion_nav.nodes import share_dir
    share = share_dir()
    base = share if share is not None else Path(sys.prefix) / 'share' / 'fusion_nav'
    return base / 'config' / 'fusion_nav.yaml'


def params_file(values: dict) -> Path:
    """The params file the nodes load."""
    return Path(values['params_file']) if values.get('params_file') else default_params_file()


def _path(text: str) -> str:
    """A map path as absolute when it exists from here (else the nodes look it up in the
    source tree and the installed share directory)."""
    p = Path(text)
    return str(p.resolve()) if p.exists() else text


def node_namespace(values: dict) -> str:
    """The nodes' namespace ('' or '/name')."""
    ns = str(values.get('namespace') or '').strip('/')
    return f'/{ns}' if ns else ''


def respawn_limits(values: dict, names) -> dict[str, int]:
    """How many times each of the nodes ``names`` may be restarted after it dies (0: never;
    ``NOT_RESPAWNED`` nodes never are)."""
    n = int(dict(defaults(), **values)['respawn'])
    if n < 0:
        from fusion_nav.core.errors import ConfigError
        raise ConfigError(f'launch argument respawn: expected a count >= 0, got {n}')
    return {name: 0 if name in NOT_RESPAWNED else n for name in names}


def node_parameters(values: dict) -> dict[str, dict]:
    """The nodes to start (``NODES``, after ``recorder`` and ``foxglove_bridge`` when asked)
    and the parameters each gets on top of the params file, from typed argument values
    (``defaults()`` updated with the caller's)."""
    v = dict(defaults(), **values)
    sim_time = bool(v['use_sim_time'])
    start = [float(x) for x in v['start']]
    goal = [float(x) for x in (v['obstacle_goal'] or start)][:2]
    out = {}                               # listeners first: they hear the others from the start
    if v['record']:
        out['recorder'] = {'output': str(Path(v['record']).absolute()), 'use_sim_time': sim_time}
    if v['foxglove']:
        out['foxglove_bridge'] = {'port': int(v['foxglove']), 'host': v['foxglove_host'],
                                  'use_sim_time': sim_time}
    out.update({
        'map_loader': {'yaml_filename': _path(v['map']), 'use_sim_time': sim_time},
        'sim_base': {'map_yaml': _path(v['world'] or v['map']),
                     'initial_pose': start,
                     'random_obstacles': int(v['obstacles']), 'random_moving': int(v['moving']),
                     'moving_speed': float(v['moving_speed']),
                     'obstacle_goal': goal, 'seed': int(v['seed']),
                     'real_time_factor': float(v['rtf']), 'publish_clock': sim_time},
        'global_planner': {'use_sim_time': sim_time},
        'local_planner': {'use_sim_time': sim_time},
    })
    return out
