"""laserrgbd against impossible data, as a real process on the bus: a fake camera in this test process
(a liveliness token and crafted TDepth frames on the camera's keys) and a fake base send frames whose
metadata cannot be true, stamps from the future, oversized payloads, and churn; every one must be
dropped and counted against its source only, nothing of it may reach the scan, and getState shows it. The process
and its client: tests/support/laserrgbd_rig.py; every wait on it is ``rig.wait`` (a deadline of tens of seconds,
done as soon as the event happens)."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
import zenoh

from laserrgbd_rig import BUDGET_S, LaserRGBDRig
from rclaser.components.runtime import RemoteError
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m

W, H, F = 320, 240, 262.5
#: two level cameras 500 mm up: the front one looks ahead, the right one to the right (+X)
XML = f"""<innerModel><transform id="world"><differentialrobot id="robot">
<transform id="front_pose" ty="500"><rgbd id="rgbd_front" width="{W}" height="{H}" focal="{F}" /></transform>
<transform id="right_pose" ty="500" ry="1.5707963"><rgbd id="rgbd_right" width="{W}" height="{H}" focal="{F}" />
</transform></differentialrobot></transform></innerModel>
"""
#: a wall 1500 mm ahead of the level camera 500 mm up, up to 1.2 m; the rows below it that meet the floor first see
#: the floor (a frame of the wall alone would look through the floor: a hole)
_ROWS = np.arange(H, dtype=np.float64)[:, None] - H / 2
WALL = np.where(_ROWS > 0, np.minimum(1500.0, 500.0 * F / np.maximum(_ROWS, 1e-9)), 1500.0).repeat(W, 1).astype(
    np.uint16)
BLOCK = zenoh.CongestionControl.BLOCK


def beam(scan: m.TLaserData, angle: float) -> int:
    return int(np.argmin(np.abs(np.asarray(scan.angle) - angle)))


def ahead_is(rig: LaserRGBDRig, state: int) -> bool:
    """The latest scan's beam straight ahead is in ``state``."""
    scan = rig.latest()
    return scan is not None and scan.state[beam(scan, 0.0)] == state


class Rig(LaserRGBDRig):
    """laserrgbd (``RGBDProxies = auto``) listening on a port; fake cameras and a fake base in this process's
    session."""

    def __init__(self, tmp_path, extra: str = "") -> None:
        super().__init__(tmp_path, xml=XML, conf="LaserBaseID = robot\nLaserSize = 360\nMinRange = 300\n"
                         f"MaxRange = 4000\nRGBDProxies = auto\nMaxFrameAge = 300\n{extra}")
        self.tokens: dict[str, object] = {}

    def join(self, name: str, node: str, *, wait: bool = True) -> None:
        """Announce a fake camera; with ``wait``, until laserrgbd has subscribed to it and its subscription has
        reached this session (a publisher of the camera's depth stream matches it)."""
        n = self.gauges().get("sources/cameras", 0.0) if wait else 0.0
        self.tokens[name] = self.session.liveliness().declare_token(keys.alive_key("CameraRGBDSimple", name, node))
        if wait:
            self.wait(lambda: self.gauges().get("sources/cameras", 0.0) > n, f"laserrgbd takes camera {name}")
            probe = self.session.declare_publisher(keys.member_key(name, "CameraRGBDSimple", "pushDepth"))
            try:
                self.wait(lambda: probe.matching_status.matching, f"laserrgbd's subscription to {name} here")
            finally:
                probe.undeclare()

    def leave(self, name: str) -> None:
        self.tokens.pop(name).undeclare()

    def frame(self, name: str, node: str, *, depth: np.ndarray = WALL, stamp_ns: int | None = None,
              **fields: float) -> None:
        kw = dict(focalx=F, focaly=F, cx=W / 2, cy=H / 2, depthFactor=1.0)
        kw.update(fields)
        factor = kw.pop("depthFactor")
        msg = m.TDepth.from_array(depth, depth_factor=1.0, header=m.THeader(
            stampNs=time.time_ns() if stamp_ns is None else stamp_ns, nodeId=node), **kw)
        msg.depthFactor = factor
        payload, attachment = codec.encode(msg)
        self.session.put(keys.member_key(name, "CameraRGBDSimple", "pushDepth"), payload, attachment=attachment,
                         congestion_control=BLOCK)

    def rss_mb(self) -> float:
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        raise AssertionError("no VmRSS")

    def settled_rss_mb(self, *, within_mb: float = 1.0, every_s: float = 0.5) -> float:
        """The resident memory once two reads ``every_s`` apart differ by less than ``within_mb``."""
        reads: list[float] = []

        def settled() -> float | None:
            reads.append(self.rss_mb())
            return reads[-1] if len(reads) > 1 and abs(reads[-1] - reads[-2]) < within_mb else None

        return self.wait(settled, "laserrgbd's memory settles", step=every_s, detail=lambda: f"{reads[-1]:.1f} MB")


