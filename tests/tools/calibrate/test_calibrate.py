"""rc-calibrate's cores and files, without a browser: where a camera's pose is edited, the pose math,
levelling from the floor and ICP alignment on synthetic scenes with known poses (the simulator's
renderer with Kinect-like depth noise), Save / Revert on real files, the headless ``--auto`` command,
and the floor of the real frames in ../shared/data/rgbd.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from helpers import REPO, shared
from innermodel import InnerModel
from innermodel.geometry import pose_matrix
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.depthfiles import read_depth_png, read_intrinsics
from rclaser.components.lib.world import load_world
from rclaser.components.runtime.component_conf import load_config
from rclaser.tools.bench.calibrate import accuracy, perturbed
from rclaser.tools.calibrate import floor
from rclaser.tools.calibrate import frames as fr
from rclaser.tools.calibrate import mounts as mt
from rclaser.tools.calibrate.session import CalibrationSession, set_conf_keys

OVERLAP_XML = REPO / "deploy" / "innermodel" / "overlap_robot.xml"
OVERLAP_CONF = REPO / "deploy" / "conf" / "overlap-laserrgbd.conf"
SIM_XML = REPO / "deploy" / "innermodel" / "sim_robot.xml"

BARE = """<innerModel>
  <!-- a camera straight on the base: no transform of its own -->
  <transform id="world">
    <differentialrobot id="robot">
      <rgbd id="cam" width="320" height="240" focal="262.5" />
      <transform id="arm" ty="500"><rgbd id="cam2" width="320" height="240" focal="262.5" /><laser id="l" /></transform>
    </differentialrobot>
  </transform>
