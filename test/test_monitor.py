"""The launcher's monitor: a run's travel time and track start when the navigator got the goal.

The callbacks are fed by hand (no processes), as a loaded machine delivers them: the monitor's
own clock and odometry are stale when it sends the goal, and the odometry of the first
moments of the run arrives late or not at all.
"""
from __future__ import annotations

import json

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from fusion_nav.nodes.monitor import Monitor  # noqa: E402


def odom(t: float, x: float, y: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1.0) * 1e9))
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.w = 1.0
    return msg


def info(**fields) -> String:
    return String(data=json.dumps(fields))


@pytest.fixture
def monitor(rclpy_context):
    node = Monitor(context=rclpy_context)
    try:
        yield node
    finally:
        node.destroy_node()


def test_travel_time_runs_from_the_planners_goal_time(monitor):
    monitor._on_odom(odom(1.0, 2.0, 3.0))          # the robot waits at its start
    monitor.send_goal(6.0, 3.0)                     # this node's clock: never spun, 0 s
    # the planner got the goal at 4.5 s; the monitor next hears odometry of 5.5 s, 0.4 m on
    monitor._on_info(info(status='planned', goal=[6.0, 3.0], goal_id=1, goal_time_s=4.5,
                          stamp=4.8))
    monitor._on_odom(odom(5.5, 2.4, 3.0))
    monitor._on_odom(odom(14.5, 6.0, 3.0))
    m = monitor.metrics('reached')
    assert m['travel_time_s'] == pytest.approx(14.5 - 4.5, abs=1e-6)
    assert m['plan_latency_sim_s'] == pytest.approx(0.3, abs=1e-9)   # plan made at 4.8 s
    assert m['track'][0] == [2.0, 3.0]             # the run's track starts at the start
    assert m['length_m'] == pytest.approx(4.0, abs=1e-6)


def test_goal_time_of_another_goal_or_a_later_plan_is_ignored(monitor):
    monitor._on_odom(odom(1.0, 2.0, 3.0))
    monitor.send_goal(6.0, 3.0)
    monitor._on_info(info(status='planned', goal=[9.0, 9.0], goal_id=7, goal_time_s=0.5))
    monitor._on_info(info(status='planned', goal=[6.0, 3.0], goal_id=1, goal_time_s=2.0))
    monitor._on_info(info(status='planned', goal=[6.0, 3.0], goal_id=1, goal_time_s=3.0,
                          trigger='blocked'))
    monitor._on_odom(odom(12.0, 6.0, 3.0))
    assert monitor.metrics('reached')['travel_time_s'] == pytest.approx(10.0, abs=1e-6)


def test_without_a_goal_time_the_send_time_counts(monitor):
    monitor._on_odom(odom(1.0, 2.0, 3.0))
    monitor.send_goal(6.0, 3.0)
    monitor._on_info(info(status='planned', goal=[6.0, 3.0], goal_id=1))
    monitor._on_odom(odom(8.0, 6.0, 3.0))
    assert monitor.metrics('reached')['travel_time_s'] == pytest.approx(8.0, abs=1e-6)


def test_the_run_ends_at_the_local_planners_outcome_stamp(monitor):
    monitor._on_odom(odom(1.0, 2.0, 3.0))
    monitor.send_goal(6.0, 3.0)
    monitor._on_info(info(status='planned', goal=[6.0, 3.0], goal_id=1, goal_time_s=1.0,
                          stamp=1.0))
    monitor._on_odom(odom(3.0, 3.0, 3.0))
    # the outcome (reached at 9.0 s) comes before this node has taken the odometry up to it
    monitor._on_status(String(data=json.dumps({'status': 'reached', 'goal': [6.0, 3.0],
                                               'reason': 'goal reached', 'stamp': 9.0})))
    assert monitor.outcome() == 'reached' and not monitor.caught_up()
    monitor._on_odom(odom(8.7, 5.9, 3.0))
    assert not monitor.caught_up()
    monitor._on_odom(odom(9.0, 6.0, 3.0))
    monitor._on_odom(odom(12.0, 6.0, 3.0))          # standing at the goal afterwards
    assert monitor.caught_up()
    m = monitor.metrics('reached')
    assert m['travel_time_s'] == pytest.approx(8.0, abs=1e-9)
    assert m['final_pose'][:2] == [6.0, 3.0]
    assert m['track'][-1] == [6.0, 3.0] and len(m['track']) == 4   # not the sample at 12 s
    assert m['length_m'] == pytest.approx(4.0, abs=1e-6)


def test_an_outcome_without_a_stamp_ends_at_the_last_odometry(monitor):
    monitor._on_odom(odom(1.0, 2.0, 3.0))
    monitor.send_goal(6.0, 3.0)
    monitor._on_status(String(data=json.dumps({'status': 'failed', 'goal': [6.0, 3.0],
                                               'reason': 'blocked'})))
    assert monitor.caught_up()
    monitor._on_odom(odom(4.0, 3.0, 3.0))
    assert monitor.metrics('failed')['travel_time_s'] == pytest.approx(4.0, abs=1e-9)
