"""SET_MODE 1 refused on the link while the latest cycle's estimate says the spacecraft tumbles:
COMMAND_ACK DENIED and the reason as STATUSTEXT; accepted once the rate is below the threshold."""
import math

import numpy as np

from flightsw.adcs.stages.records import ModeDecision
from flightsw.tmtc.commands import COMMAND_IDS


def set_mode(c, mode):
    return c.packet(c.mod.MAVLink_command_long_message(1, 1, COMMAND_IDS["SET_MODE"], 0, mode, 0, 0, 0, 0, 0, 0))


def latest_rate(env, deg_s):
    """What a 1 Hz cycle leaves: its decision, with the |w_BO| estimate."""
    env.app.mode_stage.last = ModeDecision("SAFE", np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), math.radians(deg_s),
                                           False)


def test_set_mode_nominal_while_tumbling_is_denied_with_the_reason(env):
    c = env.client()
    latest_rate(env, 3.0)
    msgs = c.exchange(set_mode(c, 1))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_DENIED
    text = "".join(m.text for m in env.of_type(msgs, "STATUSTEXT"))
    assert "SET_MODE: refused: still tumbling: |w_BO| 3.00 deg/s" in text and env.app.modes.mode == "SAFE"
    latest_rate(env, 0.2)
    msgs = c.exchange(set_mode(c, 1))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_ACCEPTED and env.app.modes.mode == "NOMINAL"
