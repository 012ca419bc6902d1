"""MAVProxy itself (the `gcs` extra, installed by `make setup`) on the flight link, and pymavlink's
mavlogdump with MAVProxy's default dialect on our tlog.

MAVProxy runs as a user would run it, `mavproxy.py --master ... --dialect adcs`, after `adcs tlm
dialect --install` (here into a copy of pymavlink on PYTHONPATH and a HOME of the test's own, so the
virtual environment and the user's ~/.pymavlink stay untouched), driven through its standard input
like a person typing; its output is read by a thread, every wait is bounded and the process group is
killed at the end. The flight side is the real link in front of the ADCS application, serviced every
5 ms in a thread (no plant: nothing here needs the spacecraft to move)."""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import flightsw.tmtc  # noqa: F401
from flightsw.tmtc import dialect, dialect_install
from flightsw.tmtc.keys import key_from_passphrase
from tools.commands.tlm_cmd import record
from tools.loopback import free_port

try:
    import MAVProxy  # noqa: F401
except ImportError:                                   # pragma: no cover - CI installs it (make setup)
    if os.environ.get("CI"):
        raise
    pytest.skip("MAVProxy is not installed (make setup installs the `gcs` extra)", allow_module_level=True)

PASSPHRASE = "opensesame"        # MAVProxy's `signing key` takes one word (mavproxy_signing.py: args[0])
WAIT_S = 40.0                    # any one MAVProxy answer, on a loaded 2-core machine
MODULES = "link,signing,param,mode,cmdlong"


def wait_for(condition, timeout: float = WAIT_S) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


class MavProxy:
    """One mavproxy.py process, typed into through stdin; ``expect`` waits (bounded) for a regex in
    what it printed since the last match."""

    def __init__(self, master: str, home: Path, site: Path, cwd: Path) -> None:
        env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK_DIALECT", "MDEF", "DISPLAY")}
        env.update(HOME=str(home), PYTHONPATH=str(site), PYTHONUNBUFFERED="1", MAVLINK20="1")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy", "--master", master, "--dialect", "adcs", "--no-state",
             "--source-system", "255", "--default-modules", MODULES],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=cwd, env=env,
            start_new_session=True)
        self.text = ""
        self.pos = 0
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        fd = self.proc.stdout.fileno()
        while True:
            chunk = os.read(fd, 4096)
            with self._cond:
                if not chunk:
                    self.text += "\n<EOF>"
                    self._cond.notify_all()
                    return
                self.text += chunk.decode("utf-8", "replace")
                self._cond.notify_all()

    def expect(self, pattern: str, timeout: float = WAIT_S, anywhere: bool = False) -> re.Match:
        """``anywhere``: for what MAVProxy prints on its own schedule (the parameter fetch it starts
        on connecting), look in everything it printed and leave the position where it is."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                m = rx.search(self.text, 0 if anywhere else self.pos)
                if m:
                    if not anywhere:
                        self.pos = m.end()
                    return m
                left = deadline - time.monotonic()
                if left <= 0 or self.text.endswith("<EOF>"):
                    raise AssertionError(f"MAVProxy did not print /{pattern}/ within {timeout:g} s; it printed:\n"
                                         f"{self.text[-3000:]}")
                self._cond.wait(min(left, 0.5))

    def send(self, line: str) -> None:
        self.proc.stdin.write(line.encode() + b"\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.stdin.close()                 # end of input: MAVProxy stops
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            pass
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)   # its own session: it and anything it started
        self.proc.wait(5)
        self._reader.join(5)
        self.proc.stdout.close()


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A copy of pymavlink on PYTHONPATH with the ADCS dialect installed into it, as `adcs tlm
    dialect --install` does into the environment's own."""
    src = dialect.PYMAVLINK_DIALECTS.parent
    root = tmp_path_factory.mktemp("site")
    shutil.copytree(src, root / "pymavlink", ignore=shutil.ignore_patterns("v10"))
    dialect_install.install(root / "pymavlink" / "dialects")
    return root


@pytest.fixture
def home(tmp_path) -> Path:
    """A HOME with pymavlink's custom mode map as `adcs tlm dialect --install` writes it."""
    h = tmp_path / "home"
    h.mkdir()
    dialect_install.install_mode_map(h)
    return h


@pytest.fixture
def mavproxy(site, home, tmp_path):
    started: list[MavProxy] = []

    def start(master: str) -> MavProxy:
        p = MavProxy(master, home, site, tmp_path)
        started.append(p)
        return p
    yield start
    for p in started:
        p.close()


