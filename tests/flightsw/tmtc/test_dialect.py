"""The ADCS dialect as the tools of the field see it: numbers no shipped dialect uses, loadable by
plain mavgen, MAVLINK_DIALECT and an installed module, and never generated into site-packages."""
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import flightsw.tmtc  # noqa: F401
from flightsw.adcs.app import AdcsApp
from flightsw.adcs.modes import MODE_IDS
from flightsw.tmtc import dialect, dialect_install
from flightsw.tmtc.commands import COMMAND_IDS

REPO = Path(__file__).resolve().parents[3]
OURS = ET.parse(dialect.XML).getroot()


def _shipped_xml() -> list[Path]:
    files = [p for v in ("v10", "v20") for p in (dialect.PYMAVLINK_DIALECTS / v).glob("*.xml")
             if p.name != "adcs.xml"]            # ours, if `adcs tlm dialect --install` ran here
    assert any(p.name == "all.xml" for p in files) and len(files) > 20
    return files


def _ids(root, enum: bool):
    if enum:
        return {int(e.get("value")): e.get("name") for en in root.iter("enum") if en.get("name") == "MAV_CMD"
                for e in en.iter("entry")}
    return {int(m.get("id")): m.get("name") for m in root.iter("message")}


@pytest.mark.parametrize("enum", [False, True], ids=["message ids", "MAV_CMD values"])
def test_no_number_of_ours_appears_in_any_dialect_pymavlink_ships(enum):
    ours = _ids(OURS, enum)
    assert ours
    clashes = []
    for path in _shipped_xml():
        theirs = _ids(ET.parse(path).getroot(), enum)
        clashes += [(path.name, n, theirs[n], ours[n]) for n in set(ours) & set(theirs)]
    assert clashes == []


def test_commands_and_modes_come_from_the_dialect():
    mod = dialect.load()
    assert set(COMMAND_IDS) == {c.name for c in AdcsApp.COMMANDS}
    assert all(mod.enums["MAV_CMD"][v].name == f"MAV_CMD_ADCS_{n}" for n, v in COMMAND_IDS.items())
    assert dialect.mode_names(mod) == {i: m for m, i in MODE_IDS.items()}


def _tlog(path: Path) -> None:
    mod = dialect.load()
    from flightsw.tmtc.signing import make_parser

    class W:
        buf = b""

        def write(self, b):
            W.buf += bytes(b)
    mav = make_parser(mod, W(), 1, 1, None, False)
    out = b""
    for msg in (mod.MAVLink_heartbeat_message(mod.MAV_TYPE_SPACECRAFT_ORBITER, 0, 1, 1, 4, 3),
                mod.MAVLink_adcs_wheels_message(1000, [1.0, 2.0, 3.0], [0.0] * 3, [1, 2, 3], [2, 2, 2], [0] * 3, 4.5),
                mod.MAVLink_adcs_torquers_message(1000, [1, -2, 3], [0.1, 0.2, 0.3])):
        W.buf = b""
        mav.send(msg)
        out += (1_700_000_000_000_000).to_bytes(8, "big") + W.buf
    path.write_bytes(out)


def test_pymavlink_default_dialect_reads_our_tlog_without_bad_data(tmp_path):
    """mavlogdump's and MAVProxy's default (all.xml) must not mistake our messages for its own."""
    tlog = tmp_path / "t.tlog"
    _tlog(tlog)
    code = ("import sys; from pymavlink import mavutil\n"
            "f = mavutil.mavlink_connection(sys.argv[1]); t = []\n"
            "while (m := f.recv_match()) is not None: t.append(m.get_type())\n"
            "print(' '.join(t))")
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK_DIALECT",)}
    env["MAVLINK20"] = "1"
    out = subprocess.run([sys.executable, "-c", code, str(tlog)], capture_output=True, text=True, env=env,
                         timeout=120, check=True).stdout.split()
    assert out[0] == "HEARTBEAT" and len(out) == 3 and "BAD_DATA" not in out, out


