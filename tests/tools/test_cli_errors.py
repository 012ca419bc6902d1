"""Bad input on the command line, in files and in the machine: one line naming what was wrong and
what was expected, exit 2, never a traceback (issue 13, "CLI: 16 kinds of traceback").

One row per reproducer: the arguments (``{tmp}`` is a fresh folder), a setup that prepares the
files or the machine, and a text the last line of stderr must contain.
"""
from __future__ import annotations

import os
import socket
import subprocess
from pathlib import Path

import pytest

from tools import scenario
from tools.analysis import outdir
from tools.commands.cli import main
from tools.loopback import free_port

WHEEL = ["sim", "--scenario", "wheel-step", "--duration", "1"]


def _read_only_dir(tmp: Path, request) -> Path:
    """A folder this process cannot write: a read-only tmpfs as root, else a mode 0555 folder."""
    ro = tmp / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
        request.addfinalizer(lambda: ro.chmod(0o755))
        return ro
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)], capture_output=True)
    if done.returncode != 0:
        pytest.skip("root without mount: no read-only folder to test with")
    request.addfinalizer(lambda: subprocess.run(["umount", str(ro)], capture_output=True))
    return ro


def _setup_files(tmp: Path, request) -> None:
    (tmp / "a-file").write_text("x")
    (tmp / "garbage.blf").write_bytes(b"\x01\x02\x03")
    (tmp / "binary.toml").write_bytes(b"\x00\x9f\xff\xfe[scenario]\n")
    text = (scenario.SCENARIO_DIR / "mission.toml").read_text()
    (tmp / "bad-date.toml").write_text(text.replace("[world]\n", '[world]\nstart_utc = "not a date"\n', 1))
    (tmp / "good.log").write_text("(0.000000) can0 080#0000000000\n(0.005000) can0 080#0100000000\n")
    (tmp / "bad.log").write_text("(0.000000) can0 080#0000000000\n\n(0.005000) can0 08G#00\n")
    (tmp / "nope.toml").write_text('[[fault]]\nname = "silent nobody"\nkind = "silence"\nnode = "NOPE"\n'
                                   "at_s = 1.0\n")
    full = tmp / "full"
    full.mkdir()
    (full / "bus.log.gz").symlink_to("/dev/full")       # every write there: ENOSPC, as on a full disk


def _port_in_use(tmp: Path, request) -> None:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    request.addfinalizer(s.close)
    (tmp / "port").write_text(str(s.getsockname()[1]))


def _locked(tmp: Path, request) -> None:
    held = outdir.claim(tmp / "busy")               # another run owns the folder
    request.addfinalizer(held.release)


def _no_server(tmp: Path, request) -> None:
    (tmp / "port").write_text(str(free_port()))


