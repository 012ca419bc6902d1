"""The SLCAN board bridge (bus/slcan_board.py) against a scripted board on python-can's virtual bus:
frames forwarded in order, late answers dropped, a silent board bounded, counters accumulated."""
from __future__ import annotations

import itertools

import can
import pytest

from bus.slcan_board import BOARD_DONE_ID, BOARD_STATUS_ID, RX_SYNC, BoardLost, SlcanBoardNode

_channels = itertools.count()


def _sync(tick: int) -> can.Message:
    return can.Message(arbitration_id=0x080, data=tick.to_bytes(4, "little") + b"\x00", is_extended_id=False)


def _done(tick: int, result: int = RX_SYNC, line_errors: int = 0) -> can.Message:
    return can.Message(arbitration_id=BOARD_DONE_ID, data=bytes([result, 1, 3, 0, 9, 0, line_errors, tick & 0xFF]),
                       is_extended_id=False)


def _frame(i: int) -> can.Message:
    return can.Message(arbitration_id=0x1A1, data=bytes([i, 0, 0]), is_extended_id=False)


@pytest.fixture
def link():
    channel = f"slcan-board-test-{next(_channels)}"
    bridge, board = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    yield bridge, board
    bridge.shutdown()
    board.shutdown()


def test_the_boards_frames_of_a_tick_go_out_in_its_order_and_done_stays_off_the_bus(link):
    bridge, board = link
    node = SlcanBoardNode("RWC_X", bridge, ("SYNC", "RW_ENC_X"), done_timeout_s=5.0)
    assert set(node.raw_subscriptions()) == {"SYNC", "RW_ENC_X"}
    node.raw_subscriptions()["SYNC"](_sync(7))
    assert board.recv(1.0).data[0] == 7                  # SYNC went down the line
    for m in (_frame(1), _frame(2), _done(7)):
        board.send(m)
    sent = []
    node.on_sync(7, sent.append)
    assert [m.data[0] for m in sent] == [1, 2] and node.step_counts == [3] and node.busy_counts == [9]


def test_a_silent_board_costs_one_bounded_wait_and_its_late_answer_is_dropped(link):
    bridge, board = link
    node = SlcanBoardNode("RWC_X", bridge, ("SYNC",), done_timeout_s=0.05)
    node.raw_subscriptions()["SYNC"](_sync(1))
    sent = []
    node.on_sync(1, sent.append)                         # nothing answered
    assert node.done_timeouts == 1 and sent == []
    node.raw_subscriptions()["SYNC"](_sync(2))
    for m in (_frame(1), _done(1), _frame(2), _done(2)):  # tick 1's answer, late, then tick 2's
        board.send(m)
    node.done_timeout_s = 5.0
    node.on_sync(2, sent.append)
    assert [m.data[0] for m in sent] == [2] and node.late == 1 and node.done_timeouts == 1


def test_reject_counters_accumulate_across_the_wrap_of_their_low_byte(link):
    bridge, board = link
    node = SlcanBoardNode("RWC_X", bridge, ("SYNC",), done_timeout_s=5.0)
    for tick, status, errors in ((1, [0, 250, 0, 1, 0, 0], 255), (2, [0, 3, 0, 1, 0, 2], 4)):
        node.raw_subscriptions()["SYNC"](_sync(tick))
        board.send(can.Message(arbitration_id=BOARD_STATUS_ID, data=bytes(status), is_extended_id=False))
        board.send(_done(tick, line_errors=errors))
        node.on_sync(tick, lambda m: None)
    assert node.rx_rejects == {"bad_crc": 259, "counter_skipped": 1, "tick_out_of_window": 2}
    assert node.line_errors == 260


def test_a_closed_link_names_the_board(link):
    bridge, board = link
    node = SlcanBoardNode("RWC_Z", bridge, ("SYNC",), channel="/dev/ttyUSB9")
    bridge.shutdown()
    with pytest.raises(BoardLost, match="RWC_Z: the board stopped at tick 0: its serial link closed") as caught:
        node.raw_subscriptions()["SYNC"](_sync(0))
    assert caught.value.filename == "/dev/ttyUSB9"
