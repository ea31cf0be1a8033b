"""Fixtures for tests that start rclpy nodes or the stack.

Every test that asks for ``ros_env`` gets its own ``ROS_DOMAIN_ID`` in 1..100 (from the pytest
worker's pid and a per-process counter, so parallel workers and successive tests do not hear
each other) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, set in ``os.environ`` for the test
(in-process nodes) and returned as a full environment for child processes. ``children`` starts
processes in their own process group and kills every group in its finaliser, whatever happens.
"""
from __future__ import annotations

import itertools
import os
from pathlib import Path
import sys
import time

import pytest

REPO = Path(__file__).resolve().parents[1]
_COUNTER = itertools.count()


def next_domain_id() -> int:
    """A preferred ROS_DOMAIN_ID in 1..100 (Fast DDS allows up to 101 with the default ports)
    from the worker's pid and a per-process counter."""
    return 1 + (os.getpid() * 37 + next(_COUNTER) * 11) % 100


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """This test's ROS_DOMAIN_ID, also exported (with LOCALHOST discovery) in os.environ.

    The id is reserved with a file lock for the test's duration, so concurrent pytest runs
    (another checkout, CI) on this machine never share a domain."""
    from fusion_nav.launcher import DomainLock
    lock = DomainLock(next_domain_id())
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lock.domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        yield lock.domain_id
    finally:
        lock.release()


@pytest.fixture
def ros_env(ros_domain) -> dict:
    """The whole environment for a child process of this test (LD_LIBRARY_PATH etc. kept)."""
    return os.environ.copy()


@pytest.fixture
def rclpy_context(ros_domain):
    """An initialised rclpy context for in-process nodes, shut down afterwards."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.signals import SignalHandlerOptions
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def children(ros_env, tmp_path):
    """A ``fusion_nav.launcher.ChildProcesses`` bound to this test's environment; every child
    (and its process group) is ended in the finaliser."""
    from fusion_nav.launcher import ChildProcesses
    procs = ChildProcesses(env=ros_env, log_dir=tmp_path / 'logs')
    try:
        yield procs
    finally:
        procs.stop_all(int_timeout=3.0, term_timeout=2.0)


PYTHON = sys.executable


def spin_until(executor, cond, child=None, timeout: float = 60.0) -> bool:
    """Spin ``executor`` until ``cond()`` holds, ``timeout`` wall seconds pass or ``child`` (a
    started node) exits; returns ``cond()``."""
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline and (child is None
                                                          or child.proc.poll() is None):
        executor.spin_once(timeout_sec=0.1)
    return cond()


def call_with_retry(spin, client, request, timeout: float = 60.0, attempt: float = 10.0,
                    alive=lambda: True):
    """Call a service once it is up; the response (AssertionError when the service did not
    come up, or no answer came, within ``timeout`` wall seconds each). ``spin(seconds, cond)``
    spins until ``cond()`` holds or the seconds pass. A request unanswered for ``attempt``
    seconds is sent again: rmw_fastrtps drops a response when the client's response reader
    has not matched the server's writer yet, so a request sent just after
    ``service_is_ready`` can go unanswered. Only for idempotent requests (a query, or setting
    a parameter to a value). Gives up at once when ``alive()`` turns false (the server's
    process ended)."""
    assert spin(timeout, client.service_is_ready), f'{client.srv_name} not ready'
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        future = client.call_async(request)
        if spin(min(attempt, max(left, 0.0)), future.done):
            return future.result()
        client.remove_pending_request(future)
        assert alive(), f'the server of {client.srv_name} ended without an answer'
        assert time.monotonic() < deadline, f'no answer from {client.srv_name} in {timeout:.0f} s'


def call_service(executor, client, request, child=None, timeout: float = 60.0):
    """``call_with_retry`` spinning ``executor`` (and giving up when ``child`` exits)."""
    return call_with_retry(lambda seconds, cond: spin_until(executor, cond, child, seconds),
                           client, request, timeout,
                           alive=lambda: child is None or child.proc.poll() is None)
