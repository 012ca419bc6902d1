"""Issue 26 item 8: `adcs tlm dialect --install / --uninstall` never touches a file or a mode-map
entry it did not write (a marker says what it wrote), never writes through a planted symlink, and
keeps the user's entries."""
import json
import os

import pytest

from flightsw.tmtc import dialect_install as inst
from tools.commands import cli


@pytest.fixture
def v20(tmp_path, monkeypatch):
    from flightsw.tmtc import dialect
    d = tmp_path / "dialects" / "v20"
    d.mkdir(parents=True)
    monkeypatch.setattr(dialect, "PYMAVLINK_DIALECTS", tmp_path / "dialects")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    return d


@pytest.mark.parametrize("name", ["adcs.py", "adcs.xml"])
def test_a_foreign_dialect_file_is_neither_overwritten_nor_uninstalled(v20, tmp_path, capsys, name):
    (v20 / name).write_text("someone else's\n")
    assert cli.main(["tlm", "dialect", "--install"]) == 2
    assert "not written by `adcs tlm dialect --install`" in capsys.readouterr().err
    assert (v20 / name).read_text() == "someone else's\n"
    assert sorted(p.name for p in v20.iterdir()) == [name]            # nothing else written either
    assert not (tmp_path / "home" / ".pymavlink").exists()
    assert cli.main(["tlm", "dialect", "--uninstall"]) == 0
    assert (v20 / name).read_text() == "someone else's\n"


def test_ours_edited_since_is_no_longer_ours(v20):
    inst.install()
    (v20 / "adcs.xml").write_text("<mavlink/> edited by the user\n")
    assert [p.name for p in inst.uninstall()] == ["adcs.py"]
    assert (v20 / "adcs.xml").read_text() == "<mavlink/> edited by the user\n"
    with pytest.raises(ValueError, match="adcs.xml: there already"):
        inst.install()


def test_the_users_own_entry_for_our_type_is_kept_by_install_and_uninstall(v20, tmp_path, capsys):
    path = inst.mode_map_path(tmp_path / "home")
    path.parent.mkdir(parents=True)
    theirs = {"45": {"0": "IDLE", "7": "BURN"}, "1": {"99": "X"}}
    path.write_text(json.dumps(theirs))
    assert cli.main(["tlm", "dialect", "--install"]) == 2
    assert "MAV_TYPE 45 already has an entry not written by" in capsys.readouterr().err
    assert json.loads(path.read_text()) == theirs and not (v20 / "adcs.py").exists()
    assert cli.main(["tlm", "dialect", "--uninstall"]) == 0
    assert json.loads(path.read_text()) == theirs


def test_install_then_uninstall_keeps_the_other_entries_and_the_file(v20, tmp_path):
    path = inst.mode_map_path(tmp_path / "home")
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({}))                                   # the user's (empty) file
    inst.install_mode_map(tmp_path / "home")
    assert json.loads(path.read_text())["45"]["1"] == "NOMINAL"
    assert inst.uninstall_mode_map(tmp_path / "home") == path
    assert path.exists() and json.loads(path.read_text()) == {}       # not created by us: kept


def test_planted_symlinks_are_never_written_through(v20, tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    home = tmp_path / "home"
    (home / ".pymavlink").mkdir(parents=True)
    for link in (v20 / ".adcs.py.tmp", v20 / ".adcs.xml.tmp", home / ".pymavlink" / ".custom_mode_map.json.tmp",
                 home / ".pymavlink" / f".{inst.MODE_MAP_MARKER}.tmp"):
        os.symlink(victim, link)
    assert cli.main(["tlm", "dialect", "--install"]) == 0
    assert victim.read_text() == "precious\n"
    assert (v20 / "adcs.py").is_file() and not (v20 / "adcs.py").is_symlink()
    (v20 / "adcs.py").unlink()
    os.symlink(victim, v20 / "adcs.py")                               # a symlink where our file was
    with pytest.raises(ValueError, match="adcs.py: there already"):
        inst.install()
    assert [p.name for p in inst.uninstall()] == ["adcs.xml"] and victim.read_text() == "precious\n"


def test_a_symlinked_mode_map_is_refused_not_followed(v20, tmp_path):
    victim = tmp_path / "victim.json"
    victim.write_text("{}")
    path = inst.mode_map_path(tmp_path / "home")
    path.parent.mkdir(parents=True)
    os.symlink(victim, path)
    with pytest.raises(ValueError, match="a symbolic link; expected pymavlink's custom mode map as a regular file"):
        inst.install_mode_map(tmp_path / "home")
    assert victim.read_text() == "{}"
