"""The offline tool ``python -m rclaser.tools.offline.laserrgbd_fuse`` as a real command: real and synthetic
frames against the float64 reference (tests/fusion_reference.py), a hand-checked real frame, two
cameras, --repeat, the .conf-relative InnerModelPath and bad input (exit 2, nothing on stdout).

Base frame: X right, Y up, Z forward, mm; beam angle atan2(x, z), rad.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from fusion_reference import FREE, HIT, UNKNOWN, assert_scans_match, reference_scan
from helpers import shared
from synthetic_scenes import Box, Scene, camera_pose, person, render_depth

STATES = {"hit": HIT, "free": FREE, "unknown": UNKNOWN}
FRONT = dict(tx=0.0, ty=1000.0, tz=0.0, yaw=0.0, pitch=0.0)
SIDE = dict(tx=150.0, ty=800.0, tz=-100.0, yaw=math.radians(-100), pitch=math.radians(20))
BACK = dict(tx=-120.0, ty=1200.0, tz=50.0, yaw=math.radians(160), pitch=math.radians(10))
SW, SH, SF = 160, 120, 130.0  # the small synthetic camera

NODE = """      <transform id="{id}_pose" tx="{tx}" ty="{ty}" tz="{tz}" ry="{yaw!r}">
        <transform id="{id}_tilt" rx="{pitch!r}"><rgbd id="{id}" width="{w}" height="{h}" focal="{f}" /></transform>
      </transform>
"""
XML = """<innerModel>
  <transform id="world">
    <differentialrobot id="robot">
{nodes}      <transform id="laser_pose" ty="300" tz="200"><laser id="laser" measures="361" max="30000" /></transform>
    </differentialrobot>
  </transform>
</innerModel>
"""
LIMITS = dict(min_range=100.0, max_range=4000.0, min_height=100.0, max_height=1800.0, min_height_neg=-100.0)


def T_of(p: dict) -> np.ndarray:
    """The pose as the synthetic helper builds it (independent of the InnerModel reader)."""
    return camera_pose(p["tx"], p["ty"], p["tz"], yaw=p["yaw"], pitch=p["pitch"])


def write_robot(folder: Path, *, conf_name: str = "fuse.conf", xml_path: str | None = None, laser_size: int = 360,
                fov: float | None = None, decimation: int = 1, limits: dict = LIMITS, extra: str = "") -> Path:
    """robot.xml with rgbd nodes front/side/back (640x480, focal 525) and small (160x120, focal 130), and a .conf."""
    folder.mkdir(parents=True, exist_ok=True)
    nodes = "".join(NODE.format(id=k, w=640, h=480, f=525, **p) for k, p in
                    (("front", FRONT), ("side", SIDE), ("back", BACK)))
    nodes += NODE.format(id="small", w=SW, h=SH, f=SF, **FRONT)
    (folder / "robot.xml").write_text(XML.format(nodes=nodes))
    keys = {"InnerModelPath": xml_path or str(folder / "robot.xml"), "LaserBaseID": "robot",
            "LaserSize": laser_size, "DecimationLevel": decimation,
            "MinRange": limits["min_range"], "MaxRange": limits["max_range"], "MinHeight": limits["min_height"],
            "MaxHeight": limits["max_height"], "MinHeightNeg": limits["min_height_neg"]}
    if fov is not None:
        keys["FOV"] = repr(fov)
    conf = folder / conf_name
    conf.write_text("".join(f"{k} = {v}\n" for k, v in keys.items()) + extra)
    return conf


def run_tool(*args: str, cwd: Path | None = None, json_out: bool = True,
             in_process: bool = False) -> subprocess.CompletedProcess:
    """laserrgbd-fuse as a process (``in_process``: its main() here, sparing an interpreter's start-up; the
    tool's own process behaviour is tested by the other tests)."""
    extra = ["--json"] if json_out and "--json" not in args else []
    if in_process:
        import contextlib
        import io

        from rclaser.tools.offline import laserrgbd_fuse

        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = laserrgbd_fuse.main([*map(str, args), *extra])
            except SystemExit as exc:
                code = int(exc.code or 0)
        return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())
    return subprocess.run([sys.executable, "-m", "rclaser.tools.offline.laserrgbd_fuse", *map(str, args), *extra],
                          capture_output=True, text=True, timeout=120, cwd=cwd,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))


