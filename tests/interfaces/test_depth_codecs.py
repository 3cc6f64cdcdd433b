"""Depth between hosts: every lossless codec round-trips every real frame of ../shared/data/rgbd exactly,
a corrupt or oversized payload is refused before it can become a scan, and over real Zenoh a replayed
camera's RVL-compressed, decimated pushDepthRemote stream fuses in a laserrgbd on it (DepthStream =
pushDepthRemote) to the scan a laserrgbd on the full frames gives."""

from __future__ import annotations

import time

import numpy as np
import pytest

from helpers import client_session, free_port, shared, start_component, stop_processes, wait_for
from rclaser.components.lib.camera import PinholeCamera, decimate_depth, decimated
from rclaser.components.runtime.proxies import CommonBehaviorPrx, LaserPrx
from rclaser.interfaces import codec, depthcodec, keys
from rclaser.interfaces import messages as m
from rclaser.tools.bus import remote
from rgbd_data import iter_real_frames


@pytest.mark.parametrize("name", [c for c in depthcodec.CODECS if c])
def test_every_codec_round_trips_every_real_frame(name):
    n = 0
    for frame in iter_real_frames():
        h, w = frame.depth.shape
        payload = depthcodec.encode(frame.depth, name)
        assert np.array_equal(depthcodec.decode(payload, name, width=w, height=h), frame.depth), frame.name
        assert len(payload) < frame.depth.nbytes  # real depth compresses
        n += 1
    assert n >= 10


def test_corrupt_and_oversized_payloads_are_refused():
    frame = next(iter_real_frames())
    h, w = frame.depth.shape
    for name in ("rvl", "zstd", "lz4", "png"):
        payload = depthcodec.encode(frame.depth, name)
        for bad in (payload[: len(payload) // 2], payload[:-4] if name == "rvl" else payload[:-1], b"\x00" * 64):
            with pytest.raises(depthcodec.DepthCodecError):
                depthcodec.decode(bad, name, width=w, height=h)
        with pytest.raises(depthcodec.DepthCodecError):  # a payload of another size
            depthcodec.decode(payload, name, width=w // 2, height=h)
    msg = m.TDepth.from_array(frame.depth, codec="rvl")
    msg.width = msg.height = 5000  # a decoded size that would be 50 MB: refused before decoding
    with pytest.raises(ValueError, match="longer than 4096 px"):
        msg.validate()
    ok = m.TDepth.from_array(frame.depth, codec="zstd")
    ok.compressed = False
    with pytest.raises(ValueError, match="compressed"):
        ok.validate()
    payload, attachment = codec.encode(m.TDepth.from_array(frame.depth, codec="lz4"))
    assert np.array_equal(codec.decode(payload, attachment, m.TDepth).array(), frame.depth)


def test_decimation_keeps_pixel_centres():
    cam = PinholeCamera(width=640, height=480, fx=525.0, fy=525.0, cx=319.5, cy=239.5)
    half = decimated(cam, 2)
    assert (half.width, half.height, half.fx, half.cx, half.cy) == (320, 240, 262.5, 159.5, 119.5)
    img = np.full((480, 640), 1000, np.uint16)
    img[::2, ::2] = 0  # a quarter of the pixels without depth: the block mean ignores them
    assert (decimate_depth(img, 2) == 1000).all()


@pytest.mark.slow
def test_a_compressed_decimated_remote_stream_fuses_like_the_full_one(tmp_path):
    folder = shared("data", "rgbd", "pcl_single_frames")
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    (tmp_path / "robot.xml").write_text('<innerModel><transform id="world"><differentialrobot id="robot">'
                                        '<transform id="cam_pose" ty="1000"><transform id="cam_tilt" rx="0.3">'
                                        '<rgbd id="cam" width="640" height="480" focal="525" /></transform>'
                                        '</transform></differentialrobot></transform></innerModel>')
    cam_conf = tmp_path / "camera.conf"
    cam_conf.write_text(f"Name = camera-cam\nCameraID = cam\nFrames = {folder}/five_people_depth.png\n"
                        f"Intrinsics = {folder}/intrinsics.json#five_people\nPeriod = 66\nRemoteCodec = rvl\n"
                        f"RemoteDecimation = 2\nZenoh.Listen = {ep}\nZenoh.Scouting = false\n")
    procs = [start_component("rclaser.components.camerargbd_replay", cam_conf, log=tmp_path / "camera.log")]
    session = None
    try:
        time.sleep(0.5)
        for name, stream in (("full", "pushDepth"), ("remote", "pushDepthRemote")):
            conf = tmp_path / f"{name}.conf"
            conf.write_text(f"Name = laserrgbd-{name}\nInnerModelPath = robot.xml\nLaserBaseID = robot\n"
                            f"MinRange = 300\nMaxRange = 4000\nRGBDProxies = auto\nDepthStream = {stream}\n"
                            "LocalMap = false\n"  # the streams fused alike: the map (its cells) is not what is tested
                            f"Zenoh.Connect = {ep}\nZenoh.Scouting = false\n")
            procs.append(start_component("rclaser.components.laserrgbd", conf, log=tmp_path / f"{name}.log"))
        session = client_session(port)
        sizes: list[int] = []
        sub = session.declare_subscriber(keys.member_key("camera-cam", "CameraRGBDSimple", "pushDepthRemote"),
                                         lambda s: sizes.append(len(s.payload)))

        def frames(name: str) -> int:
            try:
                c = remote(session, CommonBehaviorPrx, f"laserrgbd-{name}", timeout_s=2.0).getState().counters()
            except Exception:  # noqa: BLE001 - not up yet
                return 0
            return c.get("camera/cam/frames", (0, 0))[0]

        assert wait_for(lambda: frames("full") > 3 and frames("remote") > 3, timeout=60), \
            (tmp_path / "remote.log").read_text()[-1500:]
        full = remote(session, LaserPrx, "laserrgbd-full", timeout_s=3.0).getLaserData()
        rem = remote(session, LaserPrx, "laserrgbd-remote", timeout_s=3.0).getLaserData()
        a, b = np.asarray(full.state), np.asarray(rem.state)
        both = (a == m.BeamState.HIT) & (b == m.BeamState.HIT)
        assert both.sum() > 20 and np.mean(a == b) > 0.95
        err = np.abs(np.asarray(full.dist)[both] - np.asarray(rem.dist)[both])
        assert np.median(err) < 20 and np.percentile(err, 90) < 100, np.percentile(err, [50, 90, 100])
        assert sizes and max(sizes) < 640 * 480 * 2 / 8  # a quarter of the pixels, and RVL-compressed
        sub.undeclare()
    finally:
        if session is not None:
            session.close()
        stop_processes(procs, timeout=5)
