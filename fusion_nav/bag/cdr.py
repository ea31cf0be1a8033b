"""Hand-rolled CDR (little-endian XCDR1, as ROS 2 serialises) for the recorder's hot path: the
pose of a serialised nav_msgs/Odometry and a serialised tf2_msgs/TFMessage, each a few
microseconds where the generic rosbags (de)serialiser takes tens. Checked against rosbags in
test/test_bag.py."""
from __future__ import annotations

import math
import struct

from fusion_nav.core.sim.frames import Transform2D

_HEADER = b'\x00\x01\x00\x00'            # CDR_LE encapsulation


def _align(off: int, n: int) -> int:
    """``off`` (from the start of the buffer, 4 encapsulation bytes included) aligned to ``n``
    relative to the payload."""
    rel = off - 4
    return off + (-rel) % n


def _string(data, off: int) -> tuple[str, int]:
    off = _align(off, 4)
    (n,) = struct.unpack_from('<I', data, off)
    off += 4
    return bytes(data[off:off + n - 1]).decode(), off + n


def read_odometry(data) -> tuple[int, str, str, tuple[float, float, float]]:
    """(stamp [ns], frame_id, child_frame_id, (x, y, yaw)) of a serialised Odometry."""
    sec, nsec = struct.unpack_from('<iI', data, 4)
    frame, off = _string(data, 12)
    child, off = _string(data, off)
    off = _align(off, 8)
    x, y, _, qx, qy, qz, qw = struct.unpack_from('<7d', data, off)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return sec * 1_000_000_000 + nsec, frame, child, (x, y, yaw)


class _Buffer:
    def __init__(self) -> None:
        self.parts = [_HEADER]
        self.size = 4

    def pad(self, n: int) -> None:
        k = (-(self.size - 4)) % n
        if k:
            self.parts.append(b'\x00' * k)
            self.size += k

    def pack(self, fmt: str, *values, align: int = 4) -> None:
        self.pad(align)
        b = struct.pack('<' + fmt, *values)
        self.parts.append(b)
        self.size += len(b)

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self.pack('I', len(raw))
        self.parts.append(raw)
        self.size += len(raw)

    def bytes(self) -> bytes:
        return b''.join(self.parts)


def tf_message(transforms: list[Transform2D], stamp_ns: int) -> bytes:
    """A serialised tf2_msgs/TFMessage of ``transforms`` stamped ``stamp_ns``."""
    buf = _Buffer()
    buf.pack('I', len(transforms))
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    for t in transforms:
        buf.pack('iI', sec, nsec)
        buf.string(t.parent)
        buf.string(t.child)
        half = 0.5 * t.yaw
        buf.pack('7d', float(t.x), float(t.y), 0.0, 0.0, 0.0, math.sin(half), math.cos(half),
                 align=8)
    return buf.bytes()
