"""The `adcs` command: one entry point, one module per subcommand.

Each subcommand module exports ``register(subparsers)``, which adds its parser and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

# subcommand name -> module under tools/
SUBCOMMANDS = {
    "sim": "tools.sim",
    "bus": "tools.bus_cmd",
    "bench": "tools.bench",
    "orbit": "tools.orbit_cmd",
    "jitter": "tools.jitter_cmd",
    "fsw": "tools.fsw_cmd",
    "plant": "tools.plant_cmd",
    "faults": "tools.faults_cmd",
    "tlm": "tools.tlm_cmd",
    "param": "tools.param_cmd",
    "cmd": "tools.command_cmd",
    "plot": "tools.plot_cmd",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="adcs", description="ADCS flight-software emulator: flight code over CAN against a simulated spacecraft.")
    parser.add_argument("--version", action="version", version=f"adcs {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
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
    except KeyboardInterrupt:
        print(f"adcs {args.command}: interrupted; the logs written so far are closed and complete",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