def parse(proc: subprocess.CompletedProcess) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one JSON object on stdout, got {proc.stdout[:500]!r}"
    doc = json.loads(lines[0])
    assert set(doc) >= {"angle", "dist", "state"}, doc.keys()
    assert set(doc["state"]) <= set(STATES), set(doc["state"])
    return (np.asarray(doc["angle"], np.float64), np.asarray(doc["dist"], np.float64),
            np.array([STATES[s] for s in doc["state"]], np.uint8))


def intrinsics(path: Path, key: str | None = None) -> dict:
    doc = json.loads(path.read_text())
    return doc[key] if key else doc


def ref_frame(depth: np.ndarray, k: dict, T: np.ndarray) -> dict:
    return dict(depth=depth, depth_factor=1000.0 / float(k.get("depth_units_per_meter", 1000)), fx=k["fx"],
                fy=k["fy"], cx=k["cx"], cy=k["cy"], T_base_cam=T)


# folder, depth image, intrinsics key (None: the folder's single set)
REAL = [
    ("mrpt_openni2_bookshelf", "depth_mm.png", None),
    ("nyu_v2_diningroom_slambook", "depth/1.png", None),
    ("open3d_single_frames", "TUM_depth.png", "TUM_depth"),  # 5000 units/m
    ("pcl_grabber_seq_floor", "depth/frame_20121214T142255.814212.png", None),
    ("pcl_pairwise_office_seq", "depth/capture0003.png", None),
    ("pcl_single_frames", "five_people_depth.png", "five_people"),
    ("pcl_single_frames", "office1_depth.png", "office1"),
    ("tum_fr2_desk_slambook", "depth/2.png", None),  # 5000 units/m
]
SCANS = {"360-front": dict(node="front", laser_size=360, fov=None, decimation=1),
         "240deg-100-side-dec3": dict(node="side", laser_size=100, fov=math.radians(240), decimation=3)}


def real(folder: str, image: str, key: str | None) -> tuple[Path, str, dict]:
    root = shared("data", "rgbd", folder)
    spec = str(root / "intrinsics.json") + (f"#{key}" if key else "")
    return root / image, spec, intrinsics(root / "intrinsics.json", key)


@pytest.mark.parametrize("scan", list(SCANS))
@pytest.mark.parametrize(("folder", "image", "key"), REAL, ids=[f"{f}/{i}" for f, i, _ in REAL])
def test_real_frames_match_the_reference(tmp_path, folder, image, key, scan):
    s = SCANS[scan]
    png, spec, k = real(folder, image, key)
    conf = write_robot(tmp_path, laser_size=s["laser_size"], fov=s["fov"], decimation=s["decimation"])
    angle, dist, state = parse(run_tool(conf, "--frame", f"{s['node']}={png}:{spec}", "--json", in_process=True))
    depth = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    pose = {"front": FRONT, "side": SIDE}[s["node"]]
    ref = reference_scan([ref_frame(depth, k, T_of(pose))], laser_size=s["laser_size"],
                         fov=s["fov"] or 2 * math.pi, decimation=s["decimation"], **LIMITS)
    assert_scans_match(ref, (angle, dist, state))
    assert (ref.state == HIT).any() or (ref.state == FREE).any()


def test_tum_depth_units_are_applied(tmp_path):
    """TUM's 5000 units per metre: the same image read as mm would put everything 5x farther."""
    png, spec, k = real("open3d_single_frames", "TUM_depth.png", "TUM_depth")
    assert k["depth_units_per_meter"] == 5000
    conf = write_robot(tmp_path)
    _, dist, state = parse(run_tool(conf, "--frame", f"front={png}:{spec}", in_process=True))
    depth = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    wrong = reference_scan([dict(ref_frame(depth, k, T_of(FRONT)), depth_factor=1.0)], laser_size=360,
                           fov=2 * math.pi, **LIMITS)
    right = reference_scan([ref_frame(depth, k, T_of(FRONT))], laser_size=360, fov=2 * math.pi, **LIMITS)
    assert_scans_match(right, (dist, state))
    with pytest.raises(AssertionError):
        assert_scans_match(wrong, (dist, state))


def test_without_intrinsics_node_focal_and_centre(tmp_path):
    """No INTRINSICS: fx = fy = the node's focal, cx = width/2, cy = height/2, 1000 units per metre (mm)."""
    conf = write_robot(tmp_path)
    T = T_of(FRONT)
    scene = Scene(boxes=[Box(-400, 600, 0, 1000, 1500, 1900)], cylinders=[person(-900, 2400)])
    depth = render_depth(scene, T_base_cam=T, width=SW, height=SH, fx=SF, fy=SF, cx=SW / 2, cy=SH / 2)
    cv2.imwrite(str(tmp_path / "small.png"), depth)
    got = parse(run_tool(conf, "--frame", f"small={tmp_path / 'small.png'}", in_process=True))
    ref = reference_scan([dict(depth=depth, depth_factor=1.0, fx=SF, fy=SF, cx=SW / 2, cy=SH / 2, T_base_cam=T)],
                         laser_size=360, fov=2 * math.pi, **LIMITS)
    assert_scans_match(ref, got)
    ahead = 180  # beam [0, 1 deg): the box's near face at z = 1500
    assert got[2][ahead] == HIT and abs(got[1][ahead] - 1500) < 3


