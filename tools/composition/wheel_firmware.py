"""The wheel controllers of a run, as ``[wheel] firmware`` and ``firmware_axes`` choose them.

``firmware`` runs on the axes ``firmware_axes`` names ("XYZ" by default), the Python reference on
the others: "python" (flightsw/wheel/), "c" (flightsw/wheel/c/, in process through ctypes) or
"qemu", the board build of the same rwc.c on an emulated Cortex-M per axis
(tools/composition/qemu_board.py), on the bus through python-can's slcan interface as a board
behind a USB-CAN adapter (bus/slcan_board.py), or "slcan": a real board (or a QEMU started by
hand) on each of ``board_channels``, through the same bridge. docs/processor-in-the-loop.md.
"""
from __future__ import annotations

from statistics import mean

from bus.catalogue import Catalogue
from bus.nodes import AXES
import can

from bus.slcan_board import SlcanBoardNode, open_link
from flightsw.wheel.c import wheel_controller
from tools.composition.qemu_board import INSTRUCTIONS_PER_COUNT, START_TIMEOUT_S, BoardStartError, QemuBoard
from tools.scenario import Scenario, board_channels

BOARD_FRAMES = ("SYNC", "RW_ENC_{}", "RW_CMD_{}")     # what a wheel board listens to (its filter)
M0_CLOCK_HZ = 48_000_000                              # the budget's core: a 48 MHz Cortex-M0
M0_MAX_CPI = 3      # ARMv6-M cycles per instruction at most, but for LDM/STM/PUSH/POP (1 + N) and a
                    # 32-cycle multiplier (Cortex-M0 TRM r0p0, ARM DDI 0432C, table 3-1)


def board_node(axis: str) -> SlcanBoardNode:
    """The QEMU board of ``axis`` on its slcan bus, as a node of the flight host."""
    from flightsw.wheel.c.build import FirmwareBuildError, board_image
    try:
        elf = board_image(axis)
    except FirmwareBuildError as exc:
        raise BoardStartError(f'[wheel] firmware = "qemu": {exc}') from None
    board = QemuBoard(elf, f"RWC_{axis}")
    node = SlcanBoardNode(f"RWC_{axis}", board.bus, tuple(f.format(axis) for f in BOARD_FRAMES), board.channel,
                          board.describe)
    node.shutdown = board.close
    node.board = board
    return node


def serial_board_node(axis: str, channel: str) -> SlcanBoardNode:
    """The board of ``axis`` on the serial port ``channel`` (hardware in the loop)."""
    try:
        bus = open_link(channel, START_TIMEOUT_S)
    except (can.CanError, TimeoutError, ValueError) as exc:
        raise BoardStartError(f'[wheel] firmware = "slcan": RWC_{axis}: {exc}') from None
    node = SlcanBoardNode(f"RWC_{axis}", bus, tuple(f.format(axis) for f in BOARD_FRAMES), channel)
    node.shutdown = bus.shutdown
    return node


def wheel_controllers(catalogue: Catalogue, scn: Scenario) -> list:
    """The controllers of X, Y, Z in order; boards already started are closed if one fails."""
    wheel = scn["wheel"]
    channels = dict(zip(wheel["firmware_axes"], board_channels(wheel["board_channels"])))
    out = []
    try:
        for axis in AXES:
            firmware = wheel["firmware"] if axis in wheel["firmware_axes"] else "python"
            if firmware == "qemu":
                out.append(board_node(axis))
            elif firmware == "slcan":
                out.append(serial_board_node(axis, channels[axis]))
            else:
                out.append(wheel_controller(catalogue, axis, firmware, scn.secoc))
    except BaseException:
        for node in out:
            getattr(node, "shutdown", lambda: None)()
        raise
    return out


def board_report(nodes) -> dict:
    """Per board node: the instructions of its steps (QEMU icount through SysTick, +-1 count of
    INSTRUCTIONS_PER_COUNT each) against a 48 MHz Cortex-M0's tick, and what its checks counted."""
    from bus.contract import TICK_S
    out = {}
    for node in nodes:
        if not isinstance(node, SlcanBoardNode):
            continue
        steps = [c * INSTRUCTIONS_PER_COUNT for c in node.step_counts]
        busy = [c * INSTRUCTIONS_PER_COUNT for c in node.busy_counts]
        budget = M0_CLOCK_HZ * TICK_S
        out[node.name] = {
            "steps": len(steps),
            "step_instructions_mean": round(mean(steps), 1) if steps else None,
            "step_instructions_max": max(steps, default=None),
            "tick_instructions_max": max(busy, default=None),
            "tick_budget_cycles_m0_48mhz": round(budget),
            "tick_budget_used_pct_max": round(100 * M0_MAX_CPI * max(busy, default=0) / budget, 2),
            "rx_rejects": node.rx_rejects, "line_errors": node.line_errors,
            "done_timeouts": node.done_timeouts, "late_frames": node.late, "wait_ms_max": round(node.wait_s_max * 1e3, 1),
            "unparsable_lines": node.unparsable}
    return {"boards": out} if out else {}
