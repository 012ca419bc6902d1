"""`adcs fuzz --budget N`: feed N generated inputs to everything that parses outside input; 0 crashes.

Targets and their share of the budget (an input is one frame, one hub command, one chunk of hub
stream, one bus log line or one whole file):

    codecs      the DBC's compiled pack/unpack/decode: random fields round-trip, random bytes decode
    receiver    bus/receiver.py on arbitrary and mutated frames: accepted in range or counted once
    hosts       the flight host (drivers, ADCS, wheel firmware) and the plant host (devices,
                dynamics) on CRC-valid frames with nonsense fields, garbage frames and SYNCs
    hub_parser  the hub's ``send`` parser against an independent reference (regular expressions)
    hub_stream  a live hub on 127.0.0.1 fed random byte streams: it keeps serving and never
                forwards a frame with an invalid id
    bus_log     candump lines (mutated) through `adcs bus decode|stats`' reader: frames or ValueError
    scenario    mutated scenario files through tools/scenario.py: a Scenario or ValueError
    fault_campaign  mutated fault campaign files through tools/commands/faults_cmd.py: faults or ValueError
    mc_campaign mutated Monte Carlo campaign files through tools/campaigns/campaign.py: a Campaign whose
                runs stay within its limits, or ValueError
    runs_csv    mutated runs.csv journals resumed by tools/campaigns/store.py: sound rows only (one
                per run, every field, run k's seed) that survive a second resume unchanged, or ValueError
    key_files   random and mutated key files (SecOC bus/secoc.py, MAVLink signing and passphrase
                files flightsw/tmtc/keys.py): a key of the right length or ValueError
    mavlink     datagrams at the flight's MAVLink link (flightsw/tmtc/link.py): random bytes, valid
                packets cut, flipped, unsigned, signed with another key or glued together; the link
                never raises, never fails inside its parser (its parser_error count stays 0), and obeys
                none of them (mode and parameters unchanged)

A crash is an exception other than the refusal a target documents, or a broken property. Inputs
come from ``random.Random(seed)``: the same budget and seed give the same inputs. A target counts
the inputs it ran, so one that stopped early (its setup failed: a crash) reports what it did, not
its plan. Exit 0 with no crash, 1 otherwise; --json prints the report, --out writes each crash's
input for replay.
"""
from __future__ import annotations

import argparse
import json
import random
import re
import socket
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Callable

import can

SHARES = {"codecs": 0.22, "receiver": 0.30, "hosts": 0.12, "hub_parser": 0.24, "hub_stream": 0.02,
          "bus_log": 0.06, "scenario": 0.005, "fault_campaign": 0.005, "mc_campaign": 0.001, "runs_csv": 0.001,
          "key_files": 0.002, "mavlink": 0.026}
MAX_CRASHES_KEPT = 20
HEXCHARS = "0123456789abcdefABCDEF"
NOISE = "0123456789abcdefABCDEFxX-+_ <>#.()=[]{}\"'\\\n\t,zZ\x00\xff"
TOML_VALUES = ['""', '"x"', '"Y"', '"NOPE"', '"stuck"', "0", "-1", "1", "2", "1e300", "-1e-300", "nan", "inf",
               "-inf", "true", "false", "[]", "[1, 2]", "[1.0, 2.0, 3.0]", '["a"]', "{}", "{ a = 1 }", "[[1]]",
               "1979-05-27T07:32:00Z", '"2014-08-01T03:01:16Z"', '"not a date"', "0x7FF",
               "9223372036854775807", "-9223372036854775808", '"\\u0000"']
TOML_KEYS = ["zz", "name", "kind", "rate_hz", "fault", "at_s", "node", "id", "per_tick", "duration_s", "tick_s",
             "seed", "start_utc", "[x]", "[[fault]]", "[[window]]", "[adcs]", "[world]", "[[timeline]]"]



class NullBus:
    """A host's bus when frames are handed to it directly (the hosts target; tests too)."""
    _filters = None

    def send(self, msg, timeout=None):
        pass

    def recv(self, timeout=None):
        return None

class Crash(Exception):
    """A broken property (as opposed to an exception the target raised itself)."""


