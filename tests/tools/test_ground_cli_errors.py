"""Issue 13's reproducers against the ground tools, and issue 14's exit codes: each bad input is one
line on stderr naming what was wrong and what was expected, with the documented exit code (2 bad
input, 1 refused by the flight side, 3 no answer), and every call returns within a bound."""
import os
import socket
import threading
import time

import pytest

from flightsw.tmtc.keys import write_new_key
from tools.commands import cli
from tools.loopback import free_port

RETURN_WITHIN_S = 20.0


def run_cli(capsys, argv):
    """cli.main in a thread: (exit code, stdout, stderr); fails if it does not return in time."""
    box = {}

    def target():
        try:
            box["code"] = cli.main(argv)
        except SystemExit as exc:
            box["code"] = exc.code
        except BaseException as exc:            # noqa: BLE001  (a traceback reaching the user)
            box["exc"] = exc
    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(RETURN_WITHIN_S)
    assert not th.is_alive(), f"adcs {' '.join(argv)}: still running after {RETURN_WITHIN_S:g} s"
    assert "exc" not in box, f"adcs {' '.join(argv)}: {type(box['exc']).__name__}: {box['exc']}"
    out = capsys.readouterr()
    return box["code"], out.out, out.err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "random.tlog").write_bytes(os.urandom(4096))
    (tmp_path / "plain").write_text("x")
    key = tmp_path / "k.key"
    write_new_key(key)
    # a tlog with one ADCS_TORQUERS and no HEARTBEAT
    from flightsw.tmtc import dialect
    from flightsw.tmtc.signing import make_parser
    mod = dialect.load()
    buf = []

    class W:
        def write(self, b):
            buf.append(bytes(b))
    make_parser(mod, W(), 1, 1, None, False).send(mod.MAVLink_adcs_torquers_message(5, [1, 2, 3], [0.1, 0.2, 0.3]))
    (tmp_path / "t.tlog").write_bytes((1_700_000_000_000_000).to_bytes(8, "big") + buf[0])
    return tmp_path


NOBODY = "udpout:127.0.0.1:{port}"
CASES = [
    # (argv, exit code, what stderr must say)
    (["tlm", "record", "{d}/dir", "--link", NOBODY, "--duration", "1"], 2, "is a directory; expected a file path"),
    (["tlm", "record", "{d}/plain/x.tlog", "--link", NOBODY, "--duration", "1"], 2, "cannot be written"),
    (["tlm", "record", "{d}/nodir/x.tlog", "--link", NOBODY, "--duration", "1"], 2, "expected a writable file path"),
    (["tlm", "export", "{d}/dir", "--json"], 2, "is a directory; expected a .tlog file"),
    (["tlm", "dump", "{d}/random.tlog"], 2, "not a MAVLink tlog"),
    (["cmd", "70000", "--link", NOBODY, "--timeout", "1"], 2, "expected a MAV_CMD id 0..65535"),
    (["param", "list", "--link", NOBODY, "--timeout", "inf"], 2, "--timeout inf: expected a number of seconds > 0, finite"),
    (["cmd", "SET_MODE", "1", "--link", NOBODY, "--timeout", "inf"], 2, "--timeout inf: expected"),
    (["param", "get", "CTRL_WN", "--link", NOBODY, "--timeout", "-1"], 2, "--timeout -1: expected"),
    (["tlm", "record", "{d}/x.tlog", "--link", NOBODY, "--duration", "nan"], 2, "--duration nan: expected"),
    (["tlm", "watch", "HEARTBEAT.type", "--link", NOBODY, "--period", "0"], 2, "--period 0: expected"),
    (["param", "get", "A_VERY_LONG_PARAMETER_NAME", "--link", NOBODY], 2, "of 1 to 16 printable ASCII characters"),
    (["param", "set", "CTRL_WN", "nan", "--link", NOBODY, "--key", "{d}/k.key"], 2, "expected a finite number"),
    (["param", "list", "--key", "{d}/k.key", "--link", NOBODY, "--timeout", "0.3"], 3, ""),    # --key accepted
    (["cmd", "SET_MODE", "1", "--link", NOBODY, "--timeout", "0.3", "--key", "{d}/k.key"], 3, ""),
    (["param", "list", "--link", NOBODY, "--timeout", "0.3", "--key", "{d}/k.key", "--passphrase", "p"], 2,
     "--key and --passphrase: expected at most one"),
    (["plot", "{d}/t.tlog", "NOPE.x", "--out", "{d}/p.png"], 2, "no message NOPE in the ADCS dialect"),
    (["plot", "{d}/t.tlog", "ADCS_TORQUERS.on_time[7]", "--out", "{d}/p.png"], 2, "has 3 elements"),
    (["plot", "{d}/t.tlog", "HEARTBEAT.custom_mode", "--out", "{d}/p.png"], 1, "no samples of HEARTBEAT.custom_mode"),
]


@pytest.mark.parametrize("argv, code, text", CASES, ids=[" ".join(c[0][:3]) + f" -> {c[1]}" for c in CASES])
def test_ground_tool_bad_input(files, capsys, argv, code, text):
    port = free_port(socket.SOCK_DGRAM)
    argv = [a.format(d=files, port=port) for a in argv]
    got, _out, err = run_cli(capsys, argv)
    assert got == code, err
    assert text in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1, err          # one line, no traceback