def test_exported_xml_compiles_with_plain_mavgen(tmp_path):
    xml = dialect.export(tmp_path / "defs")
    assert xml == tmp_path / "defs" / "v1.0" / "adcs.xml"
    out = tmp_path / "adcs"
    r = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavgen", "--lang", "Python3", "--wire-protocol",
                        "2.0", "-o", str(out), str(xml)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    text = out.with_suffix(".py").read_text()
    assert "MAVLINK_MSG_ID_ADCS_WHEELS = 54000" in text and "MAV_CMD_ADCS_SET_MODE = 35000" in text


@pytest.fixture
def pymavlink_copy(tmp_path):
    """pymavlink without its big generated dialect modules, on a PYTHONPATH of its own, so
    installing into it (or pymavlink generating into it) leaves the real one untouched."""
    src = dialect.PYMAVLINK_DIALECTS.parent
    dst = tmp_path / "site" / "pymavlink"

    def ignore(d, names):
        if Path(d).parent.name == "dialects":
            return [n for n in names if n.endswith(".py") and n != "__init__.py"]
        return [n for n in names if n == "__pycache__"]
    shutil.copytree(src, dst, ignore=ignore)
    return dst.parent


def _run_with(site: Path, code: str, *args: str, **env_extra) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK_DIALECT", "MDEF")}
    env.update(PYTHONPATH=str(site), MAVLINK20="1", **env_extra)
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                          cwd=site, timeout=300)


READ_TLOG = ("import sys; from pymavlink import mavutil\n"
             "f = mavutil.mavlink_connection(sys.argv[1]); t = []\n"
             "while (m := f.recv_match()) is not None: t.append(m.get_type())\n"
             "print(' '.join(t), mavutil.mavlink.__file__)")


def test_installed_module_is_what_mavlink_dialect_adcs_loads(pymavlink_copy, tmp_path):
    tlog = tmp_path / "t.tlog"
    _tlog(tlog)
    written = dialect_install.install(pymavlink_copy / "pymavlink" / "dialects")
    assert {p.name for p in written} == {"adcs.py", "adcs.xml"}
    r = _run_with(pymavlink_copy, READ_TLOG, str(tlog), MAVLINK_DIALECT="adcs")
    assert r.returncode == 0, r.stderr[-2000:]
    types, path = r.stdout.rsplit(" ", 1)
    assert types.split() == ["HEARTBEAT", "ADCS_WHEELS", "ADCS_TORQUERS"]
    assert Path(path.strip()) == pymavlink_copy / "pymavlink" / "dialects" / "v20" / "adcs.py"
    removed = dialect_install.uninstall(pymavlink_copy / "pymavlink" / "dialects")
    assert {p.name for p in removed} == {"adcs.py", "adcs.xml"}
    assert not (pymavlink_copy / "pymavlink" / "dialects" / "v20" / "adcs.py").exists()


def test_mdef_and_mavlink_dialect_generate_from_the_exported_xml(pymavlink_copy, tmp_path):
    """pymavlink's own on-the-fly generation (MDEF/v1.0/<dialect>.xml) finds the exported files."""
    tlog = tmp_path / "t.tlog"
    _tlog(tlog)
    dialect.export(tmp_path / "defs")
    r = _run_with(pymavlink_copy, READ_TLOG, str(tlog), MAVLINK_DIALECT="adcs", MDEF=str(tmp_path / "defs"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[:3] == ["HEARTBEAT", "ADCS_WHEELS", "ADCS_TORQUERS"]


def test_cache_is_out_mavlink_in_a_checkout_and_the_user_cache_when_installed(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert dialect.cache_bases(REPO)[0] == REPO / "out" / "mavlink"
    site = tmp_path / "site-packages"          # what a non-editable install looks like: no pyproject.toml
    (site / "flightsw" / "tmtc").mkdir(parents=True)
    assert dialect.cache_dir(site).parent == tmp_path / "cache" / "adcs-emulator" / "mavlink"
    assert not (site / "out").exists()


def test_a_non_editable_install_never_writes_into_site_packages(tmp_path):
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target),
                        str(REPO)], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        pytest.skip(f"pip could not build the package here: {r.stderr.strip().splitlines()[-1:]}")
    code = "from flightsw.tmtc import dialect; print(dialect.build())"
    env = {**os.environ, "PYTHONPATH": str(target), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert Path(r.stdout.strip()).is_relative_to(tmp_path / "cache" / "adcs-emulator")
    assert not (target / "out").exists()
