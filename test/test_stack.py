"""One stack description: the ros2 launch file and the Python launcher start the same nodes
with the same arguments and parameters (``fusion_nav.stack``).

The launch packages are not on PyPI, so the launch file is executed with small stand-ins for
``launch``/``launch_ros`` that record what it builds; its imports are checked against what a
Jazzy install has.
"""
from __future__ import annotations

import ast
from pathlib import Path
import sys
import types

import pytest

from fusion_nav import stack
from fusion_nav.core.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILE = REPO / 'launch' / 'fusion_nav.launch.py'


class _Recorded:
    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


def _stub_launch(monkeypatch, configuration: dict[str, str]) -> None:
    """``launch`` and ``launch_ros`` stand-ins; LaunchConfiguration(name).perform(context)
    returns ``configuration[name]`` (or the declared default)."""
    declared: dict[str, str] = {}

    class DeclareLaunchArgument(_Recorded):
        def __init__(self, name, default_value=None, description=''):
            super().__init__(name, default_value=default_value, description=description)
            declared[name] = default_value

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return configuration.get(self.name, declared[self.name])

    mods = {name: types.ModuleType(name) for name in
            ('launch', 'launch.actions', 'launch.substitutions', 'launch_ros',
             'launch_ros.actions')}
    mods['launch'].LaunchDescription = type('LaunchDescription', (_Recorded,), {})
    mods['launch.actions'].DeclareLaunchArgument = DeclareLaunchArgument
    mods['launch.actions'].OpaqueFunction = type('OpaqueFunction', (_Recorded,), {})
    mods['launch.substitutions'].LaunchConfiguration = LaunchConfiguration
    mods['launch_ros.actions'].Node = type('Node', (_Recorded,), {})
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)


def _run_launch_file(monkeypatch, configuration: dict[str, str]):
    """(declared arguments {name: (default, description)}, nodes [(executable, namespace,
    params file, overrides, respawn_max_retries or 0)]) of the launch file."""
    _stub_launch(monkeypatch, configuration)
    namespace: dict = {'__name__': 'fusion_nav_launch_file'}
    exec(compile(LAUNCH_FILE.read_text(), str(LAUNCH_FILE), 'exec'), namespace)
    desc = namespace['generate_launch_description']()
    actions = desc.args[0]
    declared = {a.args[0]: (a.kwargs['default_value'], a.kwargs['description'])
                for a in actions if type(a).__name__ == 'DeclareLaunchArgument'}
    opaque = [a for a in actions if type(a).__name__ == 'OpaqueFunction']
    assert len(opaque) == 1
    nodes = opaque[0].kwargs['function'](object())
    out = []
    for node in nodes:
        kw = node.kwargs
        assert kw['package'] == 'fusion_nav'
        params_file, overrides = kw['parameters']
        assert bool(kw.get('respawn', False)) == ('respawn_max_retries' in kw)
        out.append((kw['executable'], kw.get('namespace', ''), params_file, overrides,
                    kw.get('respawn_max_retries', 0)))
    return declared, out


