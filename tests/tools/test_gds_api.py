"""The F Prime style integration API (tools/ground/gds_api.py): timeouts in simulation time."""
import pytest

from tools.ground.gds_api import FlightTestApi

QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0},
         "scenario": {"duration_s": 40.0}}


@pytest.fixture
def api(can_bus_options):
    a = FlightTestApi("mission", QUIET, can_bus_options["interface"], can_bus_options["channel"], windows=False)
    yield a
    a.close()


def test_commands_and_telemetry_in_simulation_time(api):
    assert api.set_param("TM_HB_HZ", 20.0) == pytest.approx(20.0)
    api.await_telemetry("HEARTBEAT.custom_mode", lambda v: v == 1, timeout_s=20.0)
    api.send_and_assert_command("WHEEL_TEST", 0, 300, result="DENIED")          # only in SAFE
    api.step_to_phase(0)                      # SAFE holds at least until the next ADCS cycle (tick 190)
    api.send_and_assert_command("SET_MODE", 0)
    api.send_and_assert_command("WHEEL_TEST", 0, 300)      # before SAFE's first cycle: not lost by it
    api.assert_telemetry_sequence([("HEARTBEAT.custom_mode", lambda v: v == 0),
                                   ("ADCS_WHEELS.time_boot_ms", lambda v: v > 0)], timeout_s=0.5)
    api.await_telemetry("ADCS_WHEELS.speed_rpm", lambda v: v[0] > 250.0, timeout_s=10.0)
    with pytest.raises(AssertionError, match="within 0.5 s"):
        api.await_telemetry("HEARTBEAT.custom_mode", lambda v: v == 3, timeout_s=0.5)
