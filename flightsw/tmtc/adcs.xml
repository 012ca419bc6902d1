<?xml version="1.0"?>
<!-- ADCS dialect of the flight software's ground link: what no standard MAVLink message carries.
     Includes common.xml (HEARTBEAT, ATTITUDE_QUATERNION, PARAM_*, COMMAND_*, STATUSTEXT) and
     development.xml (itself on common.xml) for the standard modes protocol: AVAILABLE_MODES (435) and
     CURRENT_MODE (436), which pymavlink 2.4.50 ships there and not yet in common.xml.

     Numbers chosen to collide with nothing pymavlink ships (every XML under pymavlink/dialects/,
     all.xml included; tests/flightsw/tmtc/test_dialect.py checks it):
       messages 54000-54004, MAV_CMD 35000-35004.

     HEARTBEAT: type MAV_TYPE_SPACECRAFT_ORBITER, autopilot MAV_AUTOPILOT_GENERIC, base_mode
     MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode = ADCS_MODE below. The mode names reach a ground
     station as AVAILABLE_MODES (MAV_CMD_REQUEST_MESSAGE 435, param2 0 = all or the 1-based index;
     SAFE and NOMINAL selectable, the passes MAV_MODE_PROPERTY_NOT_USER_SELECTABLE), CURRENT_MODE is
     streamed at 0.5 Hz and on every change, and MAV_CMD_DO_SET_MODE (base_mode with
     MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode) is MAV_CMD_ADCS_SET_MODE.

     ATTITUDE_QUATERNION: the reference frame is J2000 (mean equator and equinox of J2000), not NED:
     (q1, q2, q3, q4) = (w, x, y, z), Hamilton, the attitude of the body frame relative to J2000,
     i.e. its rotation matrix maps body-frame components to J2000 components (the transpose maps
     J2000 to body); rollspeed, pitchspeed, yawspeed = body rate relative to J2000, body axes, rad/s.

     Build it with plain mavgen: `adcs tlm dialect` (option export DIR) writes this file with the
     development.xml, common.xml, standard.xml and minimal.xml of the installed pymavlink beside it (in DIR/v1.0/);
     run mavgen.py on DIR/v1.0/adcs.xml (language Python3, wire protocol 2.0), or set MDEF=DIR and
     MAVLINK_DIALECT=adcs for pymavlink. `adcs tlm dialect` (option install) puts the generated module where
     pymavlink and MAVProxy look (pymavlink/dialects/v20/adcs.py).
     Times are simulation time since the run started. -->