def test_launch_file_imports_only_what_a_jazzy_install_has():
    tree = ast.parse(LAUNCH_FILE.read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            roots.add(node.module.split('.')[0])
    assert roots <= {'launch', 'launch_ros', 'fusion_nav'}, roots


def test_launch_file_declares_every_argument_of_the_description(monkeypatch):
    declared, nodes = _run_launch_file(monkeypatch, {})
    assert list(declared) == [a.name for a in stack.ARGUMENTS]
    for a in stack.ARGUMENTS:
        assert declared[a.name] == (a.default, a.description)
    assert [n[0] for n in nodes] == ['map_loader', 'sim_base', 'global_planner', 'local_planner']
    assert all(n[1] == '' for n in nodes)
    assert Path(nodes[0][2]).name == 'fusion_nav.yaml' and Path(nodes[0][2]).is_file()


def test_every_argument_is_a_launcher_option():
    from fusion_nav.launcher import build_parser
    options = {s for action in build_parser()._actions for s in action.option_strings}
    for a in stack.ARGUMENTS:
        assert a.option in options, a


@pytest.mark.parametrize('args', [
    {},
    {'map': 'maps/warehouse.yaml', 'world': 'maps/paper_30x30.yaml', 'namespace': 'robot1',
     'obstacles': '3', 'moving': '1', 'moving_speed': '0.45', 'seed': '7', 'rtf': '2.5',
     'use_sim_time': 'false',
     'start': '[3.0, 3.0, 0.0]', 'obstacle_goal': '[96.0, 56.0]',
     'params_file': 'config/fusion_nav.yaml', 'respawn': '2'},
])
def test_launch_file_and_launcher_start_the_same_nodes(monkeypatch, args):
    """The same arguments given to ros2 launch (name:=value) and to scripts/launch.py give
    the same nodes, namespace, params file and parameters."""
    from fusion_nav.launcher import (
        build_parser,
        format_param,
        launch_values,
        node_command,
        node_overrides,
        options_from_args,
    )
    monkeypatch.chdir(REPO)
    _, nodes = _run_launch_file(monkeypatch, args)
    argv = []
    by_name = {a.name: a for a in stack.ARGUMENTS}
    for name, text in args.items():
        a = by_name[name]
        if a.kind == 'floats':
            argv += [a.option, *text.strip('[]').replace(',', ' ').split()]
        else:
            argv += [a.option, text]
    if 'rtf' not in args:
        argv += ['--rtf', stack.defaults()['rtf'].__repr__()]
    opts = options_from_args(build_parser().parse_args(argv))
    values = launch_values(opts)
    overrides = node_overrides(opts)
    ns = stack.node_namespace(values)
    assert [n[0] for n in nodes] == list(overrides)
    respawns = stack.respawn_limits(values, overrides)
    for name, node_ns, params_file, params, retries in nodes:
        assert retries == respawns[name] == (0 if name == 'sim_base' else opts.respawn), name
        assert node_ns == ns
        assert Path(params_file).resolve() == stack.params_file(values).resolve()
        assert params == overrides[name], name
        argv_node = node_command(name, params_file, overrides[name], namespace=ns)
        for key, value in params.items():
            assert format_param(key, value) in argv_node
        if ns:
            assert f'__ns:={ns}' in argv_node
    if args:
        assert ns == '/robot1' and opts.respawn == 2
        sim = next(n[3] for n in nodes if n[0] == 'sim_base')
        assert sim['random_obstacles'] == 3 and sim['seed'] == 7 and sim['real_time_factor'] == 2.5
        assert sim['random_moving'] == 1 and sim['moving_speed'] == 0.45
        assert sim['publish_clock'] is False and sim['obstacle_goal'] == [96.0, 56.0]
        assert sim['map_yaml'].endswith('paper_30x30.yaml')
        assert next(n[3] for n in nodes if n[0] == 'map_loader')['yaml_filename'].endswith(
            'warehouse.yaml')


def test_bad_argument_values_are_refused_with_the_argument_name():
    with pytest.raises(ConfigError, match='seed'):
        stack.parse_arguments({'seed': 'seven'})
    with pytest.raises(ConfigError, match='use_sim_time'):
        stack.parse_arguments({'use_sim_time': 'maybe'})
    with pytest.raises(ConfigError, match='colour'):
        stack.parse_arguments({'colour': 'red'})


def test_respawn_option_and_its_limits():
    """A bare --respawn allows the default count of restarts, --respawn N N; sim_base and the
    recorder are never restarted; without it no node is."""
    from fusion_nav.launcher import build_parser, launch_values, options_from_args
    names = ('recorder', 'map_loader', 'sim_base', 'global_planner', 'local_planner')

    def limits(*argv):
        opts = options_from_args(build_parser().parse_args(list(argv)))
        return stack.respawn_limits(launch_values(opts), names)
    assert limits() == dict.fromkeys(names, 0)
    assert limits('--respawn') == {'recorder': 0, 'map_loader': 3, 'sim_base': 0,
                                   'global_planner': 3, 'local_planner': 3}
    assert limits('--respawn', '1')['local_planner'] == 1
    assert limits('--respawn', '1')['sim_base'] == 0
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(['--respawn', '-1'])
    assert exc.value.code == 2
