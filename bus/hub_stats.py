"""The counters of a socketcand hub (bus/socketcand_hub.py), shared by its parts: what came in, what
went out, what was dropped or refused and why; ``adcs bus hub`` prints them at the end."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class HubStats:
    clients: int = 0            # clients in raw mode now
    connections: int = 0        # connections accepted in all
    frames_in: int = 0          # frames received from clients
    frames_out: int = 0         # frames written to clients
    dropped: int = 0            # frames not written: a client's backlog was full
    to_leaving: int = 0         # frames not written: the client was disconnecting
    bad_commands: int = 0       # unparsable or unknown commands
    bad_frames: int = 0         # sends with an invalid id, DLC or data: not forwarded
    refused: int = 0            # connections refused: max_clients (or max_per_address) already connected
    handshake_timeouts: int = 0  # connections closed: no handshake within handshake_timeout_s
    evicted: int = 0            # connections closed: the oldest in handshake of an address with too many
    held_dropped: int = 0       # frames dropped: the channel's model already held max_held_frames
    per_channel: dict[str, int] = field(default_factory=dict)
