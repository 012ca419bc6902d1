"""MAVLink 2 signing with reasons: a pymavlink parser whose signature check says why it refused.

The signature (MAVLink 2 signing spec) is the first 6 bytes of SHA-256(key || packet up to and
including the 7-byte link-id + timestamp block); the timestamp counts 10 us since 2015-01-01 and
must grow strictly per stream (link id, system, component), so a replayed packet fails. A stream
seen for the first time is accepted if its timestamp is at most one minute behind ours (the same
window as pymavlink). Unlike pymavlink's own check, the signature is verified *before* the stream's
timestamp is advanced, so a forged packet cannot push a stream's timestamp ahead and lock out the
real sender; and a validly signed packet stamped more than ``MAX_FUTURE_SKEW`` (one minute, the
window the signing rules use for stale stamps) ahead of this side's own wall clock is refused as
``future_timestamp``, so one packet from a fast clock (or a key holder's mistake) cannot move the
stream a day ahead and make every later genuine packet a "replay".

Across sessions: a packet stamped before this parser was made (its session's start) is refused as
``before_session``, so a signed packet recorded in an earlier session (a PARAM_SET replayed into a
new ``adcs sim`` with the same key, 37 s later, is within the new-stream window) is never accepted.
ArduPilot instead keeps the last timestamp in a parameter across reboots, because a flight
controller boots without a real-time clock and its stored stamp is its only "now". Here both ends
run on one host (the link is loopback only) and read the same wall clock, so the session's start is
a lower bound that every genuine packet of the session meets, with no state file to protect,
bound and keep consistent.

After each decoded packet ``parser.auth`` is one of ``ok``, ``unsigned``, ``bad_signature``,
``replay``, ``stale_timestamp``, ``future_timestamp``, ``before_session`` (or ``unchecked`` when
the parser has no key). Nothing is refused at this level (the accept callback lets every packet
through to the link, which decides per message type: telemetry requests may be unsigned, commands
and parameter sets may not).
"""
from __future__ import annotations

import hashlib
import hmac
import time
from types import ModuleType

SIGNATURE_EPOCH_UNIX_S = 1420070400          # 2015-01-01T00:00:00Z
TIMESTAMP_UNITS_PER_S = 100_000              # 10 us
NEW_STREAM_WINDOW = 60 * TIMESTAMP_UNITS_PER_S
MAX_FUTURE_SKEW = 60 * TIMESTAMP_UNITS_PER_S
SIGNATURE_BLOCK = 13                         # link id (1) + timestamp (6) + signature (6)


def wall_timestamp() -> int:
    """The current signing timestamp from the wall clock (10 us units since 2015)."""
    return int((time.time() - SIGNATURE_EPOCH_UNIX_S) * TIMESTAMP_UNITS_PER_S)


def make_parser(mod: ModuleType, file, system_id: int, component_id: int, key: bytes | None,
                sign_outgoing: bool, link_id: int = 0):
    """A ``mod.MAVLink`` (robust parsing: malformed input comes back as BAD_DATA, never raised)."""

    class SignedMAVLink(mod.MAVLink):
        def decode(self, msgbuf):
            self.auth = "unsigned" if self.signing.secret_key is not None else "unchecked"
            return super().decode(msgbuf)

        def check_signature(self, msgbuf, src_system, src_component) -> bool:
            key_ = self.signing.secret_key
            digest = hashlib.sha256(key_ + bytes(msgbuf[:-6])).digest()[:6]
            if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
                self.auth = "bad_signature"
                return False
            link = msgbuf[-SIGNATURE_BLOCK]
            stamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
            if stamp < self.session_start:
                self.auth = "before_session"
                return False
            if stamp > wall_timestamp() + MAX_FUTURE_SKEW:
                self.auth = "future_timestamp"
                return False
            stream = (link, src_system, src_component)
            last = self.signing.stream_timestamps.get(stream)
            if last is not None and stamp <= last:
                self.auth = "replay"
                return False
            if last is None and stamp + NEW_STREAM_WINDOW < self.signing.timestamp:
                self.auth = "stale_timestamp"
                return False
            self.signing.stream_timestamps[stream] = stamp
            self.signing.timestamp = max(self.signing.timestamp, stamp)
            self.auth = "ok"
            return True

    mav = SignedMAVLink(file, system_id, component_id)
    mav.robust_parsing = True
    mav.auth = "unchecked"
    mav.session_start = wall_timestamp()
    if key is not None:
        mav.signing.secret_key = bytes(key)
        mav.signing.link_id = link_id
        mav.signing.timestamp = wall_timestamp()
        mav.signing.sign_outgoing = sign_outgoing
        mav.signing.allow_unsigned_callback = lambda _mav, _msg_id: True
    return mav


def reset_parser(mav) -> int:
    """Drop a partial packet left in the parser (a UDP datagram is parsed on its own); returns
    the number of bytes dropped."""
    left = mav.buf_len()
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = 8          # HEADER_LEN_V1 + 2: what the parser expects at a fresh start
    return left
