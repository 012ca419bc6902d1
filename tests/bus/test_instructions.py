"""bus/instructions.py: callgrind counts what runs inside the measured region, and only that."""
from __future__ import annotations

import pytest

from bus import instructions

pytestmark = pytest.mark.skipif(instructions.available() is not None, reason=str(instructions.available()))


def test_the_count_grows_with_the_work_inside_the_region_only():
    def code(inside: int, outside: int) -> str:
        return (f"from bus.instructions import measured\nsum(range({outside}))\n"
                f"measured(lambda: sum(range({inside})))\n")
    small, large, more_outside = (instructions.count(code(*a)) for a in ((20_000, 0), (60_000, 0), (20_000, 500_000)))
    assert 0 < small < large
    assert 2.5 < large / small < 3.5                   # three times the loop, a fixed overhead
    assert abs(more_outside - small) < 0.05 * small    # set-up outside the region is not counted


def test_outside_valgrind_the_region_just_runs_the_work():
    ran = []
    instructions.measured(lambda: ran.append(1))
    assert ran == [1]
