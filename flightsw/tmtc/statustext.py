"""STATUSTEXT out of the link: a bounded queue of (severity, text), sent a few per tick.

MAVLink 2 STATUSTEXT carries 50 characters; a longer text goes as chunks sharing a non-zero ``id``
(1..65535, cycling) with ``chunk_seq`` 0, 1, ...; the last chunk is shorter than 50 (an empty one
when the text is an exact multiple), which is how the receiver knows the text is complete
(common.xml STATUSTEXT). A one-chunk text has id 0.
"""
from __future__ import annotations

from collections import Counter, deque
from types import ModuleType
from typing import Callable

STATUSTEXT_PER_TICK = 8
STATUSTEXT_QUEUE = 64
STATUSTEXT_CHUNK = 50             # characters per STATUSTEXT


class StatusTexts:
    """Queued texts (the oldest dropped, counted in ``stats["text_dropped"]``, when full)."""

    def __init__(self, mod: ModuleType, send: Callable, stats: Counter) -> None:
        self.mod, self.send, self.stats = mod, send, stats
        self.queue: deque[tuple[int, str]] = deque(maxlen=STATUSTEXT_QUEUE)
        self._text_id = 0

    def add(self, severity: int, text: str) -> None:
        if len(self.queue) == self.queue.maxlen:
            self.stats["text_dropped"] += 1
        self.queue.append((severity, text))

    def flush(self) -> None:
        """Send up to STATUSTEXT_PER_TICK of the queued texts."""
        for _ in range(min(STATUSTEXT_PER_TICK, len(self.queue))):
            self._send_text(*self.queue.popleft())

    def _send_text(self, severity: int, text: str) -> None:
        data = text.encode("utf-8", "replace")
        chunks = [data[i:i + STATUSTEXT_CHUNK] for i in range(0, max(len(data), 1), STATUSTEXT_CHUNK)]
        if len(chunks) > 1 and len(chunks[-1]) == STATUSTEXT_CHUNK:
            chunks.append(b"")                      # an exact multiple needs a terminating chunk
        self._text_id = self._text_id % 65535 + 1
        text_id = self._text_id if len(chunks) > 1 else 0
        for seq, chunk in enumerate(chunks):
            self.send(self.mod.MAVLink_statustext_message(severity, chunk, text_id, seq))
