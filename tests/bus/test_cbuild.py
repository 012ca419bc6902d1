"""bus/cbuild.py: the strict flags reject a warning, a missing compiler is one clear line, a built
library is reused for the same sources and rebuilt for changed ones."""
from __future__ import annotations

import ctypes
import shutil

import pytest

from bus import cbuild

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")


def test_builds_once_per_source_state(tmp_path):
    src = tmp_path / "twice.c"
    src.write_text("int twice(int x);\nint twice(int x) { return 2 * x; }\n")
    first = cbuild.shared_library("twice", [src])
    assert ctypes.CDLL(str(first)).twice(21) == 42
    assert cbuild.shared_library("twice", [src]) == first
    src.write_text("int twice(int x);\nint twice(int x) { return x + x; }\n")
    assert cbuild.shared_library("twice", [src]) != first


def test_a_warning_is_an_error(tmp_path):
    src = tmp_path / "narrow.c"
    src.write_text("short narrow(long x);\nshort narrow(long x) { return x; }\n")   # -Wconversion
    with pytest.raises(cbuild.CBuildError, match="Werror"):
        cbuild.shared_library("narrow", [src])


def test_no_compiler_is_one_line(monkeypatch):
    monkeypatch.setenv("PATH", "")
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(cbuild.CBuildError, match="no C compiler found") as err:
        cbuild.compiler()
    assert "\n" not in str(err.value)
