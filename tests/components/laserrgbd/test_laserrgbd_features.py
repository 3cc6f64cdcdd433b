"""laserrgbd features, one test each: laser inputs (real SICK scans), point sensors, the laser
memory, motion compensation with odometry, the RoboComp .conf, start-up errors and --help.

Conventions: mm, rad; base frame X right, Y up, Z forward; beam angle atan2(x, z), 0 = forward,
positive towards +X. An odometry pose (x0, z0, a) maps base to odometry coordinates as
X = cos(a) x + sin(a) z + x0, Z = -sin(a) x + cos(a) z + z0 (InnerModel's Ry).
"""

from __future__ import annotations

import glob
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fusion_reference import assert_scans_match, reference_scan
from helpers import shared
from innermodel import InnerModel
from rclaser.components.laserrgbd.clocks import StreamClock
from rclaser.components.laserrgbd.fusion import (
    BeamPartial,
    CameraProjector,
    ScanSpec,
    combine,
    points_partial,
)
from rclaser.components.laserrgbd.policy import Rules, ScanPolicy
from rclaser.components.laserrgbd.sources import CameraSource, LaserSource, PointsSource, Source
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.odometry import OdometryBuffer
from rclaser.components.lib.pose import compose, inverse, relative
from rclaser.components.runtime import Arrival
from rclaser.interfaces import messages as m
from rclaser.interfaces.messages import BeamState
from synthetic_scenes import Box, Scene, camera_pose, person, render_depth

HIT, FREE, UNKNOWN, REMEMBERED = (int(s) for s in (BeamState.HIT, BeamState.FREE, BeamState.UNKNOWN,
                                                  BeamState.REMEMBERED))
W, H, F = 160, 120, 130.0
SICK = dict(tx=0.0, ty=300.0, tz=780.0)  # MRPT sensor_pose x = 0.78 m forward, z = 0.30 m up
CAM = dict(tx=0.0, ty=1000.0, tz=100.0, pitch=0.2)

XML = f"""<innerModel>
  <transform id="world">
    <differentialrobot id="robot">
      <transform id="laser_pose" tx="{SICK['tx']}" ty="{SICK['ty']}" tz="{SICK['tz']}">
        <laser id="laser" measures="361" max="80000" />
      </transform>
      <transform id="laser2_pose" ty="300">
        <laser id="laser2" measures="5" max="3000" />
      </transform>
      <transform id="cam_pose" tx="{CAM['tx']}" ty="{CAM['ty']}" tz="{CAM['tz']}">
        <transform id="cam_tilt" rx="{CAM['pitch']}">
          <rgbd id="rgbd" width="{W}" height="{H}" focal="{F}" />
        </transform>
      </transform>
      <transform id="level_pose" ty="1000">
        <rgbd id="level" width="{W}" height="{H}" focal="{F}" />
      </transform>
      <transform id="sonar_pose" tx="100" ty="500" tz="200" ry="1.5707963267948966">
        <transform id="sonar" />
      </transform>
    </differentialrobot>
  </transform>
</innerModel>
"""
LIMITS = dict(min_range=100.0, max_range=4000.0, min_height=100.0, max_height=1800.0, min_height_neg=-100.0)


@pytest.fixture(scope="module")
def im(tmp_path_factory) -> InnerModel:
    path = tmp_path_factory.mktemp("features") / "robot.xml"
    path.write_text(XML)
    return InnerModel.load(path)


def beam_of(angle: float, spec: ScanSpec) -> int:
    """The beam an angle falls in (float64, from the spec: [-FOV/2 + i w, -FOV/2 + (i+1) w))."""
    a = angle
    if spec.full_circle:
        a = (a + math.pi) % (2 * math.pi) - math.pi
    return int(math.floor((a + spec.fov / 2) / spec.beam_width))


def ref_kw(spec: ScanSpec) -> dict:
    return dict(laser_size=spec.laser_size, fov=spec.fov, min_range=spec.min_range, max_range=spec.max_range,
                min_height=spec.min_height, max_height=spec.max_height, min_height_neg=spec.min_height_neg)


