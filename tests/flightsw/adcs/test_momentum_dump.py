"""Cross-product momentum dumping: the torque opposes the momentum error normal to B; the eclipse-only
flag; a closed loop on the plant's gyrostat holding attitude with the wheels under a constant
disturbance while the torquers dump."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control.attitude_control import QuaternionFeedback
from flightsw.adcs.control.momentum_dump import MomentumDumpParams, dump_allowed, dump_dipole, dump_torque
from flightsw.mtq.on_time import OnTimeParams, dipole_to_on_times
from plant.dynamics import WHEEL_INERTIA_KGM2, Gyrostat
from plant.quaternion import quat_to_dcm

vec = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3).map(np.array)


@settings(max_examples=300, deadline=None)
@given(vec, vec, vec, st.floats(1e-4, 1e-2))
def test_torque_opposes_the_momentum_error_normal_to_the_field(h_dir, b_dir, target, k):
    if np.linalg.norm(b_dir) < 1e-3:
        return
    b = 45e-6 * b_dir / np.linalg.norm(b_dir)
    h = 0.04 * h_dir
    p = MomentumDumpParams(gain_per_s=k, h_target_sbc_nms=tuple(0.01 * target))
    h_err = h - 0.01 * target
    tau = dump_torque(dump_dipole(h, b, p), b)
    bh = b / np.linalg.norm(b)
    perp = h_err - (h_err @ bh) * bh
    assert np.allclose(tau, -k * perp, atol=1e-12 * max(1.0, np.linalg.norm(h_err)))   # tau = -K h_err_perp
    assert tau @ h_err <= 1e-18                                    # the wheels (dh/dt = tau) lose momentum
    assert abs(tau @ bh) < 1e-15                                   # nothing about the field direction


def test_dipole_value_and_weak_field():
    p = MomentumDumpParams(gain_per_s=1e-3)
    m = dump_dipole([0.01, 0, 0], [0, 0, 30e-6], p)
    # K (h x B)/|B|^2 = 1e-3 * 0.01 * (x cross z = -y) / 30e-6
    assert m == pytest.approx([0.0, -1e-5 / 30e-6, 0.0])
    assert np.all(dump_dipole([0.01, 0, 0], [0, 0, 1e-7], p) == 0.0)


def test_eclipse_only_is_the_callers_switch():
    assert dump_allowed(MomentumDumpParams(), in_eclipse=True)
    assert not dump_allowed(MomentumDumpParams(), in_eclipse=False)
    assert dump_allowed(MomentumDumpParams(eclipse_only=False), in_eclipse=False)


@pytest.mark.parametrize("field, value", [("gain_per_s", math.nan), ("gain_per_s", -1.0),
                                          ("h_target_sbc_nms", (0.0, math.inf, 0.0)), ("eclipse_only", 1),
                                          ("min_field_t", 0.0)])
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        MomentumDumpParams(**{field: value})


# ----------------------------------------------------------------------------- closed loop
MU, RE = 3.986004418e14, 6371.0e3
A_ORBIT = RE + 500e3
N_ORBIT = math.sqrt(MU / A_ORBIT ** 3)
PERIOD = 2 * math.pi / N_ORBIT
INC = math.radians(97.4)
B0, TILT = 3.12e-5, math.radians(11.0)


def field_eci(t):
    """Tilted dipole (fixed in inertial space here) along the circular 500 km orbit."""
    u = N_ORBIT * t
    rh = (math.cos(u), math.cos(INC) * math.sin(u), math.sin(INC) * math.sin(u))
    m = (-math.sin(TILT), 0.0, -math.cos(TILT))
    md = m[0] * rh[0] + m[2] * rh[2]
    k = B0 * (RE / A_ORBIT) ** 3
    return tuple(k * (3 * md * rh[i] - m[i]) for i in range(3))


def to_body(q, b):
    a = quat_to_dcm(q)
    return tuple(a[i][0] * b[0] + a[i][1] * b[1] + a[i][2] * b[2] for i in range(3))


def test_dumping_reduces_wheel_momentum_under_a_constant_disturbance():
    """(iii) Inertial hold by the wheels (1 Hz quaternion feedback), a constant body torque of
    2.7 uNm (ten times the gravity-gradient peak), 18.7 mNms stored at the start, dumping all orbit
    long (eclipse_only off).  Without dumping the body is held inertially fixed, so the wheels must
    end with h0 + d T = 32.6 mNms; measured with dumping: 5.6 mNms after one orbit."""
    d = (2e-6, -1e-6, 1.5e-6)
    h0 = np.array([0.01, -0.015, 0.005])
    g = Gyrostat(wheel_speed_rad_s=list(h0 / WHEEL_INERTIA_KGM2))
    att = QuaternionFeedback()
    dump = MomentumDumpParams(eclipse_only=False)
    mtq = OnTimeParams()
    q_t, w_t = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)
    seconds = int(PERIOD)
    worst_pointing = 0.0
    for k in range(seconds):
        b = to_body(g.q_bi, field_eci(float(k)))
        h_w = np.array(g.wheel_speed_rad_s) * WHEEL_INERTIA_KGM2
        m = np.zeros(3)
        if dump_allowed(dump, in_eclipse=False):
            m = dump_dipole(h_w, b, dump)
        m = dipole_to_on_times(m, mtq).effective_dipole_am2
        cmd = att.update(g.q_bi, g.w_bi_sbc, q_t, w_t, wheel_speed_rad_s=g.wheel_speed_rad_s)

        def torque(tt, q, w, m=m):
            bb = to_body(q, field_eci(tt))
            return (m[1] * bb[2] - m[2] * bb[1] + d[0], m[2] * bb[0] - m[0] * bb[2] + d[1],
                    m[0] * bb[1] - m[1] * bb[0] + d[2])
        g.step(motor_torque_nm=tuple(cmd.wheel_torque_nm), dt_s=1.0, torque_ext_fn=torque)
        worst_pointing = max(worst_pointing, quat.angle_rad(np.array(g.q_bi)))
    h_end = np.linalg.norm(np.array(g.wheel_speed_rad_s) * WHEEL_INERTIA_KGM2)
    h_no_dump = np.linalg.norm(h0 + np.array(d) * seconds)
    print(f"dump: |h| {np.linalg.norm(h0) * 1e3:.1f} -> {h_end * 1e3:.2f} mNms in one orbit "
          f"(no dumping: {h_no_dump * 1e3:.1f}); worst pointing {math.degrees(worst_pointing):.3f} deg")
    assert h_end < 0.5 * np.linalg.norm(h0)
    assert h_end < 0.25 * h_no_dump
    assert math.degrees(worst_pointing) < 0.5        # the wheels kept the attitude meanwhile
