"""Parity: the ROS-free simulation and the four-node ROS stack run the same navigator.

On the same scenario (map, start, goal, seeded unknown obstacles, XQ-5 preset) both must
build the same world (``World.describe()``), reach the same outcome, and take travel times
within 20 % of each other (the stack's from its first plan: the ROS-free run plans in no
simulated time). The stack runs in lockstep at a modest real-time factor, so load
slows it down instead of changing its outcome.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import REPO

pytest.importorskip('rclpy')
# serial: the stack's replans arrive when the global planner's wall time allows, and beside a
# second test process a replan round the unknown box can land elsewhere and change the route
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.serial]

from fusion_nav.core import load_map, run_navigation  # noqa: E402
from fusion_nav.launcher import LaunchOptions, Stack  # noqa: E402

MAPS = REPO / 'maps'
SCENARIOS = [  # map, start (x, y, yaw), goal (x, y), unknown boxes, seed
    ('paper_30x30', (5.0, 2.0, 1.57), (12.0, 9.0), 0, 0),
    ('paper_30x30', (3.0, 3.0, 0.0), (16.0, 3.5), 1, 4),
    ('dwa_map1', (0.0, 0.0, 0.0), (10.0, 8.0), 0, 0),
    ('dwa_map2', (0.0, 0.0, 0.0), (10.0, 10.0), 1, 2),
    ('paper_30x30', (25.5, 3.0, 3.14), (21.0, 12.0), 2, 11),
]


@pytest.mark.parametrize('name, start, goal, boxes, seed', SCENARIOS,
                         ids=[f'{s[0]}-{i}' for i, s in enumerate(SCENARIOS)])
def test_sim_and_ros_stack_agree(ros_env, tmp_path, name, start, goal, boxes, seed):
    map_yaml = str(MAPS / f'{name}.yaml')
    sim = run_navigation(load_map(map_yaml), start, goal, preset='xq5', obstacles=boxes,
                         seed=seed)
    opts = LaunchOptions(map=map_yaml, start=start, goal=goal, obstacles=boxes, seed=seed,
                         rtf=4.0, log_dir=str(tmp_path / 'logs'),
                         extra={'sim_base': {'lockstep': True}})
    with Stack(opts, env=ros_env) as stack:
        stack.start()
        world = stack.monitor.world
        stack.send_goal(*goal)
        outcome = stack.wait_outcome(3.0 * sim.travel_time_s + 60.0)
        ros = stack.metrics(outcome)
        logs = '\n'.join(f'--- {c.name}\n{stack.children.log_tail(c, 12)}'
                         for c in stack.children.children)
    # the same seed built the same world in both
    assert world is not None
    for kind in ('boxes', 'circles', 'moving'):
        np.testing.assert_allclose(np.asarray(world[kind], float).reshape(-1),
                                   np.asarray(sim.obstacles[kind], float).reshape(-1),
                                   atol=1e-9, err_msg=kind)
    assert sim.reached and sim.collisions == 0, sim.reason
    assert outcome == 'reached' and ros['collisions'] == 0, logs
    # physics: no run is faster than its straight line at v_max (0.4 m/s)
    straight = math.hypot(goal[0] - start[0], goal[1] - start[1])
    assert ros['travel_time_s'] >= straight / 0.4 and sim.travel_time_s >= straight / 0.4
    # the ROS-free run plans in no simulated time; the stack's first plan takes wall time,
    # which the real-time factor turns into simulated seconds of waiting at the start
    assert 0.0 <= ros['plan_latency_sim_s'] < ros['travel_time_s']
    ratio = (ros['travel_time_s'] - ros['plan_latency_sim_s']) / sim.travel_time_s
    assert 0.8 <= ratio <= 1.2, (ros['travel_time_s'], ros['plan_latency_sim_s'],
                                 sim.travel_time_s, logs)
    # the stack stopped at the goal, having driven its plan (without unknown boxes: within
    # 10 % of the first plan's length; the ROS-free runs: 1-3 %) at nearly v_max (the
    # ROS-free runs: 3-9 % above length / v_max)
    assert math.hypot(ros['final_pose'][0] - goal[0], ros['final_pose'][1] - goal[1]) < 0.5
    if boxes == 0:
        assert abs(ros['length_m'] - ros['plan_length_m']) <= 0.1 * ros['plan_length_m']
    driving = ros['travel_time_s'] - ros['plan_latency_sim_s']
    assert ros['length_m'] / 0.4 <= driving <= 1.3 * ros['length_m'] / 0.4
    assert ros['plan_expanded'] > 0 and ros['plan_time_s'] > 0.0
