"""One writer per actuator command: only the owner modules set a wheel setpoint or send torquer
on-times, read from the code (every call in flightsw/ and tools/composition/) and watched in a run."""
from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from bus.catalogue import default_catalogue
from flightsw.drivers.torquer import TorquerDriver
from flightsw.drivers.wheel import WheelDriver
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

ROOT = Path(__file__).resolve().parents[4]
WHEEL_OWNER = "flightsw/adcs/stages/wheel_command.py"
COIL_OWNER = "flightsw/adcs/stages/coil_command.py"
TIMELINE = "flightsw/wheel_command_timeline.py"     # the wheel slice's writer (no ADCS there)


def _params(method) -> set[str]:
    """The parameter names of a driver method, self excluded."""
    return set(list(inspect.signature(method).parameters)[1:])


def _like(call: ast.Call, params: set[str]) -> bool:
    """A call with as many arguments as ``params``, any keywords among them."""
    keywords = {k.arg for k in call.keywords}
    return len(call.args) + len(keywords) == len(params) and keywords <= params


def writers(tree_root: Path, folders=("flightsw", "tools")) -> dict[str, set[str]]:
    """Files that call a method named like the wheel driver's setter (``set`` with its three
    arguments) or the torquer driver's (``command`` with its one), or assign the wheel driver's
    ``command`` table, outside the drivers themselves (a matplotlib ``ax.set(xlabel=...)`` is not
    like the setter: its keywords are not the driver's)."""
    n_set, n_cmd = _params(WheelDriver.set), _params(TorquerDriver.command)
    out: dict[str, set[str]] = {"wheel": set(), "coil": set()}
    for folder in folders:
        for py in sorted((tree_root / folder).rglob("*.py")):
            rel = py.relative_to(tree_root).as_posix()
            if rel.startswith("flightsw/drivers/"):
                continue
            for node in ast.walk(ast.parse(py.read_text(), rel)):
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                    if node.func.attr == "set" and _like(node, n_set):
                        out["wheel"].add(rel)
                    elif node.func.attr == "command" and _like(node, n_cmd):
                        out["coil"].add(rel)
                targets = node.targets if isinstance(node, ast.Assign) else \
                    [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
                for t in targets:
                    if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Attribute) and t.value.attr == "command":
                        out["wheel"].add(rel)
    return out


def test_only_the_owners_write_actuator_commands():
    found = writers(ROOT)
    assert found["wheel"] == {WHEEL_OWNER, TIMELINE}, found["wheel"]
    assert found["coil"] == {COIL_OWNER}, found["coil"]


def test_the_check_sees_a_second_writer(tmp_path):
    """The detector itself: a module that sets a wheel speed or sends on-times is found."""
    pkg = tmp_path / "flightsw" / "adcs"
    pkg.mkdir(parents=True)
    pkg.joinpath("rogue.py").write_text("def f(app):\n    app.d['wheel'].set('X', mode='speed', value=100.0)\n"
                                        "    app.d['mtq'].command((1, 0, 0))\n")
    pkg.joinpath("table.py").write_text("def f(drv):\n    drv.command['Y'] = (2, 0)\n")
    pkg.joinpath("plot.py").write_text("def f(ax):\n    ax.set(xlabel='t', ylabel='w', title='x')\n")
    found = writers(tmp_path, ("flightsw",))
    assert found == {"wheel": {"flightsw/adcs/rogue.py", "flightsw/adcs/table.py"}, "coil": {"flightsw/adcs/rogue.py"}}


def test_the_wheel_slice_timeline_and_the_adcs_are_never_composed_together():
    """Each composition has one wheel writer: the timeline's importers do not build the ADCS."""
    for py in sorted((ROOT / "tools").rglob("*.py")):
        names = {a.name if isinstance(n, ast.Import) else n.module
                 for n in ast.walk(ast.parse(py.read_text())) if isinstance(n, (ast.Import, ast.ImportFrom))
                 for a in (n.names if isinstance(n, ast.Import) else [n])}
        if "flightsw.wheel_command_timeline" in names:
            assert not names & {"flightsw.adcs.app", "tools.composition.flight_system"}, py


def test_in_a_run_every_wheel_and_coil_command_comes_from_its_owner():
    """SAFE's hold, NOMINAL's 10 Hz control and the coils, 30 s: the caller of every driver write."""
    over = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0},
            "scenario": {"duration_s": 30.0}}
    scn = scenario.load("mission", over)
    nodes, app = build_flight(default_catalogue(), scn)
    callers: dict[str, set[str]] = {"wheel": set(), "coil": set()}
    modes = set()

    def spy(kind, method):
        def call(*args):
            callers[kind].add(Path(inspect.stack()[1].filename).resolve().relative_to(ROOT).as_posix())
            modes.add(app.modes.mode)
            return method(*args)
        return call
    app.d["wheel"].set = spy("wheel", app.d["wheel"].set)
    app.d["mtq"].command = spy("coil", app.d["mtq"].command)
    PlantSystem(scn, None, None, flight_nodes=nodes).run()
    assert modes == {"SAFE", "NOMINAL"}
    assert callers == {"wheel": {WHEEL_OWNER}, "coil": {COIL_OWNER}}


@pytest.mark.parametrize("path", [WHEEL_OWNER, COIL_OWNER, TIMELINE])
def test_the_owners_exist(path):
    assert (ROOT / path).is_file()
