"""laserrgbd changed while it runs, as a real process on the bus: ``reloadConfig`` re-reads its InnerModel (a
calibration tool rewrote a camera pose), a broken model is refused and the old one keeps running, and the
scan's geometry (heights, ranges, LaserSize, FOV) is edited with ``setParameterList``.

A camera of this test process (frames rendered analytically, tests/synthetic_scenes.py, published on the
camera's key at 20 Hz) feeds laserrgbd; each scan is held against the independent float64 reference
(tests/fusion_reference.py) of the pose and the geometry laserrgbd should be using -- exactly, so without the local
map (``LocalMap = false``: its 50 mm cells put an obstacle on a beam that passes within a cell of it), but for the
test of the map itself. The process and its client: tests/support/laserrgbd_rig.py; every wait on it is
``rig.wait`` (a deadline of tens of seconds, done as soon as the event happens).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import zenoh

from fusion_reference import assert_scans_match, reference_scan
from innermodel import InnerModel
from laserrgbd_rig import LaserRGBDRig
from rclaser.components.runtime import RemoteError
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from synthetic_scenes import Box, Scene, render_depth

W, H, F = 160, 120, 130.0
#: one level camera 500 mm up at the robot's centre, looking ahead; its pose is node front_pose's
XML = f"""<innerModel><transform id="world"><differentialrobot id="robot">
<transform id="front_pose" ty="500"><rgbd id="rgbd_front" width="{W}" height="{H}" focal="{F}" /></transform>
</differentialrobot></transform></innerModel>
"""
#: a tall box ahead, a low box (250 mm) ahead right, a shelf (1000-1300 mm up) ahead left; mm, base frame
SCENE = Scene(boxes=[Box(-300, 300, 0, 1500, 2000, 2300), Box(300, 700, 0, 250, 1300, 1700),
                     Box(-700, -300, 1000, 1300, 1300, 1700)])
SPEC = dict(laser_size=180, fov=2 * math.pi, min_range=300.0, max_range=4000.0, min_height=100.0,
            max_height=1800.0, min_height_neg=-100.0)
KEYS = {"laser_size": "LaserSize", "fov": "FOV", "min_range": "MinRange", "max_range": "MaxRange",
        "min_height": "MinHeight", "max_height": "MaxHeight", "min_height_neg": "MinHeightNeg"}
BLOCK = zenoh.CongestionControl.BLOCK


class Rig(LaserRGBDRig):
    """laserrgbd listening on a port, its .conf and InnerModel in ``tmp``; this process's camera
    ``fake-front`` (configured as RGBDProxy1) sends the scene's frame, rendered from the camera's TRUE
    pose (the XML's at start), at 20 Hz."""

    def __init__(self, tmp, extra: str = "", *, xml: str = XML, local_map: bool = False) -> None:
        super().__init__(tmp, xml=xml, conf="LaserBaseID = robot\n"
                         + "".join(f"{KEYS[k]} = {v}\n" for k, v in SPEC.items())
                         + "RGBDNumber = 1\nRGBDProxy1 = fake-front\nRGBDID1 = rgbd_front\nMaxFrameAge = 500\n"
                         + f"LocalMap = {str(local_map).lower()}\n" + extra)
        self.T_true = InnerModel.load(self.xml).transformation_matrix("robot", "rgbd_front")
        self.depth = render_depth(SCENE, T_base_cam=self.T_true, width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2)
        self._stop = threading.Event()
        self._camera = threading.Thread(target=self._send_frames, daemon=True)
        self._camera.start()

    def _send_frames(self) -> None:
        key = keys.member_key("fake-front", "CameraRGBDSimple", "pushDepth")
        while not self._stop.wait(0.05):
            msg = m.TDepth.from_array(self.depth, depth_factor=1.0, focalx=F, focaly=F, cx=W / 2, cy=H / 2,
                                      header=m.THeader(stampNs=time.time_ns(), nodeId="rgbd_front"))
            payload, attachment = codec.encode(msg)
            self.session.put(key, payload, attachment=attachment, congestion_control=BLOCK)

    def reference(self, T: np.ndarray | None = None, **spec: float):
        """The scan laserrgbd must publish if it projects the camera's frame from pose T (4x4, base <- camera)
        with the geometry SPEC updated by ``spec``."""
        frame = dict(depth=self.depth, depth_factor=1.0, fx=F, fy=F, cx=W / 2, cy=H / 2,
                     T_base_cam=self.T_true if T is None else T)
        return reference_scan([frame], **{**SPEC, **spec})

    def close(self) -> None:
        self._stop.set()
        self._camera.join(2)
        super().close()


@pytest.fixture()
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


def matches(scan: m.TLaserData | None, ref) -> bool:
    if scan is None:
        return False
    try:
        assert_scans_match(ref, (scan.angle, scan.dist, scan.state))
        return True
    except AssertionError:
        return False


def assert_from_now_on(rig: Rig, ref, *, scans: int = 3) -> m.TLaserData:
    """The scan laserrgbd holds right after a call (its getLaserData) and every scan it publishes after it
    (``scans`` of them at least) match ``ref``; the first of them."""
    first = rig.laser.getLaserData()
    assert_scans_match(ref, (first.angle, first.dist, first.state))
    seq = first.header.seq
    rig.wait(lambda: sum(s.header.seq > seq for s in list(rig.scans)) >= scans, f"{scans} scans after the call")
    for s in [s for s in list(rig.scans) if s.header.seq > seq]:
        assert_scans_match(ref, (s.angle, s.dist, s.state))
    return first


def hit_angles(scan: m.TLaserData) -> np.ndarray:
    return np.asarray(scan.angle)[np.asarray(scan.state) == m.BeamState.HIT]


@pytest.mark.slow
def test_reload_config_rereads_the_innermodel_and_moves_the_hits_from_the_next_scan(rig):
    old = rig.reference()
    rig.wait(lambda: matches(rig.latest(), old), "the scan of the first pose")
    before = rig.laser.getLaserData()
    # the calibration tool rewrites the camera's pose: 100 mm further forward, turned 0.2 rad to the right (+X)
    im = InnerModel.load(rig.xml)
    im.update_transform("front_pose", tz=100.0, ry=0.2)
    im.save(rig.xml)
    T_new = InnerModel.load(rig.xml).transformation_matrix("robot", "rgbd_front")
    new = rig.reference(T_new)
    assert not matches(before, new)
    rig.behavior.reloadConfig()  # the .conf text did not change: the InnerModel is re-read all the same
    after = assert_from_now_on(rig, new)
    # the hits turned with the camera: 0.2 rad towards +X
    shift = np.mean(hit_angles(after)) - np.mean(hit_angles(before))
    assert shift == pytest.approx(0.2, abs=0.03), shift
    ahead = int(np.argmin(np.abs(np.asarray(after.angle) - 0.2)))  # the tall box, now seen 0.2 rad right
    assert after.state[ahead] == m.BeamState.HIT
    log = rig.log()
    assert "InnerModel" in log and "1 sensor pose(s) changed" in log, log
    assert "moved by (+0.0, +0.0, +100.0) mm, turned by 0.2000 rad" in log, log
    assert "front_pose.ry 0.0 -> 0.2" in log, log
    # a reload with nothing changed keeps the same poses, and says so
    rig.behavior.reloadConfig()
    rig.wait(lambda: "no sensor pose changed" in rig.log(), "'no sensor pose changed' logged")
    assert_from_now_on(rig, new)
    assert rig.proc.poll() is None


@pytest.mark.slow
def test_a_broken_innermodel_on_reload_is_refused_and_the_old_pose_keeps_running(rig):
    old = rig.reference()
    rig.wait(lambda: matches(rig.latest(), old), "the scan of the first pose")
    good = rig.xml.read_text()
    broken = {"not XML": (good[: len(good) // 2], "InnerModelPath"),
              "the configured camera's node is gone": (good.replace('id="rgbd_front"', 'id="rgbd_elsewhere"'),
                                                       "RGBDID1"),
              "a pose that is not a number": (good.replace('ty="500"', 'ty="five hundred"'), "InnerModelPath")}
    for what, (text, key) in broken.items():
        rig.xml.write_text(text)
        with pytest.raises(RemoteError) as err:
            rig.behavior.reloadConfig()
        message = str(err.value)  # the key to blame, the file and why
        assert key in message and "nothing changed" in message and "robot.xml" in message, (what, message)
        assert_from_now_on(rig, old)  # still publishing, from the old pose
        assert rig.proc.poll() is None, rig.log()
    # repaired (and the camera moved 200 mm to the left): the next reload takes it
    rig.xml.write_text(good.replace('ty="500"', 'ty="500" tx="-200"'))
    rig.behavior.reloadConfig()
    T_new = InnerModel.load(rig.xml).transformation_matrix("robot", "rgbd_front")
    assert_from_now_on(rig, rig.reference(T_new))
    assert "moved by (-200.0, +0.0, +0.0) mm, turned by 0.0000 rad" in rig.log()


@pytest.mark.slow
def test_set_parameter_list_edits_the_scan_geometry_and_refuses_impossible_values(rig):
    ref = rig.reference()
    rig.wait(lambda: matches(rig.latest(), ref), "the scan of the first geometry")
    hit, angle = np.asarray(ref.state) == m.BeamState.HIT, np.asarray(ref.angle)
    low, shelf = hit & (angle > 0.2), hit & (angle < -0.2)  # clear of the tall box ahead (|angle| < 0.15 rad)
    assert low.sum() >= 3 and shelf.sum() >= 3
    # the low box (250 mm) stops being an obstacle when MinHeight is above it: its top is floor now
    rig.behavior.setParameterList({"MinHeight": "300"})
    s = assert_from_now_on(rig, rig.reference(min_height=300.0))
    assert not np.any(s.state[low] == m.BeamState.HIT)
    # the shelf (1000-1300 mm up) stops being one when MaxHeight is below it
    rig.behavior.setParameterList({"MaxHeight": "900"})
    s = assert_from_now_on(rig, rig.reference(min_height=300.0, max_height=900.0))
    assert not np.any(s.state[shelf] == m.BeamState.HIT)
    assert s.state[int(np.argmin(np.abs(s.angle)))] == m.BeamState.HIT  # the tall box ahead still is
    # fewer beams: scans of the new size, and the laser's configuration says so
    rig.behavior.setParameterList({"LaserSize": "90"})
    spec = dict(min_height=300.0, max_height=900.0, laser_size=90)
    s = assert_from_now_on(rig, rig.reference(**spec))
    assert len(s.dist) == 90
    conf = rig.laser.getLaserConfData()
    assert conf.maxMeasures == 90 and conf.endRange == 89 and conf.angleRes == pytest.approx(2 * math.pi / 90)
    assert conf.angleIni == pytest.approx(s.angle[0])
    # a narrower FOV and a shorter range together
    rig.behavior.setParameterList({"FOV": "2.0", "MaxRange": "3000"})
    spec.update(fov=2.0, max_range=3000.0)
    s = assert_from_now_on(rig, rig.reference(**spec))
    conf = rig.laser.getLaserConfData()
    assert conf.maxDegrees == round(math.degrees(2.0)) and conf.maxRange == 3000
    # impossible values are refused, and nothing changes: not the parameters, not the scans
    before = rig.params()
    for bad, key in (({"MinHeight": "1000"}, "MinHeight"),  # above MaxHeight (900)
                     ({"LaserSize": "45", "MinRange": "3000"}, "MinRange"),  # one of two impossible: neither
                     ({"FOV": "7"}, "FOV"), ({"LaserSize": "0"}, "LaserSize")):
        with pytest.raises(RemoteError, match=key) as err:
            rig.behavior.setParameterList(bad)
        assert key == "LaserSize" or "nothing changed" in str(err.value), str(err.value)  # 0: below its minimum
        assert rig.params() == before, bad
        assert_from_now_on(rig, rig.reference(**spec), scans=2)
    assert rig.laser.getLaserConfData().maxMeasures == 90
    # the .conf edited and reloaded: its editable keys are applied, with the InnerModel re-read
    rig.conf.write_text(rig.conf_text.replace("LaserSize = 180", "LaserSize = 120"))
    rig.behavior.reloadConfig()
    s = assert_from_now_on(rig, rig.reference(laser_size=120))  # the .conf's other keys are back too
    assert len(s.dist) == 120 and rig.params()["MinHeight"] == "100.0"
    assert rig.proc.poll() is None


@pytest.mark.slow
def test_the_local_map_follows_a_new_geometry(tmp_path):
    """Fewer beams: the map is kept (the beams are drawn from it); a new height band (what is an obstacle changed)
    or a corrected camera pose: it starts afresh, and the log says why."""
    rig = Rig(tmp_path, local_map=True)
    try:
        hits = np.asarray(rig.reference().state) == m.BeamState.HIT  # (the map may add hits a cell off a beam)
        rig.wait(lambda: (s := rig.latest()) is not None and np.all(s.state[hits] == m.BeamState.HIT),
                 "every reference hit in the scan")

        def known() -> float:
            g = rig.behavior.getState().gauge_values()
            return g["map/free_columns"] + g["map/occupied_columns"]

        rig.wait(lambda: known() > 100, "100 columns of the map known")
        im = InnerModel.load(rig.xml)  # a calibration moved the camera: the map learnt with its old pose goes
        im.update_transform("front_pose", tx=30.0)
        im.save(rig.xml)
        rig.behavior.reloadConfig()
        assert "sensor pose(s) the reloaded InnerModel corrects" in rig.log(), rig.log()
        rig.T_true = InnerModel.load(rig.xml).transformation_matrix("robot", "rgbd_front")  # the frames' pose too
        rig.wait(lambda: known() > 100, "100 columns of the new map known")
        rig.behavior.setParameterList({"LaserSize": "72"})
        hits = np.asarray(rig.reference(laser_size=72).state) == m.BeamState.HIT
        s = rig.laser.getLaserData()
        assert len(s.dist) == 72 and np.all(s.state[hits] == m.BeamState.HIT)
        assert known() > 100 and rig.log().count("local map cleared") == 1  # the calibration's only
        rig.behavior.setParameterList({"MinHeight": "300"})  # what is an obstacle changed: reset, and said so
        assert "local map cleared" in rig.log() and "its height band" in rig.log(), rig.log()
        hits = np.asarray(rig.reference(laser_size=72, min_height=300.0).state) == m.BeamState.HIT
        s = rig.laser.getLaserData()
        assert len(s.dist) == 72 and np.all(s.state[hits] == m.BeamState.HIT)
        assert not np.any(s.state == m.BeamState.REMEMBERED)  # nothing of the old band is remembered
    finally:
        rig.close()


#: the camera on a pan joint (axis Y) of a JointMotor: robot -> pan -> cam_pose -> rgbd_front
PAN_XML = f"""<innerModel><transform id="world"><differentialrobot id="robot">
<joint id="pan" axis="y" min="-1.5" max="1.5" home="0"><transform id="front_pose" ty="500">
<rgbd id="rgbd_front" width="{W}" height="{H}" focal="{F}" /></transform></joint>
</differentialrobot></transform></innerModel>
"""


@pytest.mark.slow
def test_joint_following_keeps_working_on_the_reloaded_model(tmp_path):
    rig = Rig(tmp_path, "UpdateJoint = true\nJointMotorProxy = fake-motor\n", xml=PAN_XML)
    try:
        pub = rig.session.declare_publisher(keys.member_key("fake-motor", "JointMotor", "pushMotorStates"))

        def pan(angle: float) -> None:
            payload, attachment = codec.encode(m.TMotorStateMap(
                header=m.THeader(stampNs=time.time_ns()), names=["pan"], pos=np.array([angle], np.float32),
                vel=np.zeros(1, np.float32), isMoving=np.zeros(1, bool)))
            pub.put(payload, attachment=attachment)

        def pose(xml_model: InnerModel, angle: float) -> np.ndarray:
            xml_model.update_joint("pan", angle)
            return xml_model.transformation_matrix("robot", "rgbd_front")

        panned = rig.reference(pose(InnerModel.load(rig.xml), 0.3))

        def panned_seen() -> bool:
            pan(0.3)
            return matches(rig.latest(), panned)

        rig.wait(panned_seen, "the scan of the camera panned 0.3 rad", step=0.1)
        # calibrated: the camera 150 mm further forward on its mount; the joint stays where the motor put it
        im = InnerModel.load(rig.xml)
        im.update_transform("front_pose", tz=150.0)
        im.save(rig.xml)
        rig.behavior.reloadConfig()
        assert_from_now_on(rig, rig.reference(pose(InnerModel.load(rig.xml), float(np.float32(0.3)))))
        # the motor turns the pan joint of the reloaded model
        back = rig.reference(pose(InnerModel.load(rig.xml), -0.2))

        def back_seen() -> bool:
            pan(-0.2)
            return matches(rig.latest(), back)

        rig.wait(back_seen, "the scan of the camera panned back to -0.2 rad", step=0.1)
        # a model whose joints differ is refused while following them
        rig.xml.write_text(rig.xml.read_text().replace('id="pan"', 'id="tilt"'))
        with pytest.raises(RemoteError, match="joints changed"):
            rig.behavior.reloadConfig()
        assert_from_now_on(rig, back)
    finally:
        rig.close()
