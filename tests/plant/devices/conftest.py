"""Shared by the sampled-sensor node tests (plant/devices/sampled_sensor.py)."""
import pytest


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