@pytest.fixture()
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


BAD_INTRINSICS = {
    "negative focal (a mirrored camera)": dict(focalx=-F, focaly=-F),
    "infinite focal": dict(focalx=math.inf, focaly=math.inf),
    "focal 1e7": dict(focalx=1e7, focaly=1e7),
    "focal 1e-3": dict(focalx=1e-3, focaly=1e-3),
    "principal point 1e6": dict(cx=1e6),
    "depthFactor 20": dict(depthFactor=20.0),
    "depthFactor 1e6": dict(depthFactor=1e6),
    "NaN focal": dict(focalx=math.nan),
    "NaN cx": dict(cx=math.nan),
    "fx and fy apart": dict(focalx=F, focaly=1.5 * F),
}


@pytest.mark.slow
def test_frames_whose_metadata_cannot_be_true_never_reach_the_scan(rig):
    rig.join("fake-front", "rgbd_front")
    for _ in range(5):  # good frames first: the wall ahead is a hit
        rig.frame("fake-front", "rgbd_front")
        time.sleep(0.03)
    rig.wait(lambda: ahead_is(rig, m.BeamState.HIT), "the wall ahead a hit")
    # the camera stops: its wall is remembered (the local map's), static, where it was
    rig.wait(lambda: ahead_is(rig, m.BeamState.REMEMBERED), "the wall ahead remembered")
    n = len(rig.scans)
    for fields in BAD_INTRINSICS.values():
        for _ in range(6):
            rig.frame("fake-front", "rgbd_front", **fields)
            time.sleep(0.02)
    rig.wait(lambda: rig.counters().get("dropped/intrinsics/rgbd_front", 0) == 6 * len(BAD_INTRINSICS),
             "every bad frame dropped", detail=rig.counters)
    seen = len(rig.scans)  # a scan that fused a bad frame would be among the next ones
    rig.wait(lambda: len(rig.scans) >= seen + 3, "three scans after the bad frames")
    counters = rig.counters()
    assert not [k for k in counters if k.startswith("errors/")], counters
    behind = [beam(rig.scans[-1], a) for a in np.linspace(math.pi / 2, 3 * math.pi / 2, 37)]
    for scan in rig.scans[n:]:  # nothing of a bad frame was fused or mapped: no hit anywhere, nothing behind
        state = np.asarray(scan.state)
        assert not (state == m.BeamState.HIT).any(), np.flatnonzero(state == m.BeamState.HIT)
        assert (state[behind] == m.BeamState.UNKNOWN).all(), np.flatnonzero(state[behind] != m.BeamState.UNKNOWN)
        ahead = beam(scan, 0.0)
        assert state[ahead] == m.BeamState.REMEMBERED and abs(scan.dist[ahead] - 1500) < 60
    log = rig.log()
    assert "Traceback" not in log and log.count("dropped (intrinsics/rgbd_front") == 1  # logged once, then counted
    # the camera's last good model is kept: a good frame is fused at once, the wall where it is
    rig.frame("fake-front", "rgbd_front")
    rig.wait(lambda: ahead_is(rig, m.BeamState.HIT), "the good frame's wall a hit")
    assert abs(rig.scans[-1].dist[beam(rig.scans[-1], 0.0)] - 1500) < 20
    assert rig.scans[-1].state[beam(rig.scans[-1], math.pi)] == m.BeamState.UNKNOWN
    # a frame at half the node's size with its intrinsics halved is a driver's decimation: accepted
    rig.frame("fake-front", "rgbd_front", depth=WALL[::2, ::2].copy(), focalx=F / 2, focaly=F / 2, cx=W / 4, cy=H / 4)
    rig.wait(lambda: rig.counters().get("camera/rgbd_front/frames", 0) == 7, "the decimated frame fused",
             detail=rig.counters)


