"""`adcs cmd NAME [ARGS...]`: send a flight command (COMMAND_LONG, signed) and wait for its
COMMAND_ACK; the reason of a refusal comes from the flight software's STATUSTEXT.

Commands are the dialect's MAV_CMD_ADCS_* entries (adcs.xml, 35000-35004; flightsw/tmtc/commands.py):
SET_MODE 0|1, CLEAR_FAULTS, SET_TARGET LAT LON, WHEEL_TEST AXIS RPM, TORQUER_TEST AXIS COUNTS; a
number 0..65535 sends that MAV_CMD id, e.g. 511 MSG_ID US (SET_MESSAGE_INTERVAL).
Exit status: 0 accepted, 1 refused, 2 bad input, 3 no answer in time.
"""
from __future__ import annotations

import argparse

from tools.commands.parsers import command_parser
from tools.ground.station import add_link_args, command_id, open_link, print_reply


def register(sub) -> None:
    p = command_parser(sub, "cmd", "send a flight command over MAVLink", __doc__)
    p.add_argument("name", help="command name (SET_MODE, CLEAR_FAULTS, SET_TARGET, WHEEL_TEST, TORQUER_TEST) or MAV_CMD id")
    p.add_argument("args", nargs="*", type=float, help="arguments (param1..param7)")
    add_link_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    command_id(args.name, tuple(args.args))
    g = open_link(args, need_key=True)
    try:
        reply = g.command(args.name, tuple(args.args), args.timeout)
    finally:
        g.close()
    return print_reply(args, reply, f"command {args.name}", g.ignored)
