"""Start the four fusion_nav nodes as child processes and drive one navigation run.

The nodes, their parameters and the launch arguments come from ``fusion_nav.stack`` (the same
description ``launch/fusion_nav.launch.py`` uses); ``--record BAG`` adds the recorder node,
``--foxglove [PORT]`` the Foxglove bridge, both started first and checked (path, port) before
any node starts.

ROS 2 launch is not in the PyPI wheels, so this module does its job: each node runs as
``python -m fusion_nav.nodes.<name> --ros-args --params-file ... -p ...`` in its own process
group, with the caller's environment passed on whole (the wheels need LD_LIBRARY_PATH) plus
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` when it is unset (export another value, e.g.
SUBNET, to let RViz on another machine see the stack) and the caller's ``ROS_DOMAIN_ID``.
Children die with the launcher: Ctrl-C, SIGTERM, a crashed child or the end of the run stop
every group (SIGINT, then SIGTERM, then SIGKILL, one stderr line naming the nodes each
escalation is for) before the launcher's own ROS teardown, an atexit hook does it on any
other exit, and on Linux every child also gets PR_SET_PDEATHSIG so even a SIGKILLed launcher
leaves no orphan. With ``--respawn N`` a node that dies (not sim_base: a new simulator would
reset the world) is instead restarted with the same argv, at most N times, one line each time.
"""
from __future__ import annotations

import atexit
import ctypes
from dataclasses import dataclass, field
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from fusion_nav import stack as stack_description
from fusion_nav.cli.args import MAX_RTF, MAX_SIM_TIME, StrictParser
from fusion_nav.stack import NODES, default_params_file  # noqa: F401 - part of this API

EXIT_REACHED, EXIT_NOT_REACHED, EXIT_BAD_INPUT, EXIT_CRASH = 0, 1, 2, 3
PROG = 'launch'               # the first word of every line the launcher prints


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
                 overrides: dict | None = None, python: str = sys.executable,
                 namespace: str = '') -> list[str]:
    """The argv that starts one node from this interpreter (in ``namespace`` if given)."""
    argv = [python, '-m', f'fusion_nav.nodes.{node}', '--ros-args']
    if namespace:
        argv += ['-r', f'__ns:={namespace}']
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
    argv: list[str] = field(default_factory=list)
    cwd: str | os.PathLike | None = None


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
        child = Child(name, proc, log_path, argv=list(argv), cwd=cwd)
        self.children.append(child)
        return child

    def restart(self, child: Child) -> Child:
        """Start a child that exited again, with the same argv (its log is appended to);
        the new child takes the old one's place."""
        index = self.children.index(child)
        self.children.remove(child)
        new = self.start(child.name, child.argv, child.cwd)
        self.children.remove(new)
        self.children.insert(index, new)
        return new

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

    def _wait_all(self, timeout: float) -> list[Child]:
        """Reap the children that end within ``timeout``; the ones still running."""
        deadline = time.monotonic() + timeout
        running = []
        for child in self.children:
            try:
                child.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                running.append(child)
        return running

    def stop_all(self, int_timeout: float = 5.0, term_timeout: float = 3.0,
                 kill_timeout: float = 30.0) -> None:
        """SIGINT every group, then SIGTERM, then SIGKILL (one line on stderr naming the
        nodes each escalation is for); reap every child. Idempotent."""
        if not self.children:
            return
        for child in self.children:
            child.expected_exit = True
        self._signal_all(signal.SIGINT)
        steps = ((signal.SIGTERM, int_timeout, 'SIGINT'),
                 (signal.SIGKILL, term_timeout, 'SIGTERM'))
        for sig, timeout, sent in steps:
            running = self._wait_all(timeout)
            if not running:
                break
            print(f'{PROG}: {", ".join(c.name for c in running)} still running {timeout:g} s '
                  f'after {sent}, sending {signal.Signals(sig).name}', file=sys.stderr,
                  flush=True)
            self._signal_all(sig)
        else:
            running = self._wait_all(kill_timeout)
            if running:
                print(f'{PROG}: {", ".join(f"{c.name} (pid {c.proc.pid})" for c in running)} '
                      f'still running {kill_timeout:g} s after SIGKILL', file=sys.stderr,
                      flush=True)
        self.children.clear()

    def __enter__(self) -> 'ChildProcesses':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


