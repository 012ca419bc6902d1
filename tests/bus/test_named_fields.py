"""Fields by name: a reorder of a frame's signals in the DBC moves the positions handlers read, and a
sender whose payload order no longer matches the DBC is refused at construction."""
import pytest

from bus.catalogue import DBC_PATH, Catalogue
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.controller import MODE_SPEED, WheelController


def test_getter_reads_the_named_fields(catalogue):
    spec = catalogue["RW_TLM_X"]
    raw = (123, -45, 2, 8, 3, 77)                     # SPEED, DUTY, MODE, STATUS, COUNTER, REF
    assert spec.field_names == ("SPEED", "DUTY", "MODE", "STATUS", "COUNTER", "REF")
    assert spec.getter("REF", "SPEED")(raw) == (77, 123)
    assert spec.getter("STATUS")(raw) == 8 and spec.index("COUNTER") == 4
    with pytest.raises(KeyError, match="RW_TLM_X has no signal 'SPEEDY'"):
        spec.getter("SPEEDY")
    with pytest.raises(ValueError, match="getter\\(\\) needs at least one signal name"):
        spec.getter()


def _reordered_dbc(tmp_path):
    """bus/adcs.dbc with RW_CMD_X laid out SETPOINT first (bits 0-15), then MODE and COUNTER."""
    text = DBC_PATH.read_text()
    for name, layout in (("MODE", "0|3@1+"), ("COUNTER", "4|4@1+"), ("SETPOINT", "8|16@1-")):
        new = {"MODE": "16|3@1+", "COUNTER": "20|4@1+", "SETPOINT": "0|16@1-"}[name]
        old = f" SG_ {name} : {layout}"
        block_start = text.index("BO_ 529 RW_CMD_X:")
        at = text.index(old, block_start)
        text = text[:at] + f" SG_ {name} : {new}" + text[at + len(old):]
    path = tmp_path / "reordered.dbc"
    path.write_text(text)
    return Catalogue(path)


def test_a_reordered_dbc_moves_the_positions_with_it(tmp_path):
    cat = _reordered_dbc(tmp_path)
    spec = cat["RW_CMD_X"]
    assert spec.field_names[0] == "SETPOINT"            # the reorder took effect
    rwc = WheelController(cat, "X")
    rwc._on_command(spec.unpack(spec.pack_c(1, 600, MODE_SPEED)))
    assert (rwc.mode, rwc.setpoint) == (MODE_SPEED, 600)
    with pytest.raises(ValueError, match="RW_CMD_X: the sender passes MODE, SETPOINT; the DBC's payload is SETPOINT, MODE"):
        WheelDriver(cat, axes=("X",))
