"""The rclpy nodes: thin wrappers around ``fusion_nav.core``.

They convert messages to core types and back, declare parameters, pick QoS and timing and
report errors; they contain no algorithm. Importing this package needs rclpy and the message
packages (``fusion_nav.core`` never does).
"""
from __future__ import annotations

import signal
import sys
from typing import Callable

NODE_EXIT_ERROR = 1


_STOP = {'asked': False}     # SIGINT/SIGTERM arrived


def _raise_interrupt(signum, frame):  # noqa: ARG001 - signal handler signature
    _STOP['asked'] = True
    raise KeyboardInterrupt


def run_node(factory: Callable[[], object], name: str, args: list[str] | None = None,
             threads: int = 1, events_executor: bool = False) -> int:
    """The Jazzy main pattern for one node; returns the process exit status.

    init / try spin / except (KeyboardInterrupt, ExternalShutdownException) / finally
    ``node.finish()`` (if defined: work that must be done before rclpy's teardown, which can
    outlast the launcher's stop timeouts, e.g. completing a bag) + ``node.on_exit()`` (if
    defined; the context is still valid, so a node can still publish, e.g. a zero velocity)
    + destroy_node + try_shutdown. SIGINT and SIGTERM end the spin as a
    KeyboardInterrupt (rclpy's own handlers would shut the context down first). A
    ``FusionNavError`` (a bad map, a bad configuration) or a ROS parameter error (``-p x:=4``
    for a double) is reported as one error line and exit status 1, not a traceback.
    ``events_executor``: rclpy's EventsExecutor (its C++ event loop costs far less per
    message; used by the recorder) where this rclpy has it.
    """
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import (
        ExternalShutdownException,
        MultiThreadedExecutor,
        SingleThreadedExecutor,
    )
    from rclpy.signals import SignalHandlerOptions

    from fusion_nav.core.errors import FusionNavError

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    node = None
    executor = (MultiThreadedExecutor(num_threads=threads) if threads > 1
                else SingleThreadedExecutor())
    if events_executor:
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            executor = EventsExecutor()
    status = 0
    try:
        node = factory()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.2)  # wakes up so that signals are handled promptly
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # the interrupt raised inside rclpy's message conversion reaches here as pybind11's
        # "Unable to convert call argument" RuntimeError: still the asked-for shutdown
        if not _STOP['asked']:
            raise
    except (FusionNavError, ParameterException) as exc:
        rclpy.logging.get_logger(name).error(str(exc))
        status = NODE_EXIT_ERROR
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            finish = getattr(node, 'finish', None)
            if finish is not None:
                try:
                    finish()
                except Exception as exc:  # noqa: BLE001 - the rest of the shutdown still runs
                    print(f'{name}: finish failed: {exc}', file=sys.stderr)
            on_exit = getattr(node, 'on_exit', None)
            if on_exit is not None and rclpy.ok():
                try:
                    on_exit()
                except Exception as exc:  # never lose the shutdown to a failing farewell
                    print(f'{name}: on_exit failed: {exc}', file=sys.stderr)
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def share_dir():
    """This package's installed share directory (``<prefix>/share/fusion_nav``), found through
    the ament index or next to a colcon/pip install of this module; None in a source tree
    without install."""
    from pathlib import Path
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory('fusion_nav'))
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    here = Path(__file__).resolve()
    for prefix in (here.parents[5] if len(here.parents) > 5 else None, Path(sys.prefix)):
        if prefix is not None and (prefix / 'share' / 'fusion_nav' / 'config').is_dir():
            return prefix / 'share' / 'fusion_nav'
    return None


def resolve_preset(name: str) -> str:
    """A preset name (``xq5``) as the installed ``config/preset_<name>.yaml`` when the package
    is installed (colcon), else unchanged for ``core.robot.load_preset``'s own lookup."""
    from pathlib import Path
    if '/' in name or name.endswith(('.yaml', '.yml')):
        return name
    source = Path(__file__).resolve().parents[2] / 'config' / f'preset_{name}.yaml'
    if source.is_file():
        return str(source)
    share = share_dir()
    if share is not None and (share / 'config' / f'preset_{name}.yaml').is_file():
        return str(share / 'config' / f'preset_{name}.yaml')
    return name


def resolve_data_file(path: str) -> str:
    """A relative map path that does not exist from the working directory, looked up in the
    source tree and then in the installed share directory (so that config/fusion_nav.yaml's
    ``maps/paper_30x30.yaml`` works for ``ros2 run`` too); else unchanged."""
    from pathlib import Path
    p = Path(path)
    if not path or p.is_absolute() or p.exists():
        return path
    for base in (Path(__file__).resolve().parents[2], share_dir()):
        if base is not None and (base / p).exists():
            return str(base / p)
    return path
