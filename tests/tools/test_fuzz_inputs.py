"""Fuzzing, with a fixed budget, of the parsers that take outside input: scenario and campaign files
(mutations of the shipped ones) must load or raise ValueError/FileNotFoundError naming the problem,
never another exception. The frame decoders are fuzzed in tests/bus/test_fuzz_frames.py, MAVLink
input in tests/flightsw/tmtc."""
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tools import scenario
from tools.campaigns.fault_campaign import load_campaign

BUDGET = 300
VALUES = ['""', '"x"', '"Y"', '"stuck"', '"nan"', "0", "-1", "1", "2", "1e300", "-1e-300", "nan", "inf", "-inf",
          "true", "false", "[]", "[1, 2]", "[1.0, 2.0, 3.0]", '["a"]', "{}", "{ a = 1 }", "[[1]]",
          "1979-05-27T07:32:00Z", '"2014-08-01T03:01:16Z"', "0x7FF", "9223372036854775807"]
# beside the shared campaign (tests/tools/conftest.py): the kinds and options it does not have
MORE_FAULTS = '''
[[fault]]
name = "magnetometer frames held"
kind = "bus"
frames = ["MAG_DATA"]
hold = 3
fault = "drop"
probability = 0.05

[[fault]]
name = "babbler"
kind = "babble"
id = 1
per_tick = 5

[[fault]]
name = "magnetometer stuck"
kind = "sensor"
sensor = "magnetometer"
mode = "stuck"
at_s = 10.0
'''


def mutations(text: str):
    """A strategy of texts: one to three line-level edits of ``text``."""
    lines = text.splitlines()

    @st.composite
    def mutate(draw):
        out = list(lines)
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.integers(0, len(out) - 1))
            kind = draw(st.sampled_from(["value", "delete", "duplicate", "key", "chars"]))
            if kind == "value" and "=" in out[i]:
                out[i] = out[i].split("=", 1)[0] + "= " + draw(st.sampled_from(VALUES))
            elif kind == "delete":
                del out[i]
            elif kind == "duplicate":
                out.insert(i, out[i])
            elif kind == "key":
                out.insert(i, draw(st.sampled_from(["zz", "name", "kind", "rate_hz", "fault", "at_s", "[x]",
                                                    "[[fault]]", "[[window]]", "[adcs]"]))
                           + " = " + draw(st.sampled_from(VALUES)))
            else:
                j = draw(st.integers(0, max(0, len(out[i]) - 1)))
                out[i] = out[i][:j] + draw(st.text(alphabet='=[]{}".,#\\x0a-+e', max_size=3)) + out[i][j + 1:]
            if not out:
                break
        return "\n".join(out) + "\n"
    return mutate()


SCENARIO_TEXT = (scenario.SCENARIO_DIR / "mission.toml").read_text()


FUZZ = settings(max_examples=BUDGET, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                            HealthCheck.too_slow])


@FUZZ
@given(text=mutations(SCENARIO_TEXT))
def test_fuzzed_scenario_files_load_or_are_refused_clearly(tmp_path, text):
    path = tmp_path / "fuzz.toml"
    path.write_text(text)
    try:
        scn = scenario.load(str(path))
    except (ValueError, FileNotFoundError) as exc:
        assert str(exc)                                 # says what was wrong
        return
    assert scn.n_ticks >= 1 and "tick_s" not in scn["scenario"]


@FUZZ
@given(data=st.data())
def test_fuzzed_campaign_files_load_or_are_refused_clearly(tmp_path, fault_campaign, data):
    text = data.draw(mutations(fault_campaign + MORE_FAULTS))
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    try:
        faults = load_campaign(path)
    except ValueError as exc:
        assert str(exc)
        return
    assert faults and all(f["kind"] in ("bus", "babble", "silence", "sensor", "device") for f in faults)


def test_a_missing_campaign_file_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="campaign file not found"):
        load_campaign(Path(tmp_path / "none.toml"))
