"""What the launcher checks before it starts a live Foxglove view (no rclpy needed)."""
from __future__ import annotations

import socket

from fusion_nav.core.errors import RecordingError

DEFAULT_PORT = 8765


def check_port(host: str, port: int) -> None:
    """RecordingError (one clear line) when ``host:port`` cannot be listened on: taken by
    another program, or an address this machine does not have."""
    if not 0 < int(port) < 65536:
        raise RecordingError(f'Foxglove view: port {port} is not in 1..65535')
    try:
        family = socket.AF_INET6 if ':' in host else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.bind((host, int(port)))
    except OSError as exc:
        raise RecordingError(f'Foxglove view: cannot listen on {host}:{port}: '
                             f'{exc.strerror or exc}') from None
