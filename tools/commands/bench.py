"""`adcs bench`: how fast the wheel loop runs in lockstep, every frame encoded, sent and decoded.

Not a test: numbers to report. Measured in one run, so ratios are comparable on a noisy machine:
  - the three-wheel loop (SYNC, 3 encoders, PWM, commands, telemetry, heartbeats, tick-done) on the
    ``lockstep`` bus and on python-can's ``virtual`` bus, with and without the bus log;
  - the bare transport: one frame sent and received, python-can ``virtual`` vs ``lockstep``.

``all`` also runs the default mission as a user runs it (``adcs sim``, compressed bus log and
telemetry) besides the mission without a log, and gives every figure with its cost per frame as
a multiple of one bare python-can ``virtual`` send + receive measured in the same run (the
machine-independent figure).

``--what link``: the ground-link figures (300 s of the mission by default): no link, the link with
nobody listening, one ``adcs tlm record`` client in another process at the default streams, and
every stream at 50 Hz; messages sent, received and lost. ``--what two-process``: ``adcs fsw`` and
``adcs plant`` as separate processes in lockstep over the socketcand hub on 127.0.0.1 (with
``--priority N``: two rounds, each at normal priority and then with all three at SCHED_FIFO N).

``--what engine``: the 5 ms path's cost per tick on the pure-Python path and the C engine, wall time
and (valgrind installed) instructions per tick (tools/commands/bench_engine.py, docs/tick-engine.md).

``--what realtime`` (not part of ``all``: it runs on the wall clock, ten minutes by default): first
the machine's own floor, the wake-up latency of a 5 ms timer loop (``cyclictest`` from rt-tests, at
``--priority`` or normal priority; a bare Python sleep loop where it is missing), then the default
mission in one process with SYNC paced by the wall clock at speed 1 for ``--realtime-seconds``
(busy waiting, and one probe sleeping between ticks for comparison; with ``--priority N``:
SCHED_FIFO N, memory locked, sleep-then-spin), then a search for the highest speed factor without
an overrun: doubling from 2 until a probe overruns, then three bisection steps (``--probe-seconds``
wall seconds per probe, each from the mission's start).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

from tools import realtime_priority, scenario
from tools.commands.bench_engine import engine_bench, print_engine
from tools.commands.parsers import command_parser
from tools.composition.wheel_system import WheelSystem
from tools.loopback import free_port


def register(sub) -> None:
    p = command_parser(sub, "bench", "measure lockstep speed (real-time factor, cost per frame)", __doc__)
    p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per wheel-loop run")
    p.add_argument("--plant-seconds", type=float, default=None,
                   help="simulated seconds of the plant-alone run (default: one orbit)")
    p.add_argument("--mission-seconds", type=float, default=600.0,
                   help="simulated seconds of the default mission (from its tumbling start)")
    p.add_argument("--realtime-seconds", type=float, default=600.0,
                   help="wall seconds of the speed-1 real-time run (--what realtime; default 600)")
    p.add_argument("--probe-seconds", type=float, default=60.0,
                   help="wall seconds of each speed probe (--what realtime; default 60)")
    p.add_argument("--floor-seconds", type=float, default=60.0,
                   help="wall seconds of the machine's own timer floor (--what realtime: cyclictest, else a "
                        "bare loop; default 60)")
    realtime_priority.add_argument(p, "with --what realtime or two-process: ")
    p.add_argument("--link-seconds", type=float, default=300.0, help="simulated seconds of each link run")
    p.add_argument("--two-process-seconds", type=float, default=60.0,
                   help="simulated seconds of the two-process run (--what two-process)")
    p.add_argument("--what", choices=("all", "wheel", "plant", "mission", "realtime", "link", "two-process",
                                       "firmware", "engine"),
                   default="all",
                   help="which benchmarks to run")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def bare_transport_us(interface: str, n: int = 20000) -> float:
    """Wall microseconds per frame for send + recv between two buses of ``interface``."""
    a = can.Bus(interface=interface, channel="bench-bare")
    b = can.Bus(interface=interface, channel="bench-bare")
    msg = can.Message(arbitration_id=0x121, data=b"\x00\x10\x01\x8f", is_extended_id=False)
    try:
        start = time.perf_counter()
        for _ in range(n):
            a.send(msg)
            b.recv(0)
        return (time.perf_counter() - start) / n * 1e6
    finally:
        a.shutdown()
        b.shutdown()


def loop_run(seconds: float, interface: str, log: bool) -> dict:
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": seconds}})
    with tempfile.TemporaryDirectory() as tmp:
        system = WheelSystem(scn, interface=interface, log_path=Path(tmp) / "bus.log" if log else None,
                             record_truth=False)
        data = system.run()
    return {"interface": interface, "bus_log": log, "simulated_s": seconds,
            "wall_s": round(data.wall_s, 3), "real_time_factor": round(seconds / data.wall_s, 1),
            "frames": data.frames, "frames_per_s": round(data.frames / data.wall_s)}


def firmware_bench(ticks: int = 100_000, loop_seconds: float = 20.0) -> dict:
    """The wheel controller firmware, Python (reference) against C (flightsw/wheel/c/, through ctypes):
    the node alone per 5 ms tick (an encoder sample, on_sync, a command every 20 ticks, speed mode,
    frames sent into a list), best of three; then the three-wheel loop on the lockstep bus with each."""
    from bus.catalogue import default_catalogue
    from flightsw.wheel.c import wheel_controller
    cat, out = default_catalogue(), {}
    for firmware in ("python", "c"):
        best = float("inf")
        for _ in range(3):
            node, sent = wheel_controller(cat, "X", firmware), []
            on_enc, on_cmd, on_sync = node._on_encoder, node._on_command, node.on_sync
            start = time.perf_counter()
            for tick in range(ticks):
                on_enc(((tick * 100) & 4095, 1, tick & 255))
                if tick % 20 == 10:
                    on_cmd((2, (tick // 20) & 15, 2000))
                on_sync(tick, sent.append)
            best = min(best, time.perf_counter() - start)
        scn = scenario.load("wheel-step", {"scenario": {"duration_s": loop_seconds}, "wheel": {"firmware": firmware}})
        data = WheelSystem(scn, record_truth=False).run()
        out[firmware] = {"node_us_per_tick": round(best / ticks * 1e6, 3),
                         "wheel_loop_real_time_factor": round(loop_seconds / data.wall_s, 1)}
    out["c_over_python_node_cost"] = round(out["c"]["node_us_per_tick"] / out["python"]["node_us_per_tick"], 2)
    return out


def plant_run(seconds: float | None) -> dict:
    """The plant alone (no flight software), every sensor on the bus, default dynamics step."""
    from tools.composition.plant_system import PlantSystem
    scn = scenario.load("sensors")
    if seconds is None:
        from tools.composition.plant_system import make_world
        seconds = round(make_world(scn).period_s, 1)
    scn = scenario.load("sensors", {"scenario": {"duration_s": seconds}})
    system = PlantSystem(scn)
    system.run()
    return {"simulated_s": seconds, "wall_s": round(system.wall_s, 3),
            "real_time_factor": round(seconds / system.wall_s, 1), "frames": system.recorder.frames,
            "frames_per_s": round(system.recorder.frames / system.wall_s),
            "dynamics_steps": system.spacecraft.steps}


def mission_bench(seconds: float) -> dict:
    """The default mission scenario: flight software and plant in lockstep, no bus log."""
    from bus.catalogue import default_catalogue
    from tools.composition.flight_system import build_flight
    from tools.composition.plant_system import PlantSystem
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    nodes, app = build_flight(default_catalogue(), scn)
    system = PlantSystem(scn, flight_nodes=nodes)
    system.plant.measure_busy = system.fsw.measure_busy = True
    system.run()
    adcs = app.scheduler.report(wall_clock=True)["adcs_1hz"]        # a speed bench: the wall clock is its figure
    return {"simulated_s": seconds, "wall_s": round(system.wall_s, 3),
            "real_time_factor": round(seconds / system.wall_s, 1), "frames": system.recorder.frames,
            "adcs_cycle_ms_max": adcs["max_run_ms"],
            "flight_host_busy_pct": round(100 * system.fsw.busy_s / system.wall_s, 1),
            "plant_host_busy_pct": round(100 * system.plant.busy_s / system.wall_s, 1)}


def user_mission_bench(seconds: float) -> dict:
    """The default mission as ``adcs sim`` runs it: bus.log.gz, telemetry.csv, plots, summary."""
    from tools.composition import mission_run
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary = mission_run.run(scn, Path(tmp), None, None, None)
        wall = time.perf_counter() - start
        log_mb = (Path(tmp) / "bus.log.gz").stat().st_size / 1e6
    return {"simulated_s": seconds, "wall_s": round(wall, 3), "run_wall_s": round(summary["wall_s"], 3),
            "real_time_factor": round(seconds / wall, 1), "frames": summary["frames"],
            "bus_log_gz_mb": round(log_mb, 2)}


def _bound(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


def link_run(seconds: float, case: str, tmp: Path) -> dict:
    """One mission run with the ground link in ``case``: none, idle (nobody listens), default
    (one recorder in another process, default stream rates) or all50 (every stream at 50 Hz)."""
    from bus.catalogue import default_catalogue
    from flightsw.tmtc import keys
    from flightsw.tmtc.link import MavlinkLink
    from flightsw.tmtc.streams import STREAMS
    from tools.composition.flight_system import build_flight
    from tools.composition.plant_system import PlantSystem
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    nodes, app = build_flight(default_catalogue(), scn)
    link = recorder = None
    result: dict = {"case": case, "simulated_s": seconds}
    if case != "none":
        key_file = tmp / f"{case}.key"
        key = keys.write_new_key(key_file)
        port = free_port(socket.SOCK_DGRAM)
        if case != "idle":                            # the ground station listens; the vehicle sends to it
            recorder = subprocess.Popen(
                [sys.executable, "-m", "tools.commands.cli", "tlm", "record", str(tmp / f"{case}.tlog"), "--json",
                 "--link", f"udpin:127.0.0.1:{port}", "--key", str(key_file), "--duration", "3600",
                 "--timeout", "5"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            deadline = time.monotonic() + 30
            while not _bound(port):
                if time.monotonic() > deadline or recorder.poll() is not None:
                    recorder.kill()
                    raise RuntimeError(f"link bench: the recorder did not start: {recorder.communicate()[1][-500:]}")
                time.sleep(0.05)
        link = MavlinkLink(app, f"udpout:127.0.0.1:{port}", key)
        if case == "all50":
            for name, *_ in STREAMS:
                link.link_params.set_param(name, 50.0)
        nodes.append(link)
    system = PlantSystem(scn, flight_nodes=nodes)
    if link is not None:
        link.host = system.fsw
    try:
        system.run()
    finally:
        if link is not None:
            result["sent"] = link.report().get("tx_packets", 0)
            link.close()
    result.update(wall_s=round(system.wall_s, 3), real_time_factor=round(seconds / system.wall_s, 1))
    if recorder is not None:
        out, err = recorder.communicate(timeout=60)
        rec = json.loads(out.strip().splitlines()[-1]) if out.strip() else {"messages": 0, "lost": None}
        result.update(received=rec["messages"], lost=rec["lost"],
                      received_per_wall_s=round(rec["messages"] / system.wall_s))
    return result


def link_bench(seconds: float) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        return [link_run(seconds, case, Path(tmp)) for case in ("none", "idle", "default", "all50")]


def two_process_bench(seconds: float, priority: int | None = None) -> dict:
    """``adcs fsw`` and ``adcs plant`` in lockstep as two processes over the hub on 127.0.0.1; with
    ``priority`` all three (the hub a thread here) at SCHED_FIFO ``priority``."""
    from bus.socketcand_hub import LOOPBACK, SocketcandHub
    notes = _set_policy(priority)
    hub = SocketcandHub()
    port = hub.start()                     # its thread takes this thread's policy
    _set_policy(None)
    common = ["--scenario", "mission", "--duration", str(seconds), "--interface", "socketcand",
              "--channel", "can0", "--host", LOOPBACK, "--port", str(port)]
    if priority is not None:
        common += ["--priority", str(priority)]
    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "tools.commands.cli", "fsw", *common],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        if not hub.wait_clients(1, 30.0):
            raise RuntimeError("two-process bench: adcs fsw did not connect to the hub")
        procs.append(subprocess.Popen([sys.executable, "-m", "tools.commands.cli", "plant", *common],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        outs = [p.communicate(timeout=max(120.0, seconds * 2)) for p in reversed(procs)]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        hub.stop()
    plant = json.loads(outs[0][0].strip().splitlines()[-1])
    return {"simulated_s": seconds, "priority": priority, "priority_notes": notes, "wall_s": plant["wall_s"],
            "real_time_factor": plant["real_time_factor"], "frames": plant["frames"],
            "hub_frames_in": hub.stats.frames_in, "error": plant["error"]}


def two_process_rounds(seconds: float, priority: int | None, rounds: int = 2) -> list[dict]:
    """Interleaved: normal priority, then (with ``priority``) SCHED_FIFO, ``rounds`` times."""
    cases = [None, priority] if priority is not None else [None]
    return [two_process_bench(seconds, p) for _ in range(rounds) for p in cases]


def _set_policy(priority: int | None) -> list[str]:
    """This thread at SCHED_FIFO ``priority`` (notes where refused), or back to normal for None."""
    if priority is not None:
        return realtime_priority.apply(priority)
    if hasattr(os, "SCHED_OTHER"):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return []


def realtime_run(seconds: float, speed: float, busy_wait: bool = True) -> dict:
    """The default mission from its start, SYNC paced by the wall clock at ``speed`` (bus/clock.py)."""
    from tools.composition import mission_run
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    with tempfile.TemporaryDirectory() as tmp:
        summary = mission_run.run(scn, Path(tmp), None, None, None, realtime=True, speed=speed, busy_wait=busy_wait)
    rt = summary["realtime"]
    causes = sorted({e["cause"] for e in rt.pop("overrun_events")})
    return {"speed": speed, "busy_wait": busy_wait, "simulated_s": seconds, "wall_s": round(summary["wall_s"], 2),
            **{k: (round(v, 3) if isinstance(v, float) else v) for k, v in rt.items()},
            "overrun_causes": causes, "adcs_cycle_ms_max": summary["rate_groups"]["adcs_1hz"]["max_run_ms"]}


FLOOR_INTERVAL_US = 5000        # the timer floor's period: one tick of bus/contract.py's TICK_S at speed 1


def cyclictest_floor(seconds: float, priority: int | None) -> dict | None:
    """``cyclictest -m -p P -i 5000 -D S -q -h 5000``: wake-up latency (us) of a 5 ms timer thread and
    how many wake-ups came more than a period late (its histogram's overflows); None without it."""
    exe = shutil.which("cyclictest")
    if exe is None:
        return None
    cmd = [exe, "-m", "-i", str(FLOOR_INTERVAL_US), "-D", str(max(1, round(seconds))), "-q",
           "-h", str(FLOOR_INTERVAL_US)] + (["-p", str(priority)] if priority is not None else [])
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    fields = dict(line[2:].split(": ", 1) for line in proc.stdout.splitlines()
                  if line.startswith("# ") and ": " in line)
    try:
        return {"tool": " ".join(["cyclictest", *cmd[1:]]), "samples": int(fields["Total"]),
                "min_us": int(fields["Min Latencies"]), "avg_us": int(fields["Avg Latencies"]),
                "max_us": int(fields["Max Latencies"]), "late": int(fields["Histogram Overflows"])}
    except (KeyError, ValueError):
        return None                 # refused (e.g. -p without permission) or an unknown output: bare loop


def bare_loop_floor(seconds: float) -> dict:
    """The same as cyclictest in this process (at its priority): sleep to each 5 ms deadline, record
    how late the wake-up was."""
    period, lat = FLOOR_INTERVAL_US / 1e6, []
    start = time.perf_counter()
    for i in range(1, max(1, int(seconds / period)) + 1):
        deadline = start + i * period
        time.sleep(max(0.0, deadline - time.perf_counter()))
        lat.append(time.perf_counter() - deadline)
    us = sorted(x * 1e6 for x in lat)
    return {"tool": "python sleep loop", "samples": len(us), "min_us": round(us[0]),
            "avg_us": round(sum(us) / len(us)), "max_us": round(us[-1]),
            "late": sum(x > FLOOR_INTERVAL_US for x in us)}


def realtime_bench(wall_seconds: float, probe_wall_s: float, floor_s: float = 60.0,
                   priority: int | None = None) -> dict:
    """The timer floor, then speed 1 for ``wall_seconds``, then probes of ``probe_wall_s`` wall seconds
    each: doubling from 2 while a probe holds zero overruns, then bisecting between the last good and
    the first bad. With ``priority``: SCHED_FIFO and locked memory first, pacing by sleep-then-spin."""
    notes = realtime_priority.apply(priority) if priority is not None else []
    for note in notes:
        print(f"adcs bench: {note}", file=sys.stderr, flush=True)
    floor = cyclictest_floor(floor_s, priority) or bare_loop_floor(floor_s)
    busy = priority is None
    main = realtime_run(wall_seconds, 1.0, busy_wait=busy)
    probes = [] if priority is not None else [realtime_run(probe_wall_s, 1.0, busy_wait=False)]  # sleeping

    def probe(speed: float) -> bool:
        probes.append(realtime_run(probe_wall_s * speed, speed, busy_wait=busy))
        return probes[-1]["overruns"] == 0

    good, bad, speed = None, None, 2.0
    while bad is None and speed <= 64:
        good, bad = (speed, None) if probe(speed) else (good, speed)
        speed *= 2
    lo = good if good is not None else 1.0
    for _ in range(3 if bad is not None else 0):
        mid = round((lo + bad) / 2, 3)
        if probe(mid):
            good = lo = mid
        else:
            bad = mid
    return {"floor": floor, "priority": priority, "priority_notes": notes, "speed_1": main, "probes": probes,
            "highest_zero_overrun_speed": good, "lowest_overrun_speed": bad}


def _vs_bare(run: dict, bare_us: float) -> dict:
    """A figure with its wall time per frame as a multiple of one bare ``virtual`` send + receive."""
    us = run["wall_s"] / run["frames"] * 1e6
    return {**run, "wall_us_per_frame": round(us, 3), "per_frame_vs_bare_virtual": round(us / bare_us, 3)}


def run(args: argparse.Namespace) -> int:
    if not args.seconds > 0:
        raise ValueError(f"--seconds must be > 0, got {args.seconds}")
    if args.priority is not None and args.what not in ("realtime", "two-process"):
        raise ValueError(f"--priority {args.priority}: only --what realtime and --what two-process use it; "
                         "expected --what realtime|two-process --priority N")
    if not args.floor_seconds > 0:
        raise ValueError(f"--floor-seconds must be > 0, got {args.floor_seconds}")
    result: dict = {}
    bare = None
    if args.what in ("all", "wheel", "plant", "mission"):
        bare = {"virtual_us_per_frame": round(bare_transport_us("virtual"), 3),
                "lockstep_us_per_frame": round(bare_transport_us("lockstep"), 3)}
        result["bare_transport"] = bare
    if args.what in ("all", "wheel"):
        loop_run(2.0, "lockstep", False)                       # warm-up: imports, caches
        runs = [_vs_bare(r, bare["virtual_us_per_frame"]) for r in (
            loop_run(args.seconds, "lockstep", False), loop_run(args.seconds, "lockstep", True),
            loop_run(min(args.seconds, 20.0), "virtual", False))]
        main = runs[0]
        result.update({"real_time_factor": main["real_time_factor"], "frames_per_s": main["frames_per_s"],
                       "wall_us_per_frame": main["wall_us_per_frame"],
                       "loop_cost_vs_bare_virtual": main["per_frame_vs_bare_virtual"], "runs": runs})
    if args.what in ("all", "plant"):
        result["plant_alone"] = _vs_bare(plant_run(args.plant_seconds), bare["virtual_us_per_frame"])
    if args.what in ("all", "mission"):
        result["mission"] = _vs_bare(mission_bench(args.mission_seconds), bare["virtual_us_per_frame"])
        result["mission_as_user_runs_it"] = _vs_bare(user_mission_bench(args.mission_seconds),
                                                     bare["virtual_us_per_frame"])
    if args.what == "link":
        result["link"] = link_bench(args.link_seconds)
    if args.what == "two-process":
        result["two_process"] = two_process_rounds(args.two_process_seconds, args.priority)
    if args.what == "realtime":
        result["realtime"] = realtime_bench(args.realtime_seconds, args.probe_seconds, args.floor_seconds,
                                            args.priority)
    if args.what == "firmware":
        result["firmware"] = firmware_bench()
    if args.what == "engine":
        result["engine"] = engine_bench(min(args.seconds, 20.0), min(args.mission_seconds, 60.0))
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    _print(result)
    return 0


def _print(result: dict) -> None:
    if "bare_transport" in result:
        bare = result["bare_transport"]
        print(f"bare transport: virtual {bare['virtual_us_per_frame']} us/frame, "
              f"lockstep {bare['lockstep_us_per_frame']} us/frame")
    for r in result.get("runs", []):
        print(f"wheel loop {r['interface']:>9} log={str(r['bus_log']):<5} {r['real_time_factor']:>7}x real time, "
              f"{r['wall_us_per_frame']} us/frame = {r['per_frame_vs_bare_virtual']} x bare virtual")
    for key, label in (("plant_alone", "plant alone, all sensors"), ("mission", "default mission, no log"),
                       ("mission_as_user_runs_it", "default mission as adcs sim runs it")):
        if key in result:
            m = result[key]
            print(f"{label}: {m['simulated_s']} s in {m['wall_s']} s = {m['real_time_factor']}x real time, "
                  f"{m['wall_us_per_frame']} us/frame = {m['per_frame_vs_bare_virtual']} x bare virtual")
    for r in result.get("link", []):
        extra = (f", {r['received']} of {r['sent']} received ({r['received_per_wall_s']}/s), {r['lost']} lost"
                 if "received" in r else "")
        print(f"ground link {r['case']:>7}: {r['real_time_factor']}x real time{extra}")
    for t in result.get("two_process", []):
        prio = "normal priority" if t["priority"] is None else f"SCHED_FIFO {t['priority']}"
        print(f"two processes over the hub, {prio}: {t['simulated_s']} s in {t['wall_s']} s = "
              f"{t['real_time_factor']}x real time" + "".join(f"; {n}" for n in t["priority_notes"])
              + ("" if t["error"] is None else ", error: " + t["error"]))
    for name in ("python", "c") if "firmware" in result else ():
        f = result["firmware"][name]
        print(f"wheel firmware {name:>6}: {f['node_us_per_tick']} us per tick (node alone), "
              f"wheel loop {f['wheel_loop_real_time_factor']}x real time")
    if "engine" in result:
        print_engine(result["engine"])
    if "realtime" in result:
        r = result["realtime"]
        f = r["floor"]
        print(f"machine floor ({f['tool']}): wake-up latency min/avg/max {f['min_us']}/{f['avg_us']}/"
              f"{f['max_us']} us, {f['late']} of {f['samples']} more than {FLOOR_INTERVAL_US} us late")
        print(f"priority: {'normal' if r['priority'] is None else 'SCHED_FIFO ' + str(r['priority'])}"
              + "".join(f"; {n}" for n in r["priority_notes"]))
        for p in [r["speed_1"], *r["probes"]]:
            print(f"real time x{p['speed']:<6} {'busy' if p['busy_wait'] else 'sleep'} {p['wall_s']:>7} s wall: lateness p50/p99/max "
                  f"{p['lateness_ms_p50']}/{p['lateness_ms_p99']}/{p['lateness_ms_max']} ms, "
                  f"{p['overruns']} overruns in {p['ticks']} ticks")
        print(f"highest speed factor without an overrun: {r['highest_zero_overrun_speed']} "
              f"(lowest with one: {r['lowest_overrun_speed']})")
