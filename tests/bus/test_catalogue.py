"""The compiled codecs agree with cantools on random frames, both ways."""
from hypothesis import given, settings, strategies as st

from bus.catalogue import BAD_CRC, MAC_BYTES, WRONG_LENGTH, Catalogue
from bus.integrity import frame_crc

import pytest


def _raw_values(spec):
    return st.tuples(*[st.integers(-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.signed
                       else st.integers(0, (1 << s.length) - 1) for s in spec.signals])


@pytest.mark.parametrize("name", [m.name for m in Catalogue().db.messages])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_pack_agrees_with_cantools(catalogue, name, data):
    spec = catalogue[name]
    values = data.draw(_raw_values(spec))
    ours = spec.pack(*values)
    message = catalogue.db.get_message_by_name(name)
    raw = dict(zip(spec.field_names, values))
    if spec.has_crc:
        raw["CRC"] = frame_crc(spec.frame_id, ours[:-1])
    if spec.has_mac:              # pack gives what precedes the MAC; bus/secoc.py appends it
        mac = data.draw(st.binary(min_size=MAC_BYTES, max_size=MAC_BYTES))
        raw["MAC"] = int.from_bytes(mac, "little")
        ours += mac
    theirs = message.encode(raw, scaling=False, strict=False)
    assert ours == theirs
    decoded = message.decode(ours, scaling=False, decode_choices=False)
    assert tuple(decoded[n] for n in spec.field_names) == spec.unpack(ours) == values


@pytest.mark.parametrize("name", [m.name for m in Catalogue().db.messages])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_unpack_agrees_with_cantools_on_random_bytes(catalogue, name, data):
    spec = catalogue[name]
    payload = data.draw(st.binary(min_size=spec.length, max_size=spec.length))
    theirs = catalogue.db.get_message_by_name(name).decode(payload, scaling=False, decode_choices=False)
    assert spec.unpack(payload) == tuple(theirs[n] for n in spec.field_names)
    result = spec.decode(payload)
    if spec.has_crc and payload[-1] != frame_crc(spec.frame_id, payload[:-1]):
        assert result == BAD_CRC
    else:
        assert result == spec.unpack(payload)


def test_decode_refuses_wrong_length(catalogue):
    spec = catalogue["RW_ENC_X"]
    assert spec.decode(spec.pack(1, 1, 1)[:-1]) == WRONG_LENGTH
    assert spec.decode(spec.pack(1, 1, 1) + b"\x00") == WRONG_LENGTH


def test_pack_c_puts_the_counter_in_its_place(catalogue):
    spec = catalogue["RW_TLM_X"]      # counter is the 5th signal
    assert spec.pack_c(7, -2000, 500, 2, 3, 1999) == spec.pack(-2000, 500, 2, 3, 7, 1999)


def test_a_signal_by_name_carries_the_dbc_scale(catalogue):
    speed = catalogue["RW_TLM_X"].signal("SPEED")
    dbc = catalogue.db.get_message_by_name("RW_TLM_X").get_signal_by_name("SPEED")
    assert (speed.name, speed.start, speed.length, speed.scale, speed.unit) == ("SPEED", dbc.start, dbc.length,
                                                                                dbc.scale, dbc.unit)
    with pytest.raises(KeyError, match="RW_TLM_X has no signal 'CRC'"):
        catalogue["RW_TLM_X"].signal("CRC")


def test_ids_follow_function_code_plus_node(catalogue):
    from bus import nodes as n
    assert catalogue["SYNC"].frame_id == n.SYNC_ID == 0x080
    for a in n.AXES:
        assert catalogue[f"RW_ENC_{a}"].frame_id == n.FC_ENCODER + n.RW_NODES[a]
        assert catalogue[f"RW_PWM_{a}"].frame_id == n.FC_PWM + n.RW_NODES[a]
        assert catalogue[f"RW_CMD_{a}"].frame_id == n.FC_WHEEL_CMD + n.RWC_NODES[a]
        assert catalogue[f"RW_TLM_{a}"].frame_id == n.FC_WHEEL_TLM + n.RWC_NODES[a]
        assert catalogue[f"HB_RWC_{a}"].frame_id == n.FC_HEARTBEAT + n.RWC_NODES[a]
    for name, node in (("MAG", n.MAG), ("CSS", n.CSS), ("FSS", n.FSS), ("STR", n.STR), ("MTQ", n.MTQ)):
        assert catalogue[f"HB_{name}"].frame_id == n.FC_HEARTBEAT + node
    # no heartbeat for the OBC (its liveness is its commands) nor the plant host (SYNC)
    assert "HB_OBC" not in catalogue.by_name and "HB_PLANT" not in catalogue.by_name
    assert catalogue["MAG_DATA"].frame_id == n.FC_SENSOR_1 + n.MAG
    assert catalogue["STR_STAR2"].frame_id == n.FC_SENSOR_2 + n.STR
    assert catalogue["STR_STAR3"].frame_id == n.FC_SENSOR_3 + n.STR
    assert catalogue["MTQ_CMD"].frame_id == n.FC_WHEEL_CMD + n.MTQ
    assert catalogue["TICK_DONE_OBC"].frame_id == n.FC_TICK_DONE + n.OBC
    assert catalogue["TICK_DONE_PLANT"].frame_id == n.FC_TICK_DONE + n.PLANT
    # the 5 ms encoder frames win arbitration over commands, telemetry and heartbeats
    assert max(catalogue[f"RW_ENC_{a}"].frame_id for a in "XYZ") < min(
        catalogue[n].frame_id for n in catalogue.by_name if n.startswith(("RW_PWM", "RW_CMD", "RW_TLM", "HB_")))


def test_a_dbc_breaking_the_layout_rules_is_refused(tmp_path):
    from bus.catalogue import DBC_PATH
    text = DBC_PATH.read_text().replace("BO_ 289 RW_ENC_X: 4 RW_X", "BO_ 289 RW_ENC_X: 5 RW_X")
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    with pytest.raises(ValueError, match="CRC must be the 8-bit last byte"):
        Catalogue(bad)


def test_authenticated_twins_sit_behind_their_plain_frame(catalogue):
    """Every secured frame's twin is at its id + 0x40: the same function code, so it arbitrates just
    behind the plain frames of that code and ahead of the next code's (bus/secoc.py)."""
    from bus import nodes as n
    from bus.secoc import SECOC_ID_OFFSET, secured_spec
    twins = {name: secured_spec(catalogue, catalogue[name]) for name in catalogue.by_name}
    secured = sorted(name for name, twin in twins.items() if twin is not None)
    assert secured == sorted([*(f"RW_CMD_{a}" for a in n.AXES), *(f"RW_PWM_{a}" for a in n.AXES), "MTQ_CMD"])
    for name in secured:
        plain, twin = catalogue[name], twins[name]
        assert twin.frame_id == plain.frame_id + SECOC_ID_OFFSET and twin.has_mac and not twin.has_crc
        assert (plain.frame_id & ~0x7F) == (twin.frame_id & ~0x7F)          # same function code
        # payload, then 1 freshness byte and 3 MAC bytes in place of the counter and the CRC
        assert (plain.length, twin.length) == {"RW_PWM": (3, 6), "RW_CMD": (4, 7), "MTQ_CMD": (5, 7)}[name[:6] if
                                                                                            name[:3] == "RW_" else name]
        with pytest.raises(TypeError, match="authenticated"):
            from bus.transmitter import Transmitter
            Transmitter(twin).frame(*([0] * len(twin.payload_names)))


def test_a_twin_that_does_not_match_its_plain_frame_is_refused(tmp_path):
    from bus.catalogue import DBC_PATH
    from bus.secoc import secured_spec
    text = DBC_PATH.read_text().replace("BO_ 593 RW_CMD_X_AUTH: 7 OBC\n SG_ MODE : 0|3@1+",
                                        "BO_ 593 RW_CMD_X_AUTH: 7 OBC\n SG_ MODE : 0|2@1+")
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    cat = Catalogue(bad)
    with pytest.raises(ValueError, match="RW_CMD_X_AUTH: its payload signals must be RW_CMD_X's"):
        secured_spec(cat, cat["RW_CMD_X"])
    text = DBC_PATH.read_text().replace(" SG_ MAC : 32|24@1+ (1,0) [0|16777215] \"\" MTQ",
                                        " SG_ MAC : 32|16@1+ (1,0) [0|65535] \"\" MTQ")
    bad.write_text(text)
    with pytest.raises(ValueError, match="MAC must be the unsigned 24-bit last three bytes"):
        Catalogue(bad)


def test_missing_dbc_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="expected a DBC file"):
        Catalogue(tmp_path / "none.dbc")
