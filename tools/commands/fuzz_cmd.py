"""`adcs fuzz --budget N`: feed N generated inputs to everything that parses outside input; 0 crashes.

Targets (in tools/fuzz/) and their share of the budget (an input is one frame, one hub command,
one chunk of hub stream, one bus log line or one whole file):

    codecs      the DBC's compiled pack/unpack/decode: random fields round-trip, random bytes decode
    receiver    bus/receiver.py on arbitrary and mutated frames: accepted in range or counted once
    hosts       the flight host (drivers, ADCS, wheel firmware) and the plant host (devices,
                dynamics) on CRC-valid frames with nonsense fields, garbage frames and SYNCs
    hub_parser  the hub's ``send`` parser against an independent reference (regular expressions)
    hub_stream  a live hub on 127.0.0.1 fed random byte streams: it keeps serving and never
                forwards a frame with an invalid id
    bus_log     candump lines (mutated) through `adcs bus decode|stats`' reader: frames or ValueError
    scenario    mutated scenario files through tools/scenario.py: a Scenario or ValueError
    fault_campaign  mutated fault campaign files through tools/campaigns/fault_campaign.py: faults or ValueError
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
import sys
import time
from pathlib import Path
from typing import Callable

from tools.commands.parsers import command_parser
from tools.fuzz import files, frames, hub, mavlink
from tools.fuzz.harness import Harness

# every target (tools/fuzz/) with its share of the budget, in the order they run
TARGETS: dict[str, tuple[Callable[[Harness, random.Random, int], None], float]] = {
    "codecs": (frames.codecs, 0.22), "receiver": (frames.receiver, 0.30), "hosts": (frames.hosts, 0.12),
    "hub_parser": (hub.hub_parser, 0.24), "hub_stream": (hub.hub_stream, 0.02), "bus_log": (files.bus_log, 0.06),
    "scenario": (files.scenario, 0.005), "fault_campaign": (files.fault_campaign, 0.005),
    "mc_campaign": (files.mc_campaign, 0.001), "runs_csv": (files.runs_csv, 0.001),
    "key_files": (files.key_files, 0.002), "mavlink": (mavlink.mavlink, 0.026)}
SHARES = {name: share for name, (_target, share) in TARGETS.items()}


def register(sub) -> None:
    p = command_parser(sub, "fuzz", "fuzz every parser of outside input with a stated budget", __doc__)
    from tools.commands.cli import positive_int
    p.add_argument("--budget", type=positive_int, default=1_000_000, help="inputs in all (default 1000000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the input generator (default 1)")
    p.add_argument("--only", action="append", choices=sorted(SHARES), default=None,
                   help="fuzz only this target (repeatable); the budget is shared among those given")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--out", type=Path, default=None, help="write the crashes (target, error, input) as JSON here")
    p.set_defaults(func=run)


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
    harness = Harness(seed)
    report: dict = {"budget": budget, "seed": seed, "targets": {}}
    start = time.perf_counter()
    try:
        for target in targets:
            rng = random.Random(f"{seed}:{target}")
            t0 = time.perf_counter()
            try:
                TARGETS[target][0](harness, rng, plan[target])
            except Exception as exc:            # the harness around a target failed: a crash too
                harness.crash(target, exc, "(setup)")
            report["targets"][target] = {"inputs": harness.ran[target], "planned": plan[target],
                                         "crashes": harness.counts[f"{target}_crashes"],
                                         "wall_s": round(time.perf_counter() - t0, 2)}
    finally:
        harness.close()
    report["inputs"] = sum(t["inputs"] for t in report["targets"].values())
    report["crashes"] = sum(t["crashes"] for t in report["targets"].values())
    report["wall_s"] = round(time.perf_counter() - start, 2)
    report["crash_inputs"] = harness.crashes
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
