"""The `adcs` command: one entry point, one module per subcommand.

Each subcommand module exports ``register(subparsers)``, which adds its parser and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
"""
from __future__ import annotations

import argparse
import errno
import importlib
import math
import os
import signal
import sys
import threading

from tools.commands.parsers import actions

# subcommand name -> module under tools/
SUBCOMMANDS = {
    "sim": "tools.commands.sim",
    "bus": "tools.commands.bus_cmd",
    "bench": "tools.commands.bench",
    "orbit": "tools.commands.orbit_cmd",
    "jitter": "tools.commands.jitter_cmd",
    "fsw": "tools.commands.fsw_cmd",
    "plant": "tools.commands.plant_cmd",
    "faults": "tools.commands.faults_cmd",
    "tlm": "tools.commands.tlm_cmd",
    "param": "tools.commands.param_cmd",
    "cmd": "tools.commands.command_cmd",
    "plot": "tools.commands.plot_cmd",
    "fuzz": "tools.commands.fuzz_cmd",
    "montecarlo": "tools.commands.montecarlo_cmd",
    "seeds": "tools.commands.seeds_cmd",
}


def finite_positive(text: str) -> float:
    """argparse type: a finite number > 0 (a speed factor, a timeout: every wait is bounded)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; expected a finite number > 0") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number > 0")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer > 0."""
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; expected an integer > 0") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text}: expected an integer > 0")
    return value


def index_list(text: str, limit: int | None = None) -> list[int]:
    """argparse type: integers >= 0 as ``1-10``, ``1,3,7`` or a mix (seeds, run indices); sorted, unique;
    at most ``limit`` of them, counted before any list is made."""
    spans: list[tuple[int, int]] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            a, b = int(lo), int(hi) if hi else int(lo)
            if a < 0 or b < a:
                raise ValueError
            spans.append((a, b))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers >= 0 like 1-10 or 1,3,7") from None
    if limit is not None and sum(b - a + 1 for a, b in spans) > limit:
        raise argparse.ArgumentTypeError(f"{text!r}: more than {limit} runs; expected at most {limit}")
    return sorted({k for a, b in spans for k in range(a, b + 1)})


def port_number(text: str) -> int:
    """argparse type: a TCP port 0..65535 (0: the system picks a free one)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number; expected 0..65535") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text}: expected a port number 0..65535")
    return value


def _os_error(exc: OSError, args: argparse.Namespace) -> str:
    """One line for an operating-system error: what failed, where, and what was expected."""
    where = exc.filename or getattr(args, "out", None)
    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return (f"{what} while writing {where or 'the outputs'}: the outputs there are incomplete; "
                "expected free space on that disk (or another --out)")
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return f"{what}: {where}; expected a writable location"
    return f"{what}" + (f": {where}" if where else "")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="adcs", description="ADCS flight-software emulator: flight code over CAN against a simulated spacecraft.")
    parser.add_argument("--version", action="version", version=f"adcs {_version()}")
    sub = actions(parser, "command", metavar="COMMAND")
    for name, module in SUBCOMMANDS.items():
        importlib.import_module(module).register(sub)
    return parser


def _version() -> str:
    """The installed distribution's version (pyproject.toml), else the source tree's."""
    from importlib import metadata
    try:
        return metadata.version("adcs-emulator")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def _terminate_as_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        # SIGTERM unwinds like Ctrl-C, so every open log is flushed and closed on the way out
        signal.signal(signal.SIGTERM, _terminate_as_interrupt)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, KeyError) as exc:  # bad input: say what, never a traceback
        print(f"adcs {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:    # the reader went away (`| head`): end quietly, as a Unix tool does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # no second error at exit's flush
        return 0
    except OSError as exc:     # a full or read-only disk, a device gone: one line, not a traceback
        print(f"adcs {args.command}: error: {_os_error(exc, args)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"adcs {args.command}: interrupted; the logs written so far are closed and complete",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