def test_mavproxy_names_modes_shows_and_sets_a_parameter_signed_and_commands(mavproxy, served_link):
    key = key_from_passphrase(PASSPHRASE)
    with served_link("udpin:127.0.0.1:0", key) as (app, link):
        mp = mavproxy(f"udpout:127.0.0.1:{link.port}")
        # the HEARTBEAT's custom_mode named: the prompt and MAVProxy's own announcement
        mp.expect(r"online system 1")
        mp.expect(r"SAFE> ")
        mp.expect(r"Mode SAFE")
        mp.send("mode")
        mp.expect(r"Available modes:\s+SAFE, NOMINAL, IMAGING, TARGET")
        # the parameter protocol: MAVProxy fetches the whole table, `param show` reads it
        mp.expect(rf"Received {len(link.param_table)} parameters", anywhere=True)
        mp.send("param show CTRL_WN")
        mp.expect(r"CTRL_WN\s+0\.1500000\d*\s")             # REAL32, printed in full
        # unsigned, the command is named and refused; the parameter is not changed
        mp.send("long ADCS_CLEAR_FAULTS")
        mp.expect(r"Got COMMAND_ACK: ADCS_CLEAR_FAULTS: DENIED")
        mp.send("param set CTRL_WN 0.2")
        mp.expect(r"PARAM_SET refused: unsigned")      # our STATUSTEXT; MAVProxy retries 3 times, 1 s apart
        mp.expect(r"Failed to set CTRL_WN to 0\.2 \(invalid returned value 0\.15")
        assert app.params["CTRL_WN"] == pytest.approx(0.15) and link.refused["unsigned"] >= 4
        # MAVProxy's passphrase convention keys the session: the same commands now go through
        mp.send(f"signing key {PASSPHRASE}")
        mp.expect(r"Setup signing key")
        refused = sum(link.refused.values())
        mp.send("param set CTRL_WN 0.2")              # queued, sent from MAVProxy's idle loop; silent on success
        assert wait_for(lambda: app.params["CTRL_WN"] == pytest.approx(0.2)), mp.text[-2000:]
        mp.send("param fetch CTRL_WN")                # PARAM_REQUEST_READ; MAVProxy prints the answer
        mp.expect(r"CTRL_WN = 0\.2000000")
        mp.send("long ADCS_CLEAR_FAULTS")
        mp.expect(r"Got COMMAND_ACK: ADCS_CLEAR_FAULTS: ACCEPTED")
        mp.send("mode NOMINAL")                         # MAV_CMD_DO_SET_MODE with the custom mode
        mp.expect(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED")
        mp.expect(r"NOMINAL> ")
        assert app.params["CTRL_WN"] == pytest.approx(0.2) and app.modes.mode == "NOMINAL"
        assert sum(link.refused.values()) == refused    # nothing signed was refused
        assert link.malformed == {}


def test_vehicle_initiated_link_to_a_listening_mavproxy(mavproxy, served_link):
    """MAVProxy listens (`--master udpin:`, as on 14550); the flight side sends to it."""
    port = free_port(socket.SOCK_DGRAM)
    mp = mavproxy(f"udpin:127.0.0.1:{port}")
    mp.expect(r"Waiting for heartbeat")
    with served_link(f"udpout:127.0.0.1:{port}", key_from_passphrase(PASSPHRASE)) as (app, link):
        mp.expect(r"SAFE> ")
        mp.send(f"signing key {PASSPHRASE}")
        mp.expect(r"Setup signing key")
        mp.send("long ADCS_SET_TARGET -33.9 18.9")
        mp.expect(r"Got COMMAND_ACK: ADCS_SET_TARGET: ACCEPTED")
        assert app.params["TARGET_LAT_DEG"] == pytest.approx(-33.9, abs=1e-4)


def test_mavlogdump_with_mavproxys_default_dialect_reads_our_tlog_without_bad_data(site, tmp_path, served_link):
    """A tlog of `adcs tlm record` with every stream on and the modes requested: mavlogdump (its
    default dialect is ardupilotmega, as MAVProxy's) decodes the standard messages and names ours
    UNKNOWN_<id>; with `--dialect adcs` it decodes them all."""
    tlog = tmp_path / "run.tlog"
    with served_link("udpin:127.0.0.1:0", key_from_passphrase(PASSPHRASE)) as (app, link):
        app.tlm.update({"Q_EST": [0.0, 0.0, 0.0, 1.0], "W_EST": [0.0, 0.0, 0.0]})   # ATTITUDE_QUATERNION's inputs
        out = record(f"udpout:127.0.0.1:{link.port}", tlog, 3.0, 3.0)
    assert {"HEARTBEAT", "ATTITUDE_QUATERNION", "CURRENT_MODE", "ADCS_WHEELS", "ADCS_BUS"} <= set(out["by_type"])
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK_DIALECT", "MDEF")}
    env["MAVLINK20"] = "1"

    def dump(*opts: str, pythonpath: Path | None = None) -> list[str]:
        e = dict(env, **({"PYTHONPATH": str(pythonpath)} if pythonpath else {}))
        r = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", *opts, str(tlog)],
                           capture_output=True, text=True, env=e, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        return [ln.split()[2] for ln in r.stdout.splitlines() if len(ln.split()) > 2]

    types = dump()
    assert len(types) == out["messages"] and "BAD_DATA" not in types
    assert {"HEARTBEAT", "ATTITUDE_QUATERNION"} <= set(types)
    assert {t for t in types if t.startswith("UNKNOWN")} == {f"UNKNOWN_{i}" for i in range(54000, 54005)} | {
        "UNKNOWN_436"}                                   # ours, and CURRENT_MODE (development.xml)
    types = dump("--dialect", "adcs", pythonpath=site)
    assert len(types) == out["messages"] and not [t for t in types if t == "BAD_DATA" or t.startswith("UNKNOWN")]
    assert {"ADCS_WHEELS", "ADCS_TORQUERS", "ADCS_SENSORS", "ADCS_ESTIMATOR", "ADCS_BUS", "CURRENT_MODE"} <= set(types)