class DomainLock:
    """Reserve a free ROS_DOMAIN_ID in [lo, hi] for this process among cooperating processes
    on this machine (tests, benchmarks): an exclusive flock on a file per id in a shared
    temporary directory, held until ``release()`` (or process exit)."""

    def __init__(self, preferred: int | None = None, lo: int = 1, hi: int = 100) -> None:
        import fcntl
        import tempfile
        base = Path(tempfile.gettempdir()) / 'fusion_nav_ros_domains'
        base.mkdir(exist_ok=True)
        n = hi - lo + 1
        start = (preferred if preferred is not None else os.getpid()) % n
        self.domain_id = None
        self._fd = None
        for k in range(n):
            cand = lo + (start + k * 37) % n if n % 37 else lo + (start + k) % n
            fd = os.open(base / f'{cand}.lock', os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.domain_id, self._fd = cand, fd
            return
        raise LaunchError(f'no free ROS_DOMAIN_ID in {lo}..{hi}')

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def install_signal_handlers() -> None:
    """SIGINT, SIGTERM and SIGHUP end the launcher like Ctrl-C does (the children are then
    stopped)."""
    def handler(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGINT even if inherited ignored
        signal.signal(sig, handler)


# ============================================================================= the run
@dataclass
class LaunchOptions:
    """What ``scripts/launch.py`` takes (see ``build_parser``)."""

    map: str = 'maps/paper_30x30.yaml'
    params: str | None = None                 # None: config/fusion_nav.yaml of this package
    start: tuple[float, float, float] = (5.0, 2.0, 1.57)
    goal: tuple[float, ...] | None = None     # (x, y) or (x, y, yaw)
    world: str | None = None                  # world map of the simulator (default: map)
    obstacles: int = 0
    moving: int = 0
    moving_speed: float = 0.3                 # [m/s] of every random moving disc
    seed: int = 0
    rtf: float | None = None                  # None: 4 with a goal (headless), 1 without
    namespace: str = ''                       # '' or e.g. 'robot1': every node and topic
    use_sim_time: bool = True
    record: str | None = None                 # a new rosbag2 directory: record the run
    foxglove: int | None = None               # port of the live Foxglove view
    foxglove_host: str = '127.0.0.1'
    timeout: float = 300.0                    # simulated seconds from goal to giving up
    metrics: str | None = None
    plot: str | None = None
    log_dir: str | None = None
    verbose: bool = False
    respawn: int = 0                          # restarts per dead node (not sim_base); 0: none
    extra: dict = field(default_factory=dict)  # {node: {param: value}} overrides

    @property
    def real_time_factor(self) -> float:
        return float(self.rtf if self.rtf is not None else (4.0 if self.goal else 1.0))


def launch_values(opts: LaunchOptions) -> dict:
    """The stack description's launch argument values (``fusion_nav.stack.ARGUMENTS``) of
    one launcher run."""
    return {'map': opts.map, 'params_file': opts.params or '',
            'use_sim_time': bool(opts.use_sim_time), 'namespace': opts.namespace,
            'world': opts.world or '', 'start': [float(v) for v in opts.start],
            'obstacle_goal': [float(v) for v in opts.goal[:2]] if opts.goal else [],
            'obstacles': int(opts.obstacles), 'moving': int(opts.moving),
            'moving_speed': float(opts.moving_speed),
            'seed': int(opts.seed), 'rtf': opts.real_time_factor, 'record': opts.record or '',
            'foxglove': int(opts.foxglove or 0), 'foxglove_host': opts.foxglove_host,
            'respawn': int(opts.respawn)}


def node_overrides(opts: LaunchOptions) -> dict[str, dict]:
    """The ``-p`` parameters of every node for one run (the stack description's, plus the
    caller's ``extra``)."""
    out = stack_description.node_parameters(launch_values(opts))
    for node, params in opts.extra.items():
        out.setdefault(node, {}).update(params)
    return out


def check_outputs(opts: LaunchOptions) -> None:
    """LaunchError (bad input) when ``--record`` cannot be written or the ``--foxglove`` port
    cannot be listened on, before any node starts."""
    from fusion_nav.core.errors import RecordingError
    try:
        if opts.record:
            from fusion_nav.bag.writer import check_output
            check_output(opts.record)
        if opts.foxglove:
            from fusion_nav.viewer import check_port
            check_port(opts.foxglove_host, opts.foxglove)
    except RecordingError as exc:
        raise LaunchError(str(exc), EXIT_BAD_INPUT) from None


def recording_summary(path: str) -> str:
    """One line on what the recorder wrote to ``path`` and what it dropped."""
    from fusion_nav.bag.writer import read_stats
    stats = read_stats(path)
    if stats is None:
        return f'recording {path}: no recorder counts in the bag (did the recorder start?)'
    topics = stats['topics']
    written = sum(s['written'] for s in topics.values())
    dropped = {n: s['dropped'] for n, s in topics.items() if s['dropped']}
    cpu = stats.get('cpu_fraction')
    return (f'recorded {written} messages to {path} ('
            + (f'DROPPED per topic: {dropped}' if dropped else '0 dropped')
            + (f', recorder {100 * cpu:.1f} % of one core' if cpu is not None else '') + ')')


class LaunchError(Exception):
    """The stack could not be started (bad input, a node died, nothing came up); ``node``:
    the node that died, if one did."""

    def __init__(self, message: str, code: int = EXIT_CRASH, node: str | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.node = node


class Stack:
    """The four nodes as children plus an in-process monitor node (sim time).

    ``start()`` launches and waits until the stack answers; ``send_goal``; ``wait_outcome``
    spins until reached / failed / timeout; ``metrics()``; ``close()`` (also on ``with``)
    ends the monitor and every child.
    """

    def __init__(self, opts: LaunchOptions, env: dict | None = None, out=None) -> None:
        self.opts = opts
        self.out = out                       # launcher lines (a restarted node); None: stdout
        self.restarts: dict[str, int] = {}   # node -> times restarted
        self._respawn: dict[str, int] = {}   # node -> restarts allowed
        log_dir = opts.log_dir
        if log_dir is None and not opts.verbose:
            import tempfile
            log_dir = tempfile.mkdtemp(prefix='fusion_nav_logs_')
        self.children = ChildProcesses(env=env, log_dir=log_dir if not opts.verbose else None)
        self.context = None
        self.monitor = None
        self.executor = None
        self.started: list[str] = []         # the nodes this stack started

    @property
    def recording(self) -> bool:
        """A recorder was started (its bag is ours)."""
        return 'recorder' in self.started

    # ------------------------------------------------------------------ lifecycle
    def start(self, ready_timeout: float = 90.0) -> None:
        from fusion_nav.core.errors import FusionNavError
        from fusion_nav.core.maps.map_io import load_map
        try:
            self.grid = load_map(self.opts.map)
            if self.opts.world:
                load_map(self.opts.world)
        except FusionNavError as exc:
            raise LaunchError(str(exc), EXIT_BAD_INPUT) from None
        values = launch_values(self.opts)
        params = stack_description.params_file(values)
        if not params.is_file():
            raise LaunchError(f'params file {params} not found', EXIT_BAD_INPUT)
        check_outputs(self.opts)
        namespace = stack_description.node_namespace(values)
        overrides = node_overrides(self.opts)
        self._respawn = stack_description.respawn_limits(values, overrides)
        for name, over in overrides.items():
            self.children.start(name, node_command(name, params, over, namespace=namespace))
            self.started.append(name)
        self._start_monitor()
        self._wait_ready(ready_timeout)

    def _start_context(self) -> None:
        """This process's rclpy context and executor, on the children's ROS domain."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        os.environ.update({k: v for k, v in self.children.env.items()
                           if k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)

    def _start_monitor(self) -> None:
        from fusion_nav.nodes.monitor import Monitor
        self._start_context()
        self.monitor = Monitor(context=self.context, use_sim_time=self.opts.use_sim_time,
                               listeners=tuple(n for n in ('recorder', 'foxglove_bridge')
                                               if n in self.started),
                               namespace=stack_description.node_namespace(
                                   launch_values(self.opts)) or None)
        self.executor.add_node(self.monitor)

    def check_children(self) -> None:
        """A node that died is restarted while its ``respawn`` budget lasts (one line each
        time); otherwise LaunchError naming it."""
        dead = self.children.crashed()
        if dead is None:
            return
        done = self.restarts.get(dead.name, 0)
        if done < self._respawn.get(dead.name, 0):
            self.restarts[dead.name] = done + 1
            print(f'{PROG}: {dead.name} exited with status {dead.proc.returncode}, restarting '
                  f'it ({done + 1}/{self._respawn[dead.name]})',
                  file=self.out or sys.stdout, flush=True)
            self.children.restart(dead)
            return
        tail = self.children.log_tail(dead, 8)
        again = f' (restarted {done} times before)' if done else ''
        raise LaunchError(f'{dead.name} exited with status {dead.proc.returncode}{again}'
                          + (f':\n{tail}' if tail else ''), node=dead.name)

    def spin(self, wall_seconds: float, until=None) -> bool:
        """Spin the monitor up to ``wall_seconds``; True as soon as ``until()`` holds."""
        deadline = time.monotonic() + wall_seconds
        next_check = 0.0
        while True:
            self.executor.spin_once(timeout_sec=0.05)   # one callback (or none) per call
            now = time.monotonic()
            if now < next_check:
                continue
            next_check = now + 0.1                      # children and condition at 10 Hz
            self.check_children()
            if until is not None and until():
                return True
            if now >= deadline:
                return until is None

    def _wait_ready(self, timeout: float) -> None:
        m = self.monitor
        ok = self.spin(timeout, m.stack_ready)
        if not ok:
            raise LaunchError(f'the stack did not come up within {timeout:g} s: {m.missing()}')

    def close(self) -> None:
        """End every child, then the monitor(s) and the context: the nodes are gone even
        when the monitors' teardown fails or takes the process down."""
        import rclpy
        try:
            self.children.stop_all()
        finally:
            self._destroy_monitors()
            if self.context is not None:
                rclpy.try_shutdown(context=self.context)
                self.context = None

    def _destroy_monitors(self) -> None:
        if self.monitor is not None:
            self.executor.shutdown(timeout_sec=1.0)
            self.monitor.destroy_node()
            self.monitor = None

    def __enter__(self) -> 'Stack':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ the run
    def send_goal(self, x: float, y: float, yaw: float | None = None) -> None:
        self.monitor.send_goal(x, y, yaw)

    def wait_outcome(self, sim_timeout: float, wall_timeout: float | None = None) -> str:
        """'reached', 'failed' or 'timeout' for the latest goal."""
        m = self.monitor
        if wall_timeout is None:
            wall_timeout = 60.0 + 4.0 * sim_timeout / max(self.opts.real_time_factor, 0.1)
        t_goal = m.goal_sim_time

        def done() -> bool:
            return m.outcome() is not None or m.sim_time() - t_goal > sim_timeout
        self.spin(wall_timeout, done)
        if m.outcome() is not None:
            # the odometry up to the outcome (on a loaded machine this process takes it late)
            self.spin(60.0, m.caught_up)
        return m.outcome() or 'timeout'

    def metrics(self, outcome: str) -> dict:
        return self.monitor.metrics(outcome, self.opts)


def run(opts: LaunchOptions, env: dict | None = None, out=sys.stdout) -> int:
    """Start the stack, drive to ``opts.goal`` (or wait for Ctrl-C), report; the exit status.
    When a node dies (and is not restarted) the last line names it."""
    stack = Stack(opts, env, out)
    code = None
    died = None
    try:
        print(f'starting {", ".join(NODES)} '
              f'(ROS_DOMAIN_ID={stack.children.env.get("ROS_DOMAIN_ID", "0")}, '
              f'discovery {stack.children.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}, '
              f'{opts.real_time_factor:g}x real time)', file=out, flush=True)
        stack.start()
        if opts.foxglove:
            print(f'Foxglove view on ws://{opts.foxglove_host}:{opts.foxglove} (Foxglove app: '
                  f'Open connection -> Foxglove WebSocket)', file=out, flush=True)
        if not opts.goal:
            print('stack up: send goals on /goal_pose (RViz "2D Goal Pose"); Ctrl-C stops it',
                  file=out, flush=True)
            while True:
                stack.spin(3600.0)
        yaw = opts.goal[2] if len(opts.goal) > 2 else None
        stack.send_goal(opts.goal[0], opts.goal[1], yaw)
        outcome = stack.wait_outcome(opts.timeout)
        metrics = stack.metrics(outcome)
    except LaunchError as exc:
        print(f'launch: {exc}', file=sys.stderr, flush=True)
        code, died = exc.code, exc.node
    except KeyboardInterrupt:
        print('launch: interrupted, stopping the nodes', file=sys.stderr, flush=True)
        code = 130
    finally:
        stack.close()
    if stack.recording:                    # also after Ctrl-C: what was recorded, what dropped
        print(recording_summary(opts.record), file=out, flush=True)
    if died is not None:
        print(f'launch: every node stopped because {died} died', file=sys.stderr, flush=True)
    if code is not None:
        return code
    print(format_summary(metrics), file=out, flush=True)
    if stack.children.log_dir is not None:
        print(f'node logs in {stack.children.log_dir}', file=out, flush=True)
    if opts.metrics:
        import json
        Path(opts.metrics).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.metrics).write_text(json.dumps(metrics, indent=2) + '\n')
    if opts.plot:
        from fusion_nav.run_plotting import plot_run
        plot_run(stack.grid, metrics, opts.plot)
        print(f'plot written to {opts.plot}', file=out, flush=True)
    return EXIT_REACHED if metrics['reached'] and metrics['collisions'] == 0 else EXIT_NOT_REACHED


def format_summary(m: dict) -> str:
    lines = [f"outcome        {m['outcome']}" + (f" ({m['reason']})" if m.get('reason') else ''),
             f"travel time    {m['travel_time_s']:.1f} s (simulated)",
             f"driven length  {m['length_m']:.2f} m",
             f"turning angle  {m['turning_angle_deg']:.1f} deg",
             f"collisions     {m['collisions']}"
             + ('' if m.get('min_clearance_m') is None else
                f" (min clearance {m['min_clearance_m']:.2f} m)"),
             (f"planning       {1e3 * m['plan_time_s']:.1f} ms ({1e3 * m['plan_search_s']:.1f} ms "
              f"search, {m['plan_expanded']} nodes), "
              f"{m['plans']} plan(s), first plan {1e3 * m['plan_latency_s']:.1f} ms after the goal"
              if m.get('plan_time_s') is not None else 'planning       no plan')]
    return '\n'.join(lines)


def build_parser():
    from fusion_nav.cli.args import add_moving_speed, count, finite, port, positive, seed
    from fusion_nav.cli.sim_fleet import add_fleet_arguments
    p = StrictParser(prog=PROG, description=(
        'Start the fusion_nav nodes (map_loader, sim_base, global_planner, local_planner) and '
        'drive the simulated XQ-5 to a goal. Without --goal the stack runs until Ctrl-C.'))
    p.add_argument('--map', default='maps/paper_30x30.yaml', help='Nav2 map YAML of the planner')
    p.add_argument('--world', default=None, help='world map of the simulator (default: --map)')
    p.add_argument('--params', default=None,
                   help='ROS params file (default: config/fusion_nav.yaml)')
    p.add_argument('--start', nargs=3, type=finite, action='append', default=None,
                   metavar=('X', 'Y', 'YAW'),
                   help='initial pose (default 5 2 1.57); once per robot with --robots')
    p.add_argument('--goal', nargs='+', type=finite, action='append', default=None,
                   metavar='X Y [YAW]', help='goal; once per robot with --robots')
    add_fleet_arguments(p, 'N robots in one world: one sim_base, one planner pair per '
                           'namespace /robot1../robotN',
                        'generated multi-robot scenario: --robots robots swap positions '
                        '(--seed turns and jitters it)')
    p.add_argument('--obstacles', type=count(0), default=0,
                   help='random unknown obstacles on the path')
    p.add_argument('--moving', type=count(0), default=0, help='random moving obstacles')
    add_moving_speed(p)
    p.add_argument('--seed', type=seed, default=0)
    p.add_argument('--rtf', type=positive(MAX_RTF), default=None,
                   help='real-time factor of the simulation (default 4 with --goal, 1 without)')
    p.add_argument('--timeout', type=positive(MAX_SIM_TIME, 's'), default=300.0,
                   help='simulated seconds to reach the goal')
    p.add_argument('--metrics', default=None, help='write the metrics JSON here')
    p.add_argument('--plot', default=None, help='write a PNG of the run here')
    p.add_argument('--log-dir', default=None, help='node logs (default: a temporary directory)')
    p.add_argument('--verbose', action='store_true', help='node logs on this terminal')
    respawns = stack_description.DEFAULT_RESPAWNS
    p.add_argument('--respawn', nargs='?', type=count(0), const=respawns, default=0,
                   metavar='N',
                   help=f'restart a node that dies, with the same arguments, at most N times '
                        f'(default {respawns}); never sim_base, whose restart would reset the '
                        f'world and the run (its death ends the run as without --respawn)')
    p.add_argument('--lockstep', action='store_true',
                   help='the simulation waits for the controllers and the planners (a loaded '
                        'machine slows the run down instead of changing it)')
    p.add_argument('--namespace', default='', help='namespace of every node and topic')
    p.add_argument('--use-sim-time', default='true', choices=('true', 'false'),
                   help='simulated time driven by sim_base (default true)')
    p.add_argument('--record', default=None, metavar='PATH',
                   help='record the run to this new rosbag2 (MCAP) directory')
    p.add_argument('--foxglove', nargs='?', type=port, const=8765,
                   default=None, metavar='PORT',
                   help='live view: a Foxglove WebSocket server on PORT (default 8765)')
    p.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                   help='address of the Foxglove view (default 127.0.0.1; 0.0.0.0: all)')
    return p


def main(argv: list[str] | None = None) -> int:
    from fusion_nav.cli.args import fail
    args = build_parser().parse_args(argv)
    from fusion_nav.cli.sim_fleet import wants_fleet
    fleet = wants_fleet(args)
    if any(len(g) not in (2, 3) for g in args.goal or ()):
        return fail(PROG, '--goal takes X Y [YAW]')
    if not fleet:
        args.start = _first(args.start) or (5.0, 2.0, 1.57)
        args.goal = _first(args.goal)
    from fusion_nav.core.errors import ConfigError
    from fusion_nav.core.sim.scenario import ScenarioSpec
    try:                                   # the scenario's own limits, before any node starts
        ScenarioSpec(obstacles=args.obstacles, moving=args.moving)
    except ConfigError as exc:
        return fail(PROG, exc)
    if fleet:
        if args.record or args.foxglove:
            return fail(PROG, '--record and --foxglove take one robot; with --robots, record '
                              'or view each namespace from a separate process')
        from fusion_nav.fleet_launch import check_fleet, fleet_options, run_fleet
        base = options_from_args(args, single=False)
        try:
            opts = fleet_options(args, base)
            check_fleet(opts)
        except LaunchError as exc:
            return fail(PROG, exc, exc.code)
        install_signal_handlers()
        return run_fleet(opts)
    opts = options_from_args(args)
    try:
        check_outputs(opts)
    except LaunchError as exc:
        return fail(PROG, exc, exc.code)
    install_signal_handlers()
    return run(opts)


def _first(values) -> tuple | None:
    """One pose of ``--start``/``--goal``: given once (appended: a list of one list) or
    already a flat sequence."""
    if not values:
        return None
    return tuple(values[0]) if isinstance(values[0], (list, tuple)) else tuple(values)


def options_from_args(args, single: bool = True) -> LaunchOptions:
    """The ``LaunchOptions`` of parsed ``build_parser`` arguments (``single=False``: the
    fleet's common options; starts and goals are then the fleet's)."""
    start = _first(args.start) or (5.0, 2.0, 1.57) if single else (0.0, 0.0, 0.0)
    goal = _first(args.goal) if single else (0.0, 0.0)
    return LaunchOptions(map=args.map, params=args.params, start=start,
                         goal=goal, world=args.world,
                         obstacles=args.obstacles, moving=args.moving,
                         moving_speed=args.moving_speed, seed=args.seed, rtf=args.rtf,
                         timeout=args.timeout, metrics=args.metrics,
                         plot=args.plot, log_dir=args.log_dir, verbose=args.verbose,
                         namespace=args.namespace, use_sim_time=args.use_sim_time == 'true',
                         record=args.record, foxglove=args.foxglove,
                         foxglove_host=args.foxglove_host, respawn=args.respawn,
                         extra={'sim_base': {'lockstep': True}} if args.lockstep else {})
