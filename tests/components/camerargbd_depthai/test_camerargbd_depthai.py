"""camerargbd-depthai without a device (depthai 3.12 cannot build Camera or StereoDepth pipelines without
hardware): depthai's own CalibrationHandler scales intrinsics to the output size, the driver's decimation
math and block filter, ``--list`` with no device, and the real component process with the fake device
(recorded Kinect frames) over real Zenoh: it serves under its node id with the frames' intrinsics, a
camera pulled out withdraws its token and comes back by itself, and intrinsics that do not fit the
InnerModel node stop it with exit status 2 naming them.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from helpers import LOADED_S, client_session, free_port, shared, start_component, stop_processes, wait_for
from rclaser.components.camerargbd_depthai.device import DepthSettings, decimated, from_matrix
from rclaser.components.camerargbd_depthai.fake import decimate_depth
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m


def test_depthai_scales_the_calibration_and_the_driver_decimates():
    dai = pytest.importorskip("depthai")
    calib = dai.CalibrationHandler()
    calib.setCameraIntrinsics(dai.CameraBoardSocket.CAM_A, [[1500.0, 0, 960.0], [0, 1500.0, 540.0], [0, 0, 1]],
                              1920, 1080)
    cam = from_matrix(calib.getCameraIntrinsics(dai.CameraBoardSocket.CAM_A, 640, 360), width=640, height=360)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((500.0, 500.0, 320.0, 180.0))
    half = decimated(cam, 2)
    assert (half.width, half.height, half.fx, half.cx, half.cy) == (320, 180, 250.0, 159.75, 89.75)
    # a pixel centre stays where it was: input pixel (2u + 0.5) is output pixel u
    u = 100
    assert (2 * u + 0.5 - cam.cx) / cam.fx == pytest.approx((u - half.cx) / half.fx)
    depth = np.array([[0, 0, 1000, 3000], [0, 0, 2000, 0]], np.uint16)
    assert decimate_depth(depth, 2).tolist() == [[0, 2000]]
    with pytest.raises(ValueError, match="Decimation"):
        DepthSettings(width=641, height=400, decimation=2)


@pytest.mark.slow
def test_list_says_plainly_when_no_device_is_connected():
    done = subprocess.run([sys.executable, "-m", "rclaser.components.camerargbd_depthai", "--list"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "no OAK device is connected" in done.stdout, done


def conf_text(tmp_path, *, ep: str, extra: str = "", node: str = "oak_front", focal: float = 525.0) -> str:
    folder = shared("data", "rgbd", "pcl_single_frames")
    (tmp_path / "robot.xml").write_text(f'<innerModel><transform id="world"><differentialrobot id="robot">'
                                        f'<transform id="oak_pose" ty="900"><rgbd id="{node}" width="640" '
                                        f'height="480" focal="{focal}" /></transform></differentialrobot>'
                                        '</transform></innerModel>')
    return (f"Name = camera-oak\nCameraID = {node}\nInnerModelPath = robot.xml\nDeviceId = fake\nWidth = 640\n"
            f"Height = 480\nFps = 20\nFakeFrames = {folder}/five_people_depth.png\n"
            f"FakeIntrinsics = {folder}/intrinsics.json#five_people\nRetryMinMs = 200\nRetryMaxMs = 1000\n"
            f"{extra}Zenoh.Listen = {ep}\nZenoh.Scouting = false\n")


@pytest.mark.slow
def test_a_camera_pulled_out_withdraws_its_token_and_comes_back(tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    conf = tmp_path / "oak.conf"
    conf.write_text(conf_text(tmp_path, ep=ep, extra="FakeFailAfter = 30\nFakeDownS = 2\nFakeAbsentS = 1\n"))
    proc = start_component("rclaser.components.camerargbd_depthai", conf, log=tmp_path / "oak.log")
    session = None
    try:
        time.sleep(0.5)
        session = client_session(port)
        events: list[tuple[float, str, str]] = []
        frames: list[m.TDepth] = []
        lock = threading.Lock()

        def on_token(sample) -> None:
            with lock:
                events.append((time.monotonic(), str(sample.kind), str(sample.key_expr)))

        def on_frame(sample) -> None:
            msg = codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(), m.TDepth)
            with lock:
                frames.append(msg)

        tokens = session.liveliness().declare_subscriber(keys.alive_pattern("CameraRGBDSimple"), on_token,
                                                         history=True)
        sub = session.declare_subscriber(keys.member_key("camera-oak", "CameraRGBDSimple", "pushDepth"), on_frame)
        # absent for 1 s at start-up, then 30 frames, pulled out for 2 s, then back
        assert wait_for(lambda: len(frames) >= 10, timeout=LOADED_S), (tmp_path / "oak.log").read_text()
        f = frames[0]
        assert (f.width, f.height, f.focalx, f.focaly, f.cx, f.cy) == (640, 480, 525.0, 525.0, 319.5, 239.5)
        assert f.header.nodeId == "oak_front" and f.depthFactor == 1.0
        assert wait_for(lambda: any("DELETE" in e[1] for e in events), timeout=LOADED_S), events
        gone_at = next(e[0] for e in events if "DELETE" in e[1])
        assert wait_for(lambda: sum("PUT" in e[1] for e in events) >= 2, timeout=LOADED_S), events
        back_at = [e[0] for e in events if "PUT" in e[1]][-1]
        assert 1.5 < back_at - gone_at < 6.0
        n = len(frames)
        assert wait_for(lambda: len(frames) > n + 5, timeout=LOADED_S)  # frames flow again
        assert all(e[2] == "rc/alive/CameraRGBDSimple/camera-oak/oak_front" for e in events)
        assert proc.poll() is None
        log = (tmp_path / "oak.log").read_text()
        assert "fake: absent" in log and "lost" in log and "token withdrawn" in log and "Traceback" not in log
        sub.undeclare()
        tokens.undeclare()
    finally:
        if session is not None:
            session.close()
        stop_processes([proc], timeout=5)


@pytest.mark.slow
def test_intrinsics_that_do_not_fit_the_node_stop_it_with_status_2(tmp_path):
    port = free_port()
    conf = tmp_path / "oak.conf"
    conf.write_text(conf_text(tmp_path, ep=f"tcp/127.0.0.1:{port}", focal=200.0))  # the node: 200 px; the camera: 525
    done = subprocess.run([sys.executable, "-m", "rclaser.components.camerargbd_depthai", str(conf)],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "do not fit InnerModel node oak_front" in done.stderr and "focalx" in done.stderr


@pytest.mark.slow
def test_a_bad_conf_exits_2_before_the_bus(tmp_path):
    conf = tmp_path / "oak.conf"
    conf.write_text(conf_text(tmp_path, ep="tcp/127.0.0.1:1", node="oak_front").replace("Width = 640", "Width = 320")
                    .replace("CameraID = oak_front", "CameraID = nosuch"))
    done = subprocess.run([sys.executable, "-m", "rclaser.components.camerargbd_depthai", str(conf)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "nosuch" in done.stderr and "rgbd nodes: oak_front" in done.stderr


@pytest.mark.slow
def test_fake_frames_of_another_size_are_refused(tmp_path):
    conf = tmp_path / "oak.conf"
    conf.write_text(conf_text(tmp_path, ep="tcp/127.0.0.1:1").replace("Width = 640", "Width = 320"))
    done = subprocess.run([sys.executable, "-m", "rclaser.components.camerargbd_depthai", str(conf)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "the fake frames are 640x480" in done.stderr


