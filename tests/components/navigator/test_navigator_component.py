"""The navigator as a real process over Zenoh, beside a real simulator (its base and ground truth), fed a
360-degree scan published on the bus by the test (a perfect laser: every beam free from 300 mm to 4 m):
it serves TrajectoryRobot2D and NavigationControl, drives to a goal, answers the methods it does not do
with a clear error, and when the scans stop it stops the base. Also lockstep runs of the camera robot."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import yaml

from helpers import LOADED_S, REPO, client_session, free_port, start_component, stop_processes, wait_for
from rclaser.components.lib.scan import bin_centre_angles
from rclaser.components.runtime import ProxyUnavailable, RemoteError
from rclaser.components.runtime.proxies import (
    CommonBehaviorPrx,
    NavigationControlPrx,
    SimulatorPrx,
    TrajectoryRobot2DPrx,
)
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m

WORLD = {"name": "open", "arena": {"width": 8000, "depth": 8000}, "robot": {"x": 0, "z": -2000, "alpha": 0},
         "shapes": []}
ROBOT = REPO / "deploy" / "innermodel" / "sim_robot.xml"


class Robot:
    def __init__(self, tmp_path) -> None:
        self.tmp, self.port = tmp_path, free_port()
        (tmp_path / "world.yaml").write_text(yaml.safe_dump(WORLD))
        self.procs = {}
        self.scanning = threading.Event()
        self.quit = threading.Event()

    def start(self, name: str, module: str, text: str, *, listen: bool = False) -> None:
        ep = f"tcp/127.0.0.1:{self.port}"
        conf = self.tmp / f"{name}.conf"
        conf.write_text(f"Name = {name}\n{text}" + (f"Zenoh.Listen = {ep}\n" if listen else f"Zenoh.Connect = {ep}\n")
                        + "Zenoh.Scouting = false\n")
        self.procs[name] = start_component(module, conf, log=self.tmp / f"{name}.log")

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def laser(self) -> None:
        """Publish a perfect 360-beam scan at 20 Hz while ``scanning`` is set."""
        pub = self.session.declare_publisher(keys.member_key("fake-laser", "Laser", "pushLaserData"))
        angle = bin_centre_angles(360, 2 * math.pi)
        seq = 0
        while not self.quit.is_set():
            if self.scanning.is_set():
                seq += 1
                scan = m.TLaserData(header=m.THeader(stampNs=time.time_ns(), seq=seq, nodeId="robot"), angle=angle,
                                    dist=np.full(360, 4000.0, np.float32),
                                    state=np.full(360, m.BeamState.FREE, np.uint8),
                                    near=np.zeros(360, np.float32))
                payload, attachment = codec.encode(scan)
                pub.put(payload, attachment=attachment)
            time.sleep(0.05)


@pytest.fixture
def robot(tmp_path):
    r = Robot(tmp_path)
    r.start("simulator", "rclaser.components.simulator.worker",
            f"World = world.yaml\nInnerModelPath = {ROBOT}\nWatchdogMs = 300\n", listen=True)
    time.sleep(0.3)
    r.session = client_session(r.port)
    r.start("navigator", "rclaser.components.navigator",
            "LaserProxy = fake-laser\nDifferentialRobotProxy = simulator\nCorrectedPose = false\nMaxAdvance = 300\n")
    r.scanning.set()
    thread = threading.Thread(target=r.laser, daemon=True)
    thread.start()
    yield r
    r.quit.set()
    thread.join(2)
    stop_processes(r.procs.values(), timeout=5)
    r.session.close()


def _up(proxy) -> bool:
    try:
        proxy.getState()
        return True
    except ProxyUnavailable:
        return False


@pytest.mark.slow
def test_the_navigator_drives_to_a_goal_and_stops_the_base_when_the_scans_stop(robot):
    nav = remote(robot.session, TrajectoryRobot2DPrx, "navigator", timeout_s=2)
    truth = remote(robot.session, SimulatorPrx, "simulator", timeout_s=2)
    assert wait_for(lambda: _up(nav), timeout=LOADED_S), robot.log("navigator")
    states: list[m.TNavStatus] = []
    robot.session.declare_subscriber(keys.member_key("navigator", "NavigationControl", "pushNavState"),
                                     lambda s: states.append(codec.decode(s.payload.to_bytes(), s.attachment.to_bytes(),
                                                                          m.TNavStatus)))
    # the odometry starts at zero at the world's start pose: 3 m straight ahead is (0, 3000)
    assert wait_for(lambda: nav.go(m.TargetPose(x=0.0, z=3000.0)) >= 0, timeout=LOADED_S)
    assert nav.getState().state == "EXECUTING"
    assert wait_for(lambda: truth.getGroundTruth().robotZ > -1500, timeout=LOADED_S), robot.log("navigator")
    st = nav.getState()
    assert st.state == "EXECUTING" and 0 < st.advV <= 300.0 + 1e-3 and st.distanceToTarget < 3000
    assert wait_for(lambda: len(states) > 5, timeout=LOADED_S)
    last = states[-1]
    assert last.hasTarget and last.targetZ == pytest.approx(3000.0) and last.algorithm == "rorm"
    # the methods a reactive navigator does not do say why
    with pytest.raises(RemoteError, match="backs up only to recover"):
        nav.goBackwards(m.TargetPose(x=0.0, z=-1000.0))
    with pytest.raises(RemoteError, match="no global map"):
        nav.mapBasedTarget({"room": "kitchen"})
    remote(robot.session, NavigationControlPrx, "navigator", timeout_s=2).setMaxSpeed(150.0, 0.5)
    assert wait_for(lambda: truth.getGroundTruth().adv <= 150.0 + 1.0, timeout=LOADED_S)
    # the laser goes silent: no scan newer than MaxScanAge (500 ms) -> the navigator stops the base
    robot.scanning.clear()
    silent = time.monotonic()
    assert wait_for(lambda: truth.getGroundTruth().adv == 0.0, timeout=LOADED_S)
    assert time.monotonic() - silent < 0.5 + 0.1 + 1.0  # MaxScanAge, a period, braking from 150 mm/s
    counters = remote(robot.session, CommonBehaviorPrx, "navigator", timeout_s=2).getState().counters()
    assert counters.get("nav/no-scan", (0, 0))[0] > 0
    assert "no scan from fake-laser" in robot.log("navigator")
    # scans again: it goes on to the goal and says it reached it
    robot.scanning.set()
    assert wait_for(lambda: nav.getState().state == "REACHED", timeout=LOADED_S), robot.log("navigator")
    assert abs(truth.getGroundTruth().robotZ - 1000.0) < 350  # 3 m from the start, within d_g
    assert "Traceback" not in robot.log("navigator")


@pytest.mark.slow
def test_a_short_lockstep_run_of_the_camera_robot_moves_towards_its_goals(tmp_path):
    from rclaser.tools.experiment.run import run

    out = run(world="arena5x5", goals=2, seed=1, progress=False)
    assert out["goals"] >= 1 and out["distance_m"] > 0.5
    assert out["success_rate"] is not None and out["min_clearance_mm"] is not None
    assert math.isfinite(out["wall_seconds"])
    # the settings are what ran: the resolved .conf of each component, the world's people
    st = out["settings"]
    assert (st["cameras"], st["camera_size"], st["camera_hz"]) == (3, "160x160", 10.0), st
    assert (st["goal_tolerance_mm"], st["timeout_s"], st["algorithm"]) == (300.0, 60.0, "rorm"), st
    assert st["safety_distance_mm"] >= 100.0 and (st["people"], st["careless_people"]) == (2, 0), st
    assert st["goal_clearance_mm"] == st["safety_distance_mm"]  # goals where the robot fits with it to spare


def test_the_path_ratio_counts_the_line_to_within_d_g():
    from rclaser.tools.experiment.run import path_ratio

    assert path_ratio(2700.0, 3000.0, tolerance_mm=300.0) == 1.0  # straight, stopping d_g short of the goal
    assert path_ratio(5400.0, 3000.0, tolerance_mm=300.0) == 2.0
    assert path_ratio(10.0, 200.0, tolerance_mm=300.0) == 10.0  # a goal within d_g at the start: over 1 mm


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["shipped", "gualzru"])
def test_a_low_box_hidden_in_the_blind_zone_is_not_driven_into(tmp_path, robot):
    """A 450 mm box between the robot and its goal, seen from afar: the navigator, on laserrgbd's scan (the local
    map's), goes around it or stops: never into it -- on the shipped robot, and on the paper's Gualzru layout, whose
    cameras have the box under every ray once closer than ~0.7 m (remembered by the map there)."""
    from helpers import REPO, sim_robot
    from rclaser.components.navigator.worker import NavigatorWorker

    innermodel = REPO / "deploy" / ({"shipped": "innermodel", "gualzru": "gualzru"}[robot]) / "sim_robot.xml"

    world = {"name": "low-box", "arena": {"width": 8000, "depth": 8000}, "robot": {"x": 0, "z": 0, "alpha": 0},
             "shapes": [{"type": "box", "x": 0, "z": 2200, "width": 600, "depth": 300, "height": 450}]}
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(world))
    ls = sim_robot(tmp_path, world=str(path), wander=False, innermodel=innermodel)
    ls.add(NavigatorWorker, {"LaserProxy": "laserrgbd", "DifferentialRobotProxy": "simulator", "MaxAdvance": 400,
                             "CorrectedPose": False})
    ls.start()
    ls.run(1.0)
    nav = ls.bus.proxy(TrajectoryRobot2DPrx, "navigator")
    nav.go(m.TargetPose(x=0.0, z=4200.0))
    sim = ls.runtime("simulator").worker.sim
    ls.run(40.0)
    traj = np.array(sim.trajectory)
    assert sim.counters.collisions == 0
    if robot == "shipped":  # it did set off (Gualzru may stand: see deploy/README.md)
        assert np.hypot(*(traj[-1, :2] - traj[0, :2])) > 500
    # never within reach of the box (x -300..300, z 2050..2350): its footprint (250 mm each side) never touches it
    touching = (np.abs(traj[:, 0]) < 300 + 250) & (traj[:, 1] > 2050 - 250) & (traj[:, 1] < 2350 + 250)
    assert not touching.any(), traj[touching][:5]
    ls.close()
