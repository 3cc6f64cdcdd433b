"""The .conf parser and the component command line: good files, bad files, exit status 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from helpers import shared
from rclaser.components.runtime.conf import ConfigError, Param, load_conf, parse_conf_text, resolve

PARAMS = (
    Param("InnerModelPath", "path", required=True, help="InnerModel file"),
    Param("LaserBaseID", "str", "robot", "base frame"),
    Param("LaserSize", "int", 360, "beams", min=1),
    Param("MinRange", "float", 100.0, "mm", min=0),
    Param("MaxRange", "float", 4000.0, "mm", min=0),
    Param("UpdateJoint", "bool", False, "joints"),
    Param("RGBDNumber", "int", 0, "cameras", min=0),
    Param("RGBDProxy{n}", "proxy", help="camera n"),
    Param("RGBDID{n}", "str", help="camera node n"),
    Param("LaserProxy", "proxy", "", "laser"),
    Param("Mode", "str", "a", "mode", choices=("a", "b")),
)


def test_parse_the_real_robocomp_laserrgbd_conf():
    path = shared("data", "innermodel", "shelly_laserrgbd.conf")
    conf = load_conf(path)
    assert conf.entries["LaserSize"].value == "200"
    assert conf.entries["laserRGBComp.Endpoints"].value == "tcp -p 10033"
    assert conf.entries["RGBDProxy1"].line == 18
    cfg = resolve(conf, PARAMS + (Param("OmniRobotProxy", "proxy", ""), Param("JointMotorProxy", "proxy", ""),
                                  Param("ActualLaserID", "str", ""), Param("MinHeight", "float", 0.0),
                                  Param("MaxHeight", "float", 0.0), Param("MinHeightNeg", "float", 0.0)),
                  endpoints=["laserRGBComp.Endpoints", "CommonBehavior.Endpoints"])
    assert cfg["LaserSize"] == 200 and cfg["MinRange"] == 100.0 and cfg["UpdateJoint"] is True
    assert cfg.family("RGBDProxy{n}") == {1: "rgbd"}  # identity of 'rgbd:tcp -p 10096 -h 127.0.0.1'
    assert cfg["LaserProxy"] == "laser" and cfg["OmniRobotProxy"] == "omnirobot"
    assert cfg["InnerModelPath"].endswith("ursusInWorld.xml")
    ice = [w for w in cfg.warnings if "Ice." in w]
    assert len(ice) == 6 and all("ignored" in w for w in ice)


def test_comments_blank_lines_dotted_keys_and_repeats(tmp_path):
    conf = parse_conf_text("# head\n\n  A.B.C = x y   # tail comment\nK=1\nK = 2\nT = a#b\n", path="f.conf")
    assert conf.entries["A.B.C"].value == "x y"
    assert conf.entries["K"].value == "2" and conf.entries["K"].line == 5
    assert conf.entries["T"].value == "a#b"  # '#' not after white space is part of the value


@pytest.mark.parametrize("text, line, key, what", [
    ("InnerModelPath = x\nLaserSize = many\n", 2, "LaserSize", "expected a number"),
    ("InnerModelPath = x\nLaserSize = 2.5\n", 2, "LaserSize", "whole number"),
    ("InnerModelPath = x\n\nLaserSize = 0\n", 3, "LaserSize", "below the minimum"),
    ("InnerModelPath = x\nMinRange = nan\n", 2, "MinRange", "finite"),
    ("InnerModelPath = x\nUpdateJoint = maybe\n", 2, "UpdateJoint", "true or false"),
    ("InnerModelPath = x\nMode = c\n", 2, "Mode", "one of a, b"),
    ("InnerModelPath = x\nRGBDProxy2 = bad name:tcp\n", 2, "RGBDProxy2", "component name"),
])
def test_bad_values_name_file_line_and_key(text, line, key, what):
    with pytest.raises(ConfigError) as err:
        resolve(parse_conf_text(text, path="robot.conf"), PARAMS)
    assert err.value.line == line and err.value.key == key
    assert str(err.value).startswith(f"robot.conf:{line}: {key}: ") and what in str(err.value)


def test_malformed_line_and_missing_required_key(tmp_path):
    with pytest.raises(ConfigError, match=r"robot.conf:2: expected 'Key = value'"):
        parse_conf_text("A = 1\nthis is not a key value line\n", path="robot.conf")
    with pytest.raises(ConfigError, match="InnerModelPath: required key is missing"):
        resolve(parse_conf_text("LaserSize = 3\n", path="robot.conf"), PARAMS)


def test_unreadable_file_names_it(tmp_path):
    with pytest.raises(ConfigError, match="nope.conf: cannot read"):
        load_conf(tmp_path / "nope.conf")
    binary = tmp_path / "bin.conf"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="bin.conf:1: not UTF-8 text: byte 0xff"):
        load_conf(binary)
    latin = tmp_path / "latin.conf"
    latin.write_bytes(b"Name = a\n# caf\xe9\nPeriod = 3\n")  # a Latin-1 comment on line 2
    with pytest.raises(ConfigError, match="latin.conf:2: not UTF-8"):
        load_conf(latin)


def test_unknown_keys_warn_with_the_closest_known_key():
    cfg = resolve(parse_conf_text("InnerModelPath = x\nLaserSzie = 3\nRGBDProxyy1 = a\nZzz = 1\n", path="r.conf"),
                  PARAMS)
    assert any("r.conf:2: unknown key LaserSzie; did you mean LaserSize?" in w for w in cfg.warnings)
    assert any("RGBDProxyy1" in w and "RGBDProxy1" in w for w in cfg.warnings)
    assert any(w.endswith("unknown key Zzz") for w in cfg.warnings)
    assert cfg["LaserSize"] == 360  # the default, the misspelt key changed nothing


def test_relative_paths_resolve_against_the_conf_folder(tmp_path):
    sub = tmp_path / "etc"
    sub.mkdir()
    (sub / "a.conf").write_text("InnerModelPath = ../im/robot.xml\n")
    cfg = resolve(load_conf(sub / "a.conf"), PARAMS)
    assert cfg["InnerModelPath"] == str((tmp_path / "im" / "robot.xml").resolve())


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.components.laser_replay", *args],
                          capture_output=True, text=True, timeout=30)


@pytest.mark.slow
def test_help_lists_every_key():
    out = run_cli("--help")
    assert out.returncode == 0
    for key in ("LogPath", "LaserID", "laserComp.Endpoints", "Period", "Zenoh.Mode", "Zenoh.Connect",
                "Zenoh.Listen", "Zenoh.Scouting", "Zenoh.Config", "ProxyTimeoutMs"):
        assert key in out.stdout


@pytest.mark.slow
@pytest.mark.parametrize("text, message", [
    ("LogPath = /no/such.jsonl\n", "LogPath: "),
    ("Period = -3\nLogPath = x\n", "bad.conf:1: Period: -3 is below the minimum"),
    ("Zenoh.Mode = satellite\nLogPath = x\n", "bad.conf:1: Zenoh.Mode: expected one of peer, client, router"),
    ("Name = has/slash\nLogPath = {log}\n", "invalid component name"),
    ("", "LogPath: required key is missing"),
])
def test_bad_conf_exits_2_before_touching_the_bus(tmp_path, text, message):
    log = shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl")
    conf = tmp_path / "bad.conf"
    conf.write_text(text.format(log=log))
    out = run_cli(str(conf))
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    assert "serving" not in out.stderr  # nothing was declared on the bus


@pytest.mark.slow
def test_missing_conf_file_exits_2(tmp_path):
    out = run_cli(str(tmp_path / "missing.conf"))
    assert out.returncode == 2 and "missing.conf: cannot read" in out.stderr
