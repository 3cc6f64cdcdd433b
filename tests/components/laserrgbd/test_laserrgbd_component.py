"""laserrgbd as a real process on loopback, fed by real camerargbd-replay processes.

Frames are rendered analytically (tests/synthetic_scenes.py) for three cameras of an
InnerModel, written as 16-bit PNGs and replayed; the published scan is held against the
independent reference (tests/fusion_reference.py).
"""

from __future__ import annotations

import math
import signal
import time

import cv2
import numpy as np
import pytest
import zenoh

from fusion_reference import assert_scans_match, reference_scan
from helpers import LOADED_S, client_session, free_port, start_component, stop_processes, wait_for
from innermodel import InnerModel
from rclaser.components.runtime import ProxyUnavailable
from rclaser.components.runtime.proxies import CommonBehaviorPrx, LaserPrx, LocalMapPrx
from rclaser.components.runtime.zenoh_runtime import remote
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from synthetic_scenes import Box, Scene, person, render_depth

W, H, F = 160, 120, 130.0
SCAN = dict(laser_size=180, fov=2 * math.pi, min_range=300.0, max_range=4000.0, min_height=100.0,
            max_height=1800.0, min_height_neg=-100.0)
CAMERAS = {"rgbd_front": (0.0, 150.0, 0.0), "rgbd_right": (129.9, -75.0, 2.0943951),
           "rgbd_left": (-129.9, -75.0, -2.0943951)}

XML = """<innerModel>
  <transform id="world">
    <differentialrobot id="robot">
{cams}
      <transform id="laser_pose" tz="200" ty="300"><laser id="laser" measures="361" max="80000" /></transform>
    </differentialrobot>
  </transform>
</innerModel>
"""
CAM = """      <transform id="{id}_pose" tx="{tx}" ty="900" tz="{tz}" ry="{ry}">
        <transform id="{id}_tilt" rx="0.15"><rgbd id="{id}" width="{w}" height="{h}" focal="{f}" /></transform>
      </transform>"""

