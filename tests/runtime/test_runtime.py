"""The runtime contract in process: typed proxies equal their interfaces, a closing worker receives
nothing, deployments as data (shared settings, overrides, conflicts, lockstep from the YAML), and the
small robot interface a navigation core is written against."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from helpers import LOCAL, REPO, WANDER, sim_robot
from innermodel import InnerModel
from rclaser.components.lib.robot import KinematicRobot
from rclaser.components.lib.world import parse_world
from rclaser.components.runtime import ConfigError, DifferentialRobotPrx, Worker
from rclaser.components.runtime.conf import load_conf
from rclaser.components.runtime.deployment import DeploymentError, load_deployment, worker_class
from rclaser.components.runtime.lockstep import Lockstep
from rclaser.components.runtime.main import component_conf
from rclaser.components.runtime.proxies import PROXIES
from rclaser.components.wander import WanderCore
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import INTERFACES, LASER


def test_every_interface_with_methods_has_a_typed_proxy_with_exactly_its_methods():
    for name, interface in INTERFACES.items():
        if not interface.methods:
            continue
        cls = PROXIES[name]
        mine = {n for n, f in inspect.getmembers(cls, inspect.isfunction) if not n.startswith("_")} - {"call"}
        assert mine == {meth.name for meth in interface.methods}, name


class Listener(Worker):
    """Counts laser scans; its stop() asks the base to stop."""

    NAME = "listener"

    def start(self) -> None:
        self.scans = 0
        self.base = self.rt.proxy(DifferentialRobotPrx, "simulator")
        self.rt.subscribe("laserrgbd", LASER, "pushLaserData", self._on_scan)
        self.stopped_base = False

    def _on_scan(self, msg: m.TLaserData, _arrival) -> None:
        self.scans += 1

    def stop(self) -> None:
        self.base.stopBase()  # the base is still running: components stop in reverse order
        self.stopped_base = True


def test_a_closing_worker_receives_nothing_and_its_stop_may_still_call_others(tmp_path):
    ls = sim_robot(tmp_path, wander=False)
    listener = ls.add(Listener, {})
    ls.start()
    ls.run(0.5)
    assert listener.worker.scans > 0
    listener.close()
    assert listener.worker.stopped_base and listener.state == "Stopped"
    n = listener.worker.scans
    ls.run(0.5)
    assert listener.worker.scans == n  # unsubscribed first, and no callback enters a closing worker
    assert ls.bus.proxy(DifferentialRobotPrx, "simulator").getBaseState() is not None
    ls.close()


def test_the_deployment_states_shared_settings_once(tmp_path):
    dep = load_deployment(LOCAL)
    assert [c.command for c in dep.components][:2] == ["simulator", "camerargbd-sim"]
    assert {e.key: e.value for e in dep.settings}["World"] == "arena5x5"
    for entry in (e for e in dep.components if not e.is_tool):  # no .conf restates the world or the InnerModel
        assert "World" not in load_conf(entry.conf).entries and "InnerModelPath" not in load_conf(entry.conf).entries
    conf = dep.conf_of(dep.components[1])
    assert conf.entries["World"].value == "arena5x5" and conf.entries["Zenoh.Connect"].value == dep.router
    assert conf.folder_of("InnerModelPath") == LOCAL.parent  # relative to the deployment file
    assert [c.command for c in dep.components][-5:] == ["navigator", "mission", "sim-viewer", "ros2-bridge",
                                                         "rc-calibrate"]
    assert [c.command for c in dep.components if c.optional] == ["ros2-bridge"]
    assert dep.robot == "sim" and conf.entries["Zenoh.Namespace"].value == "sim"
    wander = next(c for c in load_deployment(WANDER).components if c.command == "wander")
    assert worker_class("wander").NAME == "wander" and worker_class("navigator").NAME == "navigator"
    with pytest.raises(DeploymentError, match="is a tool, not a component"):
        worker_class("rc-status")
    # a component run by hand with --deployment and --set
    conf = component_conf(str(wander.conf), deployment=str(LOCAL), overrides=["MaxAdvance=250"])
    assert conf.entries["MaxAdvance"].value == "250" and conf.entries["World"].shared
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        component_conf(str(wander.conf), overrides=["MaxAdvance"])


def test_a_conf_and_the_deployment_disagreeing_is_an_error_naming_both(tmp_path):
    (tmp_path / "c.conf").write_text("# a camera\nWorld = office\n")
    (tmp_path / "d.yaml").write_text(f"settings:\n  World: arena5x5\ncomponents:\n  - command: camerargbd-sim\n"
                                     f"    conf: {tmp_path / 'c.conf'}\n")
    dep = load_deployment(tmp_path / "d.yaml")
    with pytest.raises(ConfigError) as err:
        dep.conf_of(dep.components[0])
    assert "c.conf:2: World" in str(err.value) and "d.yaml:2" in str(err.value)


def test_lockstep_builds_the_robot_of_the_deployment_with_a_runs_overrides(tmp_path):
    ls = Lockstep.from_deployment(LOCAL, folder=tmp_path, settings={"World": "people", "Seed": 4},
                                  components={"camera-*": {"Period": 100}}, camera_size=(80, 60),
                                  exclude=["navigator", "mission"])
    assert list(ls.names()) == ["simulator", "camera-front", "camera-right", "camera-left", "laserrgbd"]
    cams = [ls.runtime(f"camera-{k}") for k in ("front", "right", "left")]
    assert all(rt.cfg["Period"] == 100 and rt.cfg["World"] == "people" for rt in cams)
    assert ls.runtime("simulator").cfg["Seed"] == 4  # a run setting over the file's
    im = InnerModel.load(cams[0].cfg["InnerModelPath"])
    node = im.node("rgbd_front")
    original = InnerModel.load(REPO / "deploy" / "innermodel" / "sim_robot.xml").node("rgbd_front")
    assert (node.width, node.height) == (80, 60)
    assert node.focal == pytest.approx(original.focal * 80 / original.width)  # the same field of view
    ls.start()
    ls.run(0.3)
    assert ls.runtime("laserrgbd").worker.laser.scan is not None
    ls.close()


def test_lockstep_add_after_runs_a_component_right_after_another(tmp_path):
    """``add(..., after=NAME)`` places a component in the tick order right after NAME (a laser after the simulator,
    before the fuser that reads it); an unknown NAME is a KeyError naming the components."""
    from rclaser.components.laser_sim import LaserSim

    ls = Lockstep.from_deployment(LOCAL, folder=tmp_path, settings={"World": "people"},
                                  exclude=["navigator", "mission", "camera-*"])
    laser = {"World": "people", "InnerModelPath": str(REPO / "deploy" / "innermodel" / "robot3cams.xml"),
             "LaserID": "laser"}
    ls.add(LaserSim, laser, name="laser-sim", after="simulator")
    assert list(ls.names()) == ["simulator", "laser-sim", "laserrgbd"]
    ls.add(LaserSim, laser, name="laser-last")
    assert list(ls.names())[-1] == "laser-last"
    with pytest.raises(KeyError, match="no component 'nobody'"):
        ls.add(LaserSim, laser, name="laser-lost", after="nobody")
    assert "laser-lost" not in ls.names()


def test_a_navigation_core_runs_against_a_fake_robot():
    """The wander core on the KinematicRobot: it drives towards open space and stops at a wall."""
    world = parse_world({"arena": {"width": 10000, "depth": 10000, "walls": False}, "robot": {"x": 0, "z": 0},
                         "shapes": [{"type": "box", "x": 0, "z": 3000, "width": 4000, "depth": 200, "height": 800}]})
    robot = KinematicRobot(world=world, max_adv=400.0)
    core = WanderCore(safe=700.0, front=0.45, max_adv=400.0, max_rot=0.6, unknown_clearance=400.0)
    for _ in range(100):  # 10 s at 10 Hz
        assert core.step(robot) == "drive"
        robot.step(0.1)
        x, z, _ = robot.pose
        assert z < 3000 - 100 - 250  # never into the wall
    assert robot.commands and any(adv > 0 for _, adv, _ in robot.commands)
    assert any(rot != 0 for _, _, rot in robot.commands[-20:])  # turned away at the wall
    assert robot.now_s() == pytest.approx(10.0)
    start = KinematicRobot(world=world)
    scan = start.scan()  # from the start: the wall 2900 mm ahead, open behind
    ahead, behind = int(np.argmin(np.abs(scan.angle))), int(np.argmin(np.abs(np.abs(scan.angle) - math.pi)))
    assert scan.state[ahead] == m.BeamState.HIT and scan.dist[ahead] == pytest.approx(2900, abs=1)
    assert scan.state[behind] == m.BeamState.FREE and scan.dist[behind] == start.max_range
