"""Signing key files: raw or hex, fresh keys private to the user, clear errors."""
import os
import stat

import pytest

from flightsw.tmtc.keys import key_from_passphrase, load_key, load_passphrase_file, resolve_key, write_new_key


def private(path, data: bytes):
    path.write_bytes(data)
    os.chmod(path, 0o600)
    return path


def test_raw_and_hex_keys_load(tmp_path):
    key = bytes(range(32))
    private(tmp_path / "raw", key)
    private(tmp_path / "hex", (key.hex().upper() + "\n").encode())
    assert load_key(tmp_path / "raw") == key == load_key(tmp_path / "hex")


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o620])
def test_a_key_or_passphrase_file_others_can_reach_is_refused(tmp_path, mode):
    key = private(tmp_path / "k", bytes(range(32)))
    words = private(tmp_path / "p", b"correct horse\n")
    for path, load in ((key, load_key), (words, load_passphrase_file)):
        os.chmod(path, mode)
        with pytest.raises(ValueError, match=rf"mode {mode:04o} lets others.*expected mode 0600 \(chmod 600"):
            load(path)


def test_passphrase_key_is_sha256_as_mavproxy_and_ardupilot():
    # MAVProxy `signing key TEXT` / ArduPilot: secret = SHA-256(passphrase); SHA-256("abc") is the
    # FIPS 180-2 example digest
    assert key_from_passphrase("abc").hex() == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    with pytest.raises(ValueError, match="empty"):
        key_from_passphrase("")


def test_passphrase_file_first_line_and_one_way_only(tmp_path):
    p = private(tmp_path / "pass", b"abc\r\nsecond line ignored\n")
    assert load_passphrase_file(p) == key_from_passphrase("abc") == resolve_key(passphrase="abc")
    assert resolve_key() is None
    with pytest.raises(ValueError, match="--key and --passphrase: expected at most one"):
        resolve_key(key_file="k", passphrase="abc")
    with pytest.raises(ValueError, match="first line is empty"):
        load_passphrase_file(private(tmp_path / "empty", b"\nabc"))


@pytest.mark.parametrize("content", [b"", b"00" * 31, b"zz" * 32, bytes(33), b"\xff" * 64])
def test_malformed_key_names_the_file_and_the_format(tmp_path, content):
    p = tmp_path / "bad.key"
    p.write_bytes(content)
    with pytest.raises(ValueError, match=r"bad\.key: malformed.*32 raw bytes or 64 hexadecimal digits"):
        load_key(p)


def test_missing_key_file(tmp_path):
    with pytest.raises(ValueError, match=r"nokey: not found"):
        load_key(tmp_path / "nokey")


def test_fresh_keys_are_random_and_user_only(tmp_path):
    a, b = write_new_key(tmp_path / "a"), write_new_key(tmp_path / "b")
    assert a != b and len(a) == 32 and load_key(tmp_path / "a") == a
    assert stat.S_IMODE(os.stat(tmp_path / "a").st_mode) == 0o600
    with pytest.raises(FileExistsError):
        write_new_key(tmp_path / "a")


def _returns(fn, *args):
    """fn(*args) in a thread: what it raised (it must return within 5 s: a FIFO must not hang it)."""
    import threading
    box = {}

    def target():
        try:
            fn(*args)
        except BaseException as exc:        # noqa: BLE001
            box["exc"] = exc
    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(5)
    assert not th.is_alive(), f"{fn.__name__}{args}: still reading after 5 s"
    return box.get("exc")


def _secoc_load(path):
    from bus.secoc import load_key_file
    return load_key_file(path, "s.toml [bus].secoc_key_file")


@pytest.mark.parametrize("load", [load_key, load_passphrase_file, _secoc_load],
                         ids=["--key", "--passphrase-file", "secoc_key_file"])
def test_a_fifo_a_device_or_a_huge_file_is_refused_at_once(tmp_path, load):
    """Issue 26 item 9: a FIFO hung the reader, /dev/zero raised MemoryError."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    huge = private(tmp_path / "huge", b"0" * 100_000)
    for path, said in ((fifo, "a FIFO, not a regular file"), ("/dev/zero", "a device, not a regular file"),
                       (tmp_path, "a directory, not a regular file"), (huge, "100000 bytes; expected")):
        exc = _returns(load, path)
        assert isinstance(exc, ValueError) and said in str(exc), exc


def test_a_key_written_in_a_scenario_others_can_read_is_refused_as_a_key_file_would_be(tmp_path):
    from tools import scenario
    text = scenario.resolve("mission").read_text(encoding="utf-8")
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[bus]\n", f'[bus]\nsecoc = true\nsecoc_key = "{"ab" * 16}"\n', 1))
    path.chmod(0o644)
    with pytest.raises(ValueError, match=r"secoc_key: written in the scenario file .*s\.toml: mode 0644 lets "
                                         r"others read or write it; expected mode 0600"):
        scenario.load(str(path))
    path.chmod(0o600)
    assert scenario.load(str(path)).secoc.key == bytes.fromhex("ab" * 16)
    assert scenario.load("mission", {"bus": {"secoc": True, "secoc_key": "ab" * 16}}).secoc   # no file: no rule
