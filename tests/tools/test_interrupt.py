"""An interrupted `adcs sim` leaves a complete, readable bus log (SIGINT and SIGTERM alike)."""
import csv
import gzip
import signal
import subprocess
import sys
import time

import can
import pytest


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_a_complete_bus_log(tmp_path, sig):
    # paced by the wall clock (17 s for the 170 s scenario), so the signal lands mid-run on a fast
    # machine too: in lockstep the run can end before the log reaches the size waited for. SIGINT
    # gets its default disposition back in the child: a shell starts background jobs with SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler (a CI run started with `&`).
    proc = subprocess.Popen([sys.executable, "-m", "tools.commands.cli", "sim", "--scenario", "wheel-step",
                             "--realtime", "--speed", "10", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        log = tmp_path / "bus.log.gz"
        deadline = time.monotonic() + 60
        while (not log.exists() or log.stat().st_size < 50_000) and time.monotonic() < deadline:
            time.sleep(0.1)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    text = gzip.decompress(log.read_bytes()).decode()          # every gzip member complete
    assert text.endswith("\n")                                  # no torn last line
    frames = list(can.LogReader(str(log)))
    assert len(frames) == len(text.splitlines()) > 1000
    assert not (tmp_path / "summary.json").exists()             # the run did not pretend to finish


def test_interrupted_mission_leaves_complete_bus_and_telemetry_logs(tmp_path):
    """The mission's telemetry.csv gets each 1 Hz row as it is taken: killed mid-run, both logs are
    readable to the end and cover the same stretch of simulated time."""
    proc = subprocess.Popen([sys.executable, "-m", "tools.commands.cli", "sim", "--scenario", "mission", "--duration", "600",
                             "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        tlm = tmp_path / "telemetry.csv"
        deadline = time.monotonic() + 120
        while (not tlm.exists() or tlm.read_text().count("\n") < 30) and time.monotonic() < deadline:
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    with open(tlm, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 29 and all(None not in r and None not in r.values() for r in rows)   # no torn row
    times = [float(r["t_s"]) for r in rows]
    assert times == sorted(times) and times[-1] < 600.0
    frames = list(can.LogReader(str(tmp_path / "bus.log.gz")))
    assert frames[-1].timestamp >= times[-1] - 1.0                 # the bus log reaches as far
    assert not (tmp_path / "summary.json").exists()
