"""The one argument parser of every fusion_nav command and script.

Bad input gives one line on stderr, ``<prog>: error: <what is wrong>``, exit status 2, nothing
on stdout and no traceback: unknown options and missing arguments (reported by the
sub-command's parser, not the top level's), and values rejected by the typed converters here
(counts with caps, finite numbers, seeds).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Callable, NoReturn

EXIT_BAD_INPUT = 2
SEED_MAX = 2 ** 32 - 1
MAX_RTF = 1000.0              # real-time factor cap: beyond it the nodes cannot keep up
MAX_SIM_TIME = 86400.0        # [s] simulated: one day, far beyond any building
MAX_MOVING_SPEED = 10.0       # [m/s] of a random moving disc
MAX_WORKERS = max(2, os.cpu_count() or 1)   # parallel processes: one per core (2 at least)
MAX_PORT = 65535


def fail(prog: str, message: object, status: int = EXIT_BAD_INPUT) -> int:
    """Print ``<prog>: error: <message>`` as one line on stderr; return ``status``."""
    print(f'{prog}: error: {" ".join(str(message).split())}', file=sys.stderr)
    return status


class StrictParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit 2, and whose sub-command parsers
    (made by ``add_subparsers``) are StrictParsers too, each reporting its own unknown
    arguments under its own program name."""

    def error(self, message: str) -> NoReturn:
        sys.exit(fail(self.prog, f'{message} (see --help)'))

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f'unrecognized arguments: {" ".join(extras)}')
        return namespace, extras


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def finite(text: str) -> float:
    """A finite float."""
    return _number(text)


def bounded(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False,
            unit: str = '') -> Callable[[str], float]:
    """A finite float in [lo, hi] (lo excluded when ``open_lo``); the message names the range
    and the unit."""
    suffix = f' [{unit}]' if unit else ''

    def convert(text: str) -> float:
        value = _number(text)
        if lo is not None and (value <= lo if open_lo else value < lo):
            raise argparse.ArgumentTypeError(
                f'{text} must be {">" if open_lo else ">="} {lo:g}{suffix}')
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f'{text} exceeds the cap of {hi:g}{suffix}')
        return value
    convert.__name__ = 'number'
    return convert


def positive(hi: float | None = None, unit: str = '') -> Callable[[str], float]:
    """A finite float > 0 (and <= ``hi``)."""
    return bounded(0.0, hi, open_lo=True, unit=unit)


def count(lo: int = 0, hi: int | None = None, what: str = '') -> Callable[[str], int]:
    """An integer in [lo, hi]; the cap's reason goes in ``what`` (e.g. 'runs per map')."""
    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
        if value < lo:
            raise argparse.ArgumentTypeError(f'{text} must be >= {lo}')
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(
                f'{text} exceeds the cap of {hi}{" " + what if what else ""}')
        return value
    convert.__name__ = 'integer'
    return convert


seed = count(0, SEED_MAX, 'for a seed (32-bit)')
"""A random seed: an integer in [0, 2**32 - 1]."""

workers = count(1, MAX_WORKERS, 'workers (one per CPU core of this machine)')
"""A number of parallel worker processes: 1 to the machine's cores (2 at least)."""

port = count(1, MAX_PORT, 'for a TCP port')
"""A TCP port: an integer in [1, 65535]."""


def add_moving_speed(parser: argparse.ArgumentParser) -> None:
    """``--moving-speed V``, the speed of every random moving disc (``fusion_nav sim`` and the
    launcher): 0 to ``MAX_MOVING_SPEED`` m/s, default 0.3."""
    parser.add_argument('--moving-speed', type=bounded(0.0, MAX_MOVING_SPEED, unit='m/s'),
                        default=0.3, metavar='V',
                        help='speed of every random moving obstacle [m/s] (default 0.3)')


def run_main(prog: str, main: Callable[[], int]) -> int:
    """Run ``main``; a KeyboardInterrupt ends with status 130 and one line, not a traceback."""
    try:
        return int(main())
    except KeyboardInterrupt:
        print(f'{prog}: interrupted', file=sys.stderr)
        return 130