# ---------------------------------------------------------------- 1. laser inputs
def sick_scans() -> list:
    from rclaser.components.laser_replay import read_laser_log

    files = sorted(glob.glob(str(shared("data", "laser", "mrpt_malaga_sick") / "*.scans.jsonl")))
    assert len(files) >= 2, files
    out = []
    for path in files:
        scans = read_laser_log(path)
        out += [(f"{Path(path).name}#{i}", scans[i]) for i in range(0, len(scans), max(1, len(scans) // 6))]
    return out


def laser_msg(angle, dist, state, stamp_ns: int = 1) -> m.TLaserData:
    return m.TLaserData.laser(header=m.THeader(stampNs=stamp_ns, nodeId="laser"), angle=angle, dist=dist, state=state)


def arrived(stamp_ns: int, at_s: float = 0.0) -> Arrival:
    """A message that arrived at ``at_s`` (monotonic) with its capture stamp on this host's clock."""
    return Arrival(at_s, stamp_ns, stamp_ns)


def sick_rays(scan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The SICK's origin, its HIT and FREE readings as base-frame points, and which are obstacles."""
    use = (scan.state == HIT) | (scan.state == FREE)
    return np.array([SICK["tx"], SICK["ty"], SICK["tz"]]), sick_base_points(scan), scan.state[use] == HIT


def sick_base_points(scan) -> np.ndarray:
    """The HIT and FREE readings as base-frame points (the SICK at SICK, not rotated), float64."""
    use = (scan.state == HIT) | (scan.state == FREE)
    a, d = scan.angle[use].astype(np.float64), scan.dist[use].astype(np.float64)
    return np.stack([d * np.sin(a) + SICK["tx"], np.full_like(d, SICK["ty"]), d * np.cos(a) + SICK["tz"]], axis=1)


@pytest.mark.parametrize(("fov", "laser_size", "max_range"),
                         [(2 * math.pi, 360, 4000.0), (math.radians(240), 100, 8000.0), (2 * math.pi, 181, 2500.0)])
def test_real_sick_scans_fused_with_a_camera_match_the_reference(im, fov, laser_size, max_range):
    spec = ScanSpec(laser_size=laser_size, fov=fov, **dict(LIMITS, max_range=max_range))
    T = im.transformation_matrix("robot", "rgbd")
    np.testing.assert_allclose(T, camera_pose(CAM["tx"], CAM["ty"], CAM["tz"], pitch=CAM["pitch"]), atol=1e-9)
    scene = Scene(boxes=[Box(-400, 600, 0, 1000, 1500, 1900)], cylinders=[person(-900, 2400)])
    depth = render_depth(scene, T_base_cam=T, width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2)
    frame = dict(depth=depth, depth_factor=1.0, fx=F, fy=F, cx=W / 2, cy=H / 2, T_base_cam=T)
    cam = CameraProjector(spec=spec, camera=PinholeCamera(width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2),
                          base_from_camera=T).project(depth)
    scans = sick_scans()
    assert len(scans) >= 10
    # the logs hold no no-return (FREE) readings: also feed each scan with its invalid readings turned into
    # no-returns at the laser's maximum (80 m), which only extend the observed extent (capped at MaxRange)
    from dataclasses import replace

    scans += [(f"{name}+noreturn", replace(scan, state=np.where(scan.state == UNKNOWN, FREE, scan.state)
                                           .astype(np.uint8), dist=np.where(scan.state == UNKNOWN, 80000.0, scan.dist)
                                           .astype(np.float32)))
              for name, scan in scans if (scan.state == UNKNOWN).any()]
    saw_free = saw_unknown = 0
    for name, scan in scans:
        assert np.all(np.diff(scan.angle) > 0) and scan.dist.max() <= 80000
        saw_free += int((scan.state == FREE).sum())
        saw_unknown += int((scan.state == UNKNOWN).sum())
        src = LaserSource("laser", "sick", "laser")
        src.accept(laser_msg(scan.angle, scan.dist, scan.state), spec=spec, im=im, base_id="robot",
                   arrival=arrived(1))
        assert src.partial is not None and src.fresh(0.1, 0.2)
        rays = sick_rays(scan)
        try:
            # the laser alone, then beside the camera
            ref = reference_scan([], lasers=[rays], **ref_kw(spec))
            assert_scans_match(ref, (spec.angles(), *combine([src.partial], spec=spec)))
            ref = reference_scan([frame], lasers=[rays], **ref_kw(spec))
            assert_scans_match(ref, (spec.angles(), *combine([cam, src.partial], spec=spec)))
        except AssertionError as e:
            raise AssertionError(f"scan {name}: {e}") from None
        assert (ref.state == HIT).sum() > 10, name
    assert saw_unknown > 0 and saw_free > 0  # invalid readings and no-returns were really exercised


def test_laser_no_return_within_max_range_is_free_not_a_hit(im):
    """A laser whose own maximum (3000 mm) is below MaxRange (4000): its no-return (FREE) readings
    extend the observed extent to 3000 mm but are NOT obstacles; a HIT at 3000 mm is; an UNKNOWN
    (invalid) reading adds nothing, the beam stays UNKNOWN."""
    spec = ScanSpec(laser_size=360, fov=2 * math.pi, **LIMITS)
    angle = [-1.0, -0.5, 0.01, 0.5, 1.0]
    dist = [2000.0, 3000.0, 3000.0, 3000.0, 3000.0]
    state = [HIT, FREE, HIT, UNKNOWN, FREE]
    src = LaserSource("laser", "short", "laser2")  # at the base origin, 300 mm up
    src.accept(laser_msg(angle, dist, state), spec=spec, im=im, base_id="robot", arrival=arrived(1))
    d, s, near = combine([src.partial], spec=spec)
    seen = s != UNKNOWN
    assert np.all(near[seen] == LIMITS["min_range"])  # at the base origin: observed from MinRange on
    expect = {beam_of(-1.0, spec): (HIT, 2000.0), beam_of(-0.5, spec): (FREE, 3000.0),
              beam_of(0.01, spec): (HIT, 3000.0), beam_of(0.5, spec): (UNKNOWN, 4000.0),
              beam_of(1.0, spec): (FREE, 3000.0)}
    for i, (st, di) in expect.items():
        assert (int(s[i]), float(d[i])) == pytest.approx((st, di), abs=0.5), (i, int(s[i]), float(d[i]), st, di)
    others = np.ones(spec.laser_size, bool)
    others[list(expect)] = False
    assert np.all(s[others] == UNKNOWN) and np.all(d[others] == 4000.0)
    # beside a camera that sees nothing there, still FREE; a real obstacle farther away is hidden by nothing
    d2, s2, _ = combine([src.partial, BeamPartial.empty(spec.laser_size)], spec=spec)
    np.testing.assert_array_equal(s2, s)
    # the same no-return in another laser beside a hit farther out: the hit wins (FREE is no obstacle)
    far = points_partial(np.array([[3500 * math.sin(-0.5), 300.0, 3500 * math.cos(-0.5)]]), spec=spec)
    d3, s3, _ = combine([src.partial, far], spec=spec)
    i = beam_of(-0.5, spec)
    assert s3[i] == HIT and abs(d3[i] - 3500) < 0.5


# ---------------------------------------------------------------- 2. point sensors
def test_point_sensor_with_height_filter(im):
    """TPoints in the sensor's frame (sonar_pose: (100, 500, 200), Ry(pi/2): its +Z is the base's +X)."""
    spec = ScanSpec(laser_size=360, fov=2 * math.pi, **LIMITS)
    local = np.array([
        [0.0, 0.0, 1000.0],  # at sensor height (500 mm): in the band -> hit
        [300.0, -700.0, 1000.0],  # 200 mm below the floor, below MinHeightNeg: a hole -> hit
        [-600.0, -500.0, 1500.0],  # on the floor (y = 0): observed floor, free out to it
        [-300.0, 1500.0, 1000.0],  # 2000 mm up, above MaxHeight: a ceiling proves nothing (unknown)
        [150.0, 0.0, -70.0],  # base (30, 500, 50): in the band, but 58 mm < MinRange: the body (unknown)
    ], np.float32)
    c, s_ = math.cos(math.pi / 2), math.sin(math.pi / 2)
    base = np.stack([c * local[:, 0] + s_ * local[:, 2] + 100, local[:, 1] + 500,
                     -s_ * local[:, 0] + c * local[:, 2] + 200], axis=1)
    np.testing.assert_allclose(base[:4], [[1100, 500, 200], [1100, -200, -100], [1600, 0, 800], [1100, 2000, 500]],
                               atol=1e-3)
    msg = m.TPoints(header=m.THeader(stampNs=5, nodeId="sonar"), points=local.reshape(-1))
    src = PointsSource("points", "sonars", "sonar")
    src.accept(msg, spec=spec, im=im, base_id="robot", arrival=arrived(5, 1.0))
    dist, state, _ = combine([src.partial], spec=spec)
    r = np.hypot(base[:, 0], base[:, 2])
    a = np.arctan2(base[:, 0], base[:, 2])
    expect = [HIT, HIT, FREE, UNKNOWN, UNKNOWN]
    r[3:] = LIMITS["max_range"]  # unknown beams report MaxRange
    beams = [beam_of(x, spec) for x in a]
    assert len(set(beams)) == len(beams)
    for i, (b, st) in enumerate(zip(beams, expect, strict=True)):
        assert state[b] == st and abs(dist[b] - r[i]) < 0.5, (i, b, int(state[b]), float(dist[b]), st, r[i])
    rest = np.ones(spec.laser_size, bool)
    rest[beams] = False
    assert np.all(state[rest] == UNKNOWN)
    assert src.capture_ns == 5 and src.fresh(1.1, 0.2) and not src.fresh(1.3, 0.2)


# ---------------------------------------------------------------- 3. laser memory: the local map
MEM_SPEC = ScanSpec(laser_size=361, fov=2 * math.pi, **LIMITS)  # odd: 0 and -pi/2 fall inside beams


def memory_policy() -> ScanPolicy:
    return ScanPolicy(spec=MEM_SPEC, base_id="robot", rules=Rules(max_frame_age_s=1.0))


def mem_step(policy: ScanPolicy, t_ms: int, pose_: tuple, sources: list[Source]) -> tuple[np.ndarray, ...]:
    """One published scan through the publication policy: the base at pose_; each source's latest message (if it
    has one) taught to the local map first, as the worker does when it accepts it."""
    now = (t_ms + 1000) * 1_000_000  # stamps from 1 s: 0 is "unstamped"
    policy.add_odometry(now, pose_)
    for s in sources:
        s.arrival_s, s.capture_ns = t_ms / 1000, now
        policy.observe(s)
    scan = policy.scan(sources, now_s=t_ms / 1000, now_ns=now)
    return np.asarray(scan.dist), np.asarray(scan.state), np.asarray(scan.near)


def sonar_points(im: InnerModel, base_points: np.ndarray, t_ms: int) -> PointsSource:
    """A point sensor (node "robot": its points in the base frame) that saw ``base_points`` (P, 3) mm."""
    src = PointsSource("points", "sonars", "robot")
    msg = m.TPoints(header=m.THeader(stampNs=(t_ms + 1000) * 1_000_000, nodeId="robot"),
                    points=np.asarray(base_points, np.float32).reshape(-1))
    src.accept(msg, spec=MEM_SPEC, im=im, base_id="robot", arrival=arrived((t_ms + 1000) * 1_000_000, t_ms / 1000))
    return src


def laser_reading(im: InnerModel, angle: float, dist: float, state: int, t_ms: int) -> LaserSource:
    """laser2 (at the base origin, 300 mm up) with five readings 0.01 rad apart around ``angle``, all alike (at
    1500 mm they sweep 60 mm: both cells beside a ray along a cell boundary)."""
    src = LaserSource("laser", "short", "laser2")
    stamp = (t_ms + 1000) * 1_000_000
    angles = angle + 0.01 * np.arange(-2, 3)
    src.accept(laser_msg(angles, [dist] * 5, [state] * 5, stamp_ns=stamp), spec=MEM_SPEC, im=im, base_id="robot",
               arrival=arrived(stamp, t_ms / 1000))
    return src


AHEAD_300 = np.array([[10.0, 300.0, 1510.0]])  # 1510 mm ahead, 300 mm up (laser2's slice)
#: the robot's odometry x: its beams' centre rays run through cells' middles, not along their edges
X0 = 25.0


def test_laser_memory_remembers_what_no_sensor_sees_and_forgets_it_only_when_its_place_is_seen(im):
    turned = (X0, 0.0, math.pi / 2)  # turned 90 deg to the right in place
    ahead, left, right = beam_of(0.0, MEM_SPEC), beam_of(-math.pi / 2, MEM_SPEC), beam_of(math.pi / 2, MEM_SPEC)
    angles = MEM_SPEC.angles()
    mem = memory_policy()
    dist, state, _ = mem_step(mem, 0, (X0, 0.0, 0.0), [sonar_points(im, AHEAD_300, 0)])
    assert state[ahead] == HIT and abs(dist[ahead] - 1510) < 1
    # turned right (in 0.5 s: faster is an odometry jump): the point is now at the robot's LEFT (-pi/2); no sensor
    # sees anything
    dist, state, near = mem_step(mem, 500, turned, [])
    assert state[left] == REMEMBERED and abs(dist[left] - 1500) <= mem.map.res, (int(state[left]), float(dist[left]))
    assert near[left] == dist[left]  # nothing known free before it
    assert abs(angles[left] - (-math.pi / 2)) <= MEM_SPEC.beam_width / 2 + 1e-6
    assert set(np.flatnonzero(state == REMEMBERED).tolist()) <= {left - 1, left, left + 1}
    assert state[right] == UNKNOWN and state[ahead] == UNKNOWN
    assert np.all(dist[state == UNKNOWN] == 4000)
    # a static obstacle no sensor sees is not forgotten with time
    dist, state, _ = mem_step(mem, 20_000, turned, [])
    assert state[left] == REMEMBERED and abs(dist[left] - 1500) <= mem.map.res

    # a current observation of that place always wins: a hit nearer
    dist, state, _ = mem_step(mem, 20_100, turned, [laser_reading(im, -math.pi / 2, 800.0, HIT, 20_100)])
    assert state[left] == HIT and dist[left] == pytest.approx(800)
    # the laser's slice seen free only up to 1000 mm does not see the point at 1500: still remembered beyond
    dist, state, near = mem_step(mem, 20_200, turned, [laser_reading(im, -math.pi / 2, 1000.0, FREE, 20_200)])
    assert state[left] == REMEMBERED and abs(dist[left] - 1500) <= mem.map.res
    # its slice seen free past the point: its place observed, it is forgotten (the rest of the column was never
    # seen: unknown, not free)
    dist, state, _ = mem_step(mem, 20_300, turned, [laser_reading(im, -math.pi / 2, 2500.0, FREE, 20_300)])
    assert state[left] == FREE and dist[left] == pytest.approx(2500), (int(state[left]), float(dist[left]))
    dist, state, _ = mem_step(mem, 20_400, turned, [])
    assert REMEMBERED not in set(state.tolist()), np.flatnonzero(state == REMEMBERED)


def test_a_remembered_obstacle_in_a_blind_zone_is_reported_and_kept_there(im):
    """The box seen at 1500 mm; the robot closes in until it stands in the cameras' blind zone: the beam
    is observed free only from 2000 mm on (the floor behind the box). The box is reported, remembered at
    its distance -- and not forgotten, since its place was never observed."""
    ahead = beam_of(0.0, MEM_SPEC)
    mem = memory_policy()
    mem_step(mem, 0, (X0, 0.0, 0.0), [sonar_points(im, AHEAD_300, 0)])

    def floor_from_2000(t_ms: int) -> Source:
        p = BeamPartial.empty(MEM_SPEC.laser_size)
        p.far[ahead], p.near[ahead] = 3500.0, 2000.0
        return Source("camera", "cam", "rgbd", partial=p)

    for k, z in enumerate((300.0, 600.0, 900.0)):  # drove forward: the box 1200, 900, 600 mm ahead
        t = 100 * (k + 1)
        dist, state, _ = mem_step(mem, t, (X0, z, 0.0), [floor_from_2000(t)])
        assert state[ahead] == REMEMBERED and dist[ahead] == pytest.approx(1500 - z, abs=mem.map.res), (z, state[ahead])


def test_laser_memory_after_translation_and_turn(im):
    """Moved 500 mm forward (odometry Z) and turned left by 90 deg (alpha = -pi/2): the obstacle
    1500 mm ahead of the start is 1000 mm away at the robot's RIGHT (+pi/2)."""
    mem = memory_policy()
    mem_step(mem, 0, (X0, 0.0, 0.0), [sonar_points(im, AHEAD_300, 0)])
    dist, state, _ = mem_step(mem, 500, (X0, 500.0, -math.pi / 2), [])
    right = beam_of(math.pi / 2, MEM_SPEC)
    assert right in np.flatnonzero(state == REMEMBERED).tolist()
    assert abs(dist[right] - 1000) <= mem.map.res


def test_the_map_restarts_when_odometry_starts_late_or_jumps(im):
    """What the map learnt before the base's first pose (taken at the origin), or before a jump no base can drive (a
    base restarted: its odometry reset), would stand in the wrong place: the map starts afresh and says why."""
    late = ScanPolicy(spec=MEM_SPEC, base_id="robot", rules=Rules(max_frame_age_s=1.0))
    late.map.add_camera("cam", camera=PinholeCamera(width=8, height=8, fx=8, fy=8, cx=4, cy=4),
                        robot_from_camera=np.eye(4))
    src = sonar_points(im, AHEAD_300, 0)
    late.observe(src)
    late.tick(src.capture_ns)
    assert (late.map.state == 100).any()
    said = late.add_odometry(src.capture_ns + 10**8, (500.0, 200.0, 1.0))
    assert said and "before the base's first odometry" in said[0] and not (late.map.state == 100).any()

    mem = memory_policy()
    mem_step(mem, 0, (X0, 0.0, 0.0), [sonar_points(im, AHEAD_300, 0)])
    mem_step(mem, 1000, (X0 + 1000.0, 0.0, 0.5), [])  # 1 m/s, 0.5 rad/s: driven
    assert REMEMBERED in mem_step(mem, 1100, (X0 + 1000.0, 0.0, 0.5), [])[1]
    said = mem.add_odometry(2_200_000_000, (0.0, 0.0, 0.0))  # 1 m back in 100 ms: a restart
    assert said and "odometry jumped" in said[0]
    assert REMEMBERED not in mem_step(mem, 1300, (0.0, 0.0, 0.0), [])[1]


# ---------------------------------------------------------------- 4. motion compensation
def to_base(pose_: tuple, X: float, Z: float) -> tuple[float, float]:
    """Odometry (X, Z) -> base coordinates at pose_ (written out from the convention)."""
    x0, z0, a = pose_
    c, s = math.cos(a), math.sin(a)
    dx, dz = X - x0, Z - z0
    return c * dx - s * dz, s * dx + c * dz


def hit_beams(state: np.ndarray) -> np.ndarray:
    return np.flatnonzero(state == HIT)


@pytest.mark.parametrize("pose1", [(0.0, 0.0, 0.2), (150.0, 400.0, 0.2), (-100.0, 200.0, -0.25)])
def test_motion_compensation_moves_a_frame_to_the_scan_time(im, pose1):
    spec = ScanSpec(laser_size=360, fov=2 * math.pi, **LIMITS)
    t0, t1 = 1_000_000_000, 1_200_000_000
    odo = OdometryBuffer()
    pose0 = (0.0, 0.0, 0.0)
    for k in range(3):  # odometry every 100 ms, moving linearly
        w = k / 2
        odo.add(t0 + k * 100_000_000, tuple(p0 + w * (p1 - p0) for p0, p1 in zip(pose0, pose1, strict=True)))
    assert odo.pose_at(t0) == pytest.approx(pose0) and odo.pose_at(t1) == pytest.approx(pose1)
    X, Z = 300.0, 2500.0  # a static person in the odometry frame
    T = im.transformation_matrix("robot", "level")

    def frame_at(p: tuple) -> np.ndarray:
        x, z = to_base(p, X, Z)
        return render_depth(Scene(cylinders=[person(x, z)]), T_base_cam=T, width=W, height=H, fx=F, fy=F,
                            cx=W / 2, cy=H / 2)

    src = CameraSource("camera", "cam", "level")
    msg = m.TDepth.from_array(frame_at(pose0), header=m.THeader(stampNs=t0, nodeId="level"))
    src.accept(msg, spec=spec, im=im, base_id="robot", decimation=1, arrival=arrived(t0))
    # the publication policy compensates every camera to the newest contributing capture: another
    # source (a laser that saw nothing) captured at t1
    later = LaserSource("laser", "lidar", "laser", partial=BeamPartial.empty(spec.laser_size), arrival_s=0.0,
                        capture_ns=t1, clock=StreamClock(offset_ns=0))
    policy = ScanPolicy(spec=spec, base_id="robot", rules=Rules(max_frame_age_s=1.0, motion_compensation=True))
    for k in range(3):
        policy.add_odometry(t0 + k * 100_000_000, odo.pose_at(t0 + k * 100_000_000))
    scan = policy.scan([src, later], now_s=0.1, now_ns=t1)
    assert scan.header.stampNs == t1  # stamped with the time it was compensated to
    d_moved, s_moved = np.asarray(scan.dist), np.asarray(scan.state)
    direct = CameraProjector(spec=spec, camera=PinholeCamera(width=W, height=H, fx=F, fy=F, cx=W / 2, cy=H / 2),
                             base_from_camera=T).project(frame_at(pose1))
    d_direct, s_direct, _ = combine([direct], spec=spec)
    d_old, s_old, _ = combine([src.partial], spec=spec)

    h_moved, h_direct, h_old = hit_beams(s_moved), hit_beams(s_direct), hit_beams(s_old)
    assert len(h_direct) >= 6 and len(h_moved) >= 6
    # compensated: the person is where it is at t1, within one beam at either side
    assert abs(h_moved.min() - h_direct.min()) <= 1 and abs(h_moved.max() - h_direct.max()) <= 1, (h_moved, h_direct)
    common = np.intersect1d(h_moved, h_direct)
    assert len(common) >= len(h_direct) - 2
    inner = common[(common > h_direct.min() + 1) & (common < h_direct.max() - 1)]  # silhouette beams vary
    np.testing.assert_allclose(d_moved[inner], d_direct[inner], atol=30)
    # the centre of the hits moved by -dalpha (seen from the base) and the range changed by the translation
    x1, z1 = to_base(pose1, X, Z)
    centre = spec.angles()[h_moved].mean()
    assert abs(centre - math.atan2(x1, z1)) < math.radians(2), (centre, math.atan2(x1, z1))
    assert abs(d_moved[common].min() - (math.hypot(x1, z1) - 250)) < 30
    # without compensation the person stays at its old angle
    x0_, z0_ = to_base(pose0, X, Z)
    assert abs(spec.angles()[h_old].mean() - math.atan2(x0_, z0_)) < math.radians(2)
    assert len(np.intersect1d(h_old, h_direct)) < len(h_direct) - 4


def test_odometry_interpolation_compose_inverse_relative():
    odo = OdometryBuffer()
    assert odo.pose_at(5) is None
    odo.add(1000, (0.0, 0.0, 0.0))
    odo.add(2000, (100.0, 200.0, 1.0))
    assert odo.pose_at(1500) == pytest.approx((50.0, 100.0, 0.5))
    assert odo.pose_at(1250) == pytest.approx((25.0, 50.0, 0.25))
    assert odo.pose_at(0) == pytest.approx((0.0, 0.0, 0.0))  # clamped to the ends
    assert odo.pose_at(9000) == pytest.approx((100.0, 200.0, 1.0))
    odo.add(1500, (9.0, 9.0, 9.0))  # out of order: ignored
    assert odo.pose_at(1500) == pytest.approx((50.0, 100.0, 0.5)) and len(odo) == 2

    # across the +-pi seam: 3.0 -> -3.0 rad is a 0.283 rad turn through pi, not -6 rad back through 0
    wrap = OdometryBuffer()
    wrap.add(0, (0.0, 0.0, 3.0))
    wrap.add(1000, (0.0, 0.0, -3.0))
    a = wrap.pose_at(500)[2]
    assert abs(math.remainder(a - math.pi, 2 * math.pi)) < 1e-9, a
    a = wrap.pose_at(250)[2]
    assert abs(math.remainder(a - (3.0 + (2 * math.pi - 6.0) / 4), 2 * math.pi)) < 1e-9, a

    # relative(p0, p1) maps base coordinates at p0 to base coordinates at p1 (via the odometry frame)
    p0, p1 = (120.0, -40.0, 0.3), (-60.0, 500.0, -1.1)
    for x, z in ((0.0, 1000.0), (700.0, -300.0)):
        c, s = math.cos(p0[2]), math.sin(p0[2])
        X, Z = c * x + s * z + p0[0], -s * x + c * z + p0[1]
        want = to_base(p1, X, Z)
        dx, dz, da = relative(p0, p1)
        got = (math.cos(da) * x + math.sin(da) * z + dx, -math.sin(da) * x + math.cos(da) * z + dz)
        assert got == pytest.approx(want, abs=1e-9)
    assert compose(p0, inverse(p0)) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


# ---------------------------------------------------------------- 5. the real RoboComp .conf
def test_shelly_conf_loads(tmp_path):
    from rclaser.components.laserrgbd.params import load_settings
    from rclaser.components.laserrgbd.worker import LaserRGBD
    from rclaser.components.runtime.component_conf import load_config

    original = shared("data", "innermodel", "shelly_laserrgbd.conf")
    xml = shared("data", "innermodel", "shelly.xml").resolve()
    text = original.read_text()
    lines = text.splitlines()
    assert sum(line.startswith("InnerModelPath") for line in lines) == 1
    patched = "\n".join(f"InnerModelPath={xml}" if line.startswith("InnerModelPath") else line for line in lines)
    conf = tmp_path / "shelly_laserrgbd.conf"
    conf.write_text(patched + "\n")
    cfg = load_config(LaserRGBD, str(conf))
    s = load_settings(cfg)
    assert (s.lasers[0].component, s.lasers[0].node_id) == ("laser", "laserPose")
    assert [(c.component, c.node_id) for c in s.cameras] == [("rgbd", "rgbd")]
    assert s.odometry == "omnirobot" and s.base_id == "robot"
    assert s.spec.laser_size == 200 and s.spec.min_range == 100 and s.spec.max_range == 2000
    assert (s.spec.min_height, s.spec.max_height, s.spec.min_height_neg) == (200, 2000, -200)
    assert cfg["UpdateJoint"] is True and cfg["JointMotorProxy"] == "jointmotor"
    ice = [w for w in cfg.warnings if "Ice." in w]
    assert len(ice) == 6, cfg.warnings
    assert not [w for w in cfg.warnings if "Ice." not in w], cfg.warnings  # nothing else is unknown

    # the original, unchanged: its /home/robocomp InnerModel does not exist here -> ConfigError at InnerModelPath
    from rclaser.components.runtime.conf import ConfigError

    assert original.read_text() == text
    with pytest.raises(ConfigError) as err:
        cfg = load_config(LaserRGBD, str(original))  # the component checks its settings while loading
        load_settings(cfg)
    assert "InnerModelPath" in str(err.value) and "ursusInWorld.xml" in str(err.value)
    assert err.value.key == "InnerModelPath"


# ---------------------------------------------------------------- 6. start-up errors
GOOD = {
    "InnerModelPath": "robot.xml", "LaserBaseID": "robot", "LaserSize": "360", "MinRange": "100",
    "MaxRange": "4000", "MinHeight": "100", "MaxHeight": "1800", "MinHeightNeg": "-100",
    "RGBDNumber": "1", "RGBDProxy1": "cam1", "RGBDID1": "rgbd",
}
BAD_CASES = {
    "height-band": ({"MinHeight": "1900"}, ["MinHeight", "MaxHeight"]),
    "laser-size-0": ({"LaserSize": "0"}, ["LaserSize"]),
    "fov-0": ({"FOV": "0"}, ["FOV"]),
    "fov-7": ({"FOV": "7"}, ["FOV"]),
    "min-range-equal": ({"MinRange": "4000"}, ["MinRange", "MaxRange"]),
    "min-range-above": ({"MinRange": "5000"}, ["MinRange", "MaxRange"]),
    "rgbdid-not-rgbd": ({"RGBDID1": "laser"}, ["RGBDID1"]),
    "proxy2-without-id2": ({"RGBDNumber": "2", "RGBDProxy2": "cam2"}, ["RGBDProxy2", "RGBDID2"]),
    "missing-innermodel": ({"InnerModelPath": "nowhere/robot.xml"}, ["InnerModelPath"]),
    "broken-innermodel": ({"InnerModelPath": "BROKEN"}, ["InnerModelPath"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(BAD_CASES))
def test_impossible_values_exit_2_before_serving(tmp_path, case):
    changes, keys = BAD_CASES[case]
    (tmp_path / "robot.xml").write_text(XML)
    values = dict(GOOD, **changes)
    if values["InnerModelPath"] == "BROKEN":
        values["InnerModelPath"] = str(shared("data", "innermodel", "broken_ursus.xml").resolve())
    conf = tmp_path / f"{case}.conf"
    lines = [f"{k} = {v}" for k, v in values.items()] + ["Zenoh.Scouting = false"]
    conf.write_text("\n".join(lines) + "\n")
    line_of = {k: i + 1 for i, k in enumerate(values)}
    try:
        proc = subprocess.run([sys.executable, "-m", "rclaser.components.laserrgbd", str(conf)],
                              capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"{case}: the component started instead of refusing the .conf: {e.stderr!r}")
    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, err)
    assert "serving" not in err, err
    named = [k for k in keys if re.search(rf"\b{re.escape(k)}\b", err)]
    assert named, f"{case}: stderr names none of {keys}: {err}"
    located = [k for k in keys if k in line_of and f"{conf}:{line_of[k]}" in err]
    assert located, f"{case}: stderr does not give {conf}:<line of {keys}>: {err}"
    if case == "missing-innermodel":
        assert "nowhere" in err and "robot.xml" in err, err
    if case == "broken-innermodel":
        assert re.search(r"broken_ursus\.xml:29\b", err) or re.search(r"line 29\b", err), err


# ---------------------------------------------------------------- 7. --help
TABLE_I = ["InnerModelPath", "RGBDNumber", "LaserBaseID", "MinHeight", "MaxHeight", "MinHeightNeg", "LaserSize",
           "MinRange", "MaxRange", "FOV", "RGBDProxy{n}", "RGBDID{n}", "laserRGBComp.Endpoints", "DecimationLevel",
           "MaxFrameAge", "PublishRate", "MotionCompensation", "MemoryTime", "DifferentialRobotProxy"]


@pytest.mark.slow
def test_help_lists_every_table_i_key():
    proc = subprocess.run([sys.executable, "-m", "rclaser.components.laserrgbd", "--help"], capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    listed = set(re.findall(r"^\s+(\S+)\s", out, flags=re.M))
    missing = []
    for key in TABLE_I:
        if key.endswith("{n}"):
            stem = re.escape(key[:-3])
            if not re.search(rf"^\s+{stem}(\{{n\}}|N|<n>|\d)\s", out, flags=re.M):
                missing.append(key)
        elif key not in listed:
            missing.append(key)
    assert not missing, f"--help does not list {missing}:\n{out}"



def test_a_start_up_backlog_is_not_taken_for_a_clock_offset():
    """The clock offset is the lowest (arrival - sent) over a window of messages: one fast message proves
    the clocks close; slow ones (a receiver busy starting up) say nothing until a full window of them
    has been seen over SETTLE_S s, so a camera on this host is not declared off by the delay of its
    first frames (nor by a start-up stall longer than a window: its JIT compiling)."""
    from rclaser.components.laserrgbd.clocks import OFFSET_WINDOW, SAME_CLOCK_NS, SETTLE_S

    t = 1_700_000_000 * 10**9
    src = CameraSource("camera", "cam", "level")
    for k in range(OFFSET_WINDOW - 1):  # frames sent 400 ms before their arrival: a backlog or a clock ahead
        src.admit(t + k, Arrival(0.0, t + k + 400_000_000, t + k))
    assert not src.same_clock and not src.clock_settled  # not compensated, not yet reported
    src.admit(t, Arrival(0.0, t + 1_000_000, t))  # then one arrives in 1 ms: one clock
    assert src.same_clock and abs(src.offset_ns) <= SAME_CLOCK_NS
    ahead = CameraSource("camera", "far", "level")
    for k in range(OFFSET_WINDOW):  # a whole window 400 ms late, within SETTLE_S: a stall, or a clock?
        ahead.admit(t + k, Arrival(k * 0.01, t + k + 400_000_000, t + k))
    assert not ahead.clock_settled
    for k in range(OFFSET_WINDOW):  # ... still late after SETTLE_S: a clock 400 ms behind (or a stalled link)
        ahead.admit(t + k, Arrival(SETTLE_S + k * 0.01, t + k + 400_000_000, t + k))
    assert ahead.clock_settled and not ahead.same_clock and ahead.offset_ns == -400_000_000
    bare = CameraSource("camera", "bare", "level")  # a sender that stamps nothing: unmeasured, said after a window
    for k in range(OFFSET_WINDOW):
        assert not bare.clock_settled
        bare.admit(t + k, Arrival(k * SETTLE_S / (OFFSET_WINDOW - 1), t + k, None))
    assert bare.clock_settled and bare.offset_ns is None and not bare.same_clock