</innerModel>
"""


# ----------------------------------------------------------------------------- mounts and pose math
def test_a_camera_is_edited_on_its_nearest_own_transform():
    im = InnerModel.load(SIM_XML)
    assert mt.find_mount(im, "rgbd_front", base_id="robot") == "rgbd_front_tilt"
    shelly = InnerModel.load(shared("data", "innermodel", "shelly.xml"))
    assert mt.find_mount(shelly, "rgbd", base_id="robot") == "rgbd_transform"


def test_a_transform_is_inserted_where_a_camera_has_none(tmp_path):
    path = tmp_path / "bare.xml"
    path.write_text(BARE)
    im = InnerModel.load(path)
    before = {n: im.transformation_matrix("root", n) for n in im.ids()}
    mounts = mt.prepare_mounts(im, base_id="robot", cameras=["cam", "cam2"])
    # cam sits on the base; cam2's transform also holds a laser: both get their own
    assert mounts["cam"] == mt.Mount("cam", "cam_mount", inserted=True)
    assert mounts["cam2"] == mt.Mount("cam2", "cam2_mount", inserted=True)
    for n, m in before.items():
        np.testing.assert_allclose(im.transformation_matrix("root", n), m, atol=1e-12)
    mt.set_node_pose(im, "cam_mount", mt.NodePose(ty=900.0, rx=0.2))
    out = tmp_path / "out.xml"
    im.save(out)
    again = InnerModel.load(out)
    np.testing.assert_allclose(again.transformation_matrix("robot", "cam"), pose_matrix(0, 900, 0, 0.2, 0, 0),
                               atol=1e-9)
    old, new = BARE.splitlines(), out.read_text().splitlines()
    changed = [(a, b) for a, b in zip(old, new, strict=True) if a != b]
    assert changed == [('      <rgbd id="cam" width="320" height="240" focal="262.5" />',
                        '      <transform id="cam_mount" ty="900.0" rx="0.2"><rgbd id="cam" width="320" height="240" '
                        'focal="262.5" /></transform>'),
                       ('      <transform id="arm" ty="500"><rgbd id="cam2" width="320" height="240" focal="262.5" />'
                        '<laser id="l" /></transform>',
                        '      <transform id="arm" ty="500"><transform id="cam2_mount"><rgbd id="cam2" width="320" '
                        'height="240" focal="262.5" /></transform><laser id="l" /></transform>')]


@pytest.mark.parametrize("seed", range(5))
def test_pose_for_puts_the_camera_where_asked(seed):
    rng = np.random.default_rng(seed)
    im = InnerModel.load(SIM_XML)
    mounts = mt.prepare_mounts(im, base_id="robot", cameras=["rgbd_right"])
    want = pose_matrix(*rng.uniform(-500, 500, 3), *rng.uniform(-1.2, 1.2, 3))
    pose = mt.pose_for(im, mounts["rgbd_right"], want, base_id="robot")
    mt.set_node_pose(im, "rgbd_right_tilt", pose)
    np.testing.assert_allclose(im.transformation_matrix("robot", "rgbd_right"), want, atol=1e-9)
    np.testing.assert_allclose(mt.NodePose.of_matrix(pose.matrix()).matrix(), pose.matrix(), atol=1e-12)
    yaw, pitch, roll = rng.uniform(-1.4, 1.4, 3)
    r = mt.from_yaw_pitch_roll(yaw, pitch, roll)
    np.testing.assert_allclose(mt.yaw_pitch_roll(r), (yaw, pitch, roll), atol=1e-12)


def test_a_yawed_cameras_pitch_is_not_its_nodes_rx():
    im = InnerModel.load(SIM_XML)  # rgbd_right: yawed 120 degrees on one node, tilted 0.45 rad on the next
    _, pitch, roll = mt.yaw_pitch_roll(im.rotation_matrix("robot", "rgbd_right"))
    assert pitch == pytest.approx(0.45) and roll == pytest.approx(0.0, abs=1e-12)
    mounts = mt.prepare_mounts(im, base_id="robot", cameras=["rgbd_right"])
    b = im.transformation_matrix("robot", "rgbd_right")
    level = b.copy()
    level[:3, :3] = mt.from_yaw_pitch_roll(math.radians(120), 0.25, 0.0)
    pose = mt.pose_for(im, mounts["rgbd_right"], level, base_id="robot")
    assert pose.rx == pytest.approx(0.25) and pose.ry == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------------------------------- floor and ICP
@pytest.mark.slow
def test_the_floor_is_found_under_desks_people_and_walls():
    """The office: desks (their tops are horizontal planes too), walls, a pillar; one camera sees no floor."""
    true = InnerModel.load(OVERLAP_XML)
    frames = fr.render_frames(true, load_world("office"), robot_id="robot", pose=(1500.0, -3000.0, -0.4))
    for cam, frame in frames.items():
        b = true.transformation_matrix("robot", cam)
        guess = b @ pose_matrix(0, 0, 0, math.radians(4), 0, math.radians(-3))  # the pose is a few degrees off
        guess[1, 3] += 40.0
        pts = fr.organised_points(frame, step=2).reshape(-1, 3)
        fit = floor.fit_floor(pts, up=guess[1, :3], height=float(guess[1, 3]))
        on_floor = np.abs(pts @ b[1, :3] + b[1, 3]) <= 20  # NaN (no depth) compares False
        if on_floor.sum() < 1000:
            assert fit is None, cam  # rgbd_back faces a wall 1 m away: no floor, and it says so
            continue
        assert fit is not None, cam
        new = floor.level(guess, fit)
        _, tp, tr = mt.yaw_pitch_roll(b[:3, :3])
        _, gp, gr = mt.yaw_pitch_roll(new[:3, :3])
        assert abs(new[1, 3] - b[1, 3]) < 10 and abs(gp - tp) < math.radians(0.5) and abs(gr - tr) < math.radians(0.5)


def test_no_floor_is_said_so():
    pts = np.random.default_rng(0).uniform(-1000, 1000, (5000, 3)) + [0, 0, 2500]  # a fog, no plane
    assert floor.fit_floor(pts, up=np.array([0.0, 1.0, 0.0]), height=900.0) is None


@pytest.mark.slow
def test_perturbed_cameras_come_back():
    """The issue's check: every mount node perturbed by up to +-50 mm and +-5 degrees on each value; after
    level + align every camera's height, pitch and roll within 10 mm and 0.5 degrees, and the cameras whose
    images overlap (the three at the front, ~29 % shared) within 10 mm and 0.5 degrees of each other. The
    camera looking back overlaps none: it keeps its yaw and says so."""
    result = accuracy(trials=2, seed=11)
    worst = result["level_worst"]
    assert worst["height_mm"] < 10 and worst["pitch_deg"] < 0.5 and worst["roll_deg"] < 0.5, worst
    assert all(set(a) == {"rgbd_front", "rgbd_fright", "rgbd_fleft"} for a in result["aligned_per_trial"])
    rel = result["relative_worst"]
    assert rel["mm"] < 10 and rel["deg"] < 0.5, rel
    assert "no overlap" in result["not_aligned_notes"]["rgbd_back"]


# ----------------------------------------------------------------------------- save and revert
def robot_copy(tmp_path: Path) -> Path:
    """The overlapping robot's .conf and InnerModel copied into tmp_path; the .conf's path."""
    (tmp_path / "innermodel").mkdir()
    (tmp_path / "conf").mkdir()
    shutil.copy(OVERLAP_XML, tmp_path / "innermodel" / OVERLAP_XML.name)
    conf = tmp_path / "conf" / OVERLAP_CONF.name
    shutil.copy(OVERLAP_CONF, conf)
    return conf


def session_of(conf: Path) -> CalibrationSession:
    cfg = load_config(LaserRGBD, str(conf))
    return CalibrationSession(cfg, load_settings(cfg))


def test_save_writes_only_the_new_poses_and_keeps_a_backup(tmp_path):
    conf = robot_copy(tmp_path)
    xml = tmp_path / "innermodel" / OVERLAP_XML.name
    original = xml.read_bytes()
    s = session_of(conf)
    pose = s.pose("rgbd_fleft").as_dict()
    pose.update(ty=pose["ty"] + 12.5, rz=0.01)
    s.set_pose("rgbd_fleft", mt.NodePose(**pose))
    s.set_params(MaxHeight=1500.0)
    assert set(s.changed()) == {"rgbd_fleft"}
    written = s.save()
    backups = sorted((tmp_path / "innermodel").glob("*.bak"))
    assert len(backups) == 1 and backups[0].read_bytes() == original
    assert len(list((tmp_path / "conf").glob("*.bak"))) == 1
    again = InnerModel.load(xml)
    np.testing.assert_allclose(again.transformation_matrix("robot", "rgbd_fleft"),
                               s.base_from_camera("rgbd_fleft"), atol=1e-9)
    old, new = original.decode().splitlines(), xml.read_text().splitlines()
    diff = [(a, b) for a, b in zip(old, new, strict=True) if a != b]
    assert diff == [('\t\t\t\t<transform id="rgbd_fleft_tilt" rx="0.15">',
                     '\t\t\t\t<transform id="rgbd_fleft_tilt" rx="0.15" ty="12.5" rz="0.01">')], written
    text = conf.read_text()
    assert "MaxHeight = 1500\n" in text and text.startswith("# laserrgbd for deploy")  # comments kept
    assert load_config(LaserRGBD, str(conf))["MaxHeight"] == 1500.0


def test_revert_restores_the_files_poses(tmp_path):
    s = session_of(robot_copy(tmp_path))
    first = s.base_from_camera("rgbd_front")
    s.set_base_from_camera("rgbd_front", pose_matrix(10, 950, 200, 0.2, 0.1, 0.05))
    s.set_params(MinHeight=250.0)
    s.revert()
    np.testing.assert_allclose(s.base_from_camera("rgbd_front"), first, atol=1e-12)
    assert s.spec.min_height == 100.0 and not s.changed()


def test_impossible_parameters_are_refused(tmp_path):
    s = session_of(robot_copy(tmp_path))
    with pytest.raises(ValueError, match="MinHeight"):
        s.set_params(MinHeight=2500.0)
    assert s.spec.min_height == 100.0


def test_conf_keys_are_rewritten_in_place(tmp_path):
    conf = tmp_path / "x.conf"
    conf.write_text("# head\nMinHeight = 100   # a note\n\nMaxRange=4000\r\nOther = a\n")
    set_conf_keys(conf, {"MinHeight": "150", "MaxRange": "3500", "New": "1"})
    assert conf.read_bytes() == b"# head\nMinHeight = 150   # a note\n\nMaxRange=3500\r\nOther = a\nNew = 1\n"


# ----------------------------------------------------------------------------- the headless command
def rendered_robot(tmp_path: Path) -> tuple[Path, list[str]]:
    """A perturbed copy of the overlapping robot, and --frame arguments of frames the true poses give."""
    conf = robot_copy(tmp_path)
    true = InnerModel.load(OVERLAP_XML)
    args = []
    for k in range(2):
        for cam, f in fr.render_frames(true, load_world("calibration"), robot_id="robot", pose=(0.0, 0.0, 0.0),
                                       seed=k).items():
            png = tmp_path / f"{cam}_{k}.png"
            cv2.imwrite(str(png), f.depth)
            args += ["--frame", f"{cam}={png}"]
    xml = tmp_path / "innermodel" / OVERLAP_XML.name
    im = InnerModel.load(xml)
    perturbed(im, mt.prepare_mounts(im, base_id="robot", cameras=[n.id for n in im.nodes_of_type("rgbd")]),
              np.random.default_rng(3))
    im.save(xml)
    return conf, args


def rc_calibrate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.tools.calibrate.cli", *args], capture_output=True,
                          text=True, timeout=240)


@pytest.mark.slow
def test_auto_prints_poses_and_residuals_and_saves(tmp_path):
    conf, frames = rendered_robot(tmp_path)
    out = tmp_path / "calibrated.xml"
    done = rc_calibrate(str(conf), *frames, "--auto", "--json", "--save", str(out))
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    cams = {c["camera"]: c for c in report["cameras"]}
    assert set(cams) == {"rgbd_front", "rgbd_fright", "rgbd_fleft", "rgbd_back"}
    for c in cams.values():
        assert set(c["before"]) == set(c["after"]) == {"tx", "ty", "tz", "rx", "ry", "rz"}
        level = next(s for s in c["steps"] if s["step"] == "level")
        assert level["residual_mm"]["after"] < 10 < level["residual_mm"]["before"]
    assert cams["rgbd_back"]["not_estimated"] and "no overlap" in cams["rgbd_back"]["not_estimated"][0]
    true, got = InnerModel.load(OVERLAP_XML), InnerModel.load(out)
    for cam in cams:
        assert abs(got.translation("robot", cam)[1] - true.translation("robot", cam)[1]) < 10


@pytest.mark.slow
def test_bad_input_exits_2_naming_it(tmp_path):
    conf = robot_copy(tmp_path)
    done = rc_calibrate(str(conf), "--frame", f"nosuch={tmp_path / 'x.png'}", "--auto")
    assert done.returncode == 2 and "nosuch" in done.stderr and not done.stdout
    (tmp_path / "innermodel" / OVERLAP_XML.name).write_text("<innerModel><transform id='a'>")
    done = rc_calibrate(str(conf), "--auto", "--frame", "rgbd_front=x.png")
    assert done.returncode == 2 and "malformed XML" in done.stderr


# ----------------------------------------------------------------------------- real frames
def test_the_floor_of_the_pcl_floor_sequence_is_steady():
    """The three frames of pcl_grabber_seq_floor (a Kinect looking down at a floor, ~0.25 s apart): the
    same floor each time (the README reports the height and tilt)."""
    folder = shared("data", "rgbd", "pcl_grabber_seq_floor")
    k = read_intrinsics(str(folder / "intrinsics.json"))
    found = []
    for png in sorted((folder / "depth").glob("*.png")):
        depth = read_depth_png(png)
        cam = PinholeCamera(width=depth.shape[1], height=depth.shape[0], fx=k["fx"], fy=k["fy"], cx=k["cx"],
                            cy=k["cy"])
        frame = fr.CameraFrame("c", depth, 1000.0 / k["depth_units_per_meter"], cam)
        guess = pose_matrix(0, 1000, 0, 0.3, 0, 0)  # no pose known: 1 m up, 17 degrees down
        fit = floor.fit_floor(fr.organised_points(frame, step=2).reshape(-1, 3), up=guess[1, :3], height=1000.0,
                              max_tilt_error=math.radians(35))
        assert fit is not None and len(fit.inliers) > 10000 and fit.rms < 6
        _, pitch, roll = mt.yaw_pitch_roll(floor.level(guess, fit)[:3, :3])
        found.append((fit.height, math.degrees(pitch), math.degrees(roll)))
    h, p, r = np.array(found).T
    assert len(found) == 3 and np.ptp(h) < 10 and np.ptp(p) < 1 and np.ptp(r) < 1
    assert 500 < h.mean() < 1000 and 30 < p.mean() < 60  # looking down at the floor from knee to hip height
