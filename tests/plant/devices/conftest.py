"""Shared by the sampled-sensor node tests (plant/devices/sampled_sensor.py)."""
import pytest

from bus.catalogue import default_catalogue
from bus.contract import HB_OPERATIONAL


def _run(node, ticks):
    """Every frame ``node`` sends on SYNC of each tick in ``ticks``, as (tick, frame)."""
    out = []
    for t in ticks:
        sent = []
        node.on_sync(t, sent.append)
        out += [(t, m) for m in sent]
    return out


@pytest.fixture
def run_sync():
    return _run


def _scheduled_data(node, data_frame: str, ticks=range(401)):
    """The ``data_frame`` frames ``node`` sends over ``ticks``, as (tick, frame), checked to be all it sends
    beside its heartbeat, which must say operational at 0, 200 and 400."""
    cat = default_catalogue()
    frames = _run(node, ticks)
    spec, hb_spec = cat[data_frame], cat[f"HB_{node.name}"]
    data = [(t, m) for t, m in frames if m.arbitration_id == spec.frame_id]
    hb = [(t, m) for t, m in frames if m.arbitration_id == hb_spec.frame_id]
    assert len(frames) == len(data) + len(hb)
    assert [t for t, _ in hb] == [0, 200, 400] and all(hb_spec.unpack(m.data)[0] == HB_OPERATIONAL for _, m in hb)
    return data


@pytest.fixture
def scheduled_data():
    return _scheduled_data
