"""Scenario files: a missing or out-of-range parameter is refused with a message naming it."""
import pytest

from tools import scenario


def write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return str(p)


BASE = '[scenario]\nname = "t"\nduration_s = 1.0\n'


def test_the_shipped_scenario_loads():
    scn = scenario.load("wheel-step")
    assert scn.n_ticks == 34000 and len(scn.timeline) == 11                # 170 s of bus/contract.py's 5 ms ticks
    assert scn.params("wheel").time_constant_s == 8.0
    assert scn["wheel"]["firmware"] == "python"             # the reference, unless a scenario says "c"


@pytest.mark.parametrize("tick", ["0.005", "5e-3"])
def test_an_older_file_that_sets_the_contract_tick_loads_and_the_tick_is_not_carried(tmp_path, tick):
    scn = scenario.load(write(tmp_path, BASE + f"tick_s = {tick}\n"))
    assert scn.n_ticks == 200 and "tick_s" not in scn["scenario"]


@pytest.mark.parametrize("text,match", [
    ('[scenario]\nname = "t"\n', r"\[scenario\]\.duration_s: missing"),
    (BASE + '[wheel]\ntime_constant_s = -1.0\n', r"\[wheel\]: wheel.time_constant_s: -1.0"),
    (BASE + '[wheel]\ntime_constant_s = "8"\n', r"time_constant_s: expected float, got str"),
    (BASE + '[wheel]\ntime_constant_s = nan\n', r"time_constant_s: must be a finite number"),
    (BASE + '[wheel]\ntau = 8.0\n', r"\[wheel\]: unknown key\(s\) tau"),
    (BASE + '[wheels]\n', r"unknown section\(s\) wheels"),
    (BASE + '[wheel]\nfirmware = "rust"\n', r"\[wheel\]\.firmware: 'rust', expected one of python, c"),
    (BASE + '[wheel]\nfirmware = 1\n', r"\[wheel\]\.firmware: expected str"),
    (BASE + '[[timeline]]\nt_s = 0.0\naxis = "W"\nmode = "duty"\n', r"timeline\[0\]\.axis: 'W'"),
    (BASE + '[[timeline]]\nt_s = 0.0\naxis = "X"\nmode = "duty"\nvalue = 1.5\n',
     r"timeline\[0\]\.value: 1.5 is out of range for mode duty"),
    ('[scenario\n', r"not valid TOML"),
    (BASE + 'tick_s = 0.0025\n', r"tick_s: 0.0025, expected 0.005 \(the DBC's SYNC tick\): the wheel firmware"),
    (BASE + 'tick_s = 0.01\n', r"tick_s: 0.01, expected 0.005"),
    (BASE + '[spacecraft]\ninertia_products_kg_m2 = [0.5, 0.0, 0.0]\n',
     r"\[spacecraft\]: spacecraft.inertia_kg_m2 with inertia_products_kg_m2: principal moments .* positive definite"),
    (BASE + '[spacecraft]\ninertia_products_kg_m2 = [0.2, 0.0, 0.0]\n', r"the triangle inequality of a rigid body"),
    (BASE + '[spacecraft]\ninertia_products_kg_m2 = [0.01, 0.0]\n',
     r"spacecraft\]\.inertia_products_kg_m2: expected a list of 3 values"),
])
def test_bad_scenarios_name_the_field(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        scenario.load(write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="scenario file not found"):
        scenario.load(str(tmp_path / "nope.toml"))


def test_a_tle_with_a_bad_checksum_is_refused_naming_the_line(tmp_path):
    line1 = "1 99999U 14000A   14213.12587963  .00000000  00000-0  19400-3 0  9999"
    line2 = "2 99999  97.4000 275.0000 0000920  57.4000  29.3000 15.23550000    15"   # checksum is 4
    text = BASE + f'[world]\ntle_line1 = "{line1}"\ntle_line2 = "{line2}"\n'
    with pytest.raises(ValueError, match=r"\[world\]: TLE line 2: checksum"):
        scenario.load(write(tmp_path, text))