def register(sub) -> None:
    p = sub.add_parser("fuzz", help="fuzz every parser of outside input with a stated budget",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    from tools.commands.cli import positive_int
    p.add_argument("--budget", type=positive_int, default=1_000_000, help="inputs in all (default 1000000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the input generator (default 1)")
    p.add_argument("--only", action="append", choices=sorted(SHARES), default=None,
                   help="fuzz only this target (repeatable); the budget is shared among those given")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--out", type=Path, default=None, help="write the crashes (target, error, input) as JSON here")
    p.set_defaults(func=run)


# -- mutators -----------------------------------------------------------------------------------
def mutate_text(rng: random.Random, text: str, values=TOML_VALUES, keys=TOML_KEYS) -> str:
    """One to three line-level or character-level edits of ``text``."""
    lines = text.splitlines() or [""]
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(lines))
        kind = rng.random()
        if kind < 0.35 and "=" in lines[i]:
            lines[i] = lines[i].split("=", 1)[0] + "= " + rng.choice(values)
        elif kind < 0.5:
            del lines[i]
        elif kind < 0.6:
            lines.insert(i, lines[i])
        elif kind < 0.75:
            lines.insert(i, f"{rng.choice(keys)} = {rng.choice(values)}")
        elif kind < 0.97:
            j = rng.randrange(len(lines[i]) + 1)
            lines[i] = lines[i][:j] + "".join(rng.choice(NOISE) for _ in range(rng.randint(0, 3))) + lines[i][j + 1:]
        else:
            lines[i] = "".join(chr(rng.randrange(0x20, 0x3000)) for _ in range(rng.randint(1, 8)))
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def _field_value(rng: random.Random, sig) -> int:
    lo, hi = (-(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1) if sig.signed else (0, (1 << sig.length) - 1)
    r = rng.random()
    return lo if r < 0.1 else hi if r < 0.2 else 0 if r < 0.25 else rng.randint(lo, hi)


def _random_frame(rng: random.Random, ids: list[int]) -> can.Message:
    r = rng.random()
    frame_id = rng.choice(ids) if r < 0.7 else rng.randrange(0x800) if r < 0.95 else rng.randrange(1 << 29)
    n = rng.randint(0, 8) if rng.random() < 0.97 else rng.randint(9, 64)
    rtr = rng.random() < 0.03
    data = b"" if rtr else rng.randbytes(n)
    return can.Message(arbitration_id=frame_id, data=data, dlc=n, is_extended_id=frame_id > 0x7FF or rng.random() < 0.03,
                       is_remote_frame=rtr, is_fd=n > 8, check=False)


def _mutated_frame(rng: random.Random, spec, counter: int) -> can.Message:
    """A frame that is right but for one thing (or nothing): a flipped bit, a counter, a length."""
    fields = [_field_value(rng, s) for s in spec.signals]
    fields[spec.counter_index] = counter % spec.counter_modulo
    data = bytearray(spec.pack(*fields))
    data += rng.randbytes(spec.length - len(data))        # an authenticated frame: a guessed MAC (bus/secoc.py)
    r = rng.random()
    if r < 0.3 and data:
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif r < 0.4:
        data = data[:rng.randrange(len(data) + 1)]
    elif r < 0.45:
        data += rng.randbytes(rng.randint(1, 3))
    return can.Message(arbitration_id=spec.frame_id, data=bytes(data), is_extended_id=False, check=False)


# -- targets: each takes (rng, n) and returns how many inputs it ran; a crash raises ------------------
class Fuzzer:
    def __init__(self, seed: int) -> None:
        from bus.catalogue import default_catalogue
        self.seed = seed
        self.cat = default_catalogue()
        self.ids = sorted(self.cat.by_id)
        self.specs = [self.cat.by_id[i] for i in self.ids]
        self.crashes: list[dict] = []
        self.counts: Counter = Counter()
        self.ran: Counter = Counter()            # inputs each target really ran
        self._tmp = tempfile.TemporaryDirectory(prefix="adcs-fuzz-")
        self.tmp = Path(self._tmp.name)

    def close(self) -> None:
        self._tmp.cleanup()

    def crash(self, target: str, exc: BaseException, data) -> None:
        self.counts[f"{target}_crashes"] += 1
        if len(self.crashes) < MAX_CRASHES_KEPT:
            tb = traceback.extract_tb(exc.__traceback__)
            where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "property"
            self.crashes.append({"target": target, "error": f"{type(exc).__name__}: {exc}"[:300], "at": where,
                                 "input": repr(data)[:2000]})

    def guarded(self, target: str, data, action: Callable[[], None], allowed: tuple = (), inputs: int = 1) -> None:
        self.ran[target] += inputs
        try:
            action()
        except allowed:
            pass
        except Exception as exc:       # the point of fuzzing: report it with its input, go on
            self.crash(target, exc, data)

    # codecs -------------------------------------------------------------------------------------
    def codecs(self, rng: random.Random, n: int) -> None:
        from bus.catalogue import BAD_CRC, WRONG_LENGTH
        for _ in range(n):
            spec = rng.choice(self.specs)
            if rng.random() < 0.6:
                fields = tuple(_field_value(rng, s) for s in spec.signals)

                def roundtrip(spec=spec, fields=fields):
                    data = spec.pack(*fields)
                    data += bytes(spec.length - len(data))      # the MAC of an authenticated frame: bus/secoc.py's
                    if len(data) != spec.length or spec.unpack(data) != fields or spec.decode(data) != fields:
                        raise Crash(f"{spec.name}: {fields} does not survive pack/unpack/decode")
                self.guarded("codecs", (spec.name, fields), roundtrip)
            else:
                data = rng.randbytes(spec.length if rng.random() < 0.8 else rng.randint(0, 9))

                def decode(spec=spec, data=data):
                    out = spec.decode(data)
                    if isinstance(out, int):
                        if out not in (BAD_CRC, WRONG_LENGTH) or (out == WRONG_LENGTH) != (len(data) != spec.length):
                            raise Crash(f"{spec.name}: decode gave {out} for {len(data)} bytes")
                    elif len(out) != len(spec.signals) or (len(data) == spec.length and spec.unpack(data) != out):
                        raise Crash(f"{spec.name}: decode and unpack disagree")
                self.guarded("codecs", (spec.name, data), decode)

    # receiver -----------------------------------------------------------------------------------
    def receiver(self, rng: random.Random, n: int) -> None:
        from bus.nodes import SYNC_ID
        from bus.receiver import Receiver
        rejects: Counter = Counter()
        rx = Receiver(self.cat, rejects)
        counters: Counter = Counter()
        accepted = 0
        for _ in range(n):
            if rng.random() < 0.5:
                spec = rng.choice(self.specs)
                counters[spec.frame_id] += 1 if rng.random() < 0.9 else rng.randint(0, 5)
                msg = _mutated_frame(rng, spec, counters[spec.frame_id])
            else:
                msg = _random_frame(rng, self.ids)
            before = accepted + sum(rejects.values())
            out: list = []

            def accept(msg=msg, out=out):
                out.append(rx.accept(msg))
            self.guarded("receiver", msg, accept)
            if not out:
                continue
            if out[0] is not None:
                accepted += 1
                spec = self.cat.by_id[msg.arbitration_id]
                bad = len(out[0]) != len(spec.signals) or any(not lo <= out[0][i] <= hi for i, lo, hi in spec.range_checks)
                if bad:
                    self.crash("receiver", Crash(f"accepted out of range: {out[0]}"), msg)
            # each frame is accepted or counted under exactly one reason (bus/receiver.py)
            if accepted + sum(rejects.values()) != before + 1:
                self.crash("receiver", Crash("a frame was neither accepted nor counted once"), msg)

    # hosts ----------------------------------------------------------------------------------------
    def hosts(self, rng: random.Random, n: int) -> None:
        from bus.host import NodeHost
        from bus.nodes import SYNC_ID
        from bus.secoc import SECOC_ID_OFFSET, Authenticator, SecOcConfig, time_sender
        from bus.transmitter import Transmitter
        from tools import scenario
        from tools.composition.flight_system import build_flight
        from tools.composition.plant_system import PlantSystem

        scn = scenario.load("mission", {"scenario": {"duration_s": 10.0}})
        done = 0
        while done < n:                                   # a fresh pair now and then: state resets too
            nodes, _app = build_flight(self.cat, scn)
            plant_system = PlantSystem(scn)
            try:
                secoc = SecOcConfig(bytes(16)) if rng.random() < 0.5 else None      # hosts with SecOC on or off
                flight = NodeHost(NullBus(), self.cat, nodes, "TICK_DONE_OBC", "flightsw", secoc)
                plant = NodeHost(NullBus(), self.cat, plant_system.plant.nodes, "TICK_DONE_PLANT", "plant", secoc)
                tx: dict[int, Transmitter] = {}
                sync = Transmitter(self.cat.by_id[SYNC_ID])
                sync_mac = time_sender(self.cat, "SYNC", secoc)
                tick = rng.randrange(1000)
                for _ in range(min(n - done, 20_000)):
                    done += 1
                    r = rng.random()
                    if r < 0.05:
                        tick += 1
                        msg = sync.frame_with_counter(tick)
                        if sync_mac is not None:           # with SecOC a SYNC runs after its SYNC_MAC
                            mac = sync_mac.frame_with_counter(tick)
                            self.guarded("hosts", mac, lambda mac=mac: (flight.handle(mac), plant.handle(mac)))
                    elif r < 0.8:
                        spec = rng.choice(self.specs[1:] if self.specs[0].frame_id == SYNC_ID else self.specs)
                        t = tx.get(spec.frame_id)
                        if t is None:
                            t = tx[spec.frame_id] = Authenticator(spec, spec.frame_id - SECOC_ID_OFFSET, SecOcConfig(
                                bytes(16))) if spec.has_mac else Transmitter(spec)
                        payload = [_field_value(rng, s) for i, s in enumerate(spec.signals) if i != spec.counter_index]
                        msg = t.frame(*payload)
                    else:
                        msg = _mutated_frame(rng, rng.choice(self.specs), rng.randrange(256)) if r < 0.9 \
                            else _random_frame(rng, self.ids)

                    def feed(msg=msg):
                        flight.handle(msg)
                        plant.handle(msg)
                    self.guarded("hosts", msg, feed)
            finally:
                plant_system.close()

    # hub ------------------------------------------------------------------------------------------
    REF_ID = re.compile(r"[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8}")
    REF_BYTE = re.compile(r"[0-9A-Fa-f]{1,2}")

    def _reference_send(self, words: list[str]) -> bool:
        """Independent statement of a valid ``send`` (see bus/socketcand_hub.py)."""
        if len(words) < 3 or not self.REF_ID.fullmatch(words[1]):
            return False
        if int(words[1], 16) > (0x7FF if len(words[1]) == 3 else 0x1FFFFFFF):
            return False
        data = words[3:]
        return (re.fullmatch(r"[0-8]", words[2]) is not None and int(words[2]) == len(data)
                and all(self.REF_BYTE.fullmatch(b) for b in data))

    def _hub_words(self, rng: random.Random) -> list[str]:
        def token(valid: str, max_len: int) -> str:
            if rng.random() < 0.6:
                return valid
            return "".join(rng.choice(NOISE if rng.random() < 0.3 else HEXCHARS) for _ in range(rng.randint(0, max_len)))
        ident = f"{rng.randrange(0x800):03X}" if rng.random() < 0.7 else f"{rng.randrange(1 << 32):08x}"
        n = rng.randint(0, 9)
        data = [token(f"{rng.randrange(256):x}", 3) for _ in range(n)]
        words = ["send", token(ident, 10), token(f"{n:X}" if rng.random() < 0.9 else str(rng.randint(0, 20)), 2), *data]
        return [w for w in " ".join(words).split()]      # as the hub splits a command

    def hub_parser(self, rng: random.Random, n: int) -> None:
        from bus.socketcand_hub import _parse_send
        for _ in range(n):
            words = self._hub_words(rng)
            out: list = []
            self.guarded("hub_parser", words, lambda words=words, out=out: out.append(_parse_send(words)))
            if out and (out[0] is not None) != self._reference_send(words):
                self.crash("hub_parser", Crash(f"parser says {out[0]!r}, the reference disagrees"), words)
            elif out and out[0] is not None and bytes.fromhex(out[0][1].decode()) != bytes(int(b, 16) for b in words[3:]):
                self.crash("hub_parser", Crash("data changed on the way"), words)

    def hub_stream(self, rng: random.Random, n: int) -> None:
        """Random byte streams at a live hub; a python-can listener checks what it forwards."""
        import logging
        from bus.socketcand_hub import LOOPBACK, SocketcandHub
        from bus.transport import open_bus
        logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.CRITICAL)
        with SocketcandHub() as hub:
            listener = open_bus("socketcand", "can0", host=LOOPBACK, port=hub.port)
            try:
                self._stream_sessions(rng, n, hub.port)
                self._check_hub_serves(hub, listener, n)
            finally:
                listener.shutdown()

    def _stream_sessions(self, rng: random.Random, n: int, port: int) -> None:
        done = 0
        while done < n:
            s = socket.create_connection(("127.0.0.1", port), timeout=5.0)
            try:
                s.recv(64)
                s.sendall(b"< open can0 >< rawmode >" if rng.random() < 0.9 else rng.randbytes(20))
                for _ in range(min(n - done, rng.randint(1, 200))):
                    done += 1
                    r = rng.random()
                    if r < 0.5:
                        chunk = ("< " + " ".join(self._hub_words(rng)) + " >").encode("latin-1", "replace")
                    elif r < 0.8:
                        chunk = "".join(rng.choice(NOISE) for _ in range(rng.randint(1, 40))).encode("latin-1")
                    elif r < 0.98:
                        chunk = rng.randbytes(rng.randint(1, 300))
                    else:
                        chunk = b"<" + b"x" * rng.randint(200, 3000)          # over-long commands
                    self.ran["hub_stream"] += 1
                    try:
                        s.sendall(chunk)
                    except OSError:
                        break                                  # the hub hung up on garbage: allowed
            finally:
                s.close()

    def _check_hub_serves(self, hub, listener, n: int) -> None:
        from bus.socketcand_hub import LOOPBACK
        from bus.transport import open_bus
        marker = can.Message(arbitration_id=0x7FE, data=b"fuzzdone", is_extended_id=False)
        sender = open_bus("socketcand", "can0", host=LOOPBACK, port=hub.port)
        try:
            sender.send(marker)
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline:
                msg = listener.recv(1.0)
                if msg is None:
                    continue
                limit = 0x1FFFFFFF if msg.is_extended_id else 0x7FF
                if not 0 <= msg.arbitration_id <= limit or msg.dlc > 8:
                    self.crash("hub_stream", Crash(f"forwarded an invalid frame {msg}"), msg)
                if msg.arbitration_id == 0x7FE and bytes(msg.data) == b"fuzzdone":
                    return
            self.crash("hub_stream", Crash("the hub stopped forwarding after the garbage"), n)
        finally:
            sender.shutdown()

    # files ----------------------------------------------------------------------------------------
    def bus_log(self, rng: random.Random, n: int) -> None:
        from tools.commands.bus_cmd import _reader
        base = ["(0.000000) can0 080#0000000027", "(0.005000) can0 121#01F40A00D7", "(0.010000) can0 7A0#0200000000",
                "(1.000000) can0 335#R", "(2.000000) can0 12345678#00", "(3.0) can0 123##1001", "(4.0) 1 123#00 R"]
        done = 0
        path = self.tmp / "fuzz.log"
        while done < n:
            lines = [mutate_text(rng, rng.choice(base), values=["", "#", "R", "zz", "-1", "nan"], keys=["x"]).strip()
                     for _ in range(min(n - done, 20))]
            done += len(lines)
            text = "\n".join(lines) + "\n"
            path.write_text(text, encoding="utf-8", errors="replace")

            def read(path=path):
                for msg in _reader(path):
                    if not isinstance(msg, can.Message):
                        raise Crash("the reader yielded something else than a can.Message")
            self.guarded("bus_log", text, read, (ValueError,), inputs=len(lines))

    def scenario(self, rng: random.Random, n: int) -> None:
        from tools import scenario
        texts = [p.read_text() for p in sorted(scenario.SCENARIO_DIR.glob("*.toml"))]
        path = self.tmp / "fuzz.toml"
        for _ in range(n):
            text = mutate_text(rng, rng.choice(texts))
            if rng.random() < 0.02:
                path.write_bytes(rng.randbytes(rng.randint(0, 64)) + text.encode())
            else:
                path.write_text(text, encoding="utf-8", errors="surrogatepass")

            def load(path=path):
                scn = scenario.load(str(path))
                if not scn.n_ticks >= 1:
                    raise Crash(f"loaded a scenario of {scn.n_ticks} ticks")
            self.guarded("scenario", text, load, (ValueError, FileNotFoundError))

    def fault_campaign(self, rng: random.Random, n: int) -> None:
        from tools.commands.faults_cmd import DEFAULT_CAMPAIGN, FAULT_KEYS, load_campaign
        base = "\n".join(_toml_fault(f) for f in DEFAULT_CAMPAIGN)
        path = self.tmp / "campaign.toml"
        for _ in range(n):
            text = mutate_text(rng, base)
            path.write_text(text, encoding="utf-8", errors="surrogatepass")

            def load(path=path):
                faults = load_campaign(path)
                if not faults or not all(f["kind"] in FAULT_KEYS for f in faults):
                    raise Crash("a campaign loaded with an unknown kind")
            self.guarded("fault_campaign", text, load, (ValueError,))

    def mc_campaign(self, rng: random.Random, n: int) -> None:
        from tools.campaigns import campaign
        path = self.tmp / "montecarlo.toml"
        for _ in range(n):
            text = mutate_text(rng, rng.choice(MC_CAMPAIGNS), values=MC_VALUES, keys=MC_KEYS)
            path.write_text(text, encoding="utf-8", errors="surrogatepass")

            def load(path=path):
                camp = campaign.load(path)
                if not 1 <= camp.runs <= campaign.MAX_RUNS:
                    raise Crash(f"a campaign of {camp.runs} runs loaded")
                camp.draw(camp.runs - 1)                  # its last run can be drawn
            self.guarded("mc_campaign", text, load, (ValueError,))

    def runs_csv(self, rng: random.Random, n: int) -> None:
        from tools.campaigns import store
        out = self.tmp / "journal"
        out.mkdir(exist_ok=True)
        columns = [*store.FIXED, "x[0]", "m"]
        seed_of = lambda k: 1000 + k                       # noqa: E731  (run k's seed in this journal)
        good = [[str(k), str(seed_of(k)), "ok", "", "1.5", "NOMINAL", f"{k / 3!r}", "2.0"] for k in range(6)]
        base = "\n".join([",".join(columns), *(",".join(r) for r in good)]) + "\n"
        for _ in range(n):
            text = mutate_text(rng, base, values=RUNS_CSV_VALUES, keys=["0", "7", "x"])
            if rng.random() < 0.3:
                text = text.rstrip("\n")                 # a torn last line
            (out / "campaign.json").write_text("{}")
            (out / "runs.csv").write_text(text, encoding="utf-8", errors="surrogatepass")

            def resume(out=out):
                j = store.Journal(out, columns, "{}", resume=True, seed_of=seed_of)
                j.close()
                rows = j.rows()
                if any(list(r) != columns or r["seed"] != str(seed_of(int(r["run"]))) for r in rows):
                    raise Crash("resume kept a row that is not sound")
                again = store.Journal(out, columns, "{}", resume=True, seed_of=seed_of)
                again.close()
                if again.rows() != rows or again.dropped:
                    raise Crash("a second resume of the rewritten journal changed it")
            self.guarded("runs_csv", text, resume, (ValueError,))

    def key_files(self, rng: random.Random, n: int) -> None:
        from bus.secoc import KEY_MAX_BYTES, KEY_MIN_BYTES, load_key_file
        from flightsw.tmtc.keys import KEY_BYTES, load_key, load_passphrase_file
        path = self.tmp / "fuzz.key"
        bases = [bytes(range(32)), bytes(range(32)).hex().encode() + b"\n", bytes(16).hex().encode(),
                 bytes(64).hex().encode(), b"correct horse battery staple\nsecond line\n"]
        for _ in range(n):
            r = rng.random()
            if r < 0.3:
                data = rng.randbytes(rng.randint(0, 140))
            else:
                data = bytearray(rng.choice(bases))
                for _ in range(rng.randint(1, 3)):
                    i = rng.randrange(len(data) + 1)
                    data[i:i + rng.randint(0, 2)] = rng.randbytes(rng.randint(0, 2))
                data = bytes(data)
            path.write_bytes(data)
            path.chmod(0o600 if rng.random() < 0.9 else 0o644)
            which = rng.randrange(3)

            def load(path=path, which=which):
                if which == 0:
                    key = load_key_file(path, "[bus].secoc_key_file")
                    ok = KEY_MIN_BYTES <= len(key) <= KEY_MAX_BYTES
                else:
                    key = load_key(path) if which == 1 else load_passphrase_file(path)
                    ok = len(key) == KEY_BYTES
                if not (isinstance(key, bytes) and ok):
                    raise Crash(f"a key of {len(key)} bytes")
            self.guarded("key_files", data, load, (ValueError,))

    def mavlink(self, rng: random.Random, n: int) -> None:
        from flightsw.tmtc.commands import COMMAND_IDS
        from flightsw.tmtc.link import MavlinkLink
        from flightsw.tmtc.signing import make_parser
        from tools import scenario
        from tools.composition.flight_system import build_flight
        _nodes, app = build_flight(self.cat, scenario.load("mission", {"scenario": {"duration_s": 10.0}}))
        key = bytes(range(32))
        link = MavlinkLink(app, "udpin:127.0.0.1:0", key)
        try:
            mod = link.mod
            packets = []
            for sender_key in (None, bytes(range(1, 33))):          # unsigned, and signed with another key
                out = _Packets()
                mav = make_parser(mod, out, 255, 190, sender_key, sign_outgoing=sender_key is not None)
                for msg in (mod.MAVLink_command_long_message(1, 1, COMMAND_IDS["SET_MODE"], 0, 1, 0, 0, 0, 0, 0, 0),
                            mod.MAVLink_param_set_message(1, 1, b"CTRL_WN", 0.9, mod.MAV_PARAM_TYPE_REAL32),
                            mod.MAVLink_param_request_list_message(1, 1),
                            mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
                            mod.MAVLink_statustext_message(6, b"hello", 0, 0)):
                    mav.send(msg)
                packets += out.packets
            mode, params = app.modes.mode, dict(app.params)
            addr = ("127.0.0.1", 40000)
            for _ in range(n):
                data = _datagram(rng, packets)

                def receive(data=data):
                    link.receive(data, addr)
                    if link.malformed["parser_error"]:
                        raise Crash("the MAVLink parser raised inside the link (parser_error)")
                    if app.modes.mode != mode or dict(app.params) != params:
                        raise Crash("the link obeyed a datagram that is unsigned, corrupt or signed with another key")
                self.guarded("mavlink", data, receive)
                link.malformed["parser_error"] = 0
        finally:
            link.close()


