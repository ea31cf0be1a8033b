"""Progress bars: drawn on a terminal, silent in CI logs and pipes (fusion_nav.progress)."""
from __future__ import annotations

import io
import subprocess
import sys

import pytest

from fusion_nav import progress as prog

REPO = __import__('pathlib').Path(__file__).resolve().parents[1]


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize('tty, ci, drawn', [(True, None, True), (True, 'true', False),
                                            (False, None, False)])
def test_bar_only_on_a_terminal_outside_ci(monkeypatch, tty, ci, drawn):
    stream = _Tty() if tty else io.StringIO()
    monkeypatch.setattr(sys, 'stderr', stream)
    if ci is None:
        monkeypatch.delenv('CI', raising=False)
    else:
        monkeypatch.setenv('CI', ci)
    items = list(prog.progress(range(5), total=5, desc='work'))
    bar = prog.progress(total=3, desc='more')
    for _ in range(3):
        bar.update()
    bar.close()
    assert items == [0, 1, 2, 3, 4]                       # the work itself is unchanged
    assert ('work' in stream.getvalue()) == drawn
    assert ('more' in stream.getvalue()) == drawn


def test_no_bar_into_a_pipe():
    proc = subprocess.run([sys.executable, '-c', 'from fusion_nav.progress import progress; '
                           'list(progress(range(3), total=3, desc="x"))'],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 0 and proc.stderr == ''
