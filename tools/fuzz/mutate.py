"""Text mutation for the file targets (tools/fuzz/files.py) and the hub's noise (tools/fuzz/hub.py).

``mutate_text``: one to three edits of a valid text, each a value swapped for one of ``values``, a
line deleted, doubled or inserted as ``key = value`` from ``keys``, a few characters of NOISE
spliced in, or a line of random Unicode: inputs near the valid ones, where the parsers decide.
"""
from __future__ import annotations

import random

NOISE = "0123456789abcdefABCDEFxX-+_ <>#.()=[]{}\"'\\\n\t,zZ\x00\xff"
TOML_VALUES = ['""', '"x"', '"Y"', '"NOPE"', '"stuck"', "0", "-1", "1", "2", "1e300", "-1e-300", "nan", "inf",
               "-inf", "true", "false", "[]", "[1, 2]", "[1.0, 2.0, 3.0]", '["a"]', "{}", "{ a = 1 }", "[[1]]",
               "1979-05-27T07:32:00Z", '"2014-08-01T03:01:16Z"', '"not a date"', "0x7FF",
               "9223372036854775807", "-9223372036854775808", '"\\u0000"']
TOML_KEYS = ["zz", "name", "kind", "rate_hz", "fault", "at_s", "node", "id", "per_tick", "duration_s", "tick_s",
             "seed", "start_utc", "[x]", "[[fault]]", "[[window]]", "[adcs]", "[world]", "[[timeline]]"]


def mutate_text(rng: random.Random, text: str, values=TOML_VALUES, keys=TOML_KEYS) -> str:
    """One to three line-level or character-level edits of ``text``."""
    lines = text.splitlines() or [""]
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(lines))
        kind = rng.random()
        if kind < 0.35 and "=" in lines[i]:
            lines[i] = lines[i].split("=", 1)[0] + "= " + rng.choice(values)
        elif kind < 0.5:
            del lines[i]
        elif kind < 0.6:
            lines.insert(i, lines[i])
        elif kind < 0.75:
            lines.insert(i, f"{rng.choice(keys)} = {rng.choice(values)}")
        elif kind < 0.97:
            j = rng.randrange(len(lines[i]) + 1)
            lines[i] = lines[i][:j] + "".join(rng.choice(NOISE) for _ in range(rng.randint(0, 3))) + lines[i][j + 1:]
        else:
            lines[i] = "".join(chr(rng.randrange(0x20, 0x3000)) for _ in range(rng.randint(1, 8)))
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"