class _Packets:
    """A MAVLink parser's file: keeps the packets it writes."""

    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.packets.append(bytes(buf))


def _datagram(rng: random.Random, packets: list[bytes]) -> bytes:
    """Random bytes, or valid packets (unsigned, or with another key's signature) cut, flipped or glued."""
    r = rng.random()
    if r < 0.2:
        return rng.randbytes(rng.randint(0, 300))
    if r < 0.3:                              # an unknown message id
        payload = rng.randbytes(rng.randint(1, 40))
        return (bytes([0xFD, len(payload), 0, 0, rng.randrange(256), 255, 190])
                + rng.randrange(40000, 0xFFFFFF).to_bytes(3, "little") + payload + rng.randbytes(2))
    data = bytearray(b"".join(rng.choice(packets) for _ in range(rng.randint(1, 3))))
    for _ in range(rng.randint(0, 3)):
        k = rng.random()
        if k < 0.4 and data:
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif k < 0.7:
            data = data[:rng.randrange(len(data) + 1)]
        else:
            i = rng.randrange(len(data) + 1)
            data[i:i] = rng.randbytes(rng.randint(1, 8))
    return bytes(data)


MC_CAMPAIGNS = [
    '[campaign]\nseed = 7\nruns = 3\nduration_s = 10.0\n\n[dispersions]\n'
    '"spacecraft.inertia_kg_m2" = { dist = "normal", sigma = [0.013, 0.015, 0.010] }\n'
    '"magnetometer.noise_sigma_nt" = { dist = "uniform", low = 0.8, high = 1.25, scale = true }\n\n'
    '[requirements]\n"detumble_time_s" = { max = 5671.0, source = "orbit" }\n',
    '[campaign]\nruns = 2\n\n[dispersions]\n"spacecraft.initial_attitude" = { dist = "fixed", value = "quaternion" }\n'
    '"spacecraft.initial_q_bi" = { dist = "rotation", max_deg = 10.0 }\n'
    '"wheel.coulomb_friction_nm" = { dist = "choice", values = [0.0, 1e-5] }\n'
    '"adcs.CTRL_WN" = { dist = "uniform", low = 0.1, high = 0.2 }\n',
    '[campaign]\nruns = 4\n\n[dispersions]\n"world.start_utc" = { dist = "uniform", low = -30.0, high = 30.0 }\n'
    '"star_tracker.boresight_sbc" = { dist = "normal", sigma = 0.0003 }\n\n'
    '[calibration]\n"star_tracker.boresight_sbc" = { sigma = 4.8e-5 }\n',
]
MC_VALUES = [*TOML_VALUES, "1.7e308", "-1.7e308", "1e12", "-1e12", "2.5e11", "10001", "10000", "0.0003",
             '{ dist = "normal", sigma = 1e300 }', '{ dist = "uniform", low = -1e12, high = 1e12 }',
             '{ dist = "uniform", low = 1, high = 0 }', '{ dist = "rotation" }', '{ dist = "fixed" }',
             '{ sigma = 1.0 }', '{ max = 1.0 }', '{ min = "x" }']
