"""Node ids and function codes: the 11-bit identifier is function code + node id.

CANopen / ECSS-E-ST-50-15C style: a lower identifier wins arbitration, so the 5 ms encoder
frames (0x100 + node) outrank commands, telemetry and heartbeats. The DBC (`bus/adcs.dbc`) is
the catalogue; this module only names the numbers so code can say ``RW_NODES["X"]``.
"""
from __future__ import annotations

# function codes (base identifiers)
SYNC_ID = 0x080
FC_ENCODER = 0x100
FC_PWM = 0x180
FC_WHEEL_CMD = 0x200          # commands to a node (wheel controllers, torquer driver)
FC_WHEEL_TLM = 0x280
FC_SENSOR_1, FC_SENSOR_2, FC_SENSOR_3 = 0x300, 0x380, 0x400   # sensor data (CANopen TPDO1..3 style)
FC_HEARTBEAT = 0x700
FC_TICK_DONE = 0x780

# node ids
OBC = 0x01
PLANT = 0x20
RWC_NODES = {"X": 0x11, "Y": 0x12, "Z": 0x13}   # wheel controller firmware (flight side)
RW_NODES = {"X": 0x21, "Y": 0x22, "Z": 0x23}    # wheel hardware: motor driver + encoder (plant side)
AXES = ("X", "Y", "Z")
MAG, CSS, FSS, STR, MTQ = 0x31, 0x32, 0x33, 0x34, 0x35
