"""The mode names a ground station can show: the standard modes protocol (AVAILABLE_MODES on
MAV_CMD_REQUEST_MESSAGE, CURRENT_MODE streamed and on change), MAV_CMD_DO_SET_MODE as SET_MODE,
and pymavlink's custom mode map that `adcs tlm dialect --install` writes."""
import json
import os
import subprocess
import sys

import pytest

from flightsw.adcs.modes import MODE_IDS
from flightsw.tmtc import dialect, dialect_install
from flightsw.tmtc.command_protocol import MAV_CMD_DO_SET_MODE, MAV_CMD_DO_SET_STANDARD_MODE, MAV_CMD_REQUEST_MESSAGE


def command(c, cmd, *params):
    p = (list(params) + [0.0] * 7)[:7]
    return c.packet(c.mod.MAVLink_command_long_message(1, 1, cmd, 0, *p))


def request_modes(c, index):
    return command(c, MAV_CMD_REQUEST_MESSAGE, c.mod.MAVLINK_MSG_ID_AVAILABLE_MODES, index)


def test_every_mode_named_on_one_request_and_acknowledged_unsigned(env):
    c = env.client(key=None)                       # a telemetry request: no key needed
    msgs = c.exchange(request_modes(c, 0))
    ack = env.of_type(msgs, "COMMAND_ACK")
    assert [(a.command, a.result) for a in ack] == [(MAV_CMD_REQUEST_MESSAGE, c.mod.MAV_RESULT_ACCEPTED)]
    modes = env.of_type(msgs, "AVAILABLE_MODES")
    assert [(m.mode_index, m.number_modes, m.custom_mode, m.mode_name) for m in modes] == [
        (i + 1, 4, i, name) for name, i in MODE_IDS.items()]
    selectable = {m.mode_name for m in modes if not m.properties & c.mod.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE}
    assert selectable == {"SAFE", "NOMINAL"}        # what SET_MODE accepts; the passes come from the schedule
    assert all(m.standard_mode == c.mod.MAV_STANDARD_MODE_NON_STANDARD for m in modes)
    assert env.link.refused == {}


def test_one_mode_at_a_time_as_qgroundcontrol_asks_and_a_bad_index_denied(env):
    c = env.client(key=None)
    names = []
    for index in range(1, 5):
        modes = env.of_type(c.exchange(request_modes(c, index)), "AVAILABLE_MODES")
        assert len(modes) == 1 and modes[0].mode_index == index
        names.append(modes[0].mode_name)
    assert names == list(MODE_IDS)
    msgs = c.exchange(request_modes(c, 5))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_DENIED
    assert not env.of_type(msgs, "AVAILABLE_MODES")
    assert "no mode index 5; expected 0 (all) or 1..4" in "".join(m.text for m in env.of_type(msgs, "STATUSTEXT"))   # chunks of 50


