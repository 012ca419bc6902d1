"""The link's naming tables: the one place where our names meet MAVLink's numbers.

Commands (COMMAND_LONG.command) are the dialect's own MAV_CMD entries, ``MAV_CMD_ADCS_<NAME>`` in
adcs.xml (read from there, so the XML is the one source; 35000-35004, a range no dialect shipped by
pymavlink uses); the arguments are param1..:

    MAV_CMD  name           params
    35000    SET_MODE       1: mode (0 SAFE, 1 NOMINAL)
    35001    CLEAR_FAULTS   -
    35002    SET_TARGET     1: lat_deg, 2: lon_deg
    35003    WHEEL_TEST     1: axis (0 X, 1 Y, 2 Z), 2: rpm        (allowed in SAFE only)
    35004    TORQUER_TEST   1: axis (0 X, 1 Y, 2 Z), 2: counts of 10 ms, -80..80 (SAFE only)
    511      MAV_CMD_SET_MESSAGE_INTERVAL (standard; handled by the link: 1: message id, 2: interval us,
             0 = default rate, -1 = off)

Parameters: MAVLink parameter ids have at most 16 characters; the names longer than that have a
short id here (every other name is its own id). A parameter added to an application with a long
name and no entry here is a construction error of the link, not a silent truncation.

Event severities map onto MAV_SEVERITY as below.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

COMMAND_PREFIX = "MAV_CMD_ADCS_"


def _dialect_commands() -> dict[str, int]:
    """Our command name -> MAV_CMD value, from the MAV_CMD entries of adcs.xml."""
    root = ET.parse(Path(__file__).with_name("adcs.xml")).getroot()
    return {e.get("name")[len(COMMAND_PREFIX):]: int(e.get("value"))
            for enum in root.iter("enum") if enum.get("name") == "MAV_CMD"
            for e in enum.iter("entry") if e.get("name", "").startswith(COMMAND_PREFIX)}


COMMAND_IDS = _dialect_commands()
COMMAND_NAMES = {v: k for k, v in COMMAND_IDS.items()}
MAV_CMD_SET_MESSAGE_INTERVAL = 511

PARAM_ID_MAX = 16
PARAM_SHORT_IDS = {
    "CTRL_MAX_RATE_DEG_S": "CTRL_MAXRATE_DEG",
    "ECLIPSE_MARGIN_DEG": "ECLIPSE_MARG_DEG",
    "DETUMBLE_RATE_DEG_S": "DETUMBLE_RATE",
    "CONVERGED_SIGMA_DEG": "CONV_SIGMA_DEG",
    "EKF_RATE_NOISE_POINTING": "EKF_RNOISE_POINT",
    "WHEEL_TORQUE_MODE": "WHEEL_TRQ_MODE",
}

# our severity -> MAV_SEVERITY (common.xml: 2 CRITICAL, 3 ERROR, 4 WARNING, 6 INFO, 7 DEBUG)
SEVERITY = {"DEBUG": 7, "INFO": 6, "WARNING": 4, "ERROR": 3, "FATAL": 2}
SEVERITY_NAMES = {7: "DEBUG", 6: "INFO", 5: "NOTICE", 4: "WARNING", 3: "ERROR", 2: "CRITICAL", 1: "ALERT",
                  0: "EMERGENCY"}


def param_id(name: str) -> str:
    pid = PARAM_SHORT_IDS.get(name, name)
    if len(pid) > PARAM_ID_MAX:
        raise ValueError(f"parameter {name}: longer than {PARAM_ID_MAX} characters and no short id in "
                         "flightsw/tmtc/commands.py PARAM_SHORT_IDS")
    return pid
