"""rc-coverage on layouts whose answers are known by hand, and on the shipped robots."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from helpers import REPO

#: one level camera at the centre of a 200 x 200 x 100 mm body, 500 mm up, looking ahead; 100 x 100 px with focal 50:
#: 45 degrees each side of its axis, horizontally and vertically
ONE_CAMERA = """<innerModel><transform id="world"><differentialrobot id="robot">
<plane id="body" nx="0" ny="0" nz="1" px="0" py="50" pz="0" size="200,100,200" collide="1" />
<transform id="cam_pose" ty="500"><transform id="cam_tilt" rx="{tilt}">
<rgbd id="cam" width="100" height="100" focal="50" /></transform></transform>
</differentialrobot></transform></innerModel>
"""


def coverage(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.tools.coverage.cli", *args], capture_output=True, text=True,
                          timeout=120)


def at(figures: dict, key: str, azimuth_deg: float) -> float | None:
    per = figures["per_azimuth"]
    return per[key][per["azimuth_deg"].index(azimuth_deg)]


@pytest.mark.slow
def test_one_level_camera_by_hand(tmp_path):
    """A level camera 500 mm up, 45 degrees each way: the floor ahead is seen from 500 mm (its rays 45 degrees down
    meet it there), the top of an obstacle 100 mm tall from 400 mm; at 1 m and 2 m the floor is seen over the 90
    degrees of the image (a point 1 m out at 45 degrees is 707 mm deep, 500 mm down: inside), at 0.5 m only straight
    ahead; the band 100-1800 mm over 90 degrees at 1 m; no overlap; one blind sector, the other 270 degrees."""
    xml = tmp_path / "one.xml"
    xml.write_text(ONE_CAMERA.format(tilt=0.0))
    out = coverage(str(xml), "--json")
    assert out.returncode == 0, out.stderr
    f = json.loads(out.stdout)
    assert at(f, "floor_from_mm", 0.0) == pytest.approx(500.0, abs=10.0)  # 10 mm steps
    assert at(f, "obstacle_from_mm", 0.0) == pytest.approx(400.0, abs=10.0)
    assert at(f, "edge_mm", 0.0) == pytest.approx(100.0)
    # at 30 degrees the floor 500 mm down is seen from where the depth is 500 mm / (49.5 / 50) (the image's last
    # row ends half a pixel short of 50 px below its centre, cy = 50): range 583 mm (found on a 10 mm grid)
    assert at(f, "floor_from_mm", 30.0) == pytest.approx(500.0 * 50 / 49.5 / math.cos(math.radians(30.0)), abs=10.0)
    assert at(f, "floor_from_mm", 90.0) is None and at(f, "floor_from_mm", -180.0) is None  # never, within 2 m
    covered = f["angle_covered_deg"]
    assert covered["floor"]["1000"] == pytest.approx(90.0, abs=2.0)
    assert covered["floor"]["2000"] == pytest.approx(90.0, abs=2.0)
    assert covered["floor"]["500"] <= 2.0
    assert covered["band"]["1000"] == pytest.approx(90.0, abs=2.0)
    assert f["overlap_deg"]["1000"] == 0.0
    (blind,) = f["blind_sectors_deg"]  # one run, from 45 degrees round the back to -45
    assert blind[0] == pytest.approx(45.0, abs=1.5) and blind[1] == pytest.approx(-45.0, abs=1.5)
    assert f["floor_seen_beyond_edge_mm"]["max"] is None  # somewhere never


@pytest.mark.slow
def test_a_tilted_camera_by_hand(tmp_path):
    """Tilted 0.3 rad down: the lowest rays are 0.3 + pi/4 rad down, so the floor ahead is seen from 500 / tan(1.085)
    = 253 mm; the body (100 mm tall, 100 mm each side) does not hide it from 500 mm up."""
    xml = tmp_path / "tilted.xml"
    xml.write_text(ONE_CAMERA.format(tilt=0.3))
    f = json.loads(coverage(str(xml), "--json").stdout)
    assert at(f, "floor_from_mm", 0.0) == pytest.approx(500.0 / math.tan(0.3 + math.pi / 4), abs=10.0)
    assert at(f, "obstacle_from_mm", 0.0) == pytest.approx(400.0 / math.tan(0.3 + math.pi / 4), abs=10.0)


@pytest.mark.slow
def test_the_body_hides_the_floor_beside_it(tmp_path):
    """The same level camera over a body 300 mm tall reaching 250 mm ahead: the ray over its front edge (200 mm below
    the camera, 250 mm ahead) meets the floor 625 mm ahead, later than the image's own 500 mm."""
    xml = tmp_path / "tall.xml"
    xml.write_text(ONE_CAMERA.format(tilt=0.0).replace('py="50" pz="0" size="200,100,200"',
                                                       'py="150" pz="0" size="500,300,500"'))
    f = json.loads(coverage(str(xml), "--json").stdout)
    assert at(f, "floor_from_mm", 0.0) == pytest.approx(250.0 * 500.0 / 200.0, abs=10.0)


@pytest.mark.slow
def test_the_shipped_robot_sees_all_around_and_gualzru_does_not(tmp_path):
    """deploy/innermodel/sim_robot.xml meets the issue's figures (the floor within 150 mm beyond the edge, a person
    seen from 50 mm beyond it out to 2 m, everywhere); the paper's Gualzru layout has three blind sectors and never
    sees the floor near it. The picture is drawn."""
    sim = REPO / "deploy" / "innermodel" / "sim_robot.xml"
    png = tmp_path / "sim.png"
    out = coverage(str(sim), "--conf", str(REPO / "deploy" / "conf" / "sim-laserrgbd.conf"), "--out", str(png),
                   "--floor-within", "150", "--person-within", "50")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "blind sectors at 1 m: none" in out.stdout
    img = cv2.imread(str(png))
    assert img is not None and img.shape[1] > 800
    assert (np.abs(img.astype(int) - (90, 90, 230)).sum(axis=2) == 0).any()  # the unseen band beside the body
    gualzru = REPO / "deploy" / "gualzru" / "sim_robot.xml"
    out = coverage(str(gualzru), "--floor-within", "150")
    assert out.returncode == 1 and "FAILS: the floor" in out.stderr
    assert out.stdout.count(" deg") and "blind sectors at 1 m: none" not in out.stdout
    f = json.loads(coverage(str(gualzru), "--json").stdout)
    assert len(f["blind_sectors_deg"]) == 3


@pytest.mark.slow
def test_bad_input_exits_2_naming_the_file(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<innerModel><transform id='world'>")
    out = coverage(str(bad))
    assert out.returncode == 2 and "bad.xml" in out.stderr and not out.stdout
    out = coverage(str(tmp_path / "none.xml"))
    assert out.returncode == 2 and "none.xml" in out.stderr
    empty = tmp_path / "empty.xml"
    empty.write_text("<innerModel><transform id='world'><differentialrobot id='robot'/></transform></innerModel>")
    out = coverage(str(empty))
    assert out.returncode == 2 and "no rgbd node" in out.stderr
