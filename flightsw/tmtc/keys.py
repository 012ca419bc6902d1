"""MAVLink 2 signing keys (MAVLink signing: a 32-byte secret shared by the ground and the link).

Three ways to name the key, on the flight side and the ground tools alike:

- a key file (``--key FILE``): exactly 32 raw bytes, or 64 hexadecimal digits (optionally surrounded
  by whitespace, e.g. a trailing newline);
- a passphrase (``--passphrase TEXT``): the key is SHA-256 of its UTF-8 bytes, the convention of
  MAVProxy (``signing setup`` / ``signing key TEXT``), ArduPilot and Mission Planner, so a session
  keyed in one of those with the same passphrase is signed with the same key;
- a passphrase file (``--passphrase-file FILE``): its first line, without the line ending.

A key or passphrase file must be a regular file of at most 4 KB that only its owner may read or
write (as ssh refuses an unprotected private key: ``chmod 600 FILE``): bus/keyfile.py, the reader
of the SecOC key too. There is no built-in default key anywhere:
``adcs sim`` makes a fresh random one per run when none is named (``write_new_key``, mode 0600).
"""
from __future__ import annotations

import hashlib
import os
import secrets
import string
from pathlib import Path

from bus.keyfile import read_private

KEY_BYTES = 32
KEY_HEX_DIGITS = 2 * KEY_BYTES
KEY_FILE_MODE = 0o600
EXPECTED = f"{KEY_BYTES} raw bytes or {KEY_HEX_DIGITS} hexadecimal digits"


def load_key(path: str | os.PathLike) -> bytes:
    """The 32-byte key in ``path``; ValueError naming the file and the expected format otherwise."""
    p = Path(path)

    def parse(data: bytes) -> bytes:
        if len(data) == KEY_BYTES:
            return data
        try:
            text = data.decode("ascii").strip()
        except UnicodeDecodeError:
            text = ""
        if len(text) == KEY_HEX_DIGITS and all(c in string.hexdigits for c in text):
            return bytes.fromhex(text)
        raise ValueError(f"signing key file {p}: malformed, {len(data)} bytes; expected {EXPECTED}")
    return read_private(p, "signing key file", f"a file of {EXPECTED}", parse)


def write_new_key(path: str | os.PathLike) -> bytes:
    """Create ``path`` (which must not exist) with a fresh random key as hex, readable by the user only."""
    key = secrets.token_bytes(KEY_BYTES)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, KEY_FILE_MODE)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
    os.chmod(path, KEY_FILE_MODE)
    return key


def key_from_passphrase(passphrase: str) -> bytes:
    """The signing key of a passphrase: SHA-256 of its UTF-8 bytes (MAVProxy's and ArduPilot's rule)."""
    if not passphrase:
        raise ValueError("signing passphrase: empty; expected at least one character")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def load_passphrase_file(path: str | os.PathLike) -> bytes:
    """The key of the passphrase on the first line of ``path`` (owner-only file)."""
    p = Path(path)

    def parse(data: bytes) -> bytes:
        try:
            line = data.decode("utf-8").splitlines()[0] if data else ""
        except UnicodeDecodeError:
            raise ValueError(f"passphrase file {p}: not UTF-8 text (expected the passphrase on its first "
                             "line)") from None
        if not line:
            raise ValueError(f"passphrase file {p}: the first line is empty; expected the passphrase")
        return key_from_passphrase(line)
    return read_private(p, "passphrase file", "a file whose first line is the passphrase", parse)


def resolve_key(key_file: str | None = None, passphrase: str | None = None,
                passphrase_file: str | None = None) -> bytes | None:
    """The key named by at most one of the three options (None when none is given)."""
    given = [n for n, v in (("--key", key_file), ("--passphrase", passphrase),
                            ("--passphrase-file", passphrase_file)) if v is not None]
    if len(given) > 1:
        raise ValueError(f"{' and '.join(given)}: expected at most one way to name the signing key")
    if key_file is not None:
        return load_key(key_file)
    if passphrase is not None:
        return key_from_passphrase(passphrase)
    if passphrase_file is not None:
        return load_passphrase_file(passphrase_file)
    return None


def add_key_args(parser, key_help: str) -> None:
    """``--key FILE``, ``--passphrase TEXT``, ``--passphrase-file FILE`` on an argparse parser."""
    parser.add_argument("--key", default=None, metavar="FILE", help=key_help)
    parser.add_argument("--passphrase", default=None, metavar="TEXT",
                        help="signing passphrase: key = SHA-256 of it, as MAVProxy `signing key TEXT` (one word there) and ArduPilot")
    parser.add_argument("--passphrase-file", default=None, metavar="FILE",
                        help="file whose first line is the passphrase (mode 0600)")
