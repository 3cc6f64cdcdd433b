"""camerargbd-replay: recorded depth PNGs served as a CameraRGBDSimple, in a real process on loopback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import zenoh

from helpers import LOADED_S, REPO, client_session, free_port, shared, start_component, wait_for
from rclaser.components.camerargbd_replay.recording import load_recording
from rclaser.components.camerargbd_replay.worker import CameraRGBDReplay, recording_of
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.runtime import CameraRGBDSimplePrx, CommonBehaviorPrx, ConfigError, Prx, RemoteError
from rclaser.components.runtime.component_conf import load_config
from rclaser.components.runtime.conf import load_conf
from rclaser.components.runtime.lockstep import Lockstep
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m

MODULE = "rclaser.components.camerargbd_replay"


def rgbd(*parts: str):
    return shared("data", "rgbd", *parts)




def write_conf(path, text: str, port: int | None = None):
    zenoh_keys = f"Zenoh.Listen = tcp/127.0.0.1:{port}\n" if port else ""
    path.write_text(text + zenoh_keys + "Zenoh.Scouting = false\n")
    return path


@pytest.fixture()
def running(tmp_path):
    """Start a component on a free loopback port; yields (start(conf_text, name), session)."""
    procs, sessions = [], []

    def start(text: str, name: str):
        port = free_port()
        conf = write_conf(tmp_path / f"{name}.conf", f"Name = {name}\n" + text, port)
        log = tmp_path / f"{name}.log"
        procs.append(start_component(MODULE, conf, log=log))
        sessions.append(client_session(port))
        return sessions[-1], log

    yield start
    for s in sessions:
        s.close()
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait(5)


def camera(session: zenoh.Session, name: str) -> CameraRGBDSimplePrx:
    return remote(session, CameraRGBDSimplePrx, name, timeout_s=3.0)


def first_answer(proxy: Prx, method: str):
    """Call until the component has published its first frame."""

    def attempt():
        try:
            return proxy.call(method)
        except Exception:
            return None

    return wait_for(attempt, timeout=LOADED_S, step=0.1)


@pytest.mark.slow
def test_office_sequence_streams_exact_frames_and_answers(running):
    folder = rgbd("pcl_pairwise_office_seq")
    files = sorted((folder / "depth").glob("capture*.png"))
    pngs = [cv2.imread(str(f), cv2.IMREAD_UNCHANGED) for f in files]
    session, log = running(f"CameraID = rgbd_office\nFrames = {folder}/depth/capture*.png\n"
                           f"Intrinsics = {folder}/intrinsics.json\nCameraNumber = 3\nPeriod = 40\n", "cam1")
    tokens: list[str] = []
    session.liveliness().declare_subscriber(keys.alive_pattern("CameraRGBDSimple"),
                                            lambda s: tokens.append(str(s.key_expr)), history=True)
    received: list[m.TDepth] = []
    session.declare_subscriber(
        keys.member_key("cam1", "CameraRGBDSimple", "pushDepth"),
        lambda s: received.append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(), m.TDepth)))
    assert wait_for(lambda: tokens, timeout=LOADED_S), log.read_text()
    assert tokens == ["rc/alive/CameraRGBDSimple/cam1/rgbd_office"]
    assert wait_for(lambda: len(received) >= 8, timeout=LOADED_S), log.read_text()

    seqs = [d.header.seq for d in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    for d in received:
        assert d.header.nodeId == "rgbd_office" and d.cameraID == 3 and d.period == 40
        assert (d.width, d.height, d.depthFactor) == (640, 480, 1.0)
        assert (d.focalx, d.focaly, d.cx, d.cy) == (525.0, 525.0, 319.5, 239.5)  # the JSON's, not W/2
        assert np.array_equal(d.array(), pngs[(d.header.seq - 1) % 5])  # seq 1 is the first file

    cam = camera(session, "cam1")
    latest = cam.getDepth(camera="rgbd_office")
    assert np.array_equal(latest.array(), pngs[(latest.header.seq - 1) % 5])
    every = cam.getAll()
    depth = every.depth.array()
    points = every.points.array()
    valid = depth > 0
    assert len(points) == np.count_nonzero(valid) and every.points.header.seq == every.depth.header.seq
    v, u = (int(c) for c in np.argwhere(valid[200:, 80:])[0] + (200, 80))  # a valid pixel of whichever frame
    d = float(depth[v, u])
    k = np.count_nonzero(valid.reshape(-1)[: v * 640 + u])  # row-major order of valid pixels
    assert points[k] == pytest.approx([(u - 319.5) * d / 525.0, -(v - 239.5) * d / 525.0, d], rel=1e-6)
    assert (every.image.width, every.image.height) == (0, 0)  # no ColorFrames
    assert len(cam.getPoints().points) % 3 == 0

    with pytest.raises(RemoteError, match="ValueError: no camera 'rgbd_other'"):
        cam.getDepth(camera="rgbd_other")


@pytest.mark.slow
def test_single_frame_with_colour_no_loop(running):
    folder = rgbd("pcl_single_frames")
    depth_png = cv2.imread(str(folder / "five_people_depth.png"), cv2.IMREAD_UNCHANGED)
    rgb_png = cv2.imread(str(folder / "five_people_rgb.png"), cv2.IMREAD_COLOR)
    session, log = running(f"Frames = {folder}/five_people_depth.png\nColorFrames = {folder}/five_people_rgb.png\n"
                           f"Intrinsics = {folder}/intrinsics.json#five_people\nLoop = false\nPeriod = 20\n",
                           "cam2")
    cam = camera(session, "cam2")
    image = first_answer(cam, "getImage")
    assert image is not None, log.read_text()
    assert (image.width, image.height, image.depth) == (640, 480, 3) and image.header.nodeId == "rgbd"
    assert np.array_equal(image.array(), rgb_png) and (image.cx, image.cy) == (319.5, 239.5)
    behavior = remote(session, CommonBehaviorPrx, "cam2", timeout_s=3.0)
    # 15 periods of 20 ms after the first frame: a looping replay would have published more
    assert wait_for(lambda: behavior.timeAwake().seconds >= 1, timeout=LOADED_S)
    depth = cam.getDepth()
    assert depth.header.seq == 1 and np.array_equal(depth.array(), depth_png)
    state = remote(session, CommonBehaviorPrx, "cam2", timeout_s=3.0).getState().counters()
    assert state["published/CameraRGBDSimple/pushDepth"][0] == 1
    assert state["published/CameraRGBDSimple/pushImage"][0] == 1


# ---------------------------------------------------------------- bad configurations


def bad_confs(tmp_path):
    office = rgbd("pcl_pairwise_office_seq")
    frame = office / "depth" / "capture0001.png"
    gray8 = tmp_path / "gray8.png"
    cv2.imwrite(str(gray8), np.full((480, 640), 7, np.uint8))
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.full((240, 320), 1000, np.uint16))
    intr = tmp_path / "intr.json"
    intr.write_text(json.dumps({"fx": 500, "fy": 500, "cx": 160, "cy": 120, "width": 320, "height": 240}))
    broken = tmp_path / "broken.json"
    broken.write_text("{fx: ")
    colour = rgbd("pcl_single_frames", "five_people_rgb.png")
    return {
        "missing file": (f"Frames = {tmp_path}/nope.png\n", "nope.png"),
        "empty glob": (f"Frames = {tmp_path}/*.nothing\n", "*.nothing"),
        "8-bit png": (f"Frames = {frame}, {gray8}\n", "gray8.png is uint8"),
        "sizes differ": (f"Frames = {frame}, {small}\n", "small.png is 320x240"),
        "intrinsics size": (f"Frames = {frame}\nIntrinsics = {intr}\n", "intr.json is for 320x240"),
        "bad key": (f"Frames = {frame}\nIntrinsics = {rgbd('pcl_single_frames', 'intrinsics.json')}#nobody\n",
                    "intrinsics.json has no entry 'nobody'"),
        "no key": (f"Frames = {frame}\nIntrinsics = {rgbd('pcl_single_frames', 'intrinsics.json')}\n",
                   "holds one entry per frame"),
        "bad json": (f"Frames = {frame}\nIntrinsics = {broken}\n", "cannot read " + str(broken)),
        "colour count": (f"Frames = {frame}, {frame}\nColorFrames = {colour}\n", "1 colour images for 2 depth frames"),
    }


@pytest.mark.parametrize("case", ["missing file", "empty glob", "8-bit png", "sizes differ", "intrinsics size",
                                  "bad key", "no key", "bad json", "colour count"])
def test_bad_conf_is_rejected_naming_the_file(tmp_path, case):
    text, message = bad_confs(tmp_path)[case]
    conf = write_conf(tmp_path / "bad.conf", text)
    with pytest.raises(ConfigError) as err:
        load_config(CameraRGBDReplay, str(conf))
    assert message in str(err.value) and "bad.conf" in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["missing file", "8-bit png", "sizes differ", "intrinsics size", "bad key"])
def test_bad_conf_process_exits_2(tmp_path, case):
    text, message = bad_confs(tmp_path)[case]
    conf = write_conf(tmp_path / "bad.conf", text, free_port())
    out = subprocess.run([sys.executable, "-m", MODULE, str(conf)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    assert "configuration error" in out.stderr and message in out.stderr


# ---------------------------------------------------------------- in-process units


@pytest.mark.parametrize("name, frames, colour", [("five-people", 1, True), ("office", 5, False)])
def test_shipped_confs_load_with_paths_relative_to_the_conf(name, frames, colour):
    rgbd()
    conf = REPO / "deploy" / "conf" / f"camerargbd-replay-{name}.conf"
    cfg = load_config(CameraRGBDReplay, str(conf))
    rec = recording_of(cfg)
    assert len(rec.depth) == frames and bool(rec.color) == colour and rec.camera.cx == 319.5
    assert cfg["Loop"]
    if name == "office":
        assert [Path(p).name for p in rec.paths] == [f"capture000{i}.png" for i in range(1, 6)]


def test_focal_fallback_and_units_override():
    tum = rgbd("tum_fr2_desk_slambook")
    frames = (str(tum / "depth" / "1.png"), str(tum / "depth" / "2.png"))
    rec = load_recording(frames, (), "", 500.0, None)
    assert rec.camera == PinholeCamera(width=640, height=480, fx=500.0, fy=500.0, cx=320.0, cy=240.0)
    assert rec.depth_factor == 1.0
    rec = load_recording(frames, (), str(tum / "intrinsics.json"), 500.0, None)
    assert rec.depth_factor == pytest.approx(0.2) and rec.camera.cx == pytest.approx(325.1)
    assert load_recording(frames, (), str(tum / "intrinsics.json"), 500.0, 1000.0).depth_factor == 1.0
    assert load_recording(frames, (), "", 500.0, None) is load_recording(frames, (), "", 500.0, None)  # loaded once


def test_back_project_by_hand():
    depth = np.zeros((3, 4), np.uint16)
    depth[0, 3] = 2000
    depth[2, 1] = 1000
    camera = PinholeCamera(width=4, height=3, fx=100.0, fy=200.0, cx=1.5, cy=1.0)
    pts = camera.back_project(depth, depth_factor=1000.0 / 5000.0)
    # units of 0.2 mm: 2000 -> 400 mm at (u=3, v=0); 1000 -> 200 mm at (u=1, v=2)
    assert pts.dtype == np.float32
    np.testing.assert_allclose(pts, [[1.5 * 400 / 100, 1.0 * 400 / 200, 400], [-0.5 * 200 / 100, -200 / 200, 200]],
                               rtol=1e-6)


def test_servant_before_the_first_frame_and_wrong_camera(tmp_path):
    """The shared camera servant, on the in-process runtime: nothing before the first frame, another
    camera's name refused, the latest frame answered."""
    frame = rgbd("pcl_pairwise_office_seq", "depth", "capture0002.png")
    conf = load_conf(write_conf(tmp_path / "c.conf", f"Frames = {frame}\nCameraID = rgbd2\nName = cam\n"))
    ls = Lockstep(folder=tmp_path)
    rt = ls.add_conf(CameraRGBDReplay, conf)
    published: list[m.TDepth] = []
    ls.bus.subscribe(keys.member_key("cam", "CameraRGBDSimple", "pushDepth"), lambda msg, _key: published.append(msg))
    rt.worker.start()
    cam = rt.worker.camera
    with pytest.raises(RuntimeError, match="no frame yet"):
        cam.getDepth(m.TCameraRequest())
    with pytest.raises(ValueError, match="'rgbd1'"):
        cam.getPoints(m.TCameraRequest(camera="rgbd1"))
    rt.worker.compute()
    rt.worker.compute()  # Loop: the only frame again
    assert len(published) == 2 and published[0].header.nodeId == "rgbd2" and published[0].alivetime > 0
    assert cam.getDepth(m.TCameraRequest(camera="rgbd2")) is published[1]
    assert (cam.getDepth(m.TCameraRequest()).focalx, cam.depth.cx) == (525.0, 320.0)  # Focal default, W/2
