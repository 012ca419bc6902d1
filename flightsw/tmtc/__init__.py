"""The flight software's ground link: MAVLink 2 over UDP on 127.0.0.1 (pymavlink).

pymavlink speaks MAVLink 1 unless ``MAVLINK20`` is set before its first import (docs/reference.md), so
this package sets it before anything below imports pymavlink.

    dialect.py   the ADCS dialect (adcs.xml, includes common.xml), generated with mavgen
    keys.py      signing keys: file format, loading, fresh keys
    endpoint.py  ``udpin:127.0.0.1:PORT`` / ``udpout:127.0.0.1:PORT`` endpoints, loopback only
    signing.py   signature checking (HMAC first, then the replay window) with reasons counted
    link.py      the link itself, a node of the flight host serviced on SYNC: input, dispatch, output
    peers.py     its UDP socket and the ground stations it sends to
    streams.py   the telemetry streams, their rates and schedule
    telemetry.py the telemetry messages built from the application's channels
    param_protocol.py, command_protocol.py   the parameter and command protocols
    statustext.py  events and refusals as STATUSTEXT
    commands.py  the one table of command names <-> MAV_CMD ids, parameter ids, severities
"""
import os

os.environ["MAVLINK20"] = "1"
