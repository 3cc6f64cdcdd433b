"""The simulator's components as real processes over Zenoh: simulator (DifferentialRobot, ground truth),
camerargbd-sim and laserrgbd; and ``simulator --check``."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
import yaml

from helpers import (
    LOADED_S,
    client_session,
    free_port,
    shared,
    sim_robot_xml,
    start_component,
    stop_processes,
    wait_for,
)
from rclaser.components.runtime import ProxyUnavailable
from rclaser.components.runtime.proxies import DifferentialRobotPrx, SimulatorPrx
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m

WORLD = {"name": "box-ahead", "arena": {"width": 8000, "depth": 8000}, "robot": {"x": 0, "z": 0, "alpha": 0},
         "shapes": [{"type": "box", "x": 0, "z": 2000, "width": 1000, "depth": 200, "height": 800}]}


def check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rclaser.components.simulator.worker", "--check", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.slow
def test_check_accepts_the_shipped_worlds_and_rejects_bad_ones(tmp_path):
    for name in ("arena5x5", "people", "office"):
        assert check(name).returncode == 0, check(name).stderr
    bad_type = tmp_path / "bad.yaml"
    bad_type.write_text(yaml.safe_dump({**WORLD, "shapes": [{"type": "sphere", "x": 0, "z": 0}]}))
    out = check(str(bad_type))
    assert out.returncode == 2 and "shapes[0]" in out.stderr
    inside = tmp_path / "inside.yaml"
    inside.write_text(yaml.safe_dump({**WORLD, "robot": {"x": 0, "z": 2000}}))
    out = check(str(inside))
    assert out.returncode == 2 and "robot" in out.stderr
    negative = tmp_path / "negative.yaml"
    negative.write_text(yaml.safe_dump({**WORLD, "shapes": [{"type": "box", "x": 0, "z": 2000, "width": -1,
                                                               "depth": 200, "height": 800}]}))
    assert check(str(negative)).returncode == 2


@pytest.mark.slow
def test_check_barn_worlds():
    if not shared("data", "barn", "barn_worlds.json").exists():
        pytest.skip("../shared/data/barn is absent")
    assert check("barn:0").returncode == 0
    out = check("barn:300")
    assert out.returncode == 2 and "300" in out.stderr


class SimBus:
    """A simulator listening on a loopback port; cameras, laserrgbd and the test's session connect to it."""

    def __init__(self, tmp_path) -> None:
        self.tmp, self.port = tmp_path, free_port()
        (tmp_path / "world.yaml").write_text(yaml.safe_dump(WORLD))
        sim_robot_xml(tmp_path / "robot.xml", width=160)
        self.procs: dict[str, subprocess.Popen] = {}
        self.session = None

    def start(self, name: str, module: str, text: str, *, listen: bool = False) -> subprocess.Popen:
        ep = f"tcp/127.0.0.1:{self.port}"
        conf = self.tmp / f"{name}.conf"
        conf.write_text(f"Name = {name}\n{text}" + (f"Zenoh.Listen = {ep}\n" if listen else f"Zenoh.Connect = {ep}\n")
                        + "Zenoh.Scouting = false\n")
        self.procs[name] = start_component(module, conf, log=self.tmp / f"{name}.log")
        return self.procs[name]

    def simulator(self, extra: str = "") -> None:
        self.start("simulator", "rclaser.components.simulator.worker",
                   f"World = world.yaml\nInnerModelPath = robot.xml\nWatchdogMs = 300\n{extra}", listen=True)
        time.sleep(0.3)
        self.session = client_session(self.port)

    def camera(self, node: str) -> None:
        self.start(f"camera-{node}", "rclaser.components.camerargbd_sim",
                   f"World = world.yaml\nInnerModelPath = robot.xml\nCameraID = {node}\nPeriod = 100\n")

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def close(self) -> None:
        stop_processes(self.procs.values(), timeout=5)
        if self.session is not None:
            self.session.close()


@pytest.fixture
def bus(tmp_path):
    b = SimBus(tmp_path)
    yield b
    b.close()


@pytest.mark.slow
def test_the_base_obeys_clamps_and_its_watchdog_stops_it(bus):
    bus.simulator()
    base = remote(bus.session, DifferentialRobotPrx, "simulator", timeout_s=2)
    assert wait_for(lambda: _answers(base), timeout=LOADED_S), bus.log("simulator")
    base.setSpeedBase(adv=5000.0, rot=0.0)  # above MaxAdvance 600: clamped
    assert wait_for(lambda: base.getBaseState().advVz > 100, timeout=LOADED_S)
    assert base.getBaseState().advVz <= 600.0 + 1e-3
    # no more commands: the 300 ms watchdog stops it (with the 800 mm/s^2 deceleration)
    assert wait_for(lambda: not base.getBaseState().isMoving, timeout=LOADED_S)
    truth = remote(bus.session, SimulatorPrx, "simulator", timeout_s=2).getGroundTruth()
    assert 10 < truth.robotZ < 800 and truth.robotX == pytest.approx(0.0, abs=1e-3)


def _answers(proxy: DifferentialRobotPrx) -> bool:
    try:
        proxy.getBaseState()
        return True
    except ProxyUnavailable:
        return False