<mavlink>
  <include>common.xml</include>
  <include>development.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="ADCS_MODE">
      <description>ADCS mode, sent as HEARTBEAT.custom_mode.</description>
      <entry value="0" name="ADCS_MODE_SAFE"><description>SAFE: B-dot detumbling, no wheel control.</description></entry>
      <entry value="1" name="ADCS_MODE_NOMINAL"><description>NOMINAL: sun tracking (coarse or fine).</description></entry>
      <entry value="2" name="ADCS_MODE_IMAGING"><description>IMAGING: forward-motion-compensated imaging pass.</description></entry>
      <entry value="3" name="ADCS_MODE_TARGET"><description>TARGET: target tracking pass.</description></entry>
    </enum>
    <enum name="MAV_CMD">
      <entry value="35000" name="MAV_CMD_ADCS_SET_MODE" hasLocation="false" isDestination="false">
        <description>Command the ADCS mode (the passes start from the scenario's windows only).</description>
        <param index="1" label="Mode" enum="ADCS_MODE" minValue="0" maxValue="1" increment="1">0 SAFE, 1 NOMINAL.</param>
      </entry>
      <entry value="35001" name="MAV_CMD_ADCS_CLEAR_FAULTS" hasLocation="false" isDestination="false">
        <description>Clear latched FDIR faults (a seized wheel, an excluded sensor).</description>
      </entry>
      <entry value="35002" name="MAV_CMD_ADCS_SET_TARGET" hasLocation="false" isDestination="false">
        <description>Set the ground target of the target-tracking pass.</description>
        <param index="1" label="Latitude" units="deg" minValue="-90" maxValue="90">Geodetic latitude.</param>
        <param index="2" label="Longitude" units="deg" minValue="-180" maxValue="180">Longitude.</param>
      </entry>
      <entry value="35003" name="MAV_CMD_ADCS_WHEEL_TEST" hasLocation="false" isDestination="false">
        <description>Spin one reaction wheel to a speed (in SAFE only).</description>
        <param index="1" label="Axis" minValue="0" maxValue="2" increment="1">0 X, 1 Y, 2 Z.</param>
        <param index="2" label="Speed" units="rpm" minValue="-3000" maxValue="3000">Wheel speed reference.</param>
      </entry>
      <entry value="35004" name="MAV_CMD_ADCS_TORQUER_TEST" hasLocation="false" isDestination="false">
        <description>Fire one torquer coil in the next 1 s period instead of B-dot (in SAFE only).</description>
        <param index="1" label="Axis" minValue="0" maxValue="2" increment="1">0 X, 1 Y, 2 Z.</param>
        <param index="2" label="On-time" minValue="-80" maxValue="80" increment="1">Signed counts of 10 ms.</param>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="54000" name="ADCS_WHEELS">
      <description>Reaction wheels as the OBC's wheel driver last heard them, and the ADCS commands.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="float[3]" name="speed_rpm" units="rpm">Measured wheel speed, X Y Z.</field>
      <field type="float[3]" name="cmd_rpm" units="rpm">Speed reference of the attitude controller (NaN in SAFE).</field>
      <field type="int16_t[3]" name="duty">PWM duty of the wheel controller, raw 10-bit signed counts (1023 = full).</field>
      <field type="uint8_t[3]" name="mode">Wheel controller mode: 0 idle, 1 duty, 2 speed, 3 torque.</field>
      <field type="uint8_t[3]" name="status">Wheel controller status bits as sent on RW_TLM.</field>
      <field type="float" name="h_wheels_mnms" units="mN.m.s">Norm of the wheel momentum.</field>
    </message>
    <message id="54001" name="ADCS_TORQUERS">
      <description>Magnetic torquer command of the current 1 s period.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="int8_t[3]" name="on_time">Signed on-time per coil, counts of 10 ms (at most 80).</field>
      <field type="float[3]" name="dipole_am2" units="A.m^2">Effective dipole of the on-times, body axes.</field>
    </message>
    <message id="54002" name="ADCS_SENSORS">
      <description>Latest raw sensor vectors in body axes (SBC), as the drivers decoded them.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="float[3]" name="mag_nt" units="nT">Magnetometer field, latest clean sample.</field>
      <field type="float[3]" name="sun_css">Coarse sun sensor unit vector (NaN when invalid).</field>
      <field type="float[3]" name="sun_fss">Fine sun sensor unit vector (NaN when invalid).</field>
      <field type="float[3]" name="star1">First star-tracker star unit vector (NaN when invalid).</field>
      <field type="uint8_t" name="valid">Bits: 1 MAG, 2 CSS, 4 FSS, 8 STR valid.</field>
      <field type="uint8_t" name="used">Bits: sensors used by the estimator in the last cycle (same bits).</field>
    </message>
    <message id="54003" name="ADCS_ESTIMATOR">
      <description>Attitude estimator (multiplicative EKF) state in the project's own convention: q_bi scalar last (Shuster), body rates in body axes.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="float[4]" name="q_bi">Attitude quaternion x y z w (scalar last), inertial (J2000) to body.</field>
      <field type="float[3]" name="w_bi" units="rad/s">Body rate relative to inertial, body axes.</field>
      <field type="float[6]" name="cov_diag">Covariance diagonal: attitude error (rad^2) x y z, rate (rad^2/s^2) x y z.</field>
      <field type="float" name="sigma_att_deg" units="deg">Attitude sigma.</field>
      <field type="float" name="nis">Mean normalised innovation squared.</field>
      <field type="float" name="att_error_deg" units="deg">Control error to the target attitude.</field>
      <field type="float" name="rate_bo_deg_s" units="deg/s">Estimated body rate relative to the orbit frame.</field>
      <field type="uint8_t" name="initialised">1 once the estimator is started.</field>
      <field type="uint8_t" name="healthy">1 when the estimator's health checks pass.</field>
      <field type="uint8_t" name="gated">Measurements gated out in the last cycle.</field>
      <field type="uint8_t" name="submode">0 COARSE, 1 FINE sun tracking.</field>
    </message>
    <message id="54004" name="ADCS_BUS">
      <description>CAN bus statistics of the flight host, and the ground link's own counters.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Simulation time.</field>
      <field type="uint32_t" name="frames_in">CAN frames received by the flight host.</field>
      <field type="uint32_t" name="frames_rejected">CAN frames rejected by the flight host (all reasons).</field>
      <field type="uint32_t" name="link_rx">MAVLink packets received by the link.</field>
      <field type="uint32_t" name="link_bad">Malformed MAVLink input (bad prefix, CRC, length, truncated, unknown id).</field>
      <field type="uint32_t" name="link_refused">Commands and parameter sets refused for their signature (unsigned, wrong key, replay).</field>
      <field type="uint32_t" name="link_tx">MAVLink packets sent by the link.</field>
      <field type="uint32_t" name="link_tx_dropped">Packets the link could not send (socket buffer full).</field>
    </message>
  </messages>
</mavlink>
