"""rc-calibrate live, over real Zenoh between real processes: a simulator, a simulated camera and laserrgbd
on loopback; the calibration panel's bus side finds the camera as laserrgbd does (its liveliness token and
InnerModel node), fills the session with its frames, and after a Save the running laserrgbd reloads its
InnerModel; the command itself, live, prints its URL and names the camera it found.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from helpers import (
    LOADED_S,
    client_session,
    free_port,
    sim_robot_xml,
    start_on_loopback,
    stop_processes,
    wait_for,
)
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.runtime.component_conf import load_config
from rclaser.tools.calibrate.live import LiveCameras, reload_laserrgbd
from rclaser.tools.calibrate.mounts import NodePose
from rclaser.tools.calibrate.session import CalibrationSession

LASER_CONF = ("InnerModelPath = robot.xml\nLaserBaseID = robot\nLaserSize = 360\nMinRange = 300\nMaxRange = 4000\n"
              "RGBDProxies = camera-*\n")


@pytest.mark.slow
def test_live_frames_save_and_laserrgbd_reloads(tmp_path):
    port = free_port()
    sim_robot_xml(tmp_path / "robot.xml", width=160)
    ep = f"tcp/127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []

    def start(name: str, module: str, text: str, *, listen: bool = False) -> None:
        procs.append(start_on_loopback(tmp_path, name, module, text, endpoint=ep, listen=listen))

    start("simulator", "rclaser.components.simulator.worker", "World = arena5x5\nInnerModelPath = robot.xml\n",
          listen=True)
    time.sleep(0.3)
    bus = client_session(port)
    live = None
    try:
        start("camera-rgbd_front", "rclaser.components.camerargbd_sim",
              "World = arena5x5\nInnerModelPath = robot.xml\nCameraID = rgbd_front\nPeriod = 100\n")
        start("laserrgbd", "rclaser.components.laserrgbd", LASER_CONF)
        (tmp_path / "panel.conf").write_text(LASER_CONF)
        cfg = load_config(LaserRGBD, str(tmp_path / "panel.conf"))
        session = CalibrationSession(cfg, load_settings(cfg))
        got: list[str] = []
        live = LiveCameras(bus, session, lock=threading.RLock(), on_frame=got.append)
        assert wait_for(lambda: "rgbd_front" in session.frames, timeout=LOADED_S), live.dropped
        frame = session.frames["rgbd_front"]
        assert frame.depth.shape == (160, 160) and frame.camera.width == 160 and not live.dropped
        assert live.nodes == {"camera-rgbd_front": "rgbd_front"}
        log = tmp_path / "laserrgbd.log"
        assert wait_for(lambda: "running" in log.read_text(), timeout=LOADED_S)
        pose = session.pose("rgbd_front").as_dict()
        session.set_pose("rgbd_front", NodePose(**{**pose, "ty": pose["ty"] + 30.0}))
        session.save()
        said = reload_laserrgbd(bus, "laserrgbd")
        assert "reloaded" in said, said
        assert "did not reload" in reload_laserrgbd(bus, "no-such-laserrgbd")

        # the command, live: its URL on stdout, the camera it found named in its log
        web = free_port()
        done = subprocess.run([sys.executable, "-m", "rclaser.tools.calibrate.cli", str(tmp_path / "panel.conf"),
                               "--connect", ep, "--no-scouting", "--port", str(web), "--seconds", "3"],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == f"rc-calibrate: open http://127.0.0.1:{web}", done.stdout
        assert "camera camera-rgbd_front (node rgbd_front) found" in done.stderr, done.stderr
    finally:
        if live is not None:
            live.close()
        stop_processes(procs, timeout=5)
        bus.close()
