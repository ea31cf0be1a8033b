"""Start the four fusion_nav nodes as child processes and drive one navigation run.

ROS 2 launch is not in the PyPI wheels, so this module does its job: each node runs as
``python -m fusion_nav.nodes.<name> --ros-args --params-file ... -p ...`` in its own process
group, with the caller's environment passed on whole (the wheels need LD_LIBRARY_PATH) plus
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` when it is unset (export another value, e.g.
SUBNET, to let RViz on another machine see the stack) and the caller's ``ROS_DOMAIN_ID``.
Children die with the launcher: Ctrl-C, SIGTERM, a crashed child or the end of the run stop
every group (SIGINT, then SIGTERM, then SIGKILL), an atexit hook does it on any other exit,
and on Linux every child also gets PR_SET_PDEATHSIG so even a SIGKILLed launcher leaves no
orphan.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

NODES = ('map_loader', 'sim_base', 'global_planner', 'local_planner')
EXIT_REACHED, EXIT_NOT_REACHED, EXIT_BAD_INPUT, EXIT_CRASH = 0, 1, 2, 3


def child_env(base: dict | None = None) -> dict:
    """The environment for a node process: ``base`` (default os.environ) copied whole, with
    LOCALHOST discovery when ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is unset."""
    env = dict(os.environ if base is None else base)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def format_param(name: str, value) -> str:
    """A ``-p`` argument; floats always carry a decimal point (``4`` would be an int for ROS)."""
    if isinstance(value, bool):
        text = 'true' if value else 'false'
    elif isinstance(value, float):
        text = repr(value)  # always '4.0', never '4'
    elif isinstance(value, (list, tuple)):
        items = [format_param('x', v)[3:] for v in value]
        text = '[' + ','.join(items) + ']'
    else:
        text = str(value)
    return f'{name}:={text}'


def node_command(node: str, params_file: str | os.PathLike | None = None,
                 overrides: dict | None = None, python: str = sys.executable) -> list[str]:
    """The argv that starts one node from this interpreter."""
    argv = [python, '-m', f'fusion_nav.nodes.{node}', '--ros-args']
    if params_file:
        argv += ['--params-file', str(params_file)]
    for name, value in (overrides or {}).items():
        argv += ['-p', format_param(name, value)]
    return argv


def _set_pdeathsig() -> None:
    """In the child before exec: own session, and SIGTERM when the launcher dies (Linux)."""
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log_path: Path | None
    expected_exit: bool = False


@dataclass
class ChildProcesses:
    """Child processes in their own process groups, all ended by ``stop_all``."""

    env: dict | None = None
    log_dir: Path | None = None      # None: children write to this process's stdout/stderr
    children: list[Child] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.env = child_env(self.env)
        if self.log_dir is not None:
            self.log_dir = Path(self.log_dir)
            self.log_dir.mkdir(parents=True, exist_ok=True)
        atexit.register(self.stop_all)

    def start(self, name: str, argv: list[str], cwd: str | os.PathLike | None = None) -> Child:
        """Start ``argv`` in a new session; output to ``log_dir/<name>.log`` if set."""
        log_path = None
        out = None
        if self.log_dir is not None:
            log_path = self.log_dir / f'{name}.log'
            out = open(log_path, 'ab')
        try:
            proc = subprocess.Popen(argv, env=self.env, cwd=cwd, stdin=subprocess.DEVNULL,
                                    stdout=out, stderr=subprocess.STDOUT if out else None,
                                    start_new_session=True, preexec_fn=_set_pdeathsig)
        finally:
            if out is not None:
                out.close()
        child = Child(name, proc, log_path)
        self.children.append(child)
        return child

    def crashed(self) -> Child | None:
        """The first child that exited on its own (not expected to), if any."""
        for child in self.children:
            if not child.expected_exit and child.proc.poll() is not None:
                return child
        return None

    def log_tail(self, child: Child, lines: int = 5) -> str:
        if child.log_path is None or not child.log_path.exists():
            return ''
        text = child.log_path.read_text(errors='replace').strip().splitlines()
        return '\n'.join(text[-lines:])

    def _signal_all(self, sig: int) -> None:
        for child in self.children:
            if child.proc.poll() is None:
                try:
                    os.killpg(child.proc.pid, sig)
                except (ProcessLookupError, PermissionError):
                    pass

    def _wait_all(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        for child in self.children:
            try:
                child.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                return False
        return True

    def stop_all(self, int_timeout: float = 5.0, term_timeout: float = 3.0) -> None:
        """SIGINT every group, then SIGTERM, then SIGKILL; reap every child. Idempotent."""
        if not self.children:
            return
        for child in self.children:
            child.expected_exit = True
        self._signal_all(signal.SIGINT)
        if not self._wait_all(int_timeout):
            self._signal_all(signal.SIGTERM)
            if not self._wait_all(term_timeout):
                self._signal_all(signal.SIGKILL)
                self._wait_all(5.0)
        self.children.clear()

    def __enter__(self) -> 'ChildProcesses':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


class _Terminated(Exception):
    """SIGTERM / SIGHUP received by the launcher."""


def install_signal_handlers() -> None:
    """SIGTERM and SIGHUP end the launcher like Ctrl-C does (the children are then stopped)."""
    def handler(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, handler)