def test_version(capsys):
    code, out, _ = run_cli(capsys, ["--version"])
    assert code == 0 and out.startswith("adcs ") and out.split()[1][0].isdigit()


@pytest.fixture
def flight(tmp_path, served_link):
    key_file = tmp_path / "k.key"
    with served_link("udpin:127.0.0.1:0", write_new_key(key_file)) as (_app, link):
        yield f"udpout:127.0.0.1:{link.port}", key_file


@pytest.mark.parametrize("argv, text", [
    (["param", "set", "NOPE", "1"], "PARAM_SET refused: unknown parameter NOPE"),
    (["param", "get", "NOPE"], "PARAM_REQUEST_READ refused: unknown parameter NOPE"),
    (["param", "get", "SIXTEEN_CHARS_XX"], "unknown parameter SIXTEEN_CHARS_XX"),
])
def test_an_unknown_parameter_is_an_answer_exit_1_not_a_timeout(flight, capsys, argv, text):
    link, key = flight
    t0 = time.monotonic()
    code, out, err = run_cli(capsys, [*argv, "--link", link, "--key", str(key), "--timeout", "5"])
    assert code == 1 and text in out, (out, err)
    assert time.monotonic() - t0 < 4.0           # answered, not timed out


def test_param_set_with_a_passphrase_keyed_link(capsys, served_link):
    """The flight side keyed by passphrase (SHA-256, MAVProxy's rule); the tools given the same one."""
    from flightsw.tmtc.keys import key_from_passphrase
    with served_link("udpin:127.0.0.1:0", key_from_passphrase("open sesame")) as (app, link):
        url = f"udpout:127.0.0.1:{link.port}"
        code, out, _ = run_cli(capsys, ["param", "set", "CTRL_WN", "0.2", "--link", url, "--passphrase", "open sesame"])
        assert code == 0 and app.params["CTRL_WN"] == pytest.approx(0.2)
        code, out, _ = run_cli(capsys, ["param", "set", "CTRL_WN", "0.3", "--link", url, "--passphrase", "wrong"])
        # the wrong key: the flight refuses the PARAM_SET, and the tool trusts none of its answers
        assert code == 3 and "bad signature" in out and app.params["CTRL_WN"] == pytest.approx(0.2)


def test_a_signed_session_in_mavproxys_convention_end_to_end(served_link):
    """What MAVProxy does for `signing key TEXT`: pymavlink's mavutil connection with
    setup_signing(SHA-256(TEXT)) and no unsigned callback, so it drops anything not validly signed.
    Against `adcs sim --passphrase TEXT`'s link: it hears the spacecraft's signed HEARTBEAT with its
    mode named, sets a parameter and has a dialect command named and acknowledged."""
    import hashlib

    from pymavlink import mavutil

    from flightsw.tmtc import dialect
    from flightsw.tmtc.commands import COMMAND_IDS
    from flightsw.tmtc.keys import key_from_passphrase
    mod = dialect.register_with_mavutil()
    assert key_from_passphrase("open sesame") == hashlib.sha256(b"open sesame").digest()
    with served_link("udpin:127.0.0.1:0", key_from_passphrase("open sesame")) as (app, link):
        url = f"udpout:127.0.0.1:{link.port}"
        gcs = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="adcs")
        try:
            gcs.setup_signing(hashlib.sha256(b"open sesame").digest(), sign_outgoing=True)
            gcs.mav.heartbeat_send(mod.MAV_TYPE_GCS, mod.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            assert hb is not None and hb.get_signed() and mavutil.mode_string_v10(hb) == "SAFE"
            gcs.mav.param_set_send(1, 1, b"CTRL_WN", 0.2, mod.MAV_PARAM_TYPE_REAL32)
            pv = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
            assert pv is not None and pv.param_id == "CTRL_WN" and pv.param_value == pytest.approx(0.2)
            gcs.mav.command_long_send(1, 1, COMMAND_IDS["CLEAR_FAULTS"], 0, 0, 0, 0, 0, 0, 0, 0)
            ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
            assert ack is not None and ack.result == mod.MAV_RESULT_ACCEPTED
            assert mod.enums["MAV_CMD"][ack.command].name == "MAV_CMD_ADCS_CLEAR_FAULTS"
            assert app.params["CTRL_WN"] == pytest.approx(0.2)
        finally:
            gcs.close()


def _leaves(parser, path=()):
    import argparse
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for s in subs:
        for name, p in s.choices.items():
            yield from _leaves(p, (*path, name))


def test_every_ground_subcommand_has_every_ground_flag():
    """Issue 14: `param list --key K` was refused; now every subcommand that talks to the link takes
    the same flags (tools/ground/station.py add_link_args)."""
    flags = {"--link", "--timeout", "--key", "--passphrase", "--passphrase-file", "--json"}
    ground = {}
    for path, p in _leaves(cli.build_parser()):
        opts = {o for a in p._actions for o in a.option_strings}
        if "--link" in opts:
            ground[" ".join(path)] = flags - opts
    assert {"param list", "param get", "param set", "cmd", "tlm record", "tlm watch"} <= set(ground)
    assert {k: v for k, v in ground.items() if v} == {}
