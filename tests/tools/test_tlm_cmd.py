"""Scripted end to end through the `adcs` tools: a short mission runs (lockstep, paced to about 10x
real time so the ground has time to talk) with its MAVLink link on 127.0.0.1; the script lists and
sets a parameter, records a tlog while commanding SAFE, sees SAFE in HEARTBEAT and the wheels
switch from torque to speed control in ADCS_WHEELS, and exports the tlog to CSV."""
import csv
import io
import json
import threading
import time

import pytest

from bus.catalogue import default_catalogue
from flightsw.tmtc.keys import write_new_key
from flightsw.tmtc.link import MavlinkLink
from tools import scenario
from tools.commands import cli
from tools.composition.flight_system import build_flight
from tools.ground.station import GroundLink
from tools.composition.plant_system import PlantSystem

QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0}}
SIM_S = 45.0
PACE_S = 0.0004                 # wall seconds of sleep per 5 ms tick until the script is done
WHEEL_SPEED, WHEEL_TORQUE = 2, 3


def adcs(capsys, *argv):
    code = cli.main(list(argv))
    return code, capsys.readouterr().out


@pytest.fixture
def mission(tmp_path, can_bus_options):
    over = {k: dict(v) for k, v in QUIET.items()}
    over["scenario"] = {"duration_s": SIM_S}
    scn = scenario.load("mission", over)
    scn.windows.clear()
    key_file = tmp_path / "link.key"
    key = write_new_key(key_file)
    nodes, app = build_flight(default_catalogue(), scn)
    link = MavlinkLink(app, "udpin:127.0.0.1:0", key)
    nodes.append(link)
    ps = PlantSystem(scn, can_bus_options["interface"], can_bus_options["channel"], flight_nodes=nodes)
    link.host = ps.fsw
    done = threading.Event()
    errors = []

    def pace(tick):
        if not done.is_set():
            time.sleep(PACE_S)

    def run():
        try:
            ps.run(on_tick=pace)
        except BaseException as exc:        # noqa: BLE001
            errors.append(exc)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    yield app, link, key_file, f"udpout:127.0.0.1:{link.port}"
    done.set()
    th.join(60)
    link.close()
    assert not errors