def test_five_people_hand_checked(tmp_path):
    """A level camera 1000 mm up: the corridor floor is at y = -100..+50 (the real camera was slightly
    tilted), so the band is 200..1800 and holes below -200. The people are HIT at 2-3 m over several
    beams; the corridor between the second and third person is FREE out to MaxRange."""
    png, spec, k = real("pcl_single_frames", "five_people_depth.png", "five_people")
    limits = dict(LIMITS, min_height=200.0, min_height_neg=-200.0)
    conf = write_robot(tmp_path, limits=limits)
    angle, dist, state = parse(run_tool(conf, "--frame", f"front={png}:{spec}", in_process=True))
    assert len(dist) == 360
    step = 2 * np.pi / 360
    beam = {col: int((math.atan((col - k["cx"]) / k["fx"]) + np.pi) // step) for col in (80, 195, 330, 420, 540)}
    for col in (80, 195, 330, 420):  # four people at 2-3 m
        near = range(beam[col] - 2, beam[col] + 3)
        assert all(state[i] == HIT and 2000 <= dist[i] <= 3000 for i in near), (col, dist[near], state[near])
    right = range(beam[540] - 2, beam[540] + 3)  # the nearest person, on the right, about 1.9 m
    assert all(state[i] == HIT and 1750 <= dist[i] <= 2100 for i in right), (dist[right], state[right])
    assert (state == HIT).sum() >= 25
    assert (state[172:175] == FREE).all() and (dist[172:175] > 3900).all() and (dist[172:175] <= 4000).all()
    assert (state[:140] == UNKNOWN).all() and (state[220:] == UNKNOWN).all()
    assert np.all(dist[state == UNKNOWN] == 4000)
    np.testing.assert_allclose(angle, -np.pi + (np.arange(360) + 0.5) * step, atol=1e-6)


@pytest.mark.slow
def test_two_cameras_in_one_call_and_repeat(tmp_path):
    front_png, front_spec, kf = real("pcl_single_frames", "five_people_depth.png", "five_people")
    back_png, back_spec, kb = real("pcl_pairwise_office_seq", "depth/capture0001.png", None)
    conf = write_robot(tmp_path)
    args = [conf, "--frame", f"front={front_png}:{front_spec}", "--frame", f"back={back_png}:{back_spec}"]
    one = run_tool(*args)
    got = parse(one)
    frames = [ref_frame(cv2.imread(str(front_png), cv2.IMREAD_UNCHANGED), kf, T_of(FRONT)),
              ref_frame(cv2.imread(str(back_png), cv2.IMREAD_UNCHANGED), kb, T_of(BACK))]
    ref = reference_scan(frames, laser_size=360, fov=2 * math.pi, **LIMITS)
    assert_scans_match(ref, got)
    # both cameras really contribute: each alone leaves beams the other sees UNKNOWN
    alone = [reference_scan([f], laser_size=360, fov=2 * math.pi, **LIMITS) for f in frames]
    for a in alone:
        assert ((a.state == UNKNOWN) & (got[2] != UNKNOWN)).sum() > 20
    three = run_tool(*args, "--repeat", "3")
    assert three.returncode == 0, three.stderr
    assert three.stdout == one.stdout
    assert len(three.stdout.strip().splitlines()) == 1


@pytest.mark.slow
def test_innermodel_path_is_relative_to_the_conf(tmp_path):
    conf = write_robot(tmp_path / "robot_cfg", xml_path="robot.xml")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    T = T_of(FRONT)
    depth = render_depth(Scene(cylinders=[person(300, 2000)]), T_base_cam=T, width=SW, height=SH, fx=SF, fy=SF,
                         cx=SW / 2, cy=SH / 2)
    cv2.imwrite(str(tmp_path / "small.png"), depth)
    ref = reference_scan([dict(depth=depth, depth_factor=1.0, fx=SF, fy=SF, cx=SW / 2, cy=SH / 2, T_base_cam=T)],
                         laser_size=360, fov=2 * math.pi, **LIMITS)
    frame = f"small={tmp_path / 'small.png'}"
    assert_scans_match(ref, parse(run_tool(conf, "--frame", frame, cwd=elsewhere)))
    # and with the .conf itself given relative to the working directory
    assert_scans_match(ref, parse(run_tool(Path("robot_cfg") / "fuse.conf", "--frame", frame, cwd=tmp_path)))
    assert not (elsewhere / "robot.xml").exists() and not (tmp_path / "robot.xml").exists()


# ---------------------------------------------------------------- bad input
def bad_case(case: str, tmp: Path) -> list[str]:
    """The --frame arguments of one bad-input case (files written into tmp)."""
    five, five_spec, _ = real("pcl_single_frames", "five_people_depth.png", "five_people")
    if case == "missing-file":
        return [f"front={tmp / 'nothing.png'}"]
    if case == "missing-file-after-a-good-frame":
        return [f"front={five}:{five_spec}", f"back={tmp / 'nothing.png'}"]
    if case == "8-bit-png":
        cv2.imwrite(str(tmp / "eight.png"), np.full((480, 640), 100, np.uint8))
        return [f"front={tmp / 'eight.png'}"]
    if case == "size-not-the-node":
        cv2.imwrite(str(tmp / "half.png"), np.full((240, 320), 1500, np.uint16))
        return [f"front={tmp / 'half.png'}"]
    if case == "size-not-the-intrinsics":
        k = dict(width=320, height=240, fx=262.5, fy=262.5, cx=159.5, cy=119.5, depth_units_per_meter=1000)
        (tmp / "k320.json").write_text(json.dumps(k))
        return [f"front={five}:{tmp / 'k320.json'}"]
    if case == "unknown-node":
        return [f"nosuchcam={five}:{five_spec}"]
    if case == "node-not-rgbd":
        return [f"laser={five}:{five_spec}"]
    if case == "key-not-in-file":
        return [f"front={five}:{five_spec.rsplit('#', 1)[0]}#nobody"]
    if case == "missing-intrinsics-file":
        return [f"front={five}:{tmp / 'none.json'}"]
    if case == "entry-without-fx":  # open3d's SUN_depth entry holds only notes
        return [f"front={five}:{shared('data', 'rgbd', 'open3d_single_frames', 'intrinsics.json')}#SUN_depth"]
    raise KeyError(case)


BAD = ["missing-file", "missing-file-after-a-good-frame", "8-bit-png", "size-not-the-node",
       "size-not-the-intrinsics", "unknown-node", "node-not-rgbd", "key-not-in-file", "missing-intrinsics-file",
       "entry-without-fx"]


@pytest.mark.slow
@pytest.mark.parametrize("case", BAD)
def test_bad_input_exits_2_naming_the_frame(tmp_path, case):
    conf = write_robot(tmp_path / "cfg")
    frames = bad_case(case, tmp_path)
    args = [conf]
    for f in frames:
        args += ["--frame", f]
    proc = run_tool(*args)
    assert proc.returncode == 2, (proc.returncode, proc.stdout[:300], proc.stderr)
    assert proc.stdout == "", proc.stdout[:300]
    bad = frames[-1]
    assert bad in proc.stderr, f"stderr does not name the frame {bad!r}: {proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    if case == "missing-file-after-a-good-frame":
        assert frames[0] not in proc.stderr, proc.stderr  # the good frame is not blamed


@pytest.mark.slow
def test_bad_conf_and_bad_repeat_exit_2_with_nothing_on_stdout(tmp_path):
    five, five_spec, _ = real("pcl_single_frames", "five_people_depth.png", "five_people")
    frame = f"front={five}:{five_spec}"
    conf = write_robot(tmp_path / "ok")
    proc = run_tool(conf, "--frame", frame, "--repeat", "0")
    assert proc.returncode == 2 and proc.stdout == "" and "--repeat" in proc.stderr, proc.stderr
    bad = write_robot(tmp_path / "bad", limits=dict(LIMITS, min_height=1900.0))
    proc = run_tool(bad, "--frame", frame)
    assert proc.returncode == 2 and proc.stdout == "", (proc.returncode, proc.stdout[:200])
    assert "MinHeight" in proc.stderr and str(bad) in proc.stderr, proc.stderr
    missing = write_robot(tmp_path / "missing", xml_path="nowhere.xml")
    proc = run_tool(missing, "--frame", frame)
    assert proc.returncode == 2 and proc.stdout == "" and "InnerModelPath" in proc.stderr, proc.stderr
