"""The wheel firmware and its fixed-point library are integer only: no float literal, no true
division (``/``, ``operator.truediv``, ``__truediv__``), no power that can be negative (``2 ** -1``,
``pow()``), no float(), no math, statistics or numpy module, read from their syntax trees."""
import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2] / "flightsw"
FIRMWARE = sorted((ROOT / "wheel").glob("*.py")) + [ROOT / "fixedpoint.py"]


FLOAT_MODULES = ("math", "numpy", "cmath", "decimal", "fractions", "statistics", "random")
TRUE_DIVISION = ("truediv", "itruediv", "__truediv__", "__itruediv__", "__rtruediv__")


def _non_negative_int(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and type(node.value) is int and node.value >= 0


def offences(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Constant) and isinstance(node.value, (float, complex)):
            found.append(f"{where} float literal {node.value!r}")
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Div):
            found.append(f"{where} true division '/'")
        elif (isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Pow)
              and not _non_negative_int(node.right if isinstance(node, ast.BinOp) else node.value)):
            found.append(f"{where} power '**' with an exponent that is not a non-negative integer literal")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("float", "complex",
                                                                                                  "round", "pow"):
            found.append(f"{where} call to {node.func.id}()")
        elif (isinstance(node, ast.Attribute) and node.attr in TRUE_DIVISION) or (
                isinstance(node, ast.Name) and node.id in TRUE_DIVISION) or (
                isinstance(node, ast.Constant) and node.value in TRUE_DIVISION):
            found.append(f"{where} true division {getattr(node, 'attr', None) or getattr(node, 'id', None) or node.value}")
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + ([node.module] if isinstance(node, ast.ImportFrom) else [])
            bad = [n for n in names if n and (n.split(".")[0] in FLOAT_MODULES or n in TRUE_DIVISION)]
            if bad:
                found.append(f"{where} imports {', '.join(bad)}")
    return found


def test_firmware_modules_exist():
    assert {p.name for p in FIRMWARE} >= {"encoder.py", "speed_filter.py", "speed_loop.py", "controller.py", "fixedpoint.py"}


@pytest.mark.parametrize("path", FIRMWARE, ids=lambda p: p.name)
def test_no_floats(path):
    assert offences(path) == []


# The C firmware (flightsw/wheel/c/): the same rule read from its tokens. Comments and string
# literals are dropped first; then no float or double type, no floating literal, and no header but
# <stdint.h>, <string.h> and the firmware's own (rwc.h, the generated adcs.h and contract.h). The machine code is
# checked too: tests/flightsw/wheel/test_c_build.py compiles it with -mgeneral-regs-only.
C_FIRMWARE = [ROOT / "wheel" / "c" / "rwc.c", ROOT / "wheel" / "c" / "rwc.h"]
C_HEADERS = ("<stdint.h>", "<string.h>", '"rwc.h"', '"adcs.h"', '"contract.h"')
C_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*|\.\d+|\d+[eE][+-]?\d+)([eE][+-]?\d+)?[fFlL]?(?![\w.])")


def c_offences(path: Path) -> list[str]:
    text = re.sub(r"/\*.*?\*/|//[^\n]*", lambda m: "\n" * m.group().count("\n"), path.read_text(), flags=re.S)
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        where = f"{path.name}:{n}"
        include = re.match(r"\s*#\s*include\s*(\S+)", line)
        if include:
            if include.group(1) not in C_HEADERS:
                found.append(f"{where} includes {include.group(1)}")
            continue
        code = re.sub(r'"(\\.|[^"\\])*"|\'(\\.|[^\'\\])*\'', '""', line)
        found += [f"{where} {w}" for w in re.findall(r"\b(float|double|_Complex|_Imaginary)\b", code)]
        found += [f"{where} floating literal {m.group()}" for m in C_FLOAT_LITERAL.finditer(code)]
    return found


@pytest.mark.parametrize("path", C_FIRMWARE, ids=lambda p: p.name)
def test_no_floats_in_the_c_firmware(path):
    assert c_offences(path) == []


def test_no_floats_in_the_generated_contract_header(tmp_path):
    from flightsw.wheel.c import build
    header = tmp_path / build.CONTRACT_H
    header.write_text(build.contract_header())
    assert "#define CONTRACT_TICK_MS" in header.read_text() and c_offences(header) == []


# Each checker against sources written to catch it out, and against integer code it must let pass.
PY_FLOATS = [
    "import math", "x = 0.5", "y = 3 / 2", "y /= 2", "z = float(1)", "x = 2 ** -1", "x = 2 ** n", "x **= -1",
    "x = pow(2, -1)", "x = pow(2, 3)", "import operator\nx = operator.truediv(1, 2)",
    "from operator import truediv", "x = (3).__truediv__(2)", "import statistics",
    "from statistics import mean", "x = getattr(operator, 'truediv')"]
C_FLOATS = ["double x;", "static float f(void);", "int x = 1.5;", "int y = .5;", "int z = 1e3;", "int w = 2.f;",
            "#include <math.h>", "#include <stdio.h>", "long double q;"]


@pytest.mark.parametrize("suffix, source", [(".py", s) for s in PY_FLOATS] + [(".c", s) for s in C_FLOATS])
def test_the_checkers_catch_floats(tmp_path, suffix, source):
    bad = tmp_path / f"bad{suffix}"
    bad.write_text(source + "\n")
    assert (offences if suffix == ".py" else c_offences)(bad), source


@pytest.mark.parametrize("suffix, source", [
    (".py", "import operator\nx = 2 ** 16\ny = 7 // 2\nz = operator.floordiv(7, 2)\nw = x >> 3\n"
            '"""a docstring with 0.5 and 2**-17"""\n'),
    (".c", '#include <stdint.h>\n#include "rwc.h"\n/* a 0.5 in a comment, a double too */\n'
            "int32_t x = 0x1e5 + 10u + 3UL; // 2.5 here\nconst char *s = \"0.5 double\";\n")])
def test_the_checkers_allow_integer_code(tmp_path, suffix, source):
    good = tmp_path / f"good{suffix}"
    good.write_text(source)
    assert (offences if suffix == ".py" else c_offences)(good) == []