def test_request_message_of_a_stream_and_of_a_message_we_never_send(env):
    c = env.client(key=None)
    msgs = c.exchange(command(c, MAV_CMD_REQUEST_MESSAGE, c.mod.MAVLINK_MSG_ID_ADCS_BUS))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_ACCEPTED and env.of_type(msgs, "ADCS_BUS")
    msgs = c.exchange(command(c, MAV_CMD_REQUEST_MESSAGE, c.mod.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_UNSUPPORTED
    msgs = c.exchange(command(c, MAV_CMD_REQUEST_MESSAGE, c.mod.MAVLINK_MSG_ID_ATTITUDE_QUATERNION))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_TEMPORARILY_REJECTED   # no estimate yet
    assert not env.of_type(msgs, "ATTITUDE_QUATERNION")


def test_current_mode_at_once_on_a_change_and_do_set_mode_needs_a_signature(env):
    ground, stranger = env.client(), env.client(key=None, system_id=77)
    hello = ground.packet(ground.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    first = env.of_type(ground.exchange(hello, ticks=2), "CURRENT_MODE")
    assert [m.custom_mode for m in first] == [MODE_IDS["SAFE"]]       # at once to a new ground station
    flag = ground.mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    msgs = stranger.exchange(command(stranger, MAV_CMD_DO_SET_MODE, flag, MODE_IDS["NOMINAL"]))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == ground.mod.MAV_RESULT_DENIED
    assert env.app.modes.mode == "SAFE" and env.link.refused == {"unsigned": 1}
    msgs = ground.exchange(command(ground, MAV_CMD_DO_SET_MODE, flag, MODE_IDS["NOMINAL"]))
    ack = [a for a in env.of_type(msgs, "COMMAND_ACK") if a.target_system == 255][-1]  # acks reach every peer
    assert (ack.command, ack.result) == (MAV_CMD_DO_SET_MODE, ground.mod.MAV_RESULT_ACCEPTED)
    assert env.app.modes.mode == "NOMINAL"
    cur = env.of_type(msgs, "CURRENT_MODE")                # the 0.5 Hz stream is not due: this is the change
    assert [(m.custom_mode, m.intended_custom_mode) for m in cur] == [(1, 1)]
    hb = env.of_type(ground.exchange(ticks=201), "HEARTBEAT")[-1]
    assert hb.custom_mode == MODE_IDS["NOMINAL"]


@pytest.mark.parametrize("params, text", [
    ((0, 1), "expected MAV_MODE_FLAG_CUSTOM_MODE_ENABLED"),     # a base mode only
    ((1, 2), None),                                             # IMAGING: SET_MODE's range is 0..1
])
def test_do_set_mode_refusals(env, params, text):
    c = env.client()
    msgs = c.exchange(command(c, MAV_CMD_DO_SET_MODE, *params))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_DENIED and env.app.modes.mode == "SAFE"
    if text:
        assert text in "".join(m.text for m in env.of_type(msgs, "STATUSTEXT"))   # chunks of 50


def test_do_set_standard_mode_fails_no_mode_is_standard(env):
    c = env.client()
    msgs = c.exchange(command(c, MAV_CMD_DO_SET_STANDARD_MODE, c.mod.MAV_STANDARD_MODE_SAFE_RECOVERY))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_FAILED and env.app.modes.mode == "SAFE"


def test_current_mode_streams_at_half_a_hertz(env):
    c = env.client()
    msgs = c.exchange(c.packet(c.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)), ticks=2000)   # 10 s of ticks
    assert 5 <= len(env.of_type(msgs, "CURRENT_MODE")) <= 7   # the stream's 5, plus the first at once


def test_the_mode_map_makes_stock_pymavlink_name_our_modes(tmp_path):
    """`~/.pymavlink/custom_mode_map.json` as pymavlink reads it at import: mode_string_v10 and
    mode_mapping_byname (MAVProxy's prompt and `mode NAME`) without any of our code."""
    (tmp_path / ".pymavlink").mkdir()
    (tmp_path / ".pymavlink" / "custom_mode_map.json").write_text(json.dumps({"1": {"99": "THEIRS"}}))
    path = dialect_install.install_mode_map(tmp_path)
    assert json.loads(path.read_text()) == {"1": {"99": "THEIRS"}, "45": {"0": "SAFE", "1": "NOMINAL",
                                                                          "2": "IMAGING", "3": "TARGET"}}
    code = ("from pymavlink import mavutil\n"
            "m = mavutil.mavlink.MAVLink_heartbeat_message(45, 0, 1, 1, 4, 3)\n"
            "print(mavutil.mode_string_v10(m), sorted(mavutil.mode_mapping_byname(45).items()))")
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK_DIALECT"}
    env.update(HOME=str(tmp_path), MAVLINK20="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                         check=True, cwd=tmp_path).stdout
    assert out.split(" ", 1)[0] == "NOMINAL"
    assert "('IMAGING', 2), ('NOMINAL', 1), ('SAFE', 0), ('TARGET', 3)" in out
    assert dialect_install.uninstall_mode_map(tmp_path) == path
    assert json.loads(path.read_text()) == {"1": {"99": "THEIRS"}}       # only ours removed
    assert dialect_install.uninstall_mode_map(tmp_path) is None


def test_a_mode_map_that_is_not_ours_or_not_json(tmp_path):
    path = dialect_install.mode_map_path(tmp_path)
    path.parent.mkdir()
    path.write_text(json.dumps({"45": {"0": "SOMEONE_ELSES"}}))
    assert dialect_install.uninstall_mode_map(tmp_path) is None and path.exists()   # not ours: left alone
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON; expected pymavlink's custom mode map"):
        dialect_install.install_mode_map(tmp_path)
    assert path.read_text() == "{not json"
