"""The laser log reader: MRPT's right-to-left metres into RoboComp's angles and millimetres."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import shared
from rclaser.components.laser_replay.log import LaserLogError, read_laser_log, scan_from_record
from rclaser.interfaces.messages import BeamState


def test_real_sick_log_in_robocomp_convention():
    scans = read_laser_log(shared("data", "laser", "mrpt_malaga_sick", "localization_demo.scans.jsonl"))
    assert len(scans) == 37
    s = scans[0]
    assert len(s.angle) == 361 and s.max_range == 80000
    assert s.angle[0] == pytest.approx(-np.pi / 2) and s.angle[-1] == pytest.approx(np.pi / 2)
    # the first MRPT reading (2.47 m) is the robot's right: +pi/2 in RoboComp's convention
    assert s.dist[-1] == pytest.approx(2470, abs=0.5) and s.state[-1] == BeamState.HIT


def test_no_return_is_free_at_max_range_and_invalid_is_unknown():
    rec = {"type": "scan", "stamp": 1.0, "direction": "Right->Left", "max_range": 80.0, "aperture_deg": 180,
           "ranges": [1.0, 81.9, 2.0], "valid": [True, True, False]}
    s = scan_from_record(rec)
    # ascending RoboComp angle: left (+90 ccw = -pi/2) first, i.e. MRPT's last reading
    assert s.state.tolist() == [BeamState.UNKNOWN, BeamState.FREE, BeamState.HIT]
    assert s.dist.tolist() == [80000, 80000, 1000]


def test_bad_log_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.scans.jsonl"
    bad.write_text(json.dumps({"type": "scan", "ranges": [1.0]}) + "\n")
    with pytest.raises(LaserLogError, match=r"bad.scans.jsonl:1: not a valid scan record"):
        read_laser_log(bad)
    empty = tmp_path / "empty.scans.jsonl"
    empty.write_text(json.dumps({"type": "odometry_increment", "dx": 0}) + "\n")
    with pytest.raises(LaserLogError, match="no scan records"):
        read_laser_log(empty)
