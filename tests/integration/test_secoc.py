"""SecOC on a flying mission (bus/secoc.py): the quiet start flies exactly as with it off; a node
on the bus without the key commands the wheels and the torquer when it is off (the threat model)
and is refused and counted when it is on; the scenario's key is checked by name."""
from __future__ import annotations

import can
import pytest

from bus.catalogue import default_catalogue
from bus.transmitter import Transmitter
from flightsw.wheel.controller import MODE_DUTY
from tools import scenario
from tools.commands.faults_cmd import QUIET
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

CAT = default_catalogue()
KEY_HEX = "5ec0c0de" * 8
SECURED = {CAT[n].frame_id for n in ("RW_CMD_X", "RW_CMD_Y", "RW_CMD_Z", "RW_PWM_X", "RW_PWM_Y", "RW_PWM_Z",
                                     "MTQ_CMD")}
SPOOF_FROM_TICK = 1000            # 5 s: the quiet start is NOMINAL by then
GUESS_TICKS = 200                 # a guessed MAC once a second


class Spoofer:
    """A node that can send on the bus but has no key: from 5 s, every tick, a full-duty RW_CMD_X,
    a full-duty RW_PWM_Y and full MTQ_CMD on-times, each with a valid CRC and its own alive counter,
    and once a second an RW_CMD_Z_AUTH with a guessed MAC (slower than the verifier backs off at:
    tests/integration/test_secoc_links.py floods it)."""

    name = "SPOOFER"

    def __init__(self) -> None:
        self.tx = [(Transmitter(CAT["RW_CMD_X"]), (MODE_DUTY, 1023)), (Transmitter(CAT["RW_PWM_Y"]), (1023, 0)),
                   (Transmitter(CAT["MTQ_CMD"]), (80, 80, 80))]
        self.auth = CAT["RW_CMD_Z_AUTH"]

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        if tick < SPOOF_FROM_TICK:
            return
        for tx, payload in self.tx:
            send(tx.frame(*payload))
        if tick % GUESS_TICKS == 0:
            send(can.Message(arbitration_id=self.auth.frame_id, is_extended_id=False,
                             data=self.auth.pack_c(tick & 0xFF, MODE_DUTY, 1023) + tick.to_bytes(3, "little")))


def run(secoc_on: bool, spoofer: bool, tmp_path=None, seconds: float = 12.0):
    over = {k: dict(v) for k, v in QUIET.items()}
    over["scenario"] = {"duration_s": seconds}
    if secoc_on:
        over["bus"] = {"secoc": True, "secoc_key": KEY_HEX}
    scn = scenario.load("mission", over)
    scn.windows.clear()
    nodes, app = build_flight(CAT, scn)
    log = None if tmp_path is None else tmp_path / f"bus-{secoc_on}-{spoofer}.log"
    ps = PlantSystem(scn, flight_nodes=nodes, log_path=log)
    controllers = {n.axis: n for n in nodes if getattr(n, "name", "").startswith("RWC_")}
    duty_ticks, mtq_full = [], []

    def watch(tick: int) -> None:
        if controllers["X"].mode == MODE_DUTY:
            duty_ticks.append(tick)
        if ps.torquer.applied == (80, 80, 80):
            mtq_full.append(tick)
    if spoofer:
        ps.plant.nodes.append(Spoofer())
    ps.run(on_tick=watch)
    return {"app": app, "ps": ps, "truth": (list(ps.truth.q_bi), list(ps.truth.w_bi_sbc)),
            "modes": [(round(t, 3), m) for t, m, _r in app.modes.history], "duty_ticks": duty_ticks,
            "mtq_full": mtq_full, "pwm_y": ps.wheels["Y"].motor.duty, "log": log,
            "warnings": [e for e in app.events if e.severity in ("WARNING", "ERROR", "FATAL")]}


@pytest.fixture(scope="module")
def clean_off():
    return run(False, False)


@pytest.fixture(scope="module")
def clean_on(tmp_path_factory):
    return run(True, False, tmp_path_factory.mktemp("secoc"))


def test_secoc_on_flies_exactly_like_off(clean_off, clean_on):
    assert clean_on["app"].modes.mode == clean_off["app"].modes.mode == "NOMINAL"
    assert clean_on["modes"] == clean_off["modes"]
    assert not clean_on["warnings"] and not clean_off["warnings"]         # FDIR quiet
    assert clean_on["ps"].rejects() == {"plant": {}, "flightsw": {}, "time_master": {}}
    assert clean_on["truth"] == clean_off["truth"]                        # bit for bit
    ids = {m.arbitration_id for m in can.LogReader(str(clean_on["log"]))}
    assert not ids & SECURED                                              # only the authenticated twins
    assert {i + 0x40 for i in SECURED} <= ids


