"""Fuzz targets on the files and lines users hand to the tools, each to load or be refused with
ValueError: ``bus_log`` (candump lines), ``scenario``, ``fault_campaign``, ``mc_campaign`` (Monte
Carlo campaign files), ``runs_csv`` (resumed journals) and ``key_files`` (SecOC, MAVLink key and
passphrase files). What each feeds and checks: the target list of tools/commands/fuzz_cmd.py
(`adcs fuzz --help`).
"""
from __future__ import annotations

import json
import random

import can

from tools.fuzz.harness import Crash, Harness
from tools.fuzz.mutate import TOML_KEYS, TOML_VALUES, mutate_text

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


def bus_log(h: Harness, rng: random.Random, n: int) -> None:
    from tools.analysis.bus_log_reader import read_bus_log
    base = ["(0.000000) can0 080#0000000027", "(0.005000) can0 121#01F40A00D7", "(0.010000) can0 7A0#0200000000",
            "(1.000000) can0 335#R", "(2.000000) can0 12345678#00", "(3.0) can0 123##1001", "(4.0) 1 123#00 R"]
    done = 0
    path = h.tmp / "fuzz.log"
    while done < n:
        lines = [mutate_text(rng, rng.choice(base), values=["", "#", "R", "zz", "-1", "nan"], keys=["x"]).strip()
                 for _ in range(min(n - done, 20))]
        done += len(lines)
        text = "\n".join(lines) + "\n"
        path.write_text(text, encoding="utf-8", errors="replace")

        def read(path=path):
            for msg in read_bus_log(path):
                if not isinstance(msg, can.Message):
                    raise Crash("the reader yielded something else than a can.Message")
        h.guarded("bus_log", text, read, (ValueError,), inputs=len(lines))


def scenario(h: Harness, rng: random.Random, n: int) -> None:
    from tools import scenario
    texts = [p.read_text() for p in sorted(scenario.SCENARIO_DIR.glob("*.toml"))]
    path = h.tmp / "fuzz.toml"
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
        h.guarded("scenario", text, load, (ValueError, FileNotFoundError))


def fault_campaign(h: Harness, rng: random.Random, n: int) -> None:
    from tools.campaigns.fault_campaign import DEFAULT_CAMPAIGN, FAULT_KEYS, load_campaign
    base = "\n".join(_toml_fault(f) for f in DEFAULT_CAMPAIGN)
    path = h.tmp / "campaign.toml"
    for _ in range(n):
        text = mutate_text(rng, base)
        path.write_text(text, encoding="utf-8", errors="surrogatepass")

        def load(path=path):
            faults = load_campaign(path)
            if not faults or not all(f["kind"] in FAULT_KEYS for f in faults):
                raise Crash("a campaign loaded with an unknown kind")
        h.guarded("fault_campaign", text, load, (ValueError,))


def mc_campaign(h: Harness, rng: random.Random, n: int) -> None:
    from tools.campaigns import campaign
    path = h.tmp / "montecarlo.toml"
    for _ in range(n):
        text = mutate_text(rng, rng.choice(MC_CAMPAIGNS), values=MC_VALUES, keys=MC_KEYS)
        path.write_text(text, encoding="utf-8", errors="surrogatepass")

        def load(path=path):
            camp = campaign.load(path)
            if not 1 <= camp.runs <= campaign.MAX_RUNS:
                raise Crash(f"a campaign of {camp.runs} runs loaded")
            camp.draw(camp.runs - 1)                  # its last run can be drawn
        h.guarded("mc_campaign", text, load, (ValueError,))


def runs_csv(h: Harness, rng: random.Random, n: int) -> None:
    from tools.campaigns import store
    out = h.tmp / "journal"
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
        h.guarded("runs_csv", text, resume, (ValueError,))


def key_files(h: Harness, rng: random.Random, n: int) -> None:
    from bus.secoc import KEY_MAX_BYTES, KEY_MIN_BYTES, load_key_file
    from flightsw.tmtc.keys import KEY_BYTES, load_key, load_passphrase_file
    path = h.tmp / "fuzz.key"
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
        h.guarded("key_files", data, load, (ValueError,))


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