SCENE = Scene(boxes=[Box(-400, 400, 0, 900, 1500, 1900)], cylinders=[person(1800, -1200), person(-2000, 500)])


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The InnerModel, one rendered PNG per camera, and the reference scan of all three."""
    root = tmp_path_factory.mktemp("laserrgbd")
    cams = "\n".join(CAM.format(id=k, tx=tx, tz=tz, ry=ry, w=W, h=H, f=F) for k, (tx, tz, ry) in CAMERAS.items())
    (root / "robot.xml").write_text(XML.format(cams=cams))
    im = InnerModel.load(root / "robot.xml")
    frames = {}
    for cam in CAMERAS:
        T = im.transformation_matrix("robot", cam)
        depth = render_depth(SCENE, T_base_cam=T, width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2)
        cv2.imwrite(str(root / f"{cam}.png"), depth)
        frames[cam] = dict(depth=depth, depth_factor=1.0, fx=F, fy=F, cx=W / 2, cy=H / 2, T_base_cam=T)
    return root, frames


class Bus:
    """laserrgbd listening on a loopback port; components and a client session connect to it."""

    def __init__(self, root, tmp_path) -> None:
        self.root, self.tmp, self.port = root, tmp_path, free_port()
        self.procs: dict[str, object] = {}
        self.session = client_session(self.port)
        self.scans: list[tuple[float, m.TLaserData]] = []

    def zenoh(self, *, listen: bool) -> str:
        ep = f"tcp/127.0.0.1:{self.port}"
        return (f"Zenoh.Listen = {ep}\n" if listen else f"Zenoh.Connect = {ep}\n") + "Zenoh.Scouting = false\n"

    def start(self, name: str, module: str, text: str, *, listen: bool = False):
        conf = self.tmp / f"{name}.conf"
        conf.write_text(f"Name = {name}\n{text}{self.zenoh(listen=listen)}")
        self.procs[name] = start_component(module, conf, log=self.tmp / f"{name}.log")
        return self.procs[name]

    def camera(self, name: str, node: str, *, frame: str | None = None, period: int = 50):
        frame = frame or str(self.root / f"{node}.png")
        return self.start(name, "rclaser.components.camerargbd_replay",
                          f"CameraID = {node}\nFrames = {frame}\nFocal = {F}\nPeriod = {period}\n")

    def laserrgbd(self, name: str = "vlaser", extra: str = "", *, listen: bool = True):
        keys_ = "".join(f"{k} = {v}\n" for k, v in {
            "InnerModelPath": self.root / "robot.xml", "LaserBaseID": "robot", "LaserSize": SCAN["laser_size"],
            "MinRange": SCAN["min_range"], "MaxRange": SCAN["max_range"], "MinHeight": SCAN["min_height"],
            "MaxHeight": SCAN["max_height"], "MinHeightNeg": SCAN["min_height_neg"], "MaxFrameAge": 300}.items())
        return self.start(name, "rclaser.components.laserrgbd", keys_ + extra, listen=listen)

    def listen(self, name: str = "vlaser") -> None:
        def on(sample):
            self.scans.append((time.monotonic(), codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(),
                                                              m.TLaserData)))
        self.session.declare_subscriber(keys.member_key(name, "Laser", "pushLaserData"), on)

    def latest(self) -> m.TLaserData | None:
        return self.scans[-1][1] if self.scans else None

    def state(self, name: str = "vlaser") -> m.TComponentState:
        return remote(self.session, CommonBehaviorPrx, name, timeout_s=3).getState()

    def counter(self, counter: str, name: str = "vlaser") -> int:
        """A counter of getState, 0 while the component is not up yet."""
        try:
            return self.state(name).counters().get(counter, (0, 0.0))[0]
        except ProxyUnavailable:
            return 0

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def close(self) -> None:
        stop_processes(self.procs.values())
        self.session.close()


@pytest.fixture()
def bus(world, tmp_path):
    b = Bus(world[0], tmp_path)
    yield b
    b.close()


def reference(frames: dict, cams) -> object:
    return reference_scan([frames[c] for c in cams], **SCAN)


def matches(scan: m.TLaserData | None, ref) -> bool:
    if scan is None:
        return False
    try:
        assert_scans_match(ref, (scan.dist, scan.state))
        return True
    except AssertionError:
        return False


@pytest.mark.slow
def test_static_and_discovered_cameras_are_fused_exactly(bus, world):
    _, frames = world
    bus.laserrgbd(extra="RGBDNumber = 1\nRGBDProxy1 = cam_front\nRGBDID1 = rgbd_front\nRGBDProxies = auto\n")
    bus.listen()
    bus.camera("cam_front", "rgbd_front")
    ref1 = reference(frames, ["rgbd_front"])
    assert wait_for(lambda: matches(bus.latest(), ref1), timeout=LOADED_S), bus.log("vlaser")
    # cameras started after laserrgbd are discovered and fused, without a restart
    bus.camera("cam_right", "rgbd_right")
    bus.camera("cam_left", "rgbd_left")
    ref3 = reference(frames, list(CAMERAS))
    assert wait_for(lambda: matches(bus.latest(), ref3), timeout=LOADED_S), bus.log("vlaser")
    scan = bus.latest()
    assert_scans_match(ref3, (scan.dist, scan.state))
    assert scan.header.nodeId == "robot" and scan.header.stampNs > 0
    # the box straight ahead is a hit at its near face, about 1500 mm
    ahead = np.argmin(np.abs(scan.angle))
    assert scan.state[ahead] == m.BeamState.HIT and 1490 < scan.dist[ahead] < 1560
    laser = remote(bus.session, LaserPrx, "vlaser", timeout_s=3)
    conf = laser.getLaserConfData()
    assert conf.maxMeasures == 180 and conf.maxDegrees == 360 and conf.maxRange == 4000 and conf.minRange == 300
    assert conf.angleRes == pytest.approx(2 * math.pi / 180) and conf.angleIni == pytest.approx(scan.angle[0])
    assert len(laser.getLaserAndBStateData().laserData.dist) == 180
    gauges = bus.state().gauge_values()
    assert gauges["camera/rgbd_front/fresh"] == 1.0 and "scan/latency_ms_p99" in gauges
    assert "fusing discovered camera cam_right (node rgbd_right)" in bus.log("vlaser")


@pytest.mark.slow
def test_camera_with_a_node_not_in_the_innermodel_is_ignored(bus, world):
    bus.laserrgbd(extra="RGBDProxies = auto\n")
    bus.listen()
    bus.camera("cam_front", "rgbd_front")
    bus.camera("cam_stranger", "rgbd_nowhere", frame=str(world[0] / "rgbd_right.png"))
    assert wait_for(lambda: "camera cam_stranger ignored" in bus.log("vlaser"), timeout=LOADED_S), bus.log("vlaser")
    assert wait_for(lambda: matches(bus.latest(), reference(world[1], ["rgbd_front"])), timeout=LOADED_S)
    assert bus.state().counters()["ignored/camera-node"][0] == 1


@pytest.mark.slow
def test_a_killed_cameras_beams_are_remembered_or_invaded_never_free_beyond_what_was_seen_and_it_comes_back(bus,
                                                                                                          world):
    """The front camera is killed: within MaxFrameAge its hits are the local map's (REMEMBERED, where they were: no
    odometry, the robot stands), what it saw free is no longer observed and is invaded from the unknown at
    MaxObstacleSpeed (a beam stays FREE only up to where it was seen, and not for long); it comes back exactly."""
    _, frames = world
    bus.laserrgbd(extra="RGBDProxies = auto\nPeriod = 50\n")
    bus.listen()
    bus.camera("cam_front", "rgbd_front")
    bus.camera("cam_right", "rgbd_right")
    both = reference(frames, ["rgbd_front", "rgbd_right"])
    assert wait_for(lambda: matches(bus.latest(), both), timeout=LOADED_S), bus.log("vlaser")
    only_right = reference(frames, ["rgbd_right"])
    front_only = (np.asarray(both.state) != m.BeamState.UNKNOWN) & (np.asarray(only_right.state) == m.BeamState.UNKNOWN)
    hits = front_only & (np.asarray(both.state) == m.BeamState.HIT)
    assert front_only.sum() > 10 and hits.sum() > 3
    before = bus.latest()
    killed = time.monotonic()
    bus.procs["cam_front"].send_signal(signal.SIGKILL)

    def remembered() -> bool:
        t, s = bus.scans[-1]
        return t > killed + 0.35 and bool(np.all(s.state[hits] == m.BeamState.REMEMBERED))

    assert wait_for(remembered, timeout=LOADED_S), [np.bincount(s.state[hits], minlength=4) for _, s in bus.scans[-5:]]
    first = next(t for t, s in bus.scans if t > killed and np.all(s.state[hits] == m.BeamState.REMEMBERED))
    assert first - killed < 0.3 + 0.2  # MaxFrameAge 300 ms (+ the 50 ms period and slack)
    s = bus.latest()
    np.testing.assert_allclose(s.dist[hits], np.asarray(both.dist)[hits], atol=60)  # a cell
    time.sleep(3.0)  # 6 m at 2 m/s: whatever the camera saw free is invaded by now
    for t, s in bus.scans:
        if t > killed:  # never free further than it was seen, never a hit further than it was (the right camera
            # may mark a cell these beams cross: a hit there, nearer)
            free = front_only & (s.state == m.BeamState.FREE)
            assert np.all(s.dist[free] <= np.asarray(before.dist)[free] + 1.0)
            hit = front_only & (s.state == m.BeamState.HIT)
            assert np.all(s.dist[hit] <= np.asarray(before.dist)[hit] + 60.0)
    s = bus.latest()
    assert not np.any(s.state[front_only] == m.BeamState.FREE), np.flatnonzero(s.state[front_only] == 1)
    assert np.all(s.state[hits] == m.BeamState.REMEMBERED)  # static: kept, however long it is unseen
    bus.camera("cam_front", "rgbd_front")
    assert wait_for(lambda: matches(bus.latest(), both), timeout=LOADED_S)
    assert "no DifferentialRobotProxy: the robot is taken as standing still" in bus.log("vlaser")


@pytest.mark.slow
def test_wrong_size_frames_and_truncated_messages_are_dropped_and_counted(bus, world, tmp_path):
    big = np.full((H * 2, W * 2), 1000, np.uint16)
    cv2.imwrite(str(tmp_path / "big.png"), big)
    bus.laserrgbd(extra="RGBDNumber = 2\nRGBDProxy1 = cam_front\nRGBDID1 = rgbd_front\n"
                        "RGBDProxy2 = cam_big\nRGBDID2 = rgbd_left\n")
    bus.listen()
    bus.camera("cam_front", "rgbd_front")
    bus.camera("cam_big", "rgbd_left", frame=str(tmp_path / "big.png"))
    ref = reference(world[1], ["rgbd_front"])
    assert wait_for(lambda: matches(bus.latest(), ref), timeout=LOADED_S), bus.log("vlaser")
    # twice the node's size in each direction: larger than a frame of the node can be, refused before decoding
    assert wait_for(lambda: bus.counter("dropped/size/cam_big/CameraRGBDSimple/pushDepth") >= 3, timeout=LOADED_S)
    key = keys.member_key("cam_front", "CameraRGBDSimple", "pushDepth")
    payload, att = codec.encode(m.TDepth.from_array(np.zeros((H, W), np.uint16)))
    for _ in range(3):
        bus.session.put(key, payload[:-7], attachment=att, congestion_control=zenoh.CongestionControl.BLOCK)
    assert wait_for(lambda: bus.counter("dropped/decode/cam_front/CameraRGBDSimple/pushDepth") == 3, timeout=LOADED_S)
    assert matches(bus.latest(), ref)  # the scan is unaffected
    assert bus.procs["vlaser"].poll() is None


@pytest.mark.slow
def test_all_zero_depth_gives_unknown_never_free(bus, world, tmp_path):
    cv2.imwrite(str(tmp_path / "zero.png"), np.zeros((H, W), np.uint16))
    bus.laserrgbd(extra="RGBDProxies = auto\n")
    bus.listen()
    bus.camera("cam_zero", "rgbd_front", frame=str(tmp_path / "zero.png"))
    assert wait_for(lambda: bus.counter("camera/rgbd_front/frames") >= 3, timeout=LOADED_S)
    n = len(bus.scans)
    assert wait_for(lambda: len(bus.scans) > n + 2, timeout=LOADED_S)  # scans made from those frames
    scan = bus.latest()
    assert np.all(scan.state == m.BeamState.UNKNOWN) and np.all(scan.dist == 4000)


@pytest.mark.slow
def test_hierarchical_fusion_gives_the_same_hits(bus, world):
    _, frames = world
    # a sub-fuser of two cameras feeds the main one as a laser in the same base frame and beams
    bus.laserrgbd(extra="RGBDNumber = 1\nRGBDProxy1 = cam_left\nRGBDID1 = rgbd_left\n"
                        "LaserProxy1 = sub\nLaserID1 = robot\n")
    bus.laserrgbd("sub", extra="RGBDNumber = 2\nRGBDProxy1 = cam_front\nRGBDID1 = rgbd_front\n"
                               "RGBDProxy2 = cam_right\nRGBDID2 = rgbd_right\n", listen=False)
    bus.listen()
    for name, node in (("cam_front", "rgbd_front"), ("cam_right", "rgbd_right"), ("cam_left", "rgbd_left")):
        bus.camera(name, node)
    ref = reference(frames, list(CAMERAS))
    hits = np.asarray(ref.state) == m.BeamState.HIT
    assert hits.sum() > 20

    def same_hits() -> bool:
        s = bus.latest()
        return s is not None and np.all(s.state[hits] == m.BeamState.HIT) and \
            np.allclose(s.dist[hits], np.asarray(ref.dist)[hits], atol=1.0)

    assert wait_for(same_hits, timeout=LOADED_S), bus.log("vlaser") + bus.log("sub")
    s = bus.latest()
    # beyond the reference's, a hit only where the local map's 50 mm cells, coarser than a beam near the robot, put
    # an obstacle a sensor marks now on the beam beside one (beams_kernel.merge_beams: erring on the near side)
    extra = np.flatnonzero((np.asarray(s.state) == m.BeamState.HIT) & ~hits)
    beside = np.flatnonzero(hits)
    n = len(hits)
    assert all(min(min(abs(int(b) - int(h)), n - abs(int(b) - int(h))) for h in beside) <= 2 for b in extra), \
        (extra.tolist(), beside.tolist())


@pytest.mark.slow
def test_overlay_shows_each_pixel_class(bus, world):
    bus.laserrgbd(extra="RGBDProxies = auto\nOverlayRate = 5\n")
    images: list[m.TImage] = []
    times: list[float] = []

    def on(sample) -> None:  # the sender's publication time (the sample's Zenoh timestamp): arrivals can bunch
        times.append(sample.timestamp.get_time_as_ntp64().as_nanos() / 1e9)
        images.append(codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(), m.TImage))

    bus.session.declare_subscriber(keys.member_key("vlaser", "LaserRGBDDiagnostics", "pushOverlay"), on)
    bus.camera("cam_front", "rgbd_front")  # 20 frames/s
    assert wait_for(lambda: len(images) >= 4, timeout=LOADED_S), bus.log("vlaser")
    img = images[-1]
    assert img.header.nodeId == "rgbd_front" and (img.width, img.height) == (W, H)
    colours = {tuple(c) for c in img.array().reshape(-1, 3)}
    assert (0, 0, 255) in colours and (0, 160, 0) in colours  # obstacles (the box) and floor
    assert min(np.diff(times)) > 0.15  # at most OverlayRate (5) per second, not one per frame


@pytest.mark.slow
def test_odometry_stream_feeds_get_laser_and_bstate(bus, world):
    bus.laserrgbd(extra="RGBDProxies = auto\nDifferentialRobotProxy = base\nMotionCompensation = true\n")
    bus.listen()
    bus.camera("cam_front", "rgbd_front")
    assert wait_for(lambda: bus.latest() is not None, timeout=LOADED_S), bus.log("vlaser")
    pub = bus.session.declare_publisher(keys.member_key("base", "GenericBase", "pushBaseState"))
    laser = remote(bus.session, LaserPrx, "vlaser", timeout_s=3)

    def state_seen() -> bool:
        st = m.TBaseState(header=m.THeader(stampNs=time.time_ns(), nodeId="robot"), x=120.0, z=-40.0, alpha=0.25,
                          advVz=200.0, rotV=0.1, isMoving=True)
        payload, attachment = codec.encode(st)
        pub.put(payload, attachment=attachment)
        b = laser.getLaserAndBStateData().bState
        return b.isMoving and (b.x, b.z) == (120.0, -40.0) and abs(b.alpha - 0.25) < 1e-6

    assert wait_for(state_seen, timeout=LOADED_S)
    # a standing robot (constant pose): compensation changes nothing, the scan is still exact
    assert wait_for(lambda: matches(bus.latest(), reference(world[1], ["rgbd_front"])), timeout=LOADED_S)


@pytest.mark.slow
def test_the_local_map_round_trip_pushed_and_asked(bus, world):
    """laserrgbd's LocalMap over the bus: pushLocalMap at LocalMapRate (5 a second) and getLocalMap, decoded with
    the codec: the columns where the scene's box stands occupied (its top 900 mm), the floor seen in front of it
    free for as long as anyone can tell (the camera sees it now), the robot's odometry pose (none: the origin), the
    grid's geometry as configured. A wall behind the box answers the rays that pass over it: a column is free only
    when every slice up to the robot's height is seen through to a return (a ray into the void proves nothing)."""
    root, frames = world
    wall = Scene(boxes=[*SCENE.boxes, Box(-3000, 3000, 0, 2500, 3000, 3100)], cylinders=SCENE.cylinders)
    f = frames["rgbd_front"]
    depth = render_depth(wall, T_base_cam=f["T_base_cam"], width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2)
    cv2.imwrite(str(bus.tmp / "front-wall.png"), depth)
    bus.laserrgbd(extra="RGBDProxies = auto\nLocalMapSize = 6000\nLocalMapResolution = 50\n")
    bus.listen()
    maps: list[tuple[float, m.TLocalMap]] = []
    bus.session.declare_subscriber(keys.member_key("vlaser", "LocalMap", "pushLocalMap"), lambda sample: maps.append(
        (time.monotonic(), codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(), m.TLocalMap))))
    bus.camera("cam_front", "rgbd_front", frame=str(bus.tmp / "front-wall.png"))
    assert wait_for(lambda: len(maps) >= 8, timeout=LOADED_S), bus.log("vlaser")
    times = [t for t, _ in maps[-6:]]
    assert 0.1 < float(np.median(np.diff(times))) < 0.4  # about 5 a second
    asked = remote(bus.session, LocalMapPrx, "vlaser", timeout_s=3).getLocalMap()
    for lm in (maps[-1][1], asked):
        lm.validate()
        assert (lm.width, lm.height, lm.resolution) == (120, 120, 50.0)
        assert (lm.robotX, lm.robotZ, lm.robotAlpha) == (0.0, 0.0, 0.0) and lm.header.nodeId == "robot"
        assert lm.originX <= -2900 and lm.originX + 6000 >= 2900  # the robot near the map's centre
        state = np.asarray(lm.state).reshape(lm.height, lm.width)
        top = np.asarray(lm.top).reshape(lm.height, lm.width)
        free_for = np.asarray(lm.freeFor).reshape(lm.height, lm.width)

        def cell(x: float, z: float, lm: m.TLocalMap = lm) -> tuple[int, int]:
            return int((z - lm.originZ) // lm.resolution), int((x - lm.originX) // lm.resolution)

        face = cell(25.0, 1525.0)  # the box: x -400..400, z 1500..1900, 900 mm tall
        assert state[face] == m.localmap.OCCUPIED and 800 <= top[face] <= 1000, (state[face], top[face])
        floor = cell(900.0, 2000.0)  # the floor beside it, in the camera's view (the box hides all before it)
        assert state[floor] == m.localmap.FREE and free_for[floor] == 65535
        assert state[cell(25.0, 2200.0)] == m.localmap.UNKNOWN  # the box's shadow
        assert state[cell(25.0, -2000.0)] == m.localmap.UNKNOWN  # behind the robot: no camera there