def test_without_secoc_a_spoofer_commands_the_wheels_and_the_torquer(clean_off):
    """The threat model: frames with a valid CRC from a node without any key are obeyed."""
    spoofed = run(False, True)
    assert spoofed["duty_ticks"] and spoofed["duty_ticks"][0] >= SPOOF_FROM_TICK      # wheel X in duty mode
    assert spoofed["mtq_full"]                                                        # coils at 80 % on-time
    assert spoofed["truth"] != clean_off["truth"]


def test_with_secoc_the_spoofer_is_refused_counted_and_changes_nothing(clean_on):
    spoofed = run(True, True)
    assert not spoofed["duty_ticks"] and not spoofed["mtq_full"]
    assert spoofed["modes"] == clean_on["modes"]
    assert [e.name for e in spoofed["warnings"]] == ["AUTH_FAILED"]       # FDIR reports the forgeries
    assert spoofed["truth"] == clean_on["truth"]                          # flew exactly as without it
    rejects = spoofed["ps"].rejects()
    spoof_ticks = 12 * 200 - SPOOF_FROM_TICK
    # the flight host's wheel controllers refuse RW_CMD_X (plain) and RW_CMD_Z_AUTH (guessed MAC);
    # the plant host's wheel Y refuses RW_PWM_Y and its torquer MTQ_CMD (plain)
    assert rejects["flightsw"]["unauthenticated"] == spoof_ticks
    assert rejects["flightsw"].get("bad_mac", 0) + rejects["flightsw"].get("stale_freshness", 0) == \
        spoof_ticks // GUESS_TICKS
    assert rejects["plant"] == {"unauthenticated": 2 * spoof_ticks}


def _scenario_file(tmp_path, bus: str) -> str:
    """The mission scenario with ``bus`` added to its [bus] table, as a file in ``tmp_path``."""
    text = scenario.resolve("mission").read_text(encoding="utf-8")
    assert "[bus]\n" in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[bus]\n", f"[bus]\n{bus}\n", 1))
    return str(path)


def test_the_scenario_key_is_checked_by_name(tmp_path):
    bad = {"scenario": {"duration_s": 1.0}}
    with pytest.raises(ValueError, match=r"\[bus\]: secoc = true needs exactly one of secoc_key \(hex\) and "
                                         r"secoc_key_file, got neither"):
        scenario.load("mission", dict(bad, bus={"secoc": True}))
    with pytest.raises(ValueError, match="got both"):
        scenario.load("mission", dict(bad, bus={"secoc": True, "secoc_key": KEY_HEX, "secoc_key_file": "k"}))
    with pytest.raises(ValueError, match=r"\[bus\]\.secoc_key: not a key \(6 characters\); expected 32 to 128 hex"):
        scenario.load("mission", dict(bad, bus={"secoc": True, "secoc_key": "abcdef"}))
    with pytest.raises(ValueError, match=r"\[bus\]\.secoc_key_file: .*nope\.key: not found"):
        scenario.load("mission", dict(bad, bus={"secoc": True, "secoc_key_file": str(tmp_path / "nope.key")}))
    with pytest.raises(ValueError, match=r"\[bus\]\.secoc_window: 0 is out of range, expected 1 \.\. 255"):
        scenario.load("mission", dict(bad, bus={"secoc": True, "secoc_key": KEY_HEX, "secoc_window": 0}))
    with pytest.raises(ValueError, match=r'firmware = "c" does not implement SecOC'):
        scenario.load("mission", dict(bad, bus={"secoc": True, "secoc_key": KEY_HEX}, wheel={"firmware": "c"}))
    assert scenario.load("mission", dict(bad, wheel={"firmware": "c"})).secoc is None     # off: no key needed
    key = tmp_path / "keys" / "secoc.key"
    key.parent.mkdir()
    key.write_text(KEY_HEX + "\n")
    key.chmod(0o600)
    path = _scenario_file(tmp_path, 'secoc = true\nsecoc_key_file = "keys/secoc.key"')
    scn = scenario.load(path, bad)
    assert scn.secoc.key == bytes.fromhex(KEY_HEX) and KEY_HEX not in repr(scn.secoc)   # relative to the file


def test_a_bad_key_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    from tools.commands.cli import main
    path = _scenario_file(tmp_path, 'secoc = true\nsecoc_key = "not hex"')
    assert main(["sim", "--scenario", path, "--duration", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[bus].secoc_key: not a key (7 characters)" in err[0]
    path = _scenario_file(tmp_path, f'secoc = true\nsecoc_key = "{KEY_HEX}"')
    assert main(["sim", "--scenario", path, "--duration", "1", "--firmware", "c", "--out", str(tmp_path / "c")]) == 2
    assert 'firmware = "c" does not implement SecOC' in capsys.readouterr().err
