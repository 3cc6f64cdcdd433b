"""The simulation core (collisions, people, goals) and the lockstep run of the whole robot:
simulator + three simulated cameras + laserrgbd + wander in one process on a simulated clock."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from helpers import sim_robot
from rclaser.components.lib.world import parse_world
from rclaser.components.runtime.local import LocalBus
from rclaser.components.runtime.proxies import DifferentialRobotPrx, JointMotorPrx
from rclaser.components.simulator.base import BaseLimits
from rclaser.components.simulator.sim import Simulation
from rclaser.interfaces import messages as m

#: a robot with a camera "cam" 900 mm high on a pan joint "pan" (axis Y)
PAN_ROBOT = ('<innerModel><transform id="world"><differentialrobot id="robot">'
             '<joint id="pan" axis="y" min="-1.5" max="1.5" home="0"><transform id="cam_pose" ty="900">'
             '<rgbd id="cam" width="160" height="120" focal="130" /></transform></joint>'
             '</differentialrobot></transform></innerModel>')


#: a robot with a 180 degree, 361-beam laser "laser" 300 mm high, 200 mm ahead of its centre
LASER_ROBOT = ('<innerModel><transform id="world"><differentialrobot id="robot">'
               '<transform id="laser_pose" ty="300" tz="200"><laser id="laser" min="100" max="30000" measures="361" '
               'angle="3.14159265" /></transform></differentialrobot></transform></innerModel>')


def nearest_hit(scan: m.TLaserData) -> tuple[float, float]:
    """(angle rad, dist mm) of the nearest hit beam."""
    hit = np.asarray(scan.state) == m.BeamState.HIT
    i = np.flatnonzero(hit)[np.argmin(np.asarray(scan.dist)[hit])]
    return float(scan.angle[i]), float(scan.dist[i])


def open_world(shapes: list[dict], **extra: object):
    return parse_world({"arena": {"width": 6000, "depth": 6000}, "robot": {"x": 0, "z": 0}, "shapes": shapes,
                        **extra})


def test_driving_into_a_wall_is_one_collision_and_the_robot_stops_at_it():
    sim = Simulation(open_world([{"type": "box", "x": 0, "z": 1000, "width": 2000, "depth": 200, "height": 800}]))
    events = []
    for k in range(400):  # 4 s at 500 mm/s towards a box whose face is 650 mm from the robot's front
        if k % 10 == 0:
            sim.command(500.0, 0.0)
        events += sim.step(0.01)
    assert [e.kind for e in events] == ["obstacle"] and events[0].moving
    assert sim.counters.collisions == 1
    assert 900 - 250 - 20 < sim.base.pose[1] + 250 <= 900  # stopped at the face (z = 900), not through it
    assert not sim.base.is_moving
    assert sim.base.odometry[1] == pytest.approx(sim.base.pose[1], abs=1e-6)  # the bumped steps are not odometry


def test_a_collision_is_counted_by_what_was_hit():
    """Under a table (top at 740 mm, legs 50 mm) the robot meets the top; beside it, a leg; the arena's edge
    is a wall of its own kind."""
    table = {"type": "table", "x": 0, "z": 1200, "width": 1600, "depth": 800, "top_height": 740, "leg": 50}
    world = open_world([table])
    assert world.touched(0.0, 600.0, 0.0) == ["table_top"]
    assert world.touched(-775.0, 1000.0, 0.0) == ["table_leg", "table_top"]
    assert world.touched(0.0, -2800.0, 0.0) == ["arena_wall"] and world.touched(0.0, 0.0, 0.0) == []
    sim = Simulation(world)
    events = []
    for k in range(300):  # 3 s at 500 mm/s into the table's front edge, 550 mm from the robot's front
        if k % 10 == 0:
            sim.command(500.0, 0.0)
        events += sim.step(0.01)
    assert [e.what for e in events] == ["obstacle: table_top"]
    assert sim.counters.collisions == 1 and sim.counters.collisions_by == {"table_top": 1}


def test_passing_close_by_is_not_a_collision():
    # the robot (500 wide) drives along a box whose side is 10 mm from its flank
    sim = Simulation(open_world([{"type": "box", "x": 510, "z": 1000, "width": 20, "depth": 1500, "height": 800}]))
    events = []
    for k in range(400):
        if k % 10 == 0:
            sim.command(500.0, 0.0)
        events += sim.step(0.01)
    assert events == [] and sim.counters.collisions == 0 and sim.base.pose[1] > 1500


def test_a_long_step_cannot_jump_over_a_thin_pole():
    sim = Simulation(open_world([{"type": "cylinder", "x": 0, "z": 500, "radius": 10, "height": 1000}]),
                     limits=BaseLimits(max_adv=3000.0, max_acc=1e9))
    sim.command(3000.0, 0.0)
    events = sim.step(0.1)  # 300 mm in one call: cut into 20 mm sub-steps
    for _ in range(5):
        sim.command(3000.0, 0.0)
        events += sim.step(0.1)
    assert [e.kind for e in events] == ["obstacle"] and sim.base.pose[1] < 500


def test_a_careless_person_walking_into_the_stopped_robot_is_recorded_apart():
    w = open_world([], people={"count": 1, "region": [-2500, -2500, 2500, 2500], "speed": [800, 800], "seed": 0,
                               "careless": 1})
    sim = Simulation(w)
    sim.people.pos[0] = (0.0, 1500.0)
    sim.people.target[0] = (0.0, 0.0)  # straight at the robot
    sim.people.walking[0] = True
    events = []
    for _ in range(300):
        events += sim.step(0.01)
    assert [e.kind for e in events] == ["person-bump"]
    assert sim.counters.person_contacts == 1 and sim.counters.collisions == 0
    assert np.hypot(*sim.people.pos[0]) >= 250 + 250 - 1  # it stopped at the robot, not inside it


def test_goals_are_reached_in_turn():
    w = open_world([], goals=[[0, 1000], [0, 2000]])
    sim = Simulation(w, goal_tolerance=200.0)
    for k in range(800):
        if k % 10 == 0:
            sim.command(400.0, 0.0)
        sim.step(0.01)
    assert [g.reached for g in sim.counters.goals] == [True, True] and sim.goal is None


def run_robot(tmp_path, *, seed: int, seconds: float = 8.0, **kw: object):
    ls = sim_robot(tmp_path, world="arena5x5", seed=seed, **kw)
    ls.start()
    ls.run(seconds)
    sim = ls.runtime("simulator").worker.sim
    scan = ls.runtime("laserrgbd").worker.laser.scan
    result = (np.array(sim.trajectory), sim.people_xz().copy(), np.asarray(scan.dist).copy(),
              np.asarray(scan.state).copy())
    ls.close()
    return result


@pytest.mark.slow
def test_a_lockstep_run_is_bit_identical_when_repeated(tmp_path):
    a = run_robot(tmp_path / "a", seed=3)
    b = run_robot(tmp_path / "b", seed=3)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert np.hypot(*(a[0][-1, :2] - a[0][0, :2])) > 300  # the wander moved it
    c = run_robot(tmp_path / "c", seed=4)
    assert not np.array_equal(a[1], c[1])  # another seed: the people walk elsewhere
    # through the wire codec, as live: bit-identical when repeated too, and the same run but for the
    # commands' float32 rounding on the wire
    d = run_robot(tmp_path / "d", seed=3, use_codec=True)
    e = run_robot(tmp_path / "e", seed=3, use_codec=True)
    for x, y in zip(d, e, strict=True):
        assert np.array_equal(x, y)
    assert np.abs(a[0] - d[0]).max() < 1.0


def test_the_fused_scan_shows_the_worlds_obstacles_where_they_are(tmp_path):
    world = {"name": "box-ahead", "arena": {"width": 8000, "depth": 8000}, "robot": {"x": 0, "z": 0, "alpha": 0},
             "shapes": [{"type": "box", "x": 0, "z": 2000, "width": 1000, "depth": 200, "height": 800},
                        {"type": "cylinder", "x": -1732, "z": -1000, "radius": 100, "height": 1500}]}
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(world))
    ls = sim_robot(tmp_path, world=str(path), wander=False)
    ls.start()
    ls.run(1.0)
    scan = ls.runtime("laserrgbd").worker.laser.scan
    angles, dist, state = np.asarray(scan.angle), np.asarray(scan.dist), np.asarray(scan.state)
    ahead = np.argmin(np.abs(angles))

    def reported(angle: float, r: float) -> None:
        """The beams within 1.5 deg of ``angle`` hit something at ``r`` mm (a cell), none sees through it (the
        cameras at 160 px: 1.3 deg a pixel, so a 1 deg beam may have no pixel of its own, and the local map's
        cells, 50 mm, fill it in)."""
        near_beams = np.abs(np.remainder(angles - angle + math.pi, 2 * math.pi) - math.pi) <= math.radians(1.5)
        hits = near_beams & (state == m.BeamState.HIT)
        assert np.any(hits & (np.abs(dist - r) <= 30.0)), (state[near_beams], dist[near_beams])
        assert not np.any(near_beams & (state != m.BeamState.UNKNOWN) & (dist > r + 30.0))

    reported(0.0, 1900.0)
    reported(math.atan2(-1732, -1000), 1900.0)  # the pole at 240 degrees (-120), 2 m away: its near side at 1900
    # the robot sees all around: no beam unknown, every one known free from the robot out (the band beside the
    # body, that no camera sees, by the start-up assumption, StartFreeRadius in deploy/conf/sim-laserrgbd.conf)
    assert not np.any(state == m.BeamState.UNKNOWN), np.flatnonzero(state == m.BeamState.UNKNOWN)
    assert np.all(np.asarray(scan.near) == 0.0), np.flatnonzero(np.asarray(scan.near) > 0)
    ls.close()
    # without the assumption the band is unknown: each beam known free only from where its floor is seen, at most
    # 150 mm beyond the footprint's edge (250 mm ahead; rc-coverage deploy/innermodel/sim_robot.xml)
    ls = sim_robot(tmp_path / "raw", world=str(path), wander=False, laser={"StartFreeRadius": 0})
    ls.start()
    ls.run(1.0)
    scan = ls.runtime("laserrgbd").worker.laser.scan
    angles, dist, state, near = (np.asarray(v) for v in (scan.angle, scan.dist, scan.state, scan.near))
    reported(0.0, 1900.0)
    edge = np.minimum(250.0 / np.maximum(np.abs(np.cos(angles)), 1e-9), 250.0 / np.maximum(np.abs(np.sin(angles)),
                                                                                           1e-9))
    seen = state != m.BeamState.UNKNOWN
    assert np.all(near[seen] > edge[seen]), np.flatnonzero(seen & (near <= edge))  # never free from the robot
    ahead = np.abs(angles) <= math.radians(30)  # the floor from at most 150 mm beyond the edge (its 1.5 cells)
    assert np.all(near[ahead & seen] <= edge[ahead & seen] + 150.0 + 75.0), near[ahead & seen]
    assert seen.mean() > 0.9  # a beam with no pixel of its own is unknown where the map knows no run from the robot
    ls.close()


def test_the_base_stops_when_commands_stop_coming(tmp_path):
    ls = sim_robot(tmp_path, wander=False, simulator={"WatchdogMs": 300})
    ls.start()
    base = ls.bus.proxy(DifferentialRobotPrx, "simulator")
    base.setSpeedBase(adv=300.0, rot=0.0)
    ls.run(0.25)
    assert base.getBaseState().isMoving
    ls.run(1.0)
    state = base.getBaseState()
    assert not state.isMoving and state.advVz == 0.0
    ls.close()


def test_the_local_bus_keeps_each_keys_order_when_a_callback_publishes():
    bus = LocalBus(use_codec=True)
    got: list[tuple[str, float]] = []

    def first(msg: m.TSpeedBase, _key: str) -> None:
        got.append(("s1", msg.adv))
        if msg.adv == 1.0:
            bus.publish("k", m.TSpeedBase(adv=2.0))  # published during the delivery of message 1

    bus.subscribe("k", first)
    bus.subscribe("k", lambda msg, _key: got.append(("s2", msg.adv)))
    bus.publish("k", m.TSpeedBase(adv=1.0))
    assert got == [("s1", 1.0), ("s2", 1.0), ("s1", 2.0), ("s2", 2.0)]


def test_a_closed_local_component_receives_and_computes_nothing(tmp_path):
    ls = sim_robot(tmp_path, wander=False)
    ls.start()
    ls.run(0.5)
    laser = ls.runtime("laserrgbd")
    laser.close()
    before = laser.stats.get("received/simulator/GenericBase/pushBaseState")
    ls.run(0.5)
    assert laser.stats.get("received/simulator/GenericBase/pushBaseState") == before
    assert not laser.compute_due(ls.clock.t_ns + 10**9)


def test_base_limits_clamp_in_the_simulation():
    sim = Simulation(open_world([]), limits=BaseLimits(max_adv=300.0))
    assert sim.command(900.0, 0.0) == (300.0, 0.0)


def test_a_simulated_laser_sees_the_box_and_laserrgbd_fuses_it(tmp_path):
    from rclaser.components.laser_sim import LaserSim
    from rclaser.components.laserrgbd import LaserRGBD
    from rclaser.components.runtime.lockstep import Lockstep
    from rclaser.components.simulator.worker import SimulatorWorker

    world = {"name": "box", "arena": {"width": 8000, "depth": 8000, "walls": False}, "robot": {"x": 0, "z": 0},
             "shapes": [{"type": "box", "x": 0, "z": 2000, "width": 1000, "depth": 200, "height": 800}]}
    (tmp_path / "w.yaml").write_text(yaml.safe_dump(world))
    (tmp_path / "robot.xml").write_text(LASER_ROBOT)
    ls = Lockstep(folder=tmp_path)
    ls.add(SimulatorWorker, {"World": "w.yaml", "InnerModelPath": "robot.xml"})
    laser = ls.add(LaserSim, {"World": "w.yaml", "InnerModelPath": "robot.xml"})
    fused = ls.add(LaserRGBD, {"InnerModelPath": "robot.xml", "LaserBaseID": "robot", "LaserSize": 360,
                               "MinRange": 300, "MaxRange": 4000, "RGBDNumber": 0, "LaserProxy1": "laser-sim",
                               "LaserID1": "laser"})
    ls.start()
    ls.run(0.5)
    scan = laser.worker.laser.scan
    angle, dist, state = np.asarray(scan.angle), np.asarray(scan.dist), np.asarray(scan.state)
    assert len(angle) == 361 and angle[0] == pytest.approx(-math.pi / 2) and angle[-1] == pytest.approx(math.pi / 2)
    ahead = 180
    assert state[ahead] == m.BeamState.HIT and dist[ahead] == pytest.approx(1900 - 200, abs=0.01)
    # 10 degrees to the right: the box face at z = 1900, seen from (0, 200): (1700 / cos 10 deg)
    right = 200  # 361 beams over 180 degrees: 0.5 degree apart
    assert dist[right] == pytest.approx(1700 / math.cos(math.radians(10)), abs=0.05)
    assert state[0] == m.BeamState.FREE and dist[0] == 30000  # open floor, no walls: a no-return at max
    out = fused.worker.laser.scan
    i = int(np.argmin(np.abs(np.asarray(out.angle))))
    assert out.state[i] == m.BeamState.HIT and float(out.dist[i]) == pytest.approx(1900, abs=10)
    ls.close()


@pytest.mark.slow
def test_the_simulator_writes_the_picture_of_the_run_at_exit(tmp_path):
    import cv2

    ls = sim_robot(tmp_path, seed=1, simulator={"PicturePath": "run.png"})
    ls.start()
    ls.run(3.0)
    ls.close()
    from rclaser.components.lib.world.picture import PATH_COLOUR

    img = cv2.imread(str(tmp_path / "run.png"))
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 300
    assert np.all(img == np.array(PATH_COLOUR, np.uint8), axis=2).sum() > 20  # the path the wander drove


def test_update_joint_moves_a_camera_on_a_pan_joint(tmp_path):
    """laserrgbd follows a JointMotor (jointmotor-sim): the same frame, the camera panned by 0.5 rad,
    puts the box 0.5 rad to the right."""
    import cv2

    from rclaser.components.camerargbd_replay import CameraRGBDReplay
    from rclaser.components.jointmotor_sim import JointMotorSim
    from rclaser.components.laserrgbd import LaserRGBD
    from rclaser.components.runtime.lockstep import Lockstep
    from synthetic_scenes import Box, Scene, camera_pose, render_depth

    (tmp_path / "robot.xml").write_text(PAN_ROBOT)
    depth = render_depth(Scene(boxes=[Box(-300, 300, 0, 1500, 1900, 2100)]), T_base_cam=camera_pose(ty=900.0),
                         width=160, height=120, fx=130.0, fy=130.0, cx=80.0, cy=60.0)
    cv2.imwrite(str(tmp_path / "box.png"), depth)
    ls = Lockstep(folder=tmp_path)
    motors = ls.add(JointMotorSim, {"InnerModelPath": "robot.xml", "MaxSpeed": 1.0})
    ls.add(CameraRGBDReplay, {"Frames": "box.png", "Focal": 130, "CameraID": "cam", "Period": 100}, name="camera")
    fused = ls.add(LaserRGBD, {"InnerModelPath": "robot.xml", "LaserBaseID": "robot", "LaserSize": 360,
                               "MinRange": 300, "MaxRange": 4000, "RGBDNumber": 1, "RGBDProxy1": "camera",
                               "RGBDID1": "cam", "UpdateJoint": "true", "JointMotorProxy": "jointmotor-sim",
                               "MaxFrameAge": 1000})
    ls.start()

    ls.run(0.5)
    a0, d0 = nearest_hit(fused.worker.laser.scan)
    assert abs(a0) < 0.01 and d0 == pytest.approx(1900, abs=10)
    ls.bus.proxy(JointMotorPrx, "jointmotor-sim").setPosition(name="pan", position=0.5, maxSpeed=0.0)
    ls.run(1.5)  # 0.5 rad at 1 rad/s, then the next frames
    assert motors.worker.getAllMotorState().pos[0] == pytest.approx(0.5)
    a1, d1 = nearest_hit(fused.worker.laser.scan)
    assert a1 == pytest.approx(0.5, abs=0.01) and d1 == pytest.approx(1900, abs=10)
    assert fused.stats.get("joints/updates") > 10
    ls.close()


def test_a_simulated_camera_on_a_pan_joint_follows_it_and_laserrgbd_keeps_the_box_in_place(tmp_path):
    from rclaser.components.camerargbd_sim import CameraRGBDSim
    from rclaser.components.jointmotor_sim import JointMotorSim
    from rclaser.components.laserrgbd import LaserRGBD
    from rclaser.components.runtime.lockstep import Lockstep
    from rclaser.components.simulator.worker import SimulatorWorker

    world = {"name": "box", "arena": {"width": 8000, "depth": 8000, "walls": False}, "robot": {"x": 0, "z": 0},
             "shapes": [{"type": "box", "x": 0, "z": 2000, "width": 600, "depth": 200, "height": 1500}]}
    (tmp_path / "w.yaml").write_text(yaml.safe_dump(world))
    (tmp_path / "robot.xml").write_text(PAN_ROBOT)
    common = {"World": "w.yaml", "InnerModelPath": "robot.xml"}
    ls = Lockstep(folder=tmp_path)
    ls.add(SimulatorWorker, common)
    ls.add(JointMotorSim, {"InnerModelPath": "robot.xml"})
    ls.add(CameraRGBDSim, {**common, "CameraID": "cam", "Period": 100, "JointMotorProxy": "jointmotor-sim"})
    fused = ls.add(LaserRGBD, {"InnerModelPath": "robot.xml", "LaserBaseID": "robot", "LaserSize": 360,
                               "MinRange": 300, "MaxRange": 4000, "RGBDNumber": 1, "RGBDProxy1": "camerargbd-sim",
                               "RGBDID1": "cam", "UpdateJoint": "true", "JointMotorProxy": "jointmotor-sim"})
    ls.start()

    ls.run(0.5)
    a, d = nearest_hit(fused.worker.laser.scan)
    assert abs(a) < 0.01 and d == pytest.approx(1900.0, abs=10.0)
    ls.bus.proxy(JointMotorPrx, "jointmotor-sim").setPosition(name="pan", position=0.2, maxSpeed=0.0)
    ls.run(1.0)
    a, d = nearest_hit(fused.worker.laser.scan)  # the camera turned, the box did not: it is still straight ahead
    assert abs(a) < 0.01 and d == pytest.approx(1900.0, abs=10.0)
    ls.close()


def test_the_wander_never_drives_on_bad_or_unknown_beams():
    from rclaser.components.wander import clearance, wander_command

    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False).astype(np.float32) + math.pi / 360
    kw = dict(turning=0, safe=700.0, front=0.45, max_adv=400.0, max_rot=0.6)
    walls = np.full(360, 300.0, np.float32)
    for bad in (np.nan, np.inf, -5.0):
        dist = walls.copy()
        dist[np.abs(angles) < 0.5] = bad
        scan = m.TLaserData(angle=angles, dist=dist, state=np.zeros(360, np.uint8), near=np.zeros(360, np.float32))
        adv, _, _ = wander_command(angles, clearance(scan, unknown_clearance=400.0), **kw)
        assert adv == 0.0, bad
    unknown = m.TLaserData(angle=angles, dist=np.full(360, 4000.0, np.float32),
                           state=np.full(360, m.BeamState.UNKNOWN, np.uint8), near=np.full(360, 4000.0, np.float32))
    assert wander_command(angles, clearance(unknown, unknown_clearance=400.0), **kw)[0] == 0.0
    free = m.TLaserData(angle=angles, dist=np.full(360, 4000.0, np.float32),
                        state=np.full(360, m.BeamState.FREE, np.uint8), near=np.zeros(360, np.float32))
    adv, rot, _ = wander_command(angles, clearance(free, unknown_clearance=400.0), **kw)
    assert adv > 0 and abs(rot) < 0.01  # all open: straight ahead, not circling
    with pytest.raises(ValueError):
        clearance(m.TLaserData(angle=angles, dist=walls[:10], state=np.zeros(360, np.uint8), near=walls),
                  unknown_clearance=400.0)
    # free beams seen only from 1400 mm on (the cameras' blind zone): as far as unknown space, no farther
    blind = m.TLaserData(angle=angles, dist=np.full(360, 4000.0, np.float32),
                         state=np.full(360, m.BeamState.FREE, np.uint8), near=np.full(360, 1400.0, np.float32))
    assert np.all(clearance(blind, unknown_clearance=400.0) == 400.0)
    assert wander_command(angles, clearance(blind, unknown_clearance=400.0), **kw)[0] == 0.0
