"""What the kernel says about a process (/proc), for tests that check children are gone."""
from __future__ import annotations


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def status(pid: int) -> str:
    """The name, state, parent and signal-mask lines of /proc/PID/status (for a failure
    report)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            keep = ('Name', 'State', 'PPid', 'SigBlk', 'SigIgn', 'SigCgt')
            return '; '.join(ln.strip() for ln in f if ln.split(':')[0] in keep)
    except OSError:
        return 'gone'
