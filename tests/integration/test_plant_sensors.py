"""The plant alone with every sensor a CAN node: what crosses the bus matches the specs, and the
same seed gives the same bus log."""
import json

import pytest

from tools.commands.cli import main


@pytest.fixture(scope="module")
def sensors_out(run_sim):
    return run_sim("sensors", 60)


def test_every_sensor_frame_crossed_the_bus_and_matches_its_spec(sensors_out):
    summary = json.loads((sensors_out / "summary.json").read_text())
    s = summary["sensors"]
    assert s["magnetometer"]["samples"] == 600                  # 10 Hz over 60 s
    assert all(450 < sigma < 550 for sigma in s["magnetometer"]["error_sigma_nt"])
    assert s["css"]["valid_fraction"] == 1.0 and s["css"]["error_deg_max"] < 15
    assert s["fss"]["valid_fraction"] == 1.0 and s["fss"]["error_deg_p50"] < 0.6   # ~60 deg incidence: sigma 0.3
    assert s["star_tracker"]["samples"] == 120 and s["star_tracker"]["valid_fraction"] == 1.0
    assert summary["frames_rejected"] == {}
    for name in ("mag_data", "css_data", "fss_data", "str_star1", "truth"):
        assert (sensors_out / f"{name}.csv").stat().st_size > 1000
    assert (sensors_out / "sensors.png").read_bytes()[:4] == b"\x89PNG"


def test_seed_determines_the_bus_log(tmp_path):
    for name, seed in (("a", 7), ("b", 7), ("c", 8)):
        assert main(["sim", "--scenario", "sensors", "--duration", "5", "--seed", str(seed),
                     "--out", str(tmp_path / name)]) == 0
    a, b, c = ((tmp_path / n / "bus.log.gz").read_bytes() for n in "abc")   # compressed, byte for byte
    assert a == b and a != c
