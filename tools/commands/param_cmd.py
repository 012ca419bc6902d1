"""`adcs param list|get|set`: the flight software's parameters over the MAVLink link.

Exit status: 0 done, 1 refused (out of range, unknown parameter, unsigned), 2 bad input, 3 no answer
in time.
"""
from __future__ import annotations

import argparse
import json

from tools.commands.parsers import actions, command_parser
from tools.ground.station import EXIT_OK, add_link_args, check_param_id, open_link, print_reply


def register(sub) -> None:
    ps = actions(command_parser(sub, "param", "list, read or set flight parameters over MAVLink", __doc__),
                 "param_command")
    a = ps.add_parser("list", help="every parameter and its value")
    add_link_args(a)
    a.set_defaults(func=run_list)
    a = ps.add_parser("get", help="one parameter")
    a.add_argument("name")
    add_link_args(a)
    a.set_defaults(func=run_get)
    a = ps.add_parser("set", help="set one parameter (signed)")
    a.add_argument("name")
    a.add_argument("value", type=float)
    add_link_args(a)
    a.set_defaults(func=run_set)


def run_list(args: argparse.Namespace) -> int:
    g = open_link(args)
    try:
        values = g.param_list(args.timeout)
    finally:
        g.close()
    if values is None:
        return print_reply(args, None, "PARAM_REQUEST_LIST", g.ignored)
    if args.json:
        print(json.dumps(values, indent=1))
    else:
        for name, value in values.items():
            print(f"{name:<17}{value:.7g}")
    return EXIT_OK


def run_get(args: argparse.Namespace) -> int:
    check_param_id(args.name)
    g = open_link(args)
    try:
        reply = g.param_get(args.name, args.timeout)
    finally:
        g.close()
    return print_reply(args, reply, f"PARAM_REQUEST_READ {args.name}", g.ignored)


def run_set(args: argparse.Namespace) -> int:
    check_param_id(args.name)
    g = open_link(args, need_key=True)
    try:
        reply = g.param_set(args.name, args.value, args.timeout)
    finally:
        g.close()
    return print_reply(args, reply, f"PARAM_SET {args.name}", g.ignored)
