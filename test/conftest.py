"""Suite-wide pytest set-up: the ROS fixtures (per-test ROS_DOMAIN_ID, child reaping) and the
no-skip rule: with ``FUSION_NAV_NO_SKIP=1`` (set by ``.ci/run``) a test that would be skipped
(``../shared`` data, rclpy or colcon missing) fails instead, so CI cannot pass by skipping."""
import os

import pytest
from ros_fixtures import *  # noqa: F401,F403  (fixtures: ros_env, ros_domain, children)

NO_SKIP = os.environ.get('FUSION_NAV_NO_SKIP', '') not in ('', '0')


def _as_failure(report) -> None:
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
    report.outcome = 'failed'
    report.longrepr = f'skipped under FUSION_NAV_NO_SKIP=1: {reason}'


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if NO_SKIP and report.skipped and not hasattr(report, 'wasxfail'):
        _as_failure(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if NO_SKIP and report.skipped:
        _as_failure(report)
