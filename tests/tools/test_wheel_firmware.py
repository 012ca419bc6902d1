"""[wheel] firmware and firmware_axes choose each axis's controller; a board that cannot be started
here is refused in one line (tools/composition/wheel_firmware.py)."""
from __future__ import annotations

import pytest

from bus.catalogue import default_catalogue
from flightsw.wheel.c import WheelControllerC
from flightsw.wheel.controller import WheelController
from tools import scenario
from tools.commands.cli import main
from tools.composition import qemu_board
from tools.composition.wheel_firmware import wheel_controllers


def test_firmware_axes_pick_the_axes_the_firmware_runs_on():
    scn = scenario.load("wheel-step", {"wheel": {"firmware": "c", "firmware_axes": "Y"}})
    kinds = [type(node) for node in wheel_controllers(default_catalogue(), scn)]
    assert kinds == [WheelController, WheelControllerC, WheelController]


@pytest.mark.parametrize("axes", ["", "XX", "XW", "xyz"])
def test_firmware_axes_other_than_some_of_x_y_z_are_refused(axes):
    with pytest.raises(ValueError, match="firmware_axes: .* expected some of X, Y, Z once each"):
        scenario.load("wheel-step", {"wheel": {"firmware": "qemu", "firmware_axes": axes}})


def test_no_qemu_here_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(qemu_board.shutil, "which", lambda name: None)    # neither QEMU nor the cross compiler
    assert main(["sim", "--scenario", "wheel-step", "--duration", "1", "--firmware", "qemu",
                 "--out", str(tmp_path / "o")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("adcs sim: error:")]
    assert len(err) == 1 and 'firmware = "qemu"' in err[0] and "apt-get install" in err[0], err
