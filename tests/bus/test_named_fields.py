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


def _tick_second_dbc(tmp_path):
    """bus/adcs.dbc with a spare byte before TICK in SYNC and TICK_DONE_OBC: TICK is field 1, not 0."""
    text = DBC_PATH.read_text()
    for head in ("BO_ 128 SYNC: 5 TIME", "BO_ 1921 TICK_DONE_OBC: 5 OBC"):
        at = text.index(head)
        end = text.index("\n\n", at)
        block = text[at:end].replace(": 5 ", ": 6 ").replace("TICK : 0|32@1+", "TICK : 8|32@1+")
        block = block.replace("CRC : 32|8@1+", "CRC : 40|8@1+")
        receivers = block.split('"tick" ')[1].split("\n")[0]
        block = block.replace("\n SG_ TICK", f'\n SG_ SPARE : 0|8@1+ (1,0) [0|255] "" {receivers}\n SG_ TICK', 1)
        text = text[:at] + block + text[end:]
    path = tmp_path / "tick_second.dbc"
    path.write_text(text)
    return Catalogue(path)


class _QueueBus:
    """Sends nowhere; receives from ``queue``."""

    def __init__(self):
        self.queue = []

    def send(self, msg):
        pass

    def recv(self, timeout=None):
        return self.queue.pop(0) if self.queue else None


def test_sync_and_tick_done_are_read_by_name(tmp_path):
    """bus/host.py and bus/clock.py take TICK by name: with a field before it they still read it."""
    from bus.clock import TimeMaster
    from bus.host import NodeHost
    cat = _tick_second_dbc(tmp_path)
    assert cat["SYNC"].field_names == ("SPARE", "TICK") and cat["TICK_DONE_OBC"].index("TICK") == 1
    bus = _QueueBus()
    host = NodeHost(bus, cat, [])
    host.handle(cat["SYNC"].message(9, 41))
    assert host.tick == 41
    master = TimeMaster(bus, cat, ["TICK_DONE_OBC"])
    master.tick = 41
    bus.queue = [cat["TICK_DONE_OBC"].message(200, 41)]
    master.collect()
    assert master._done[cat["TICK_DONE_OBC"].frame_id] == 41 and not master.rejects


def _heartbeat_with_spare_dbc(tmp_path):
    """bus/adcs.dbc with a SPARE signal after STATE and COUNTER in every HB_* frame."""
    text = DBC_PATH.read_text()
    out, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        out.append(line)
        if line.startswith(" SG_ COUNTER : 8|4@1+") and lines[i - 2].startswith("BO_ ") and " HB_" in lines[i - 2]:
            out.append(' SG_ SPARE : 12|4@1+ (1,0) [0|15] "" OBC')
    path = tmp_path / "hb_spare.dbc"
    path.write_text("\n".join(out) + "\n")
    return Catalogue(path)


def _heartbeat_senders():
    import numpy as np
    from plant.devices.css import CssNode, CssParams
    from plant.devices.fss import FssNode, FssParams
    from plant.devices.magnetometer import MagnetometerNode, MagnetometerParams
    from plant.devices.star_tracker import StarTrackerNode, StarTrackerParams
    from plant.devices.torquer import TorquerNode, TorquerParams
    from plant.devices.wheel import WheelNode, WheelParams
    rng = np.random.default_rng(0)
    return {
        "RWC_X": lambda cat: WheelController(cat, "X"),
        "RW_X": lambda cat: WheelNode(cat, "X", WheelParams()),
        "MTQ": lambda cat: TorquerNode(cat, TorquerParams()),
        "MAG": lambda cat: MagnetometerNode(cat, MagnetometerParams(), None, rng, 20),
        "CSS": lambda cat: CssNode(cat, CssParams(), None, rng, 20),
        "FSS": lambda cat: FssNode(cat, FssParams(), None, rng, 20),
        "STR": lambda cat: StarTrackerNode(cat, StarTrackerParams(), None, rng, 200),
    }


@pytest.mark.parametrize("node", sorted(_heartbeat_senders()))
def test_a_heartbeat_whose_payload_is_not_state_alone_is_refused(catalogue, tmp_path, node):
    make = _heartbeat_senders()[node]
    make(catalogue)                                     # the real DBC: built
    cat = _heartbeat_with_spare_dbc(tmp_path)
    assert cat[f"HB_{node}"].payload_names == ("STATE", "SPARE")
    with pytest.raises(ValueError, match=f"HB_{node}: the sender passes STATE; the DBC's payload is STATE, SPARE"):
        make(cat)
