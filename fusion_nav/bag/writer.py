"""A rosbag2 (MCAP, format version 9) writer for fusion_nav's topics, on the Jazzy type store.

``check_output(path)`` refuses a path that exists or cannot be created, before anything runs.
``BagWriter`` adds one connection per topic of ``bag.topics`` (type, message definition and
offered QoS as ``ros2 bag info`` shows them), writes serialised messages with monotonic
timestamps and counts them; ``close(stats)`` stores ``stats`` (received / written / dropped per
topic) as the bag's custom data ``fusion_nav.recorder``. ``build`` makes a message of any
Jazzy type from nested dicts, every field not given at its zero value.
"""
from __future__ import annotations

from functools import lru_cache
import json
import os
from pathlib import Path

import numpy as np

from fusion_nav.bag.topics import TOPICS, Topic, absolute, rosbags_qos
from fusion_nav.core.errors import RecordingError

STATS_KEY = 'fusion_nav.recorder'
_DTYPES = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'octet': np.uint8,
           'float32': np.float32, 'float64': np.float64, 'int8': np.int8, 'uint8': np.uint8,
           'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32,
           'int64': np.int64, 'uint64': np.uint64}


@lru_cache(maxsize=1)
def typestore():
    """The rosbags type store of ROS 2 Jazzy (tf2_msgs and visualization_msgs included)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def check_output(path: str | os.PathLike) -> Path:
    """``path`` as a Path if a new bag can be written there; RecordingError otherwise."""
    p = Path(path)
    if p.exists():
        raise RecordingError(f'bag path {p} exists already: give a new path (a bag is never '
                             f'overwritten)')
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise RecordingError(f'cannot write the bag {p}: {parent} is not a directory')
    try:                                   # a real probe: permissions, read-only or odd mounts
        import tempfile
        os.rmdir(tempfile.mkdtemp(prefix='.fusion_nav_probe_', dir=parent))
    except OSError as exc:
        raise RecordingError(f'cannot write the bag {p}: {parent}: '
                             f'{exc.strerror or exc}') from None
    return p


def _default(ts, node) -> object:
    kind, detail = node
    if kind == 1:                                      # BASE
        name = detail[0]
        return '' if name == 'string' else (False if name == 'bool' else
                                            (0.0 if name.startswith('float') else 0))
    if kind == 2:                                      # NAME
        return build(detail)
    sub, size = detail                                 # ARRAY (fixed size) / SEQUENCE
    if sub[0] == 1 and sub[1][0] in _DTYPES:
        return np.zeros(size if kind == 3 else 0, dtype=_DTYPES[sub[1][0]])
    return [_default(ts, sub) for _ in range(size if kind == 3 else 0)]


def _value(ts, node, value):
    kind, detail = node
    if kind == 2 and isinstance(value, dict):
        return build(detail, **value)
    if kind in (3, 4):
        sub, _ = detail
        if sub[0] == 1 and sub[1][0] in _DTYPES:
            return np.asarray(value, dtype=_DTYPES[sub[1][0]])
        return [_value(ts, sub, v) for v in value]
    if kind == 1 and detail[0].startswith('float'):
        return float(value)
    return value


def build(msgtype: str, **values):
    """A message of ``msgtype`` (e.g. 'nav_msgs/msg/Odometry') from keyword values; nested
    messages may be dicts, numeric sequences any array-like; missing fields are zero."""
    ts = typestore()
    _, fields = ts.fielddefs[msgtype]
    unknown = set(values) - {name for name, _ in fields}
    if unknown:
        raise KeyError(f'{msgtype} has no field(s) {sorted(unknown)}')
    kwargs = {name: (_value(ts, node, values[name]) if name in values else _default(ts, node))
              for name, node in fields}
    return ts.types[msgtype](**kwargs)


class BagWriter:
    """One open bag with a connection per topic, ``write`` / ``write_raw`` and ``close``."""

    def __init__(self, path: str | os.PathLike, namespace: str = '',
                 topics: tuple[Topic, ...] = TOPICS) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
        self.path = check_output(path)
        self.topics = {t.name: t for t in topics}
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            self.writer.open()
        except (OSError, WriterError) as exc:
            raise RecordingError(f'cannot write the bag {self.path}: {exc}') from None
        ts = typestore()
        self.conns = {t.name: self.writer.add_connection(
            absolute(t.name, namespace), t.msgtype, typestore=ts,
            offered_qos_profiles=[rosbags_qos(t.qos)]) for t in topics}
        self.counts = {t.name: 0 for t in topics}
        self._last_ns = 0
        self.closed = False

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write serialised (CDR) ``data`` on ``topic`` at ``t_ns`` (never before the previous
        message: the bag's time runs forward)."""
        t_ns = max(int(t_ns), self._last_ns)
        self._last_ns = t_ns
        self.writer.write(self.conns[topic], t_ns, data)
        self.counts[topic] += 1

    def write(self, topic: str, t_ns: int, msg) -> None:
        """Serialise a message (``build``'s) and write it."""
        self.write_raw(topic, t_ns, typestore().serialize_cdr(msg, self.topics[topic].msgtype))

    def close(self, stats: dict | None = None) -> None:
        if self.closed:
            return
        self.closed = True
        if stats is not None:
            self.writer.set_custom_data(STATS_KEY, json.dumps(stats, sort_keys=True))
        self.writer.close()


def read_stats(path: str | os.PathLike) -> dict | None:
    """The recorder's counts stored in a bag's metadata (``close(stats)``), or None."""
    import yaml
    meta = Path(path) / 'metadata.yaml'
    if not meta.is_file():
        return None
    info = (yaml.safe_load(meta.read_text()) or {}).get('rosbag2_bagfile_information', {})
    text = (info.get('custom_data') or {}).get(STATS_KEY)
    return json.loads(text) if text else None
