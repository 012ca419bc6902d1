"""The OBC wheel driver: RW_TLM read with the DBC's scales (no literal of its own), RW_CMD sent."""
from __future__ import annotations

import pytest

from bus.catalogue import DBC_PATH, Catalogue
from bus.nodes import AXES
from flightsw.drivers.wheel import WheelDriver



def test_the_driver_reads_speed_and_reference_with_the_dbc_scales(catalogue):
    drv = WheelDriver(catalogue)
    for a in AXES:
        spec = catalogue[f"RW_TLM_{a}"]
        tlm = drv.telemetry[a]
        assert tlm.speed_lsb_rpm == spec.signal("SPEED").scale
        assert tlm.ref_lsb_rpm == spec.signal("REF").scale
    drv.tick = 37
    speed_raw, ref_raw = -123457, 2001
    drv.subscriptions()["RW_TLM_Y"](catalogue["RW_TLM_Y"].unpack(
        catalogue["RW_TLM_Y"].pack(speed_raw, -511, 2, 5, 9, ref_raw)))
    tlm = drv.telemetry["Y"]
    assert (tlm.speed_raw, tlm.duty, tlm.mode, tlm.status, tlm.ref_raw, tlm.tick) == (speed_raw, -511, 2, 5, ref_raw, 37)
    assert tlm.speed_rpm == speed_raw * catalogue["RW_TLM_Y"].signal("SPEED").scale
    assert tlm.ref_rpm == ref_raw * 0.5 == 1000.5
    assert tlm.duty_fraction == pytest.approx(-511 / 1023)
    assert drv.telemetry["X"].tick == -1                     # untouched


def _dbc_with(tmp_path, old: str, new: str) -> Catalogue:
    text = DBC_PATH.read_text()
    assert text.count(old) == 3                              # the X, Y and Z frames
    path = tmp_path / "changed.dbc"
    path.write_text(text.replace(old, new))
    return Catalogue(path)


def test_the_scale_is_the_dbcs_not_the_drivers(catalogue, tmp_path):
    """Change the SPEED scale in the DBC and the driver follows it."""
    speed = catalogue["RW_TLM_X"].signal("SPEED")
    old = f"SG_ SPEED : 0|{speed.length}@1- ({speed.scale!r},0)"
    assert old in DBC_PATH.read_text()
    changed = _dbc_with(tmp_path, old, f"SG_ SPEED : 0|{speed.length}@1- (0.001,0)")
    drv = WheelDriver(changed, axes=("X",))
    drv.subscriptions()["RW_TLM_X"]((250000, 0, 0, 0, 1, 0))
    assert drv.telemetry["X"].speed_rpm == pytest.approx(250.0)


def test_a_speed_not_in_rpm_is_refused(catalogue, tmp_path):
    text = DBC_PATH.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith(" SG_ SPEED") and "OBC" in ln)
    changed = _dbc_with(tmp_path, line, line.replace('"rpm"', '"rad/s"'))
    with pytest.raises(ValueError, match="RW_TLM_X.SPEED: 'rad/s'"):
        WheelDriver(changed)


def test_commands_go_out_every_100_ms_in_raw_units(catalogue):
    drv = WheelDriver(catalogue)
    drv.set("X", "speed", 1000.5)
    drv.set("Z", "duty", -0.5)
    sent = []
    for tick in range(40):
        drv.on_sync(tick, sent.append)
    cmd = {m.arbitration_id: catalogue.by_id[m.arbitration_id].unpack(bytes(m.data)) for m in sent}
    assert len(sent) == 6                                    # ticks 19 and 39, three wheels
    assert cmd[catalogue["RW_CMD_X"].frame_id][::2] == (2, 2001)
    assert cmd[catalogue["RW_CMD_Z"].frame_id][::2] == (1, round(-0.5 * 1023))
    assert not drv.stale("Y")
    drv.on_sync(61, sent.append)                             # 62 ticks since "tick -1": stale
    assert drv.stale("Y")