def test_end_to_end_param_command_heartbeat_tlog_csv(mission, tmp_path, capsys):
    app, link, key_file, url = mission
    common = ["--link", url, "--timeout", "5"]
    g = GroundLink(url)
    try:
        hb = g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 1, 20.0)
    finally:
        g.close()
    assert hb is not None, "never reached NOMINAL"

    code, out = adcs(capsys, "param", "list", *common, "--json")
    values = json.loads(out)
    assert code == 0 and len(values) == len(link.param_table) and values["CTRL_WN"] == pytest.approx(0.15)
    code, out = adcs(capsys, "param", "set", "CTRL_WN", "0.2", *common, "--key", str(key_file), "--json")
    assert code == 0 and json.loads(out)["value"] == pytest.approx(0.2)
    code, out = adcs(capsys, "param", "set", "CTRL_WN", "3", *common, "--key", str(key_file), "--json")
    assert code == 1 and "out of range" in json.loads(out)["text"]
    # heartbeat at 50 Hz: a commanded SAFE may last only until the next 1 Hz ADCS cycle when the
    # spacecraft is already detumbled (ModeManager keeps its detumble timer), so sample it finely
    code, out = adcs(capsys, "param", "set", "TM_HB_HZ", "50", *common, "--key", str(key_file))
    assert code == 0
    code, out = adcs(capsys, "param", "get", "CTRL_WN", *common, "--json")
    assert code == 0 and json.loads(out)["value"] == pytest.approx(0.2)
    code, out = adcs(capsys, "cmd", "SET_MODE", "0", *common, "--json")          # no key: refused
    assert code == 1 and "unsigned" in json.loads(out)["text"]

    tlog = tmp_path / "run.tlog"
    rec: dict = {}
    recorder = threading.Thread(target=lambda: rec.update(code=cli.main(
        ["tlm", "record", str(tlog), "--link", url, "--duration", "2.0", "--timeout", "2"])))
    recorder.start()
    time.sleep(0.5)
    code, out = adcs(capsys, "cmd", "SET_MODE", "0", *common, "--key", str(key_file), "--json")
    assert code == 0 and json.loads(out)["result"] == "MAV_RESULT_ACCEPTED"
    recorder.join(10)
    assert rec["code"] == 0
    assert app.params["CTRL_WN"] == pytest.approx(0.2)
    assert any(h[1] == "SAFE" and h[2] == "ground command" for h in app.modes.history)

    capsys.readouterr()
    code, out = adcs(capsys, "tlm", "export", str(tlog), "--csv")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert code == 0 and rows
    hb = [r for r in rows if r["mavpackettype"] == "HEARTBEAT"]
    modes = [int(r["custom_mode"]) for r in hb]
    assert 1 in modes and 0 in modes and modes.index(0) > modes.index(1)
    t_safe = float(hb[modes.index(0)]["timestamp"])
    wheels = [(float(r["timestamp"]), int(r["mode_0"])) for r in rows if r["mavpackettype"] == "ADCS_WHEELS"]
    assert any(m == WHEEL_TORQUE for t, m in wheels if t < t_safe)
    texts = [r["text"] for r in rows if r["mavpackettype"] == "STATUSTEXT"]
    assert any("command SET_MODE: mode SAFE" in t for t in texts)
    # the recording (2 s of wall time at up to 12.5x) spans the next 1 Hz ADCS cycle, which takes the
    # commanded SAFE: an event says so, and from then the wheels are held by speed
    assert any("MODE_CHANGE: mode SAFE" in t for t in texts)
    assert any(m == WHEEL_SPEED for t, m in wheels if t > t_safe)

    code, out = adcs(capsys, "plot", str(tlog), "HEARTBEAT.custom_mode", "ADCS_WHEELS.speed_rpm[0]",
                     "--out", str(tmp_path / "p.png"))
    assert code == 0 and (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    code, out = adcs(capsys, "tlm", "export", str(tlog), "--json", "--type", "ATTITUDE_QUATERNION")
    att = json.loads(out)
    assert att and all(abs(r["q1"] ** 2 + r["q2"] ** 2 + r["q3"] ** 2 + r["q4"] ** 2 - 1) < 1e-5 for r in att)


def test_tlog_opens_in_pymavlink_mavutil(mission, tmp_path):
    """pymavlink's own reader (what mavlogdump uses): standard messages with its default dialect,
    the ADCS ones once the dialect is registered."""
    from pymavlink import mavutil

    from flightsw.tmtc import dialect
    from tools.commands.tlm_cmd import record
    _app, _link, _key, url = mission
    tlog = tmp_path / "x.tlog"
    out = record(url, tlog, 1.0, 5.0)
    assert out["messages"] > 20 and out["lost"] == 0
    types = set()
    f = mavutil.mavlink_connection(str(tlog))
    while (m := f.recv_match()) is not None:
        types.add(m.get_type())
    assert "HEARTBEAT" in types
    dialect.register_with_mavutil()
    f = mavutil.mavlink_connection(str(tlog), dialect="adcs")
    types = set()
    while (m := f.recv_match()) is not None:
        types.add(m.get_type())
    assert {"HEARTBEAT", "ADCS_WHEELS", "ADCS_BUS"} <= types


def test_watch_prints_rows_of_fields(mission, capsys):
    _app, _link, _key, url = mission
    code, out = adcs(capsys, "tlm", "watch", "HEARTBEAT.custom_mode", "ADCS_WHEELS.speed_rpm[2]", "--link", url,
                     "--duration", "1.0", "--period", "0.3", "--json")
    rows = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and len(rows) >= 2
    assert rows[-1]["HEARTBEAT.custom_mode"] in (0, 1) and isinstance(rows[-1]["ADCS_WHEELS.speed_rpm[2]"], float)


def test_sim_with_mavlink_makes_a_private_key_and_reports_the_link(tmp_path, monkeypatch, capsys):
    import os
    import socket
    import stat
    monkeypatch.chdir(tmp_path)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    code = cli.main(["sim", "--duration", "2", "--out", str(tmp_path / "run"), "--mavlink", f"udpin:127.0.0.1:{port}"])
    assert code == 0
    assert stat.S_IMODE(os.stat(tmp_path / "run" / "mavlink.key").st_mode) == 0o600
    pointer = json.loads((tmp_path / "out" / "mavlink-link.json").read_text())
    assert pointer["endpoint"] == f"udpin:127.0.0.1:{port}" and pointer["key"].endswith("mavlink.key")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["mavlink"]["endpoint"] == pointer["endpoint"]
    (tmp_path / "bad.key").write_text("not a key")
    code = cli.main(["sim", "--duration", "1", "--out", str(tmp_path / "r2"), "--mavlink", f"udpin:127.0.0.1:{port}",
                     "--key", str(tmp_path / "bad.key")])
    assert code == 2 and "bad.key: malformed" in capsys.readouterr().err
    assert cli.main(["sim", "--duration", "1", "--out", str(tmp_path / "r3"), "--mavlink", "udpin:10.0.0.1:14560"]) == 2


def test_sim_refuses_a_mavlink_port_in_use_and_keeps_the_pointer(tmp_path, monkeypatch, capsys):
    import socket
    monkeypatch.chdir(tmp_path)
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", 0))                   # the first sim's link, without SO_REUSEADDR
    port = held.getsockname()[1]
    pointer = tmp_path / "out" / "mavlink-link.json"
    pointer.parent.mkdir()
    pointer.write_text('{"endpoint": "udpin:127.0.0.1:%d", "key": "first.key"}\n' % port)
    try:
        code = cli.main(["sim", "--duration", "1", "--out", str(tmp_path / "r"), "--mavlink", f"udpin:127.0.0.1:{port}"])
    finally:
        held.close()
    assert code == 2 and f"port {port} is already in use" in capsys.readouterr().err
    assert json.loads(pointer.read_text())["key"] == "first.key"


def test_sim_with_udpout_sends_to_a_listening_ground_station(tmp_path, monkeypatch):
    """The vehicle-initiated link: a ground station listens, the sim sends (keyed by passphrase)."""
    import hashlib
    import socket

    from flightsw.tmtc import dialect
    from flightsw.tmtc.signing import make_parser
    monkeypatch.chdir(tmp_path)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    gcs.bind(("127.0.0.1", 0))
    port = gcs.getsockname()[1]
    mod = dialect.load()
    rx = make_parser(mod, None, 0, 0, hashlib.sha256(b"abc").digest(), False)   # its session: from now
    try:
        code = cli.main(["sim", "--duration", "3", "--out", str(tmp_path / "r"), "--mavlink",
                         f"udpout:127.0.0.1:{port}", "--passphrase", "abc"])
        gcs.setblocking(False)
        beats = []
        while True:
            try:
                data = gcs.recv(65536)
            except BlockingIOError:
                break
            m = rx.parse_char(data)
            if m is not None and m.get_type() == "HEARTBEAT":
                beats.append((m, rx.auth))
    finally:
        gcs.close()
    assert code == 0 and len(beats) >= 3
    assert all(b.type == mod.MAV_TYPE_SPACECRAFT_ORBITER and auth == "ok" for b, auth in beats)
    assert json.loads((tmp_path / "out" / "mavlink-link.json").read_text()) == {
        "endpoint": f"udpout:127.0.0.1:{port}", "key": None}


def test_dialect_install_and_uninstall_from_the_command_line(tmp_path, monkeypatch, capsys):
    """`adcs tlm dialect --install` writes the module, the XML and our entry of pymavlink's custom
    mode map; `--uninstall` removes exactly those (here into a dialects folder and HOME of the test's own)."""
    from flightsw.tmtc import dialect
    (tmp_path / "dialects" / "v20").mkdir(parents=True)
    monkeypatch.setattr(dialect, "PYMAVLINK_DIALECTS", tmp_path / "dialects")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cli.main(["tlm", "dialect", "--install"]) == 0
    out = capsys.readouterr().out
    mode_map = tmp_path / "home" / ".pymavlink" / "custom_mode_map.json"
    assert str(mode_map) in out and json.loads(mode_map.read_text())["45"]["1"] == "NOMINAL"
    assert sorted(p.name for p in (tmp_path / "dialects" / "v20").iterdir()) == [".adcs-emulator-install.json", "adcs.py",
                                                                            "adcs.xml"]
    assert cli.main(["tlm", "dialect", "--uninstall"]) == 0
    assert "the ADCS entry of" in capsys.readouterr().out
    assert not mode_map.exists() and not list((tmp_path / "dialects" / "v20").iterdir())
