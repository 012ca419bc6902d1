"""Issue 26 item 13: a tool whose reader closes the pipe early (`adcs bus decode FILE | head`) ends
quietly with exit status 0, like any Unix tool; once in the CLI entry, for every subcommand."""
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from flightsw.tmtc import dialect
from flightsw.tmtc.signing import make_parser

ROOT = Path(__file__).resolve().parents[2]


def candump(path: Path) -> Path:
    path.write_text("".join(f"({i * 0.0001:.6f}) can0 735#0501 R\n" for i in range(20000)))
    return path


def tlog(path: Path) -> Path:
    mod = dialect.load()

    mav = make_parser(mod, None, 1, 1, None, False)
    packets = [mod.MAVLink_heartbeat_message(45, 0, 1, i % 4, 4, 3).pack(mav) for i in range(3000)]
    path.write_bytes(b"".join(struct.pack(">Q", 1_700_000_000_000_000 + i) + p for i, p in enumerate(packets)))
    return path


@pytest.mark.parametrize("argv, make", [(["bus", "decode"], candump), (["tlm", "dump"], tlog)],
                         ids=["bus decode", "tlm dump"])
def test_a_closed_pipe_ends_the_tool_quietly_with_status_0(tmp_path, argv, make):
    f = make(tmp_path / ("in.log" if make is candump else "in.tlog"))
    p = subprocess.Popen([sys.executable, "-m", "tools.commands.cli", *argv, str(f)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = p.stdout.readline()                      # `| head -1`: one line, then the reader is gone
    p.stdout.close()
    try:
        err = p.stderr.read().decode()
        code = p.wait(60)
    finally:
        p.kill()
    assert first and code == 0 and err == "", (code, err)