@pytest.mark.slow
def test_one_cameras_nan_intrinsics_never_touch_another_camera_or_the_publication(tmp_path):
    rig = Rig(tmp_path, "DifferentialRobotProxy = base\nMotionCompensation = true\n")
    try:
        rig.join("fake-front", "rgbd_front")
        rig.join("fake-right", "rgbd_right")
        pub = rig.session.declare_publisher(keys.member_key("base", "GenericBase", "pushBaseState"))
        t0 = time.monotonic()
        end = t0 + 3.0
        k = 0
        while time.monotonic() < end:  # the base turns at 1 rad/s; front sends NaN, right good frames
            alpha = time.monotonic() - t0
            state = m.TBaseState(header=m.THeader(stampNs=time.time_ns()), alpha=alpha, rotV=1.0, isMoving=True)
            payload, attachment = codec.encode(state)
            pub.put(payload, attachment=attachment)
            rig.frame("fake-front", "rgbd_front", focalx=math.nan)
            rig.frame("fake-right", "rgbd_right")
            k += 1
            time.sleep(1 / 30)

        def handled() -> bool:  # every frame sent (but the last two: in flight), a scan per healthy frame
            c = rig.counters()
            return (c.get("dropped/intrinsics/rgbd_front", 0) >= k - 2 and c.get("camera/rgbd_right/frames", 0) >= k - 2
                    and c.get("published/Laser/pushLaserData", 0) >= k - 5)

        rig.wait(handled, f"{k} frames of each camera handled", detail=rig.counters)
        counters = rig.counters()
        assert not [c for c in counters if c.startswith("errors/")], counters
        scan = rig.scans[-1]
        right = beam(scan, math.pi / 2)
        assert scan.state[right] == m.BeamState.HIT and abs(scan.dist[right] - 1500) < 60
        assert "Traceback" not in rig.log()
    finally:
        rig.close()


@pytest.mark.slow
def test_stamps_from_the_future_or_the_past_are_dropped_and_move_nothing(tmp_path):
    rig = Rig(tmp_path, "MemoryTime = 3000\n")
    try:
        rig.join("fake-front", "rgbd_front")
        for k in range(40):
            stamp = 2 ** 62 if k == 10 else (time.time_ns() - 30 * 10**9 if k == 20 else None)
            rig.frame("fake-front", "rgbd_front", stamp_ns=stamp)
            time.sleep(0.03)
        last_frame_ns = time.time_ns()
        rig.wait(lambda: rig.counters().get("dropped/time/rgbd_front", 0) == 2, "two frames dropped",
                 detail=rig.counters)
        rig.wait(lambda: rig.counters().get("camera/rgbd_front/frames", 0) == 38, "38 frames fused",
                 detail=rig.counters)
        now = time.time_ns()
        stamps = [s.header.stampNs for s in rig.scans]
        assert max(stamps) <= now and min(stamps) > now - 60 * 10**9, (max(stamps) - now)
        # the map still learns: the camera stops; its wall is remembered in place and, static, kept past MemoryTime
        scan = rig.scans[-1]
        assert scan.state[beam(scan, 0.0)] == m.BeamState.HIT
        rig.wait(lambda: ahead_is(rig, m.BeamState.REMEMBERED), "the wall ahead remembered")
        # a scan of laserrgbd's clock 3.5 s after the last frame: past MemoryTime
        scan = rig.wait(lambda: (s := rig.latest()).header.stampNs > last_frame_ns + 3_500_000_000 and s,
                        "a scan 3.5 s after the last frame")
        assert scan.state[beam(scan, 0.0)] == m.BeamState.REMEMBERED and abs(scan.dist[beam(scan, 0.0)] - 1500) < 60
    finally:
        rig.close()


