"""Node parameters come from the core's config dataclasses and are checked, at start-up and
on ``ros2 param set`` (a SetParameters call): an invalid value is refused with the reason."""
from __future__ import annotations

import time

import pytest

pytest.importorskip('rclpy')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from ros_fixtures import call_service  # noqa: E402

from fusion_nav.launcher import node_command  # noqa: E402


def test_invalid_start_up_parameter_ends_the_node_with_one_line(children):
    proc = children.start('global_planner', node_command('global_planner', None,
                                                         {'inflation': -0.1}))
    deadline = time.monotonic() + 60.0
    while proc.proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert proc.proc.returncode == 1
    log = proc.log_path.read_text()
    assert 'PlannerConfig.inflation must be a finite number >= 0' in log and '-0.1' in log
    assert 'Traceback' not in log


@pytest.mark.parametrize('node, name, bad, good, words', [
    ('global_planner', 'algorithm', 'dijkstra', 'astar', 'PlannerConfig.algorithm'),
    ('global_planner', 'obstacle_decay_time', -1.0, 4.0, 'ObstacleLayerConfig.decay_time'),
    ('local_planner', 'recoveries', ['backup', 'spin_forever'], ['wait'], 'unknown recovery'),
    ('local_planner', 'xy_goal_tolerance', 0.0, 0.3, 'xy_goal_tolerance'),
    ('local_planner', 'scan_topic', 'other_scan', None, 'read-only'),
    ('local_planner', 'tracker_gate', -1.0, 2.5, 'TrackerConfig.gate'),
])
def test_ros2_param_set_refuses_invalid_values_with_the_reason(children, rclpy_context, node,
                                                               name, bad, good, words):
    from rcl_interfaces.srv import GetParameters, SetParameters
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    proc = children.start(node, node_command(node, None, {}))
    client_node = rclpy.create_node('param_client', context=rclpy_context)
    set_params = client_node.create_client(SetParameters, f'/{node}/set_parameters')
    get_params = client_node.create_client(GetParameters, f'/{node}/get_parameters')
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(client_node)

    def call(client, request):
        return call_service(executor, client, request, proc)

    def set_value(value):
        msg = Parameter(name, value=value).to_parameter_msg()
        return call(set_params, SetParameters.Request(parameters=[msg])).results[0]

    def current():
        res = call(get_params, GetParameters.Request(names=[name]))
        return Parameter.from_parameter_msg(
            type('P', (), {'name': name, 'value': res.values[0]})()).value

    try:
        before = current()
        result = set_value(bad)
        assert not result.successful and words in result.reason, result.reason
        assert current() == before                       # nothing changed
        if good is not None:
            result = set_value(good)
            assert result.successful, result.reason
            assert current() == good
        assert proc.proc.poll() is None
    finally:
        executor.shutdown()
        client_node.destroy_node()
