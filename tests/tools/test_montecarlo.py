"""`adcs montecarlo`: campaign checks, seeds, statistics, and the engine on a LocalCluster, on a
`dask scheduler` with two `dask worker` processes, killed with -9 and resumed (same table each time)."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tools.commands.cli import main
from tools.campaigns import campaign, stats, task
from tools.campaigns.metrics import Requirement
from tools.loopback import free_port

RUNS, DURATION = 4, "20"
ADCS = [sys.executable, "-m", "tools.commands.cli"]
REPO = Path(__file__).resolve().parents[2]


def _table(out: Path) -> list[dict[str, str]]:
    """runs.csv in run order without the wall-clock column."""
    rows = list(csv.DictReader(open(out / "runs.csv", newline="")))
    for r in rows:
        r.pop("wall_s")
    return sorted(rows, key=lambda r: int(r["run"]))


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mc") / "local"
    assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out), "--workers", "2"]) == 0
    return out


def test_run_k_has_the_seeds_of_spawn_and_the_same_draws_in_any_campaign_size():
    c = campaign.load(None, runs=3, duration_s=20.0)
    big = campaign.load(None, runs=200, duration_s=20.0)
    children = np.random.SeedSequence(c.seed).spawn(5)
    for k in range(3):
        seed, values, over, told = c.draw(k)
        assert (seed, values, told) == (big.draw(k)[:2] + big.draw(k)[3:])
        expected = int(children[k].spawn(2)[1].generate_state(1, np.uint64)[0]) & (2**63 - 1)
        assert seed == expected == over["scenario"]["seed"]
    assert c.draw(0)[1] != c.draw(1)[1]
    q = [c.draw(k)[1][f"spacecraft.initial_q_bi[{i}]"] for k in range(3) for i in range(4)]
    assert np.allclose(np.linalg.norm(np.reshape(q, (3, 4)), axis=1), 1.0)


def test_the_default_campaign_disperses_at_least_the_engineers_list():
    c = campaign.load(None)
    paths = {d.param.path for d in c.dispersions}
    assert c.runs >= 50
    assert {"spacecraft.inertia_kg_m2", "spacecraft.residual_dipole_am2", "magnetometer.bias_sbc_nt",
            "star_tracker.boresight_sbc", "wheel.coulomb_friction_nm", "spacecraft.initial_q_bi",
            "spacecraft.initial_rate_orc_deg_s", "world.start_utc"} <= paths


def test_a_calibrated_parameter_reaches_the_flight_as_the_truth_plus_its_residual():
    c = campaign.load(None)
    residuals = []
    for k in range(40):
        _, values, over, told = c.draw(k)
        true = np.array(over["star_tracker"]["boresight_sbc"])
        residual = np.array([values[f"calibration.star_tracker.boresight_sbc[{i}]"] for i in range(3)])
        assert np.allclose(told["star_tracker_boresight_sbc"], true + residual, rtol=0, atol=1e-15)
        residuals.append(residual)
    sigma = campaign.DEFAULT_CALIBRATION["star_tracker.boresight_sbc"]["sigma"]
    assert 0.7 * sigma < np.std(residuals) < 1.3 * sigma
    with_none = campaign.build("mission", campaign.DEFAULT_SEED, 2, None, campaign.DEFAULT_DISPERSIONS, None, "t")
    assert with_none.draw(0)[3] == {} and with_none.draw(0)[1] == {k: v for k, v in c.draw(0)[1].items()
                                                                  if not k.startswith("calibration.")}


@pytest.mark.parametrize("text, needle", [
    ('"magnetometer.bias_sbc_nt" = { sigma = 1.0 }', "the flight software has no model of it"),
    ('"star_tracker.boresight_sbc[0]" = { sigma = 1e-5 }', "the flight is told the whole vector"),
    ('"star_tracker.boresight_sbc" = { sigma = [1e-5, 1e-5] }', "expected { sigma = a number or a list of 3"),
    ('"star_tracker.boresight_sbc" = { sigma = -1.0 }', "expected { sigma"),
    ('"star_tracker.boresight_sbc" = { sigma = 0.02 }', "each 0 .. 0.01 (1 % of the parameter's size)"),
    ('"spacecraft.inertia_kg_m2" = { sigma = nan }', "expected { sigma"),
    ('"star_tracker.boresight_sbc" = { mean = 1.0 }', "expected { sigma")])
def test_a_bad_calibration_is_named(tmp_path, text, needle):
    path = tmp_path / "c.toml"
    path.write_text(f"[calibration]\n{text}\n")
    with pytest.raises(ValueError, match=r"\[calibration\]") as exc:
        campaign.load(path)
    assert needle in str(exc.value)


def test_normal_draws_are_truncated_at_three_sigma():
    text = '[dispersions]\n"spacecraft.residual_dipole_am2" = { dist = "normal", mean = 0.0, sigma = 0.01 }\n'
    c = campaign.build("mission", 7, 10, 20.0, __import__("tomllib").loads(text)["dispersions"], None, "t")
    rng = np.random.default_rng(3)
    x = np.array([c.dispersions[0].draw(rng) for _ in range(3000)])
    assert np.abs(x).max() <= 0.03 and np.abs(x).max() > 0.025


BAD = '''
[campaign]
seed = 1
[dispersions]
"spacecraft.inertia_kg_m2" = { dist = "normal", sigma = [0.01, 0.01] }
"spacecraft.products_of_inertia" = { dist = "normal", sigma = 0.01 }
"wheel.coulomb_friction_nm" = { dist = "gauss", sigma = 1e-5 }
"magnetometer.noise_sigma_nt" = { dist = "uniform", low = 2.0, high = 1.0 }
"torquer.max_dipole_am2" = { dist = "normal", sigma = 1.0 }
"spacecraft.initial_q_bi" = { dist = "rotation" }
"scenario.seed" = { dist = "fixed", value = 3 }
"css.noise_sigma" = { dist = "choice", values = ["high"] }
'''


def test_a_bad_campaign_names_every_bad_key_and_distribution_in_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BAD)
    assert main(["montecarlo", "--campaign", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "8 problem(s)" in err and "Traceback" not in err
    for needle in ("inertia_kg_m2: sigma must be a number or a list of 3", "no key products_of_inertia",
                   "dist must be one of", "low must be <= high", "torquer.max_dipole_am2 = ",
                   "initial_q_bi: has no effect unless", "scenario.seed: not dispersible", "values[0]: expected float"):
        assert needle in err, needle
    assert not (tmp_path / "o" / "runs.csv").exists()


def test_clopper_pearson_matches_known_values():
    assert stats.clopper_pearson(0, 10)[1] == pytest.approx(0.3085, abs=1e-4)
    lo, hi = stats.clopper_pearson(5, 10)
    assert (lo, hi) == (pytest.approx(0.1871, abs=1e-4), pytest.approx(0.8129, abs=1e-4))
    assert stats.clopper_pearson(50, 50) == (pytest.approx(0.9289, abs=1e-4), 1.0)


def test_pass_rate_counts_errors_as_failures_and_skips_unreached_figures_only_when_cut_short():
    rows = [{"run": "0", "status": "ok", "m": "1.0"}, {"run": "1", "status": "ok", "m": "3.0"},
            {"run": "2", "status": "failed", "m": ""}, {"run": "3", "status": "ok", "m": ""}]
    req = Requirement("m", max=2.0)
    short, full = stats.pass_rate(rows, req, False), stats.pass_rate(rows, req, True)
    assert (short["passed"], short["runs"], short["failing_runs"]) == (1, 3, [1, 2])
    assert (full["passed"], full["runs"], full["failing_runs"]) == (1, 4, [1, 2, 3])


def test_a_local_cluster_campaign_writes_the_table_the_statistics_and_the_report(local_run):
    rows = _table(local_run)
    assert [int(r["run"]) for r in rows] == list(range(RUNS)) and all(r["status"] == "ok" for r in rows)
    assert all(r["final_mode"] == "SAFE" and float(r["bus_load_pct"]) > 10 for r in rows)
    import pyarrow.parquet as pq
    table = pq.read_table(local_run / "runs.parquet").to_pylist()
    assert [r["run"] for r in sorted(table, key=lambda r: r["run"])] == list(range(RUNS))
    assert table[0]["spacecraft.inertia_kg_m2[0]"] == float(_table(local_run)[int(table[0]["run"])]["spacecraft.inertia_kg_m2[0]"])
    st = json.loads((local_run / "stats.json").read_text())
    assert st["runs"] == RUNS and st["failed"] == 0
    assert st["metrics"]["bus_load_pct"]["n"] == RUNS and {"p50", "p95", "p99", "worst_run"} <= set(st["metrics"]["bus_load_pct"])
    clean = next(q for q in st["requirements"] if q["metric"] == "frames_rejected")
    assert clean["passed"] == clean["runs"] == RUNS and clean["ci95"][0] == pytest.approx((0.025) ** (1 / RUNS), abs=1e-3)
    wheel = next(q for q in st["requirements"] if q["metric"] == "wheel_speed_rpm_max")
    assert not wheel["evaluated"] and wheel["runs"] == 0          # 20 s in SAFE: the wheels were not flown
    report = (local_run / "report.md").read_text()
    assert "95 % Clopper-Pearson" in report and "| wheel_speed_rpm_max <= 3800 | FDIR: momentum dumping threshold | NOT EVALUATED" in report
    assert (local_run / "plots" / "frames_rejected.png").stat().st_size > 1000
    assert not (local_run / "plots" / "wheel_speed_rpm_max.png").exists()


def test_only_re_flies_the_named_runs_with_their_artefacts_and_the_campaign_s_rows(local_run, tmp_path, capsys):
    out = tmp_path / "only"
    assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out), "--workers", "1",
                 "--only", "1,3", "--keep-runs"]) == 0
    whole = {r["run"]: r for r in _table(local_run)}
    assert _table(out) == [whole["1"], whole["3"]]
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["run-00001", "run-00003"]
    assert (out / "runs" / "run-00003" / "telemetry.csv").stat().st_size > 0
    capsys.readouterr()
    assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(tmp_path / "o2"),
                 "--only", "2,4"]) == 2
    err = capsys.readouterr().err
    assert "--only 4: the campaign has runs 0..3" in err and err.count("\n") == 1


def test_run_k_in_this_process_gives_the_cluster_s_row(local_run):
    c = campaign.load(None, runs=RUNS, duration_s=float(DURATION))
    seed, values, over, told = c.draw(2)
    result = task.run_one({"run": 2, "seed": seed, "scenario": c.scenario, "overrides": over,
                           "flight_model": c.flight_model(told)})
    row = _table(local_run)[2]
    assert row["seed"] == str(seed)
    for k, v in result["metrics"].items():
        assert row[k] == ("" if v is None else repr(v) if isinstance(v, float) else str(v)), k


def _dask(*args: str) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def test_an_existing_scheduler_with_two_workers_gives_the_local_per_run_results(local_run, tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        for _ in range(2):
            procs.append(_dask("worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                               "--host", "127.0.0.1"))
        from distributed import Client
        deadline = time.monotonic() + 60
        while True:                       # both workers registered (bounded)
            try:
                with Client(address, timeout=5) as client:
                    if len(client.scheduler_info()["workers"]) >= 2:
                        break
            except OSError:
                pass
            assert time.monotonic() < deadline, "dask workers did not register within 60 s"
            time.sleep(0.5)
        out = tmp_path / "remote"
        assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out),
                     "--scheduler", address]) == 0
        assert _table(out) == _table(local_run)
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)


def _children(pid: int) -> set[int]:
    """Every descendant of pid (from /proc)."""
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parents[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parents.items() if p in frontier} - out
        out |= frontier
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_kill_9_leaves_no_worker_and_resume_completes_the_same_table(local_run, tmp_path):
    out = tmp_path / "killed"
    cmd = [*ADCS, "montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not ((out / "runs.csv").exists() and len((out / "runs.csv").read_text().splitlines()) >= 3):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no two runs within 120 s"
            time.sleep(0.2)
        kids = _children(proc.pid)
        assert kids, "the local cluster has worker processes"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    deadline = time.monotonic() + 15
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [k for k in kids if _alive(k)], "worker processes outlived the killed parent"
    done = len(_table(out))
    assert 2 <= done < RUNS
    assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out), "--workers", "1"]) == 2
    assert main(["montecarlo", "--runs", str(RUNS), "--duration", DURATION, "--out", str(out), "--workers", "1",
                 "--resume"]) == 0
    assert _table(out) == _table(local_run)


def test_resume_refuses_another_campaign(local_run, tmp_path, capsys):
    assert main(["montecarlo", "--runs", "2", "--duration", "30", "--out", str(local_run), "--resume",
                 "--workers", "1"]) == 2
    assert "different campaign" in capsys.readouterr().err


def test_a_run_past_its_time_limit_is_a_failed_result_and_the_others_complete():
    from tools.campaigns.engine import Engine
    got: dict[int, object] = {}
    t0 = time.monotonic()
    with Engine(workers=2) as engine:
        engine.run(time.sleep, [0.1, 8.0, 0.2], got.__setitem__, run_timeout_s=2.0)
    assert time.monotonic() - t0 < 40
    assert got[0] is None and got[2] is None
    assert got[1]["status"] == "failed" and "timed out after 2 s" in got[1]["error"]


EXAMPLE = REPO / "tools" / "campaigns" / "mass-properties-and-orbit.toml"
EXTRA = {"spacecraft.inertia_products_kg_m2", "onboard_tle.age_days", "onboard_tle.drag_error"}


def test_the_example_campaign_is_the_default_one_plus_products_of_inertia_and_the_onboard_tle_age():
    default, example = campaign.load(None), campaign.load(EXAMPLE)
    mine = {d.param.path: (d.dist, d.args) for d in example.dispersions}
    theirs = {d.param.path: (d.dist, d.args) for d in default.dispersions}
    assert set(mine) == set(theirs) | EXTRA and not EXTRA & set(theirs)    # the default list is unchanged
    assert all(mine[p] == theirs[p] for p in theirs)
    assert not default.orbit_metrics and example.orbit_metrics
    assert "orbit_knowledge_error_m_max" in example.metric_names
    assert "orbit_knowledge_error_m_max" not in default.metric_names        # the default table as it was
    assert example.calibrations == default.calibrations
    _seed, values, over, _told = example.draw(0)
    assert len(over["spacecraft"]["inertia_products_kg_m2"]) == 3 and over["onboard_tle"]["age_days"] > 0.0
    assert {"spacecraft.inertia_products_kg_m2[0]", "onboard_tle.age_days", "onboard_tle.drag_error"} <= set(values)


def test_a_run_of_the_example_campaign_flies_the_products_and_measures_the_old_tles_orbit_error():
    c = campaign.load(EXAMPLE, runs=2, duration_s=20.0)
    seed, values, over, told = c.draw(1)
    spec = {"run": 1, "seed": seed, "scenario": c.scenario, "overrides": over, "orbit_metrics": True,
            "flight_model": c.flight_model(told)}
    result = task.run_one(spec)
    assert result["status"] == "ok", result["error"]
    products = [values[f"spacecraft.inertia_products_kg_m2[{i}]"] for i in range(3)]
    assert result["summary"]["disturbances"]["gravity_gradient"]["inertia_products_kg_m2"] == products
    age, drag = values["onboard_tle.age_days"], values["onboard_tle.drag_error"]
    err = result["metrics"]["orbit_knowledge_error_m_max"]
    # 30 % drag error: 0.6 / 5.4 / 29 km at 1 / 3 / 7 days (tests/plant/world/test_tle_age.py): about
    # 2 km per day^2 per unit of drag error, along track, plus the TLE text's few metres
    assert err == pytest.approx(2000.0 * abs(drag) * age ** 2, rel=0.15, abs=30.0), (age, drag, err)
    assert result["metrics"]["orbit_reference_error_arcsec_max"] == pytest.approx(
        err / 6.87e6 * 206264.8, rel=0.05)