@pytest.mark.slow
def test_oversized_payloads_are_refused_before_decoding(rig):
    rig.join("fake-front", "rgbd_front")
    rig.frame("fake-front", "rgbd_front")
    rig.wait(lambda: rig.counters().get("camera/rgbd_front/frames", 0) == 1, "the first frame fused")
    base = rig.settled_rss_mb()  # the first frame's lazy set-up (~10 MB in its first 0.4 s) is not buffering
    big = np.ones((1200, 1600), np.uint16)  # 3.8 MB: a valid frame, but not of the node's 320x240
    msg = m.TDepth.from_array(big, header=m.THeader(stampNs=time.time_ns(), nodeId="rgbd_front"))
    payload, attachment = codec.encode(msg)
    key = keys.member_key("fake-front", "CameraRGBDSimple", "pushDepth")
    dropped = "dropped/size/fake-front/CameraRGBDSimple/pushDepth"
    for k in range(20):  # one at a time: what is measured is laserrgbd's buffering, not Zenoh's queue of a burst
        rig.session.put(key, payload, attachment=attachment, congestion_control=BLOCK)
        rig.wait(lambda k=k: rig.counters().get(dropped, 0) == k + 1, f"oversized frame {k + 1} dropped",
                 detail=rig.counters)
    assert rig.counters().get("dropped/decode/fake-front/CameraRGBDSimple/pushDepth", 0) == 0
    # 50 MB: above the session's Zenoh.MaxMessageBytes (16 MiB); never buffered whole by laserrgbd
    huge = bytes(50 * 1024 * 1024)
    rig.session.put(key, huge, attachment=attachment, congestion_control=BLOCK)
    rig.frame("fake-front", "rgbd_front")  # behind it on the same link: fused once the huge one is behind laserrgbd
    rig.wait(lambda: rig.counters().get("camera/rgbd_front/frames", 0) == 2, "a frame after the 50 MB one fused",
             detail=rig.counters)
    assert rig.proc.poll() is None and rig.up()
    assert rig.rss_mb() < base + 40, (base, rig.rss_mb())


@pytest.mark.slow
def test_a_thousand_cameras_joining_and_leaving_leave_nothing_behind(rig):
    def churn(n: int, prefix: str) -> None:
        for i in range(n):
            rig.join(f"{prefix}{i}", "rgbd_right", wait=False)
            if i >= 20:
                rig.leave(f"{prefix}{i - 20}")
            time.sleep(0.003)  # ~300 joins and leaves a second
        for i in range(max(0, n - 20), n):
            rig.leave(f"{prefix}{i}")

    churn(300, "warm")
    rig.wait(lambda: rig.gauges().get("sources/cameras") == 0.0, "the warm-up cameras gone", detail=rig.gauges)
    before = rig.rss_mb()
    churn(1000, "fake")
    rig.wait(lambda: rig.counters().get("released/camera", 0) >= 1300, "1300 cameras released", detail=rig.counters)
    rig.wait(lambda: rig.gauges().get("sources/cameras") == 0.0, "every camera gone", detail=rig.gauges)
    after = rig.rss_mb()
    # was ~25 kB a name, never released (25 MB here). laserrgbd keeps nothing of a departed camera now; what
    # is left, ~1.6 kB a name, is Zenoh 1.10's own routing state for each token key ever seen (Zenoh alone,
    # declaring and undeclaring 1000 tokens of new names, grows the same way)
    assert after - before < 4.0, (before, after)


@pytest.mark.slow
def test_operators_typos_are_refused_and_a_laser_with_no_source_says_so(tmp_path):
    rig = LaserRGBDRig(tmp_path, xml=XML, conf="", name="lonely")
    port, behavior = rig.port, rig.behavior
    try:
        rig.wait(lambda: "NO SOURCE TO FUSE" in rig.log(), "NO SOURCE TO FUSE logged")
        st = behavior.getState()
        assert st.gauge_values()["sources/configured"] == 0.0 and st.gauge_values()["sources/cameras"] == 0.0
        # what an operator sees: rc-status prints the gauges beside the counters, as text and as JSON
        status = [sys.executable, "-m", "rclaser.tools.operator.status", "--connect", f"tcp/127.0.0.1:{port}",
                  "--no-scouting"]
        text = subprocess.run(status, capture_output=True, text=True, timeout=60)
        assert text.returncode == 0 and re.search(r"sources/configured\s+0\n", text.stdout), text.stdout + text.stderr
        report = json.loads(subprocess.run([*status, "--json"], capture_output=True, text=True, timeout=60).stdout)
        assert report["lonely"]["gauges"]["sources/cameras"] == 0.0, report
        for value in ("600000", "0", "-5"):
            with pytest.raises(RemoteError, match="MaxFrameAge"):
                behavior.setParameterList({"MaxFrameAge": value})
        behavior.setParameterList({"MaxFrameAge": "500"})
        assert behavior.getParameterList().as_dict()["MaxFrameAge"] == "500"
    finally:
        rig.close()


FAKETIME = "/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1"


