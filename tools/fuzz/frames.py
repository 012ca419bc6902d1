"""Fuzz targets on CAN frames: ``codecs`` (the DBC's compiled pack/unpack/decode), ``receiver``
(bus/receiver.py) and ``hosts`` (the flight and plant node hosts, SecOC on or off). What each feeds
and the property it checks: the target list of tools/commands/fuzz_cmd.py (`adcs fuzz --help`).
"""
from __future__ import annotations

import random
from collections import Counter

import can

from tools.fuzz.harness import Crash, Harness


class NullBus:
    """A host's bus when frames are handed to it directly (the hosts target; tests too)."""
    _filters = None

    def send(self, msg, timeout=None):
        pass

    def recv(self, timeout=None):
        return None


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


def codecs(h: Harness, rng: random.Random, n: int) -> None:
    from bus.catalogue import BAD_CRC, WRONG_LENGTH
    for _ in range(n):
        spec = rng.choice(h.specs)
        if rng.random() < 0.6:
            fields = tuple(_field_value(rng, s) for s in spec.signals)

            def roundtrip(spec=spec, fields=fields):
                data = spec.pack(*fields)
                data += bytes(spec.length - len(data))      # the MAC of an authenticated frame: bus/secoc.py's
                if len(data) != spec.length or spec.unpack(data) != fields or spec.decode(data) != fields:
                    raise Crash(f"{spec.name}: {fields} does not survive pack/unpack/decode")
            h.guarded("codecs", (spec.name, fields), roundtrip)
        else:
            data = rng.randbytes(spec.length if rng.random() < 0.8 else rng.randint(0, 9))

            def decode(spec=spec, data=data):
                out = spec.decode(data)
                if isinstance(out, int):
                    if out not in (BAD_CRC, WRONG_LENGTH) or (out == WRONG_LENGTH) != (len(data) != spec.length):
                        raise Crash(f"{spec.name}: decode gave {out} for {len(data)} bytes")
                elif len(out) != len(spec.signals) or (len(data) == spec.length and spec.unpack(data) != out):
                    raise Crash(f"{spec.name}: decode and unpack disagree")
            h.guarded("codecs", (spec.name, data), decode)


def receiver(h: Harness, rng: random.Random, n: int) -> None:
    from bus.receiver import Receiver
    rejects: Counter = Counter()
    rx = Receiver(h.cat, rejects)
    counters: Counter = Counter()
    accepted = 0
    for _ in range(n):
        if rng.random() < 0.5:
            spec = rng.choice(h.specs)
            counters[spec.frame_id] += 1 if rng.random() < 0.9 else rng.randint(0, 5)
            msg = _mutated_frame(rng, spec, counters[spec.frame_id])
        else:
            msg = _random_frame(rng, h.ids)
        before = accepted + sum(rejects.values())
        out: list = []

        def accept(msg=msg, out=out):
            out.append(rx.accept(msg))
        h.guarded("receiver", msg, accept)
        if not out:
            continue
        if out[0] is not None:
            accepted += 1
            spec = h.cat.by_id[msg.arbitration_id]
            bad = len(out[0]) != len(spec.signals) or any(not lo <= out[0][i] <= hi for i, lo, hi in spec.range_checks)
            if bad:
                h.crash("receiver", Crash(f"accepted out of range: {out[0]}"), msg)
        # each frame is accepted or counted under exactly one reason (bus/receiver.py)
        if accepted + sum(rejects.values()) != before + 1:
            h.crash("receiver", Crash("a frame was neither accepted nor counted once"), msg)


def hosts(h: Harness, rng: random.Random, n: int) -> None:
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
        nodes, _app = build_flight(h.cat, scn)
        plant_system = PlantSystem(scn)
        try:
            secoc = SecOcConfig(bytes(16)) if rng.random() < 0.5 else None      # hosts with SecOC on or off
            flight = NodeHost(NullBus(), h.cat, nodes, "TICK_DONE_OBC", "flightsw", secoc)
            plant = NodeHost(NullBus(), h.cat, plant_system.plant.nodes, "TICK_DONE_PLANT", "plant", secoc)
            tx: dict[int, Transmitter] = {}
            sync = Transmitter(h.cat.by_id[SYNC_ID])
            sync_mac = time_sender(h.cat, "SYNC", secoc)
            tick = rng.randrange(1000)
            for _ in range(min(n - done, 20_000)):
                done += 1
                r = rng.random()
                if r < 0.05:
                    tick += 1
                    msg = sync.frame_with_counter(tick)
                    if sync_mac is not None:           # with SecOC a SYNC runs after its SYNC_MAC
                        mac = sync_mac.frame_with_counter(tick)
                        h.guarded("hosts", mac, lambda mac=mac: (flight.handle(mac), plant.handle(mac)))
                elif r < 0.8:
                    spec = rng.choice(h.specs[1:] if h.specs[0].frame_id == SYNC_ID else h.specs)
                    t = tx.get(spec.frame_id)
                    if t is None:
                        t = tx[spec.frame_id] = Authenticator(spec, spec.frame_id - SECOC_ID_OFFSET, SecOcConfig(
                            bytes(16))) if spec.has_mac else Transmitter(spec)
                    payload = [_field_value(rng, s) for i, s in enumerate(spec.signals) if i != spec.counter_index]
                    msg = t.frame(*payload)
                else:
                    msg = _mutated_frame(rng, rng.choice(h.specs), rng.randrange(256)) if r < 0.9 \
                        else _random_frame(rng, h.ids)

                def feed(msg=msg):
                    flight.handle(msg)
                    plant.handle(msg)
                h.guarded("hosts", msg, feed)
        finally:
            plant_system.close()
