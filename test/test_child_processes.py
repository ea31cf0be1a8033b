"""The launcher's child processes end when it stops them, whatever signals they ignore.

Plain Python children (no ROS): one that ends on SIGINT, one that ignores SIGINT, one that
ignores SIGINT and SIGTERM. The oracle is the kernel's process table (/proc), not the
launcher's own bookkeeping.
"""
from __future__ import annotations

import os
import signal
import sys
import time

from processes import alive as _running

from fusion_nav.launcher import ChildProcesses

READY = 'ready'

# a child that ignores the given signals, says it is ready, then sleeps
CHILD = """
import signal, sys, time
for name in sys.argv[1:]:
    signal.signal(getattr(signal, name), signal.SIG_IGN)
print('ready', flush=True)
time.sleep(120)
"""


def _start(procs: ChildProcesses, name: str, ignored: list[str], log_dir) -> int:
    child = procs.start(name, [sys.executable, '-c', CHILD, *ignored])
    log = log_dir / f'{name}.log'
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        if log.exists() and READY in log.read_text():
            return child.proc.pid
        time.sleep(0.05)
    raise AssertionError(f'{name} did not start: {log.read_text() if log.exists() else ""}')


def test_stop_all_escalates_until_every_child_is_gone(tmp_path, capsys):
    procs = ChildProcesses(env=dict(os.environ), log_dir=tmp_path)
    pids = {}
    try:
        pids['polite'] = _start(procs, 'polite', [], tmp_path)
        pids['deaf_int'] = _start(procs, 'deaf_int', ['SIGINT'], tmp_path)
        pids['deaf_all'] = _start(procs, 'deaf_all', ['SIGINT', 'SIGTERM'], tmp_path)
        t0 = time.monotonic()
        procs.stop_all(int_timeout=0.5, term_timeout=0.5)
        took = time.monotonic() - t0
        assert not [name for name, pid in pids.items() if _running(pid)]
        assert took < 10.0
        err = capsys.readouterr().err.splitlines()
        assert err == ['launch: deaf_int, deaf_all still running 0.5 s after SIGINT, '
                       'sending SIGTERM',
                       'launch: deaf_all still running 0.5 s after SIGTERM, sending SIGKILL']
        assert not procs.children
    finally:
        for pid in pids.values():
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


def test_stop_all_says_nothing_when_sigint_is_enough(tmp_path, capsys):
    procs = ChildProcesses(env=dict(os.environ), log_dir=tmp_path)
    pid = _start(procs, 'polite', [], tmp_path)
    procs.stop_all(int_timeout=5.0)
    assert not _running(pid)
    assert capsys.readouterr().err == ''