MC_KEYS = [*TOML_KEYS, "runs", "scenario", '"spacecraft.cp_offset_m"', '"world.start_utc"', '"adcs.NOPE"',
           '"spacecraft.inertia_kg_m2[3]"', '"scenario.seed"', '"onboard_tle.age_days"', "[dispersions]",
           "[requirements]", "[calibration]", "[campaign]"]
RUNS_CSV_VALUES = ["", "0", "1", "1000", "1001", "-1", "999999999999", "nan", '"', '"a,b"', "x" * 140_000,
                   "ok", "failed", "\x00", "\u00b2", "1,2,3", "ok,,1.0"]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"


def _toml_fault(f: dict) -> str:
    return "[[fault]]\n" + "\n".join(f"{k} = {_toml_value(v)}" for k, v in f.items()) + "\n"


def split_budget(budget: int, targets: list[str]) -> dict[str, int]:
    """Inputs per target: the budget shared by ``SHARES``, at least one each, summing to ``budget``."""
    total = sum(SHARES[t] for t in targets)
    out = {t: max(1, int(budget * SHARES[t] / total)) for t in targets}
    out[max(targets, key=lambda t: SHARES[t])] += budget - sum(out.values())
    return out


def fuzz(budget: int, seed: int = 1, only: list[str] | None = None) -> dict:
    """Run the fuzzers; returns the report (inputs and crashes per target, wall time, crashes kept)."""
    targets = list(only or SHARES)
    plan = split_budget(budget, targets)
    fuzzer = Fuzzer(seed)
    report: dict = {"budget": budget, "seed": seed, "targets": {}}
    start = time.perf_counter()
    try:
        for i, target in enumerate(targets):
            rng = random.Random(f"{seed}:{target}")
            t0 = time.perf_counter()
            try:
                getattr(fuzzer, target)(rng, plan[target])
            except Exception as exc:            # the harness around a target failed: a crash too
                fuzzer.crash(target, exc, "(setup)")
            report["targets"][target] = {"inputs": fuzzer.ran[target], "planned": plan[target],
                                         "crashes": fuzzer.counts[f"{target}_crashes"],
                                         "wall_s": round(time.perf_counter() - t0, 2)}
    finally:
        fuzzer.close()
    report["inputs"] = sum(t["inputs"] for t in report["targets"].values())
    report["crashes"] = sum(t["crashes"] for t in report["targets"].values())
    report["wall_s"] = round(time.perf_counter() - start, 2)
    report["crash_inputs"] = fuzzer.crashes
    return report


def run(args: argparse.Namespace) -> int:
    report = fuzz(args.budget, args.seed, args.only)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report["crash_inputs"], indent=2) + "\n")
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for name, t in report["targets"].items():
            short = f" (of {t['planned']} planned: it stopped)" if t["inputs"] < t["planned"] else ""
            print(f"  {name:<14} {t['inputs']:>9} inputs  {t['crashes']:>4} crashes  {t['wall_s']:>8.2f} s{short}")
        print(f"adcs fuzz: {report['inputs']} inputs, {report['crashes']} crashes in {report['wall_s']:.1f} s "
              f"(seed {args.seed})")
        for c in report["crash_inputs"]:
            print(f"  crash in {c['target']} at {c['at']}: {c['error']}\n    input {c['input'][:200]}", file=sys.stderr)
    return 1 if report["crashes"] else 0
