"""Progress bars for long work (experiments, campaigns, benchmarks): a tqdm bar on stderr when
it is a terminal, nothing at all otherwise (CI logs, pipes, files) or without tqdm."""
from __future__ import annotations

import os
import sys


class _Quiet:
    """The silent stand-in: iterates, counts nothing, prints nothing."""

    write = None                           # callers print rows themselves when no bar is up

    def __init__(self, iterable=None) -> None:
        self.iterable = iterable

    def __iter__(self):
        return iter(self.iterable if self.iterable is not None else ())

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> '_Quiet':
        return self

    def __exit__(self, *exc) -> None:
        pass


def on_terminal(stream=None) -> bool:
    """Whether a bar should be drawn: ``stream`` (stderr) is a terminal and CI is not set."""
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, 'isatty', lambda: False)()) and not os.environ.get('CI')


def progress(iterable=None, total: int | None = None, desc: str = '', unit: str = 'it'):
    """``tqdm(iterable, total, desc, unit)`` on stderr when ``on_terminal()``, else a quiet
    stand-in with the same ``update``/``close``/iteration."""
    if on_terminal():
        try:
            from tqdm import tqdm
        except ImportError:
            return _Quiet(iterable)
        tqdm.monitor_interval = 0          # no monitor thread (worker processes fork)
        return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, leave=False)
    return _Quiet(iterable)
