"""Issue 26 item 4: the ground tools on a vehicle-initiated link (the flight on ``udpout``, the tools
on ``udpin``) wait for the vehicle before a request; with a key they trust only answers signed
with it, so a process answering in the vehicle's place is ignored and named, on both link
directions. Issue 25.9: a command given by number shows the refusal reason its name would."""
import select
import socket
import threading

import pytest

from flightsw.tmtc import dialect
from flightsw.tmtc.keys import write_new_key
from flightsw.tmtc.signing import make_parser
from tests.tools.test_ground_cli_errors import free_port, run_cli

OTHER_KEY = bytes(range(1, 33))


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "link.key"
    return path, write_new_key(path)


def test_param_and_cmd_on_a_vehicle_initiated_link(capsys, served_link, key_file):
    path, key = key_file
    port = free_port()
    with served_link(f"udpout:127.0.0.1:{port}", key) as (app, _link):
        common = ["--link", f"udpin:127.0.0.1:{port}", "--key", str(path)]
        code, out, _ = run_cli(capsys, ["param", "get", "CTRL_WN", *common])
        assert code == 0 and out.startswith("CTRL_WN = 0.15")
        code, out, _ = run_cli(capsys, ["param", "set", "CTRL_WN", "0.2", *common])
        assert code == 0 and app.params["CTRL_WN"] == pytest.approx(0.2)
        code, out, _ = run_cli(capsys, ["cmd", "CLEAR_FAULTS", *common])
        assert code == 0, out


class Impostor:
    """A process answering in the vehicle's place (system 1): ACCEPTED to every command, the value
    asked for to every PARAM_SET, 5.0 to every read; signed with ``key`` (None: unsigned)."""

    def __init__(self, key: bytes | None, bind_port: int = 0, ground_port: int | None = None) -> None:
        self.mod = dialect.load()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", bind_port))
        self.to = ("127.0.0.1", ground_port) if ground_port else None
        self.mav = make_parser(self.mod, self, 1, 1, key, sign_outgoing=key is not None)
        self.rx = make_parser(self.mod, None, 0, 0, None, False)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def write(self, buf: bytes) -> None:
        if self.to is not None:
            self.sock.sendto(bytes(buf), self.to)

    def run(self) -> None:
        mod = self.mod
        while not self.stop.is_set():
            self.mav.send(mod.MAVLink_heartbeat_message(45, 0, 1, 0, 4, 3))
            while select.select([self.sock], [], [], 0.05)[0]:
                data, self.to = self.sock.recvfrom(65536)
                m = self.rx.parse_char(data)
                if m is None or m.get_type() == "BAD_DATA":
                    continue
                if m.get_type() == "COMMAND_LONG":
                    self.mav.send(mod.MAVLink_command_ack_message(m.command, mod.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
                elif m.get_type() in ("PARAM_SET", "PARAM_REQUEST_READ"):
                    value = m.param_value if m.get_type() == "PARAM_SET" else 5.0
                    self.mav.send(mod.MAVLink_param_value_message(m.param_id.encode(), value,
                                                                  mod.MAV_PARAM_TYPE_REAL32, 1, 0))

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.sock.close()


@pytest.mark.parametrize("direction", ["ground udpin", "ground udpout"])
@pytest.mark.parametrize("impostor_key, reason", [(None, "unsigned"), (OTHER_KEY, "bad signature")],
                         ids=["keyless", "other key"])
def test_a_process_answering_in_the_vehicles_place_is_not_trusted(capsys, key_file, direction, impostor_key,
                                                                  reason):
    path, _key = key_file
    port = free_port()
    if direction == "ground udpin":      # the impostor sends to where the ground listens
        imp, link = Impostor(impostor_key, ground_port=port), f"udpin:127.0.0.1:{port}"
    else:                                # the impostor holds the port the ground sends to
        imp, link = Impostor(impostor_key, bind_port=port), f"udpout:127.0.0.1:{port}"
    try:
        common = ["--link", link, "--key", str(path), "--timeout", "1"]
        code, out, _ = run_cli(capsys, ["cmd", "SET_MODE", "7", *common])
        assert code == 3 and "ACCEPTED" not in out and f"ignored" in out and reason in out, out
        code, out, _ = run_cli(capsys, ["param", "set", "CTRL_WN", "5.0", *common])
        assert code == 3 and "CTRL_WN = 5" not in out and reason in out, out
        code, out, _ = run_cli(capsys, ["param", "get", "CTRL_WN", *common])
        assert code == 3 and "CTRL_WN = 5" not in out and reason in out, out
    finally:
        imp.close()


def test_a_command_by_number_shows_the_refusal_reason_its_name_does(capsys, served_link, key_file):
    path, key = key_file
    with served_link("udpin:127.0.0.1:0", key) as (_app, link):
        common = ["--link", f"udpout:127.0.0.1:{link.port}", "--key", str(path)]
        by_name = run_cli(capsys, ["cmd", "SET_MODE", "3", *common])
        by_number = run_cli(capsys, ["cmd", "35000", "3", *common])
    assert by_name[0] == by_number[0] == 1
    assert "out of range" in by_name[1] and by_number[1] == by_name[1], (by_name, by_number)


def test_the_last_sims_key_is_used_only_on_the_last_sims_link(tmp_path, monkeypatch, key_file):
    """The pointer file pairs a link with its key: a tool told another --link does not take that
    key (it would ignore every packet of a vehicle signing with its own)."""
    import json as _json
    from tools.ground import station
    key_path, key = key_file
    pointer = tmp_path / "mavlink-link.json"
    pointer.write_text(_json.dumps({"endpoint": "udpin:127.0.0.1:14571", "key": str(key_path)}))
    monkeypatch.setattr(station, "POINTER_FILE", pointer)
    monkeypatch.delenv(station.KEY_ENV, raising=False)
    assert station.find_key(None) == key
    assert station.find_key(None, link=station.default_link()) == key
    assert station.find_key(None, link="udpout:127.0.0.1:50677") is None
