"""The loopback address every local process of a run talks on, and a free port there.

Traffic between the processes of a run stays on 127.0.0.1. A port a child binds itself must be
known up front in a few places (QEMU's serial server, Bokeh's origin check, a MAVLink ``udpin``);
:func:`free_port` asks the kernel for one that is free now (a race with other programs remains, as
with any such choice; each caller fails in one line if it is taken meanwhile).
"""
from __future__ import annotations

import socket

HOST = "127.0.0.1"


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port free on 127.0.0.1 now, for ``kind`` (``socket.SOCK_STREAM``: TCP, ``SOCK_DGRAM``: UDP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]