CASES = [
    # (id, argv, setup, expected text in the last line of stderr)
    ("unknown interface", [*WHEEL, "--interface", "nosuch", "--out", "{tmp}/o"], None,
     "interface 'nosuch' is not a python-can interface; expected one of"),
    ("socketcan without the device", [*WHEEL, "--interface", "socketcan", "--channel", "nosuch0",
                                      "--out", "{tmp}/o"], None, "channel nosuch0: cannot open"),
    ("socketcand on sim without host/port", [*WHEEL, "--interface", "socketcand", "--channel", "can0",
                                             "--out", "{tmp}/o"], None, "needs a server host and port"),
    ("--out an existing file", [*WHEEL, "--out", "{tmp}/a-file"], _setup_files, "is a file; expected a folder"),
    ("--out a read-only folder", [*WHEEL, "--out", "{tmp}/ro/run"], _read_only_dir,
     "cannot write there"),
    ("--out a full disk", [*WHEEL, "--out", "{tmp}/full"], _setup_files,
     "No space left on device while writing"),
    ("bus decode of a 3-byte .blf", ["bus", "decode", "{tmp}/garbage.blf"], _setup_files,
     "garbage.blf: not a readable .blf log"),
    ("bus stats --bitrate 0", ["bus", "stats", "{tmp}/good.log", "--bitrate", "0"], _setup_files,
     "--bitrate: 0: expected an integer > 0"),
    ("bus stats --bitrate -5", ["bus", "stats", "{tmp}/good.log", "--bitrate", "-5"], _setup_files,
     "--bitrate: -5: expected an integer > 0"),
    ("bus hub on a port in use", ["bus", "hub", "--quiet", "--port", "{port}"], _port_in_use,
     "cannot listen on 127.0.0.1:"),
    ("fsw without a hub", ["fsw", "--duration", "1", "--interface", "socketcand", "--port", "{port}"],
     _no_server, "no server at 127.0.0.1:"),
    ("plant without a hub", ["plant", "--duration", "1", "--interface", "socketcand", "--port", "{port}"],
     _no_server, "no server at 127.0.0.1:"),
    ("--start-timeout inf", ["fsw", "--start-timeout", "inf"], None, "--start-timeout: inf: expected a finite"),
    ("--mavlink on a wheel-step run", [*WHEEL, "--mavlink", "udpin:127.0.0.1:14599", "--out", "{tmp}/o"], None,
     "expected a scenario of kind mission"),
    ("--speed inf", [*WHEEL, "--realtime", "--speed", "inf", "--out", "{tmp}/o"], None,
     "--speed: inf: expected a finite number > 0"),
    ("--speed without --realtime", [*WHEEL, "--speed", "3", "--out", "{tmp}/o"], None,
     "has no effect without --realtime"),
    ("campaign with node NOPE", ["faults", "--quick", "--campaign", "{tmp}/nope.toml", "--out", "{tmp}/f"],
     _setup_files, "node 'NOPE' is not a node of the run; expected one of"),
    ("binary TOML", ["sim", "--scenario", "{tmp}/binary.toml", "--out", "{tmp}/o"], _setup_files,
     "binary.toml: not a text file"),
    ("start_utc not a date", ["sim", "--scenario", "{tmp}/bad-date.toml", "--out", "{tmp}/o"], _setup_files,
     "bad-date.toml [world].start_utc: 'not a date' is not an ISO 8601 date-time"),
    ("malformed candump line", ["bus", "decode", "{tmp}/bad.log"], _setup_files,
     "bad.log:3: malformed candump line '(0.005000) can0 08G#00'"),
    ("two runs into one --out", [*WHEEL, "--out", "{tmp}/busy"], _locked, "in use by another run (pid"),
]


@pytest.mark.parametrize("argv, setup, expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(argv, setup, expected, tmp_path, request, capsys, monkeypatch):
    monkeypatch.setattr("bus.transport.CONNECT_TIMEOUT_S", 0.2, raising=False)
    if setup is not None:
        setup(tmp_path, request)
    port = (tmp_path / "port").read_text() if (tmp_path / "port").exists() else ""
    argv = [a.format(tmp=tmp_path, port=port) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:             # argparse's own refusals: usage, then one error line
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("adcs ") and expected in last, err


def test_a_full_disk_is_not_claimed_as_a_finished_run(tmp_path, request, capsys):
    _setup_files(tmp_path, request)
    assert main([*WHEEL, "--out", str(tmp_path / "full")]) == 2
    assert not (tmp_path / "full" / "summary.json").exists()
    assert "results in" not in capsys.readouterr().out


def test_the_output_lock_is_released_after_a_run(tmp_path):
    with outdir.claim(tmp_path / "o"):
        pass
    with outdir.claim(tmp_path / "o") as again:       # free again: the next run may have it
        assert (tmp_path / "o" / outdir.LOCK_NAME).read_text().strip() == str(os.getpid())
        assert again.path == tmp_path / "o"


def test_a_second_process_is_refused_while_the_first_owns_the_folder(tmp_path):
    import sys
    with outdir.claim(tmp_path / "o"):
        done = subprocess.run([sys.executable, "-m", "tools.commands.cli", *WHEEL, "--out", str(tmp_path / "o")],
                              capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and f"pid {os.getpid()}" in done.stderr, done.stderr
