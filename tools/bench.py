"""`adcs bench`: how fast the wheel loop runs in lockstep, every frame encoded, sent and decoded.

Not a test: numbers to report. Measured in one run, so ratios are comparable on a noisy machine:
  - the three-wheel loop (SYNC, 3 encoders, PWM, commands, telemetry, heartbeats, tick-done) on the
    ``lockstep`` bus and on python-can's ``virtual`` bus, with and without the bus log;
  - the bare transport: one frame sent and received, python-can ``virtual`` vs ``lockstep``.

``--what realtime`` (not part of ``all``: it runs on the wall clock, ten minutes by default): the
default mission in one process with SYNC paced by the wall clock (busy waiting), at speed 1 for
``--realtime-seconds`` (and one probe sleeping between ticks, for comparison), then a search for the highest speed factor without an overrun: doubling
from 2 until a probe overruns, then three bisection steps (``--probe-seconds`` wall seconds per
probe, each from the mission's start).
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import can

from tools import scenario
from tools.wheel_system import WheelSystem


def register(sub) -> None:
    p = sub.add_parser("bench", help="measure lockstep speed (real-time factor, cost per frame)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per wheel-loop run")
    p.add_argument("--plant-seconds", type=float, default=None,
                   help="simulated seconds of the plant-alone run (default: one orbit)")
    p.add_argument("--mission-seconds", type=float, default=600.0,
                   help="simulated seconds of the default mission (from its tumbling start)")
    p.add_argument("--realtime-seconds", type=float, default=600.0,
                   help="wall seconds of the speed-1 real-time run (--what realtime; default 600)")
    p.add_argument("--probe-seconds", type=float, default=60.0,
                   help="wall seconds of each speed probe (--what realtime; default 60)")
    p.add_argument("--what", choices=("all", "wheel", "plant", "mission", "realtime", "firmware"), default="all",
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
            "frames": data.frames, "frames_per_s": round(data.frames / data.wall_s),
            "wall_us_per_frame": round(data.wall_s / data.frames * 1e6, 3)}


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
    from tools.plant_system import PlantSystem
    scn = scenario.load("sensors")
    if seconds is None:
        from tools.plant_system import make_world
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
    from tools.flight_system import build_flight
    from tools.plant_system import PlantSystem
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    nodes, app = build_flight(default_catalogue(), scn)
    system = PlantSystem(scn, flight_nodes=nodes)
    system.plant.measure_busy = system.fsw.measure_busy = True
    system.run()
    adcs = app.scheduler.report()["adcs_1hz"]
    return {"simulated_s": seconds, "wall_s": round(system.wall_s, 3),
            "real_time_factor": round(seconds / system.wall_s, 1), "frames": system.recorder.frames,
            "adcs_cycle_ms_max": adcs["max_run_ms"],
            "flight_host_busy_pct": round(100 * system.fsw.busy_s / system.wall_s, 1),
            "plant_host_busy_pct": round(100 * system.plant.busy_s / system.wall_s, 1)}


def realtime_run(seconds: float, speed: float, busy_wait: bool = True) -> dict:
    """The default mission from its start, SYNC paced by the wall clock at ``speed`` (bus/clock.py)."""
    from tools import mission_run
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}})
    with tempfile.TemporaryDirectory() as tmp:
        summary = mission_run.run(scn, Path(tmp), None, None, None, realtime=True, speed=speed, busy_wait=busy_wait)
    rt = summary["realtime"]
    causes = sorted({e["cause"] for e in rt.pop("overrun_events")})
    return {"speed": speed, "busy_wait": busy_wait, "simulated_s": seconds, "wall_s": round(summary["wall_s"], 2),
            **{k: (round(v, 3) if isinstance(v, float) else v) for k, v in rt.items()},
            "overrun_causes": causes, "adcs_cycle_ms_max": summary["rate_groups"]["adcs_1hz"]["max_run_ms"]}


def realtime_bench(wall_seconds: float, probe_wall_s: float) -> dict:
    """Speed 1 for ``wall_seconds``, then probes of ``probe_wall_s`` wall seconds each: doubling from 2
    while a probe holds zero overruns, then bisecting between the last good and the first bad."""
    main = realtime_run(wall_seconds, 1.0)
    probes = [realtime_run(probe_wall_s, 1.0, busy_wait=False)]          # the same, sleeping between ticks

    def probe(speed: float) -> bool:
        probes.append(realtime_run(probe_wall_s * speed, speed))
        return probes[-1]["overruns"] == 0

    good, bad, speed = None, None, 2.0
    while bad is None and speed <= 64:
        good, bad = (speed, None) if probe(speed) else (good, speed)
        speed *= 2
    lo = good if good is not None else 1.0
    for _ in range(3):
        mid = round((lo + bad) / 2, 3)
        if probe(mid):
            good = lo = mid
        else:
            bad = mid
    return {"speed_1": main, "probes": probes, "highest_zero_overrun_speed": good,
            "lowest_overrun_speed": bad}


def run(args: argparse.Namespace) -> int:
    if not args.seconds > 0:
        raise ValueError(f"--seconds must be > 0, got {args.seconds}")
    result: dict = {}
    if args.what in ("all", "wheel"):
        loop_run(2.0, "lockstep", False)                       # warm-up: imports, caches
        runs = [loop_run(args.seconds, "lockstep", False), loop_run(args.seconds, "lockstep", True),
                loop_run(min(args.seconds, 20.0), "virtual", False)]
        bare = {"virtual_us_per_frame": round(bare_transport_us("virtual"), 3),
                "lockstep_us_per_frame": round(bare_transport_us("lockstep"), 3)}
        main = runs[0]
        result.update({"real_time_factor": main["real_time_factor"], "frames_per_s": main["frames_per_s"],
                       "wall_us_per_frame": main["wall_us_per_frame"], "bare_transport": bare,
                       "loop_cost_vs_bare_virtual": round(main["wall_us_per_frame"] / bare["virtual_us_per_frame"], 2),
                       "runs": runs})
    if args.what in ("all", "plant"):
        result["plant_alone"] = plant_run(args.plant_seconds)
    if args.what in ("all", "mission"):
        result["mission"] = mission_bench(args.mission_seconds)
    if args.what == "realtime":
        result["realtime"] = realtime_bench(args.realtime_seconds, args.probe_seconds)
    if args.what == "firmware":
        result["firmware"] = f = firmware_bench()
        if not args.json:
            for name in ("python", "c"):
                print(f"wheel firmware {name:>6}: {f[name]['node_us_per_tick']} us per tick (node alone), "
                      f"wheel loop {f[name]['wheel_loop_real_time_factor']}x real time")
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    for r in result.get("runs", []):
        print(f"wheel loop {r['interface']:>9} log={str(r['bus_log']):<5} {r['real_time_factor']:>7}x real time, "
              f"{r['frames_per_s']:>8} frames/s, {r['wall_us_per_frame']} us/frame")
    if "bare_transport" in result:
        bare = result["bare_transport"]
        print(f"bare transport: virtual {bare['virtual_us_per_frame']} us/frame, "
              f"lockstep {bare['lockstep_us_per_frame']} us/frame")
    if "plant_alone" in result:
        p = result["plant_alone"]
        print(f"plant alone, all sensors: {p['simulated_s']} s in {p['wall_s']} s = {p['real_time_factor']}x real time")
    if "mission" in result:
        m = result["mission"]
        print(f"default mission: {m['simulated_s']} s in {m['wall_s']} s = {m['real_time_factor']}x real time "
              f"(flight host busy {m['flight_host_busy_pct']} %, plant host {m['plant_host_busy_pct']} %)")
    if "realtime" in result:
        r = result["realtime"]
        for p in [r["speed_1"], *r["probes"]]:
            print(f"real time x{p['speed']:<6} {'busy' if p['busy_wait'] else 'sleep'} {p['wall_s']:>7} s wall: lateness p50/p99/max "
                  f"{p['lateness_ms_p50']}/{p['lateness_ms_p99']}/{p['lateness_ms_max']} ms, "
                  f"{p['overruns']} overruns in {p['ticks']} ticks")
        print(f"highest speed factor without an overrun: {r['highest_zero_overrun_speed']} "
              f"(lowest with one: {r['lowest_overrun_speed']})")
    return 0