@pytest.mark.slow
def test_a_camera_on_a_laptop_whose_clock_is_ahead(tmp_path):
    """A real camerargbd-replay process whose whole clock (Python's and Zenoh's) runs 400 ms ahead, under
    libfaketime: laserrgbd still fuses it (freshness is judged on its own clock), measures the offset,
    keeps the scan's stamps in its own time, and does not motion-compensate it (saying so once)."""
    if not os.path.exists(FAKETIME):
        pytest.skip(f"libfaketime is not installed ({FAKETIME}; Debian package faketime)")
    rig = Rig(tmp_path, "DifferentialRobotProxy = base\nMotionCompensation = true\n")
    try:
        cv2.imwrite(str(tmp_path / "wall.png"), WALL)
        cam = tmp_path / "cam.conf"
        cam.write_text(f"Name = far-camera\nCameraID = rgbd_front\nFrames = wall.png\nFocal = {F}\nPeriod = 50\n"
                       f"Zenoh.Connect = tcp/127.0.0.1:{rig.port}\nZenoh.Scouting = false\n")
        env = dict(os.environ, LD_PRELOAD=FAKETIME, FAKETIME="+0.4", FAKETIME_DONT_FAKE_MONOTONIC="1",
                   PYTHONUNBUFFERED="1")
        log = open(tmp_path / "cam.log", "wb")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen([sys.executable, "-m", "rclaser.components.camerargbd_replay", str(cam)],
                                stdout=log, stderr=subprocess.STDOUT, env=env)
        pub = rig.session.declare_publisher(keys.member_key("base", "GenericBase", "pushBaseState"))
        stamp_id = rig.session.new_timestamp().get_id()
        try:
            def fused() -> bool:
                now = time.time_ns()  # a base on laserrgbd's clock, its samples stamped as the runtime does
                state = m.TBaseState(header=m.THeader(stampNs=now), alpha=0.0)
                payload, attachment = codec.encode(state)
                pub.put(payload, attachment=attachment,
                        timestamp=zenoh.Timestamp(zenoh.NTP64(now // 10**9, now % 10**9), stamp_id))
                # a full clock window over SETTLE_S (the log says so once it has held CLOCK_WARN_S)
                return rig.counters().get("camera/rgbd_front/frames", 0) > 40 and rig.gauges().get(
                    "camera/rgbd_front/clock_offset_ms", 0) > 350
            rig.wait(fused, "the camera 400 ms ahead fused, its offset measured", step=0.05,
                     detail=lambda: (tmp_path / "cam.log").read_text())
            gauges = rig.gauges()
            assert 350 < gauges["camera/rgbd_front/clock_offset_ms"] < 450, gauges
            assert gauges["camera/rgbd_front/same_clock"] == 0.0 and gauges["camera/rgbd_front/fresh"] == 1.0
            assert rig.counters().get("dropped/time/rgbd_front", 0) == 0
            scan = rig.scans[-1]
            assert scan.state[beam(scan, 0.0)] == m.BeamState.HIT
            assert scan.header.stampNs <= time.time_ns()  # in laserrgbd's clock, not 400 ms ahead
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(BUDGET_S)
    finally:
        rig.close()


@pytest.mark.slow
def test_files_with_impossible_numbers_or_bytes_exit_2_naming_the_place(tmp_path):
    bad = tmp_path / "inf.xml"
    bad.write_text(XML.replace('<transform id="front_pose" ty="500">', '<transform id="front_pose" ty="500"\n'
                                                                       ' tx="inf">'))
    conf = tmp_path / "l.conf"
    conf.write_text("InnerModelPath = inf.xml\nRGBDProxies = auto\n")
    out = subprocess.run([sys.executable, "-m", "rclaser.components.laserrgbd", str(conf)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "inf.xml:3" in out.stderr and "finite" in out.stderr, out.stderr
    out = subprocess.run([sys.executable, "-m", "rclaser.tools.offline.laserrgbd_fuse", str(conf), "--frame",
                          f"rgbd_front={tmp_path / 'x.png'}"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "inf.xml:3" in out.stderr and not out.stdout, out.stderr
    world = tmp_path / "w.yaml"
    world.write_bytes(b"name: x\n# caf\xe9\narena: {width: 1000, depth: 1000}\n")
    out = subprocess.run([sys.executable, "-m", "rclaser.components.simulator.worker", "--check", str(world)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "w.yaml:2" in out.stderr and "UTF-8" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
    (tmp_path / "robot.xml").write_text(XML)
    sim = tmp_path / "sim.conf"
    sim.write_text(f"World = {world}\nInnerModelPath = robot.xml\n")
    out = subprocess.run([sys.executable, "-m", "rclaser.components.simulator", str(sim)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "w.yaml:2" in out.stderr and "Traceback" not in out.stderr, out.stderr