@pytest.mark.slow
def test_camera_frames_decode_and_fuse_into_a_scan_with_the_box_where_it_is(bus):
    bus.simulator()
    frames: list[m.TDepth] = []
    bus.session.declare_subscriber(keys.member_key("camera-rgbd_front", "CameraRGBDSimple", "pushDepth"),
                                   lambda s: frames.append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(),
                                                                        m.TDepth)))
    scans: list[m.TLaserData] = []
    bus.session.declare_subscriber(keys.member_key("laserrgbd", "Laser", "pushLaserData"),
                                   lambda s: scans.append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(),
                                                                       m.TLaserData)))
    bus.camera("rgbd_front")  # 160 px over 120 deg: 1.3 deg a pixel, so 2 deg beams (180)
    bus.start("laserrgbd", "rclaser.components.laserrgbd",
              "InnerModelPath = robot.xml\nLaserBaseID = robot\nLaserSize = 180\nMinRange = 300\nMaxRange = 4000\n"
              "MinHeight = 100\nMaxHeight = 1800\nMinHeightNeg = -100\nRGBDProxies = camera-*\nMaxFrameAge = 400\n")
    assert wait_for(lambda: len(frames) >= 2, timeout=LOADED_S), bus.log("camera-rgbd_front")
    depth = frames[-1].array()
    assert depth.shape == (160, 160) and frames[-1].header.nodeId == "rgbd_front"
    # the front camera (at z = 50, 900 mm high, tilted 0.45 down): its centre ray meets the box face z = 1900
    # 6 mm above the floor, 1850 / cos(0.45) mm along it (the z-depth of the centre pixel)
    assert 900 - 1850 * math.tan(0.45) > 0
    assert depth[80, 80] * frames[-1].depthFactor == pytest.approx(1850 / math.cos(0.45), abs=1.0)

    def box_ahead() -> bool:
        if not scans:
            return False
        s = scans[-1]
        i = int(np.argmin(np.abs(np.asarray(s.angle))))
        return s.state[i] == m.BeamState.HIT and abs(float(s.dist[i]) - 1900.0) < 15.0

    assert wait_for(box_ahead, timeout=LOADED_S), bus.log("laserrgbd")
    # the simulator dies: the camera stops publishing stale frames, the box is the local map's (remembered, where it
    # was), never free
    bus.procs["simulator"].send_signal(signal.SIGKILL)
    killed = time.monotonic()

    def ahead_remembered() -> bool:
        s = scans[-1]
        i = int(np.argmin(np.abs(np.asarray(s.angle))))
        assert s.state[i] != m.BeamState.FREE
        return s.state[i] == m.BeamState.REMEMBERED and abs(float(s.dist[i]) - 1900.0) < 60.0

    n_frames = len(frames)
    assert wait_for(ahead_remembered, timeout=LOADED_S), bus.log("laserrgbd")
    assert time.monotonic() - killed < 3.0
    time.sleep(0.6)
    assert len(frames) <= n_frames + 6  # at most the frames of the 500 ms MaxTruthAge


@pytest.mark.slow
def test_the_viewer_serves_its_page(bus):
    bus.simulator()
    port = free_port()
    bus.start("sim-viewer", "rclaser.components.sim_viewer",
              f"World = world.yaml\nInnerModelPath = robot.xml\nPort = {port}\n")

    def page() -> str:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as r:
                return r.read().decode("utf-8", "replace")
        except OSError:
            return ""

    html = wait_for(page, timeout=LOADED_S)
    assert "<html" in html.lower(), bus.log("sim-viewer")
    assert wait_for(lambda: f"open http://127.0.0.1:{port}" in bus.log("sim-viewer"), timeout=LOADED_S)


@pytest.mark.slow
def test_a_simulated_camera_killed_and_restarted_behaves_like_a_real_driver(bus):
    bus.simulator()
    scans: list[tuple[float, m.TLaserData]] = []
    bus.session.declare_subscriber(keys.member_key("laserrgbd", "Laser", "pushLaserData"),
                                   lambda s: scans.append((time.monotonic(), codec.decode(
                                       s.payload.to_bytes(), s.attachment.to_bytes(), m.TLaserData))))
    bus.camera("rgbd_front")
    bus.start("laserrgbd", "rclaser.components.laserrgbd",
              "InnerModelPath = robot.xml\nLaserBaseID = robot\nLaserSize = 180\nMinRange = 300\nMaxRange = 4000\n"
              "RGBDProxies = camera-*\nMaxFrameAge = 400\nPeriod = 50\n")

    def ahead(state: int) -> bool:
        if not scans:
            return False
        s = scans[-1][1]
        return s.state[int(np.argmin(np.abs(np.asarray(s.angle))))] == state

    assert wait_for(lambda: ahead(m.BeamState.HIT), timeout=LOADED_S), bus.log("laserrgbd")
    bus.procs["camera-rgbd_front"].send_signal(signal.SIGKILL)
    killed = time.monotonic()
    assert wait_for(lambda: ahead(m.BeamState.REMEMBERED), timeout=LOADED_S)  # the box, the local map's now
    first = next(t for t, s in scans if t > killed and s.state[int(np.argmin(np.abs(np.asarray(s.angle))))]
                 == m.BeamState.REMEMBERED)
    assert first - killed < 0.4 + 0.3  # MaxFrameAge, the 50 ms period, slack
    assert all(s.state[int(np.argmin(np.abs(np.asarray(s.angle))))] != m.BeamState.FREE for t, s in scans if t > killed)
    bus.camera("rgbd_front")  # restarted: fused again without restarting laserrgbd
    assert wait_for(lambda: ahead(m.BeamState.HIT), timeout=LOADED_S), bus.log("laserrgbd")
