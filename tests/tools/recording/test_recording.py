"""Recordings in MCAP with real processes over Zenoh: rc-record beside a replay camera (closed by Ctrl-C:
a complete, indexed file; killed: the complete chunks recovered), every message's IDL schema, rc-play's
refusals, and every real RGBD set of ../shared/data/rgbd through rc-import-rgbd -> rc-play -> laserrgbd
-> a scan."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from helpers import LOADED_S, client_session, free_port, shared, start_component, stop_processes, wait_for
from rclaser.components.runtime.proxies import CommonBehaviorPrx, LaserPrx
from rclaser.interfaces import codec
from rclaser.interfaces import messages as m
from rclaser.interfaces.idl import idl_text, type_name
from rclaser.tools.bus import discover, remote
from rclaser.tools.recording.mcaplog import Recording, read_messages, summary

FIVE = "../shared/data/rgbd/pcl_single_frames"


def tool(module: str, *args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", f"rclaser.tools.recording.{module}", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def replay_camera(tmp_path: Path, ep: str, *, name: str = "camera-front", node: str = "rgbd",
                  listen: bool = True) -> subprocess.Popen:
    folder = shared("data", "rgbd", "pcl_single_frames")
    conf = tmp_path / f"{name}.conf"
    conf.write_text(f"Name = {name}\nCameraID = {node}\nFrames = {folder}/five_people_depth.png\n"
                    f"Intrinsics = {folder}/intrinsics.json#five_people\nPeriod = 33\n"
                    f"Zenoh.{'Listen' if listen else 'Connect'} = {ep}\nZenoh.Scouting = false\n")
    return start_component("rclaser.components.camerargbd_replay", conf, log=tmp_path / f"{name}.log")


def wait_recording(rec: subprocess.Popen) -> None:
    """Until rc-record says it records (its first line on stderr: it has subscribed), LOADED_S at most."""
    first: list[str] = []
    reader = threading.Thread(target=lambda: first.append(rec.stderr.readline()), daemon=True)
    reader.start()
    reader.join(LOADED_S)
    assert first and first[0].startswith("rc-record: recording"), first


def wait_alive(port: int, component: str) -> None:
    """Until ``component`` is alive on the bus at ``port`` (its liveliness token), LOADED_S at most."""
    session = client_session(port)
    try:
        assert wait_for(lambda: any(p.component == component for p in discover(session, timeout_s=0.5)),
                        timeout=LOADED_S, step=0.2), f"{component} is not alive"
    finally:
        session.close()


def recorded(path: Path, key: str) -> int:
    """How many ``key`` messages the complete chunks of ``path`` hold so far (rc-record still writing it)."""
    return sum(info.key == key for info, _ in read_messages(path))


def test_every_message_has_an_idl_schema():
    for cls in m.ALL_MESSAGES:
        text = idl_text(cls)
        module, name = cls.WIRE_NAME.split("/")
        assert f"module {module} {{\n  struct {name} {{" in text
        assert text.rindex(f"struct {name} ") > max((text.find(f"struct {n} ") for n in ("THeader",)), default=-1) \
            or name == "THeader"
    assert type_name(m.TLaserData) == "RoboCompLaser::TLaserData"
    assert "RoboCompCommon::THeader header;" in idl_text(m.TLaserData)


@pytest.mark.slow
def test_record_closes_a_complete_file_and_a_killed_one_is_recovered(tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    cam = replay_camera(tmp_path, ep)
    procs = [cam]
    key = "rc/camera-front/CameraRGBDSimple/pushDepth"
    try:
        out = tmp_path / "run.mcap"
        rec = tool("record", str(out), "--connect", ep, "--no-scouting", "--json")
        procs.append(rec)
        wait_recording(rec)
        assert wait_for(lambda: recorded(out, key) >= 30, timeout=LOADED_S, step=0.5), \
            (tmp_path / "camera-front.log").read_text()[-2000:]
        rec.send_signal(signal.SIGINT)
        stdout, stderr = rec.communicate(timeout=LOADED_S)
        assert rec.returncode == 0, stderr
        said = json.loads(stdout)
        assert said["channels"][key] >= 30 and said["dropped"] == 0
        s = summary(out)
        ch = next(c for c in s["channels"] if c["key"] == key)
        assert ch["type"] == f"{m.TDepth.WIRE_NAME}@{m.TDepth.WIRE_VERSION}" and ch["node"] == "rgbd"
        with open(out, "rb") as f:
            reader = make_reader(f)
            schemas = reader.get_summary().schemas
            assert any(sc.encoding == "omgidl" and b"struct TDepth" in sc.data for sc in schemas.values())
        n = 0
        for info, msg in read_messages(out):
            if info.key == key:
                depth = codec.decode(msg.data, info.wire.encode(), m.TDepth)
                assert msg.publish_time == depth.header.stampNs and msg.log_time >= depth.header.stampNs - 5e8
                n += 1
        assert n == said["channels"][key]

        killed = tmp_path / "killed.mcap"
        rec2 = tool("record", str(killed), "--connect", ep, "--no-scouting", "--compression", "none")
        procs.append(rec2)
        wait_recording(rec2)
        assert wait_for(lambda: recorded(killed, key) >= 6, timeout=LOADED_S, step=0.5)
        rec2.kill()
        rec2.wait(LOADED_S)
        found = Recording()
        frames = [msg for info, msg in read_messages(killed, recording=found) if info.key == key]
        assert not found.complete and found.problem
        assert len(frames) >= 6  # a 4 MB chunk holds 6 frames of 614 kB: the complete ones are there
        for msg in frames:
            codec.decode(msg.data, codec.envelope(m.TDepth), m.TDepth)
    finally:
        stop_processes(procs, timeout=LOADED_S)


@pytest.mark.slow
def test_play_refuses_beside_a_live_namesake_and_any_base(tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "five.mcap"
    done = subprocess.run([sys.executable, "-m", "rclaser.tools.recording.import_rgbd", str(shared("data", "rgbd",
                           "pcl_single_frames")), str(out), "--id", "rgbd", "--intrinsics-key", "five_people",
                           "--component", "camera-front"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    cam = replay_camera(tmp_path, ep)
    try:
        wait_alive(port, "camera-front")
        play = subprocess.run([sys.executable, "-m", "rclaser.tools.recording.play", str(out), "--connect", ep,
                               "--no-scouting"], capture_output=True, text=True, timeout=60)
        assert play.returncode == 2 and "camera-front is alive on this bus" in play.stderr
    finally:
        stop_processes([cam], timeout=LOADED_S)
    sim_conf = tmp_path / "simulator.conf"
    (tmp_path / "robot.xml").write_text('<innerModel><transform id="world"><differentialrobot id="robot"/>'
                                        '</transform></innerModel>')
    sim_conf.write_text(f"Name = simulator\nWorld = arena5x5\nInnerModelPath = robot.xml\nZenoh.Listen = {ep}\n"
                        "Zenoh.Scouting = false\n")
    sim = start_component("rclaser.components.simulator", sim_conf, log=tmp_path / "simulator.log")
    try:
        wait_alive(port, "simulator")
        play = subprocess.run([sys.executable, "-m", "rclaser.tools.recording.play", str(out), "--connect", ep,
                               "--no-scouting"], capture_output=True, text=True, timeout=60)
        assert play.returncode == 2 and "a base is alive on this bus" in play.stderr, play.stderr
    finally:
        stop_processes([sim], timeout=LOADED_S)


#: every real set with intrinsics: (folder, --intrinsics-key)
SETS = [("mrpt_openni2_bookshelf", None), ("nyu_v2_diningroom_slambook", None), ("pcl_grabber_seq_floor", None),
        ("pcl_pairwise_office_seq", None), ("tum_fr2_desk_slambook", None), ("pcl_single_frames", "five_people"),
        ("pcl_single_frames", "office1"), ("pcl_single_frames", "person"), ("open3d_single_frames", "TUM_depth")]


@pytest.mark.slow
def test_every_real_set_imports_plays_and_fuses(tmp_path):
    """Each set imported as its own camera (node camK, 1 m up, looking ahead 20 degrees down), all played
    together, fused by one laserrgbd: every camera's frames are accepted and the scan has hits."""
    root = shared("data", "rgbd")
    files, nodes = [], []
    for k, (folder, key) in enumerate(SETS):
        out = tmp_path / f"set{k}.mcap"
        args = [str(root / folder), str(out), "--id", f"cam{k}"] + (["--intrinsics-key", key] if key else [])
        done = subprocess.run([sys.executable, "-m", "rclaser.tools.recording.import_rgbd", *args], capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, (folder, key, done.stderr)
        assert summary(out)["messages"] >= 1
        files.append(str(out))
        nodes.append(f'<transform id="cam{k}_pose" ty="1000" ry="{k * 0.7:.3f}"><transform id="cam{k}_tilt" rx="0.35">'
                     f'<rgbd id="cam{k}" width="640" height="480" focal="525" /></transform></transform>')
    (tmp_path / "robot.xml").write_text('<innerModel><transform id="world"><differentialrobot id="robot">'
                                        + "".join(nodes) + "</differentialrobot></transform></innerModel>")
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    conf = tmp_path / "laserrgbd.conf"
    conf.write_text(f"InnerModelPath = robot.xml\nLaserBaseID = robot\nMinRange = 300\nMaxRange = 4000\n"
                    f"RGBDProxies = auto\nMaxFrameAge = 1000\nZenoh.Listen = {ep}\nZenoh.Scouting = false\n")
    laser = start_component("rclaser.components.laserrgbd", conf, log=tmp_path / "laserrgbd.log")
    play = None
    session = None
    try:
        time.sleep(2.0)
        play = tool("play", *files, "--loop", "--connect", ep, "--no-scouting")
        session = client_session(port)
        behaviour = remote(session, CommonBehaviorPrx, "laserrgbd", timeout_s=3.0)

        def counts() -> dict[str, int]:
            try:
                return behaviour.getState().counters()
            except Exception:  # noqa: BLE001 - not up yet
                return {}

        def all_fused() -> bool:
            c = counts()
            return all(c.get(f"camera/cam{k}/frames", (0, 0))[0] > 0 for k in range(len(SETS)))

        assert wait_for(all_fused, timeout=LOADED_S), (counts(), (tmp_path / "laserrgbd.log").read_text()[-2000:])
        scan = remote(session, LaserPrx, "laserrgbd", timeout_s=3.0).getLaserData()
        state = np.asarray(scan.state)
        assert (state == m.BeamState.HIT).sum() > 20 and (state != m.BeamState.UNKNOWN).sum() > 300  # seen all round
    finally:
        if session is not None:
            session.close()
        stop_processes([p for p in (play, laser) if p is not None], timeout=LOADED_S)


@pytest.mark.slow
def test_foxglove_channels_read_back_in_rep103(tmp_path):
    """rc-record --foxglove beside a replay camera and the test's own scan and odometry: Foxglove's
    LaserScan (REP-103 angles, hit = range, free to the scan's range = +inf, unknown and short free = NaN),
    RawImage (16UC1 mm) and FrameTransform (odom -> robot, x forward, y left, yaw counter-clockwise)."""
    decoder = pytest.importorskip("mcap_protobuf.decoder", reason="mcap-protobuf-support is absent (pip: .[dev])")
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    procs = [replay_camera(tmp_path, ep)]
    session = None
    try:
        out = tmp_path / "fox.mcap"
        rec = tool("record", str(out), "--connect", ep, "--no-scouting", "--foxglove")
        procs.append(rec)
        wait_recording(rec)
        session = client_session(port)
        angle = np.array([-0.5, 0.0, 0.5, 1.0], np.float32)  # RoboComp: clockwise positive
        dist = np.array([1200.0, 4000.0, 900.0, 4000.0], np.float32)
        state = np.array([m.BeamState.HIT, m.BeamState.FREE, m.BeamState.FREE, m.BeamState.UNKNOWN], np.uint8)
        scan = m.TLaserData(header=m.THeader(stampNs=time.time_ns(), nodeId="robot"), angle=angle, dist=dist,
                            state=state, near=dist.copy())
        base = m.TBaseState(header=m.THeader(stampNs=time.time_ns(), nodeId="robot"), x=1000.0, z=2000.0,
                            alpha=0.5)
        sent = {key: codec.encode(msg) for msg, key in ((scan, "rc/laserrgbd/Laser/pushLaserData"),
                                                        (base, "rc/base/DifferentialRobot/pushBaseState"))}

        def all_recorded() -> bool:  # put until the recorder has both and a frame (its link may not be up yet)
            for key, (payload, att) in sent.items():
                session.put(key, payload, attachment=att)
            return all(recorded(out, key) for key in (*sent, "rc/camera-front/CameraRGBDSimple/pushDepth"))

        assert wait_for(all_recorded, timeout=LOADED_S, step=0.3)
        rec.send_signal(signal.SIGINT)
        assert rec.wait(LOADED_S) == 0
        got: dict[str, object] = {}
        with open(out, "rb") as f:
            for _schema, channel, _msg, proto in make_reader(f, decoder_factories=[decoder.DecoderFactory()]) \
                    .iter_decoded_messages(topics=["/foxglove/laserrgbd/scan", "/foxglove/camera-front/depth",
                                                   "/foxglove/base/pose"]):
                got[channel.topic] = proto
        s = got["/foxglove/laserrgbd/scan"]
        assert s.start_angle == pytest.approx(-1.0) and s.end_angle == pytest.approx(0.5)
        r = list(s.ranges)  # ascending REP-103 angle: -1.0 (unknown), -0.5 (short free), 0 (free), 0.5 (hit)
        assert np.isnan(r[0]) and np.isnan(r[1]) and r[2] == np.inf and r[3] == pytest.approx(1.2)
        d = got["/foxglove/camera-front/depth"]
        assert (d.width, d.height, d.encoding, d.step, len(d.data)) == (640, 480, "16UC1", 1280, 640 * 480 * 2)
        p = got["/foxglove/base/pose"]
        assert (p.parent_frame_id, p.child_frame_id) == ("odom", "robot")
        assert (p.translation.x, p.translation.y) == pytest.approx((2.0, -1.0))
        assert 2 * np.arctan2(p.rotation.z, p.rotation.w) == pytest.approx(-0.5)
    finally:
        if session is not None:
            session.close()
        stop_processes(procs, timeout=LOADED_S)
