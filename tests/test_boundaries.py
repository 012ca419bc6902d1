"""The boundaries of docs/design.md, over every module: ``flightsw/`` never imports ``plant/`` and ``plant/``
never imports ``flightsw/``; neither imports ``tools/``; ``bus/`` imports none of the three. Imports are
read from the syntax tree (top level, inside functions, under TYPE_CHECKING alike), and so are
string-named imports (``__import__``, ``importlib.import_module``). Inside ``tools/`` the parts stand on
floors and import only downwards (docs/layout.md)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"flightsw": {"plant", "tools"}, "plant": {"flightsw", "tools"}, "bus": {"flightsw", "plant", "tools"}}
MODULES = sorted(p.relative_to(ROOT) for side in FORBIDDEN for p in (ROOT / side).rglob("*.py"))


def imported_packages(source: str) -> set[str]:
    """The top-level package of every module a source imports (relative imports stay in their package)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if name in ("__import__", "import_module"):
                out.add(node.args[0].value.split(".")[0])
    return out


def test_every_module_is_checked():
    sides = {m.parts[0] for m in MODULES}
    assert sides == set(FORBIDDEN) and len(MODULES) > 90
    assert Path("flightsw/tmtc/link.py") in MODULES and Path("plant/world/orbit.py") in MODULES


def test_the_reader_sees_every_kind_of_import():
    src = ("import os\nfrom plant.world import tle\ndef f():\n    import tools.commands.cli\n"
           "from . import sibling\nimportlib.import_module('flightsw.adcs')\n__import__('numpy')\n")
    assert imported_packages(src) == {"os", "plant", "tools", "flightsw", "numpy"}


@pytest.mark.parametrize("module", MODULES, ids=str)
def test_no_import_crosses_a_boundary(module):
    crossing = imported_packages((ROOT / module).read_text(encoding="utf-8")) & FORBIDDEN[module.parts[0]]
    assert not crossing, f"{module} imports {', '.join(sorted(crossing))} (docs/design.md: {module.parts[0]}/ may not)"


# Inside tools/: each part stands on a floor and imports only parts on lower floors (docs/layout.md), so
# no import runs back up: the commands (the CLI) on top, nothing imports them.
TOOLS_FLOORS = {"commands": 4, "fuzz": 3, "api": 3, "peer": 3, "campaigns": 2, "ground": 2, "composition": 1,
                "analysis": 0, "scenario": 0, "realtime_priority": 0, "loopback": 0,
                "parent_death": 0, "scenarios": 0}
TOOLS_MODULES = sorted(p.relative_to(ROOT) for p in (ROOT / "tools").rglob("*.py") if p.name != "__init__.py"
                       or p.parent != ROOT / "tools")


def tools_part(module: Path) -> str:
    return module.parts[1] if len(module.parts) > 2 else module.stem


def imported_tools_parts(source: str) -> set[str]:
    """The tools/ parts a source imports (``tools.X...`` and ``from tools import X``)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{a.name}" for a in node.names]
        out |= {n.split(".")[1] for n in names if n.startswith("tools.") and len(n.split(".")) > 1}
    return out


def test_every_tools_part_has_a_floor():
    assert {tools_part(m) for m in TOOLS_MODULES} == set(TOOLS_FLOORS) - {"scenarios"}
    assert imported_tools_parts("from tools import scenario\nimport tools.commands.cli\n"
                                "from tools.campaigns.store import x\n") == {"scenario", "commands", "campaigns"}


@pytest.mark.parametrize("module", TOOLS_MODULES, ids=str)
def test_no_import_inside_tools_runs_back_up(module):
    own = tools_part(module)
    up = {p for p in imported_tools_parts((ROOT / module).read_text(encoding="utf-8")) - {own}
          if TOOLS_FLOORS[p] >= TOOLS_FLOORS[own]}
    assert not up, f"{module} ({own}, floor {TOOLS_FLOORS[own]}) imports {', '.join(sorted(up))}, not below it"
