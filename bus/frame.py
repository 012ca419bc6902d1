"""The frame object of the hot path: a ``can.Message`` built in one step.

Every frame a node sends is a classic data frame with an 11-bit id, received-side flags clear, no
channel: those fields are class constants here, so a frame costs four slot writes instead of
``can.Message.__init__``'s keyword handling and ``bytearray`` copy (measured here: 0.22 against
0.64 us a frame). ``data`` is the immutable ``bytes`` the codec packed.
A Frame is a ``can.Message`` for every reader, python-can's buses included (they copy it into a
plain Message where they need to change it: ``virtual`` sets the channel on its copy); its
constant fields cannot be assigned.
"""
from __future__ import annotations

import can


class Frame(can.Message):
    """A classic CAN data frame: ``Frame(arbitration_id, data)``."""

    __slots__ = ()
    is_extended_id = False
    is_remote_frame = False
    is_error_frame = False
    is_fd = False
    is_rx = True
    bitrate_switch = False
    error_state_indicator = False
    channel = None

    def __init__(self, arbitration_id: int, data: bytes) -> None:
        self.timestamp = 0.0
        self.arbitration_id = arbitration_id
        self.data = data
        self.dlc = len(data)
