"""``python -m plant.c``: build the plant's C twins now (``make setup`` runs this); only a note
without a compiler (the Python plant needs none), exit 1 with ``--strict``."""
from __future__ import annotations

import sys

from plant import c as twins


def main(argv: list[str]) -> int:
    reason = twins.available()
    if reason is None:
        print(f"plant C twins: {twins.load()._name}")
        return 0
    print(f"plant C twins not built: {reason} (the Python plant needs none)", file=sys.stderr)
    return 1 if "--strict" in argv else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
