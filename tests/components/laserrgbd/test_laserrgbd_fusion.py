"""The fused virtual laser (rclaser.components.laserrgbd.fusion) against the float64 reference of the spec
(tests/fusion_reference.py), on real depth frames and on analytic synthetic scenes.

Base frame (InnerModel): X right, Y up, Z forward, mm; floor at y = 0; beam angle atan2(x, z), rad.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_reference import FREE, HIT, UNKNOWN, RefScan, assert_scans_match, beam_centres, reference_scan
from rclaser.components.lib.camera import PinholeCamera
from rgbd_data import iter_real_frames, real_frame
from synthetic_scenes import (
    Box,
    Cylinder,
    Pit,
    Scene,
    beam_sectors,
    camera_pose,
    disk_min_range_in_sector,
    floor_extent_top_row,
    person,
    pit_near_edge_range,
    pole,
    pose,
    rect_min_range_in_sector,
    render_depth,
    table,
)

LIMITS = dict(min_range=100.0, max_range=4000.0, min_height=100.0, max_height=1800.0, min_height_neg=-100.0)
K = dict(fx=525.0, fy=525.0, cx=319.5, cy=239.5)
W, H = 640, 480
HALF_HFOV = math.atan(319.5 / 525.0)  # a level camera's pixels span [-HALF_HFOV, +HALF_HFOV] in beam angle
PIXEL_ANGLE = 1.0 / 525.0  # rad between pixel columns, at most
TOL = 12.0  # mm, analytic truth vs a scan of rounded-mm pixels sampled every PIXEL_ANGLE


@pytest.fixture(scope="module")
def fusion():
    from rclaser.components.laserrgbd import fusion

    return fusion


# ---------------------------------------------------------------- helpers
def frame(depth: np.ndarray, T: np.ndarray, *, depth_factor: float = 1.0, **k) -> dict:
    """A reference frame dict (intrinsics default to K)."""
    return dict(depth=depth, depth_factor=depth_factor, T_base_cam=T, **(k or K))


def synthetic_frame(scene: Scene, T: np.ndarray) -> dict:
    return frame(render_depth(scene, T_base_cam=T, width=W, height=H, **K), T)


def implementation_scan(fusion, frames: list[dict], *, laser_size: int, fov: float, decimation: int = 1,
                        points: tuple = (), **limits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dist, state, near) of the implementation for the same inputs as reference_scan."""
    spec = fusion.ScanSpec(laser_size=laser_size, fov=fov, **limits)
    parts = []
    for f in frames:
        h, w = f["depth"].shape
        cam = PinholeCamera(width=w, height=h, fx=f["fx"], fy=f["fy"], cx=f["cx"], cy=f["cy"])
        proj = fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=f["T_base_cam"], decimation=decimation)
        part = proj.project(f["depth"], depth_factor=f["depth_factor"])
        assert part.hit.shape == part.far.shape == part.near.shape == (laser_size,)
        parts.append(part)
    parts += [fusion.points_partial(np.asarray(p, dtype=np.float64), spec=spec) for p in points]
    dist, state, near = fusion.combine(parts, spec=spec)
    assert dist.dtype == np.float32 and state.dtype == np.uint8 and near.dtype == np.float32
    return dist, state, near


def compare(fusion, frames: list[dict], *, laser_size: int = 360, fov: float = 2 * np.pi, decimation: int = 1,
            points: tuple = (), limits: dict = LIMITS) -> RefScan:
    """Run the implementation and the reference on the same inputs, assert they match, return the reference."""
    kw = dict(laser_size=laser_size, fov=fov, decimation=decimation, points=points, **limits)
    ref = reference_scan(frames, **kw)
    got = implementation_scan(fusion, frames, **kw)
    angles = (fusion.ScanSpec(laser_size=laser_size, fov=fov, **limits)).angles()
    assert_scans_match(ref, (angles, *got))
    return ref


def straddles(sector: np.ndarray, edges: list[float], margin: float = 2 * PIXEL_ANGLE) -> bool:
    """True if any silhouette edge angle lies within the sector widened by margin (wrap-aware)."""
    a0, a1 = sector
    return any((e - (a0 - margin)) % (2 * np.pi) < (a1 - a0 + 2 * margin) for e in edges)


def rect_edges(b: Box) -> list[float]:
    """Silhouette edge angles (the extreme corner angles) of a box seen from the base origin."""
    corners = [(x, z) for x in (b.x0, b.x1) for z in (b.z0, b.z1)]
    mid = math.atan2((b.x0 + b.x1) / 2, (b.z0 + b.z1) / 2)
    rel = [(math.atan2(x, z) - mid + np.pi) % (2 * np.pi) - np.pi for x, z in corners]
    return [mid + min(rel), mid + max(rel)]


def disk_edges(c: Cylinder) -> list[float]:
    mid, half = math.atan2(c.x, c.z), math.asin(c.radius / math.hypot(c.x, c.z))
    return [mid - half, mid + half]


def check_analytic(dist: np.ndarray, state: np.ndarray, *, fov: float, boxes=(), disks=(), covered=None,
                   tol: float = TOL) -> int:
    """Check every beam against the nearest planar range of the boxes/disks in its sector, skipping beams that
    straddle a silhouette edge or are not (fully) seen by a camera (covered(sector) -> bool). Returns #checked."""
    edges = [e for b in boxes for e in rect_edges(b)] + [e for c in disks for e in disk_edges(c)]
    checked = 0
    for i, sector in enumerate(beam_sectors(len(dist), fov)):
        if straddles(sector, edges) or (covered is not None and not covered(sector)):
            continue
        expected = min([rect_min_range_in_sector(b.x0, b.x1, b.z0, b.z1, *sector) for b in boxes]
                       + [disk_min_range_in_sector(c.x, c.z, c.radius, *sector) for c in disks] + [np.inf])
        if expected <= LIMITS["max_range"]:
            assert state[i] == HIT and abs(dist[i] - expected) <= tol, (i, sector, state[i], dist[i], expected)
        else:
            assert state[i] != HIT, (i, sector, state[i], dist[i])
        checked += 1
    return checked


def level_coverage(yaws: list[float]):
    """covered(sector): the sector lies inside the horizontal FOV of a level camera at one of the yaws."""
    def covered(sector: np.ndarray) -> bool:
        for yaw in yaws:
            lo = (sector[0] - yaw + np.pi) % (2 * np.pi) - np.pi
            if -HALF_HFOV + PIXEL_ANGLE <= lo and lo + (sector[1] - sector[0]) <= HALF_HFOV - PIXEL_ANGLE:
                return True
        return False
    return covered


# ---------------------------------------------------------------- real frames
REAL_POSES = [
    camera_pose(0, 1000, 0),  # forward at 1 m
    camera_pose(150, 800, -100, yaw=math.radians(-100), pitch=math.radians(20)),  # crosses the 240 deg FOV edge
    camera_pose(-120, 1200, 50, yaw=math.radians(160), pitch=math.radians(10)),  # crosses the +-pi seam
]
SCAN_CASES = [(2 * np.pi, 360), (2 * np.pi, 100), (math.radians(240), 360), (math.radians(240), 100),
              (math.radians(90), 360), (math.radians(90), 100)]
SCAN_IDS = [f"{round(math.degrees(f))}deg-{n}" for f, n in SCAN_CASES]


@pytest.mark.slow
@pytest.mark.parametrize("decimation", [1, 3])
@pytest.mark.parametrize(("fov", "laser_size"), SCAN_CASES, ids=SCAN_IDS)
def test_real_frames_match_reference(fusion, fov, laser_size, decimation):
    """Every real frame, seen by three cameras at different poses, fused by the implementation = the reference."""
    n = 0
    for f in iter_real_frames():
        frames = [frame(f.depth, T, depth_factor=f.depth_factor, fx=f.fx, fy=f.fy, cx=f.cx, cy=f.cy)
                  for T in REAL_POSES]
        try:
            ref = compare(fusion, frames, laser_size=laser_size, fov=fov, decimation=decimation)
        except AssertionError as e:
            raise AssertionError(f"frame {f.name}: {e}") from None
        assert (ref.state == HIT).any(), f.name
        n += 1
    assert n >= 15


@pytest.mark.slow
def test_real_frame_single_camera_forward(fusion):
    """A single forward camera per real frame (its own partial), full circle, every pixel."""
    n = 0
    for f in iter_real_frames():
        compare(fusion, [frame(f.depth, REAL_POSES[0], depth_factor=f.depth_factor, fx=f.fx, fy=f.fy, cx=f.cx,
                               cy=f.cy)])
        n += 1
    assert n >= 20, f"only {n} real frames were fused"


def test_five_people_hand_checked(fusion):
    """pcl five_people: a level camera at 1000 mm puts the corridor floor at y = -100..+50 mm (the real camera
    was slightly tilted), so the band here is 200..1800 mm and holes below -200 mm. The five people are HIT at
    about 2-3 m, and the corridor between the second and third person is FREE over the floor the camera saw:
    from about 2.2 m (its lowest row, 24.5 deg below the horizon from 1 m up) to nearly MaxRange."""
    f = real_frame("pcl_single_frames/five_people_depth")
    limits = dict(LIMITS, min_height=200.0, min_height_neg=-200.0)
    ref = compare(fusion, [frame(f.depth, camera_pose(0, 1000, 0), fx=f.fx, fy=f.fy, cx=f.cx, cy=f.cy)],
                  limits=limits)
    dist, state = ref.dist, ref.state
    step = 2 * np.pi / 360
    beam = {col: int((math.atan((col - f.cx) / f.fx) + np.pi) // step) for col in (80, 195, 330, 420, 540)}
    for col in (80, 195, 330, 420):  # the four people at 2-3 m
        near = range(beam[col] - 2, beam[col] + 3)
        assert all(state[i] == HIT and 2000 <= dist[i] <= 3000 for i in near), (col, dist[near], state[near])
    right = range(beam[540] - 2, beam[540] + 3)  # the nearest person, on the right, at about 1.9 m
    assert all(state[i] == HIT and 1750 <= dist[i] <= 2100 for i in right), (dist[right], state[right])
    assert (state[172:175] == FREE).all() and (dist[172:175] > 3900).all() and (dist[172:175] <= 4000).all()
    assert (ref.near[172:175] > 1900).all() and (ref.near[172:175] < 2600).all(), ref.near[172:175]
    assert (state[:140] == UNKNOWN).all() and (state[220:] == UNKNOWN).all()


# ---------------------------------------------------------------- synthetic scenes, analytic truth
@pytest.mark.parametrize("decimation", [1, 3])
def test_boxes(fusion, decimation):
    boxes = [Box(-400, 600, 0, 1000, 1500, 1900), Box(-900, -700, 0, 600, 1200, 1500), Box(500, 900, 0, 80, 900, 1000)]
    ref = compare(fusion, [synthetic_frame(Scene(boxes=boxes), camera_pose(0, 600, 0))], decimation=decimation)
    # the low box (80 mm tall) is below MinHeight: not an obstacle
    n = check_analytic(ref.dist, ref.state, fov=2 * np.pi, boxes=boxes[:2], covered=level_coverage([0.0]))
    assert n > 40
    assert (ref.state == HIT).sum() > 30


def test_table_on_thin_legs(fusion):
    """The top slab (700-740 mm) is HIT at the top's near edge range; beyond the table only floor (FREE)."""
    parts = table(-500, 500, 1200, 2000)
    ref = compare(fusion, [synthetic_frame(Scene(boxes=parts), camera_pose(0, 1000, 0))])
    n = check_analytic(ref.dist, ref.state, fov=2 * np.pi, boxes=parts[:1], covered=level_coverage([0.0]))
    assert n > 40
    i = 180  # beam [0, 1 deg): the table's front face at z = 1200
    assert ref.state[i] == HIT and abs(ref.dist[i] - 1200) < 2


def test_legs_only_and_thin_poles(fusion):
    """Thin poles (r 20 mm) are HIT in the beam of their centre at |c| - r; other beams see only floor."""
    poles = [pole(300, 2500), pole(-800, 1800), pole(640, 1100, radius=15)]
    for decimation in (1, 3):
        ref = compare(fusion, [synthetic_frame(Scene(cylinders=poles), camera_pose(0, 900, 0))],
                      decimation=decimation)
        for p in poles:
            i = int((math.atan2(p.x, p.z) + np.pi) // (2 * np.pi / 360))
            assert ref.state[i] == HIT and abs(ref.dist[i] - (math.hypot(p.x, p.z) - p.radius)) < 5, (p, ref.dist[i])
        assert (ref.state == HIT).sum() <= 2 * len(poles)
        check_analytic(ref.dist, ref.state, fov=2 * np.pi, disks=poles, covered=level_coverage([0.0]))


def test_person_cylinder_two_overlapping_cameras(fusion):
    """A person in the overlap of two cameras (yaw 0 and 40 deg, slightly offset) is HIT at its analytic range."""
    people = [person(700, 2000), person(-600, 2600)]
    scene = Scene(cylinders=people)
    frames = [synthetic_frame(scene, camera_pose(-80, 1000, 0)),
              synthetic_frame(scene, camera_pose(80, 1000, 30, yaw=math.radians(40)))]
    ref = compare(fusion, frames)
    n = check_analytic(ref.dist, ref.state, fov=2 * np.pi, disks=people, covered=level_coverage([0.0]), tol=15)
    assert n > 40
    compare(fusion, frames, laser_size=100, fov=math.radians(90), decimation=3)


def test_pit_negative_obstacle(fusion):
    """A pit 300 mm deep, near edge at z = 1500: HIT at the nearest visible pit bottom, i.e. the ray grazing the
    near edge, at (1500 / cos a) * (h + 300) / h; the floor around it is not an obstacle."""
    h, pit = 1000.0, Pit(-600, 600, 1500, 2500, depth=300)
    ref = compare(fusion, [synthetic_frame(Scene(pits=[pit]), camera_pose(0, h, 0, pitch=math.radians(30)))])
    checked = 0
    for i, (a0, a1) in enumerate(beam_sectors(360, 2 * np.pi)):
        if max(abs(a0), abs(a1)) > math.radians(10):
            continue
        a_near = 0.0 if a0 <= 0 < a1 else min(abs(a0), abs(a1))
        expected = pit_near_edge_range(1500 / math.cos(a_near), h, pit.depth)
        assert ref.state[i] == HIT and expected - 5 <= ref.dist[i] <= expected + 20, (i, ref.dist[i], expected)
        checked += 1
    assert checked >= 18
    no_pit = compare(fusion, [synthetic_frame(Scene(), camera_pose(0, h, 0, pitch=math.radians(30)))])
    assert not (no_pit.state == HIT).any()


@pytest.mark.slow
@pytest.mark.parametrize(("fov", "laser_size"), [(2 * np.pi, 360), (2 * np.pi, 100), (math.radians(240), 100)])
def test_four_cameras_gaps_are_unknown_and_wrap(fusion, fov, laser_size):
    """Four level cameras at yaw 0, +-90, 180 deg: beams in the gaps are UNKNOWN (never FREE); a box straight
    behind the robot straddles +-pi and lands in beams 0.. and ..N-1 at its analytic range."""
    yaws = [0.0, math.pi / 2, math.pi, -math.pi / 2]
    boxes = [Box(-300, 300, 0, 1200, -2300, -2000), Box(1500, 1800, 0, 1500, -200, 400)]
    scene = Scene(boxes=boxes, cylinders=[person(-300, 2200)])
    ref = compare(fusion, [synthetic_frame(scene, camera_pose(0, 800, 0, yaw=y)) for y in yaws],
                  laser_size=laser_size, fov=fov)
    covered = level_coverage(yaws)
    sectors = beam_sectors(laser_size, fov if abs(fov - 2 * np.pi) > 1e-3 else 2 * np.pi)
    for i, s in enumerate(sectors):
        if not any(covered(np.array([a, a])) for a in np.linspace(s[0], s[1], 20)):
            assert ref.state[i] == UNKNOWN and ref.dist[i] == LIMITS["max_range"], (i, s)
    assert (ref.state == UNKNOWN).sum() >= laser_size * 0.2
    checked = check_analytic(ref.dist, ref.state, fov=sectors[-1][1] - sectors[0][0], boxes=boxes,
                             disks=scene.cylinders, covered=covered)
    assert checked > 0.4 * laser_size
    if fov == 2 * np.pi:
        assert ref.state[0] == HIT and ref.state[-1] == HIT


def test_pole_at_the_seam_is_not_duplicated(fusion):
    """Thin poles behind the robot: at the centre of beam 0, of beam N-1, and exactly at +-pi."""
    n, w = 360, 2 * np.pi / 360
    T = camera_pose(0, 900, 0, yaw=math.pi)
    for angle, beams in ((-np.pi + w / 2, {0}), (np.pi - w / 2, {n - 1}), (np.pi, {0, n - 1})):
        p = pole(3000 * math.sin(angle), 3000 * math.cos(angle), radius=10)
        ref = compare(fusion, [synthetic_frame(Scene(cylinders=[p]), T)], laser_size=n)
        assert set(np.flatnonzero(ref.state == HIT)) == beams, (angle, np.flatnonzero(ref.state == HIT))
        assert all(abs(ref.dist[i] - 2990) < 5 for i in beams)


def test_tilted_camera_floor_only_is_free_to_its_extent(fusion):
    """A camera 1 m up tilted 45 deg down sees only floor: FREE beams at the floor's observed extent
    (the top row's farthest floor point, about 2.7 m ahead), not MaxRange; beyond the image UNKNOWN."""
    T = camera_pose(0, 1000, 0, pitch=math.radians(45))
    ref = compare(fusion, [synthetic_frame(Scene(), T)])
    assert not (ref.state == HIT).any()
    for i, s in enumerate(beam_sectors(360, 2 * np.pi)):
        if max(abs(s[0]), abs(s[1])) < math.radians(28):
            expected = floor_extent_top_row(T_base_cam=T, width=W, sector=tuple(s), **K)
            assert ref.state[i] == FREE and abs(ref.dist[i] - expected) < 2, (i, ref.dist[i], expected)
            assert 2600 < ref.dist[i] < 3100
        elif max(abs(s[0]), abs(s[1])) > math.radians(60):
            assert ref.state[i] == UNKNOWN
    compare(fusion, [synthetic_frame(Scene(), T)], decimation=3, laser_size=100, fov=math.radians(90))


def test_robot_body_closer_than_min_range_is_not_a_hit(fusion):
    """A sensor mount in the band (y up to 450 mm) but within 100 mm of the base origin: FREE, not HIT."""
    body = Box(-40, 40, 0, 450, 40, 90)
    T = camera_pose(0, 500, 0, pitch=math.radians(45))
    ref = compare(fusion, [synthetic_frame(Scene(boxes=[body]), T)])
    pts = ref.points
    in_band = (pts.r < LIMITS["min_range"]) & (pts.y >= LIMITS["min_height"])
    assert in_band.sum() > 100  # the body is really in view and in the height band
    assert not (ref.state == HIT).any()
    assert (ref.state[170:190] == FREE).all()


def test_all_zero_depth_is_unknown(fusion):
    """No valid pixel: every beam UNKNOWN at MaxRange, also for cameras away from the base origin (an invalid
    pixel must not become a point at the camera's own position)."""
    zero = np.zeros((H, W), np.uint16)
    poses = [camera_pose(), camera_pose(yaw=2.0), camera_pose(300, 800, -400, yaw=-1.0), camera_pose(0, 500, 50)]
    for fov, n in SCAN_CASES[:3]:
        for decimation in (1, 3):
            ref = compare(fusion, [frame(zero, T) for T in poses], laser_size=n, fov=fov, decimation=decimation)
            assert (ref.state == UNKNOWN).all() and (ref.dist == LIMITS["max_range"]).all()


def test_invalid_pixels_add_nothing(fusion):
    """A camera away from the base origin whose image is valid only in its left half: the beams it sees only
    through zero pixels stay UNKNOWN (no point at the camera's position, r = 500 mm, 800 mm high)."""
    T = camera_pose(300, 800, -400, yaw=math.radians(-60))
    depth = render_depth(Scene(boxes=[Box(-2500, -1500, 0, 1500, -1500, 1500)]), T_base_cam=T, width=W, height=H, **K)
    depth[:, W // 2:] = 0
    ref = compare(fusion, [frame(depth, T)])
    i_cam = int((math.atan2(300, -400) + np.pi) // (2 * np.pi / 360))  # the camera's own direction, 143 deg
    assert ref.state[i_cam] == UNKNOWN


def test_laser_points(fusion):
    """Laser points are base-frame: an obstacle iff MinRange <= r <= MaxRange, with no height filter; a point
    with no ray (nearer than MinRange, or beyond MaxRange) proves nothing: its beam stays unknown."""
    w = 2 * np.pi / 360

    def at(i: int, r: float, y: float = 300.0) -> list[float]:  # a point at beam i's centre
        a = -np.pi + (i + 0.5) * w
        return [r * math.sin(a), y, r * math.cos(a)]

    pts = np.array([at(10, 1500), at(10, 1200, y=5000), at(20, 50), at(30, 6000), at(40, 3999), at(50, 99.9),
                    [0.0, 0.0, -1000.0], at(200, 2500, y=-900)])
    ref = compare(fusion, [], points=(pts,))
    expect = {10: (HIT, 1200), 40: (HIT, 3999), 0: (HIT, 1000), 200: (HIT, 2500)}
    for i, (state, dist) in expect.items():
        assert ref.state[i] == state and abs(ref.dist[i] - dist) < 1e-6, (i, ref.state[i], ref.dist[i])
    assert (ref.state == UNKNOWN).sum() == 360 - len(expect)  # beams 20, 30 and 50 among them
    # laser points fused with a camera
    scene = Scene(boxes=[Box(-400, 600, 0, 1000, 1500, 1900)])
    compare(fusion, [synthetic_frame(scene, camera_pose(0, 600, 0))], points=(pts, pts[:3] * 0.5))
    compare(fusion, [], points=(pts,), laser_size=100, fov=math.radians(240))


@pytest.mark.parametrize(("fov", "n"), [(2 * np.pi, 360), (2 * np.pi, 100), (math.radians(240), 360), (1.0, 7)])
def test_beam_angles_are_centres(fusion, fov, n):
    angles = (fusion.ScanSpec(laser_size=n, fov=fov, **LIMITS)).angles()
    assert angles.dtype == np.float32 and angles.shape == (n,)
    assert np.all(np.diff(angles) > 0)
    assert abs(angles[0] - (-fov / 2 + fov / (2 * n))) < 1e-6
    np.testing.assert_allclose(angles, -fov / 2 + (np.arange(n) + 0.5) * fov / n, atol=1e-6)


def test_camera_pose_is_innermodel_convention():
    """synthetic_scenes.pose = innermodel.geometry.pose_matrix; pitch > 0 looks down, yaw > 0 towards +X."""
    from innermodel.geometry import pose_matrix

    np.testing.assert_allclose(pose(10, 20, 30, 0.3, -0.7, 0.2), pose_matrix(10, 20, 30, 0.3, -0.7, 0.2), atol=1e-12)
    forward = camera_pose(0, 0, 0, yaw=0.4, pitch=0.3)[:3, :3] @ [0, 0, 1]
    assert forward[1] < 0 and forward[0] > 0 and abs(math.atan2(forward[0], forward[2]) - 0.4) < 1e-12


def test_beam_state_values():
    from rclaser.interfaces.messages import BeamState

    assert (BeamState.HIT, BeamState.FREE, BeamState.UNKNOWN) == (HIT, FREE, UNKNOWN)


# ---------------------------------------------------------------- the tolerance helper itself
def _scene_frames() -> list[dict]:
    scene = Scene(boxes=[Box(-400, 600, 0, 1000, 1500, 1900)], cylinders=[person(-900, 2400), pole(900, 1300)])
    return [synthetic_frame(scene, camera_pose(0, 700, 0)),
            synthetic_frame(scene, camera_pose(50, 900, 0, yaw=0.5, pitch=0.2))]


@pytest.mark.slow
def test_assert_scans_match_accepts_float32_rounding_and_rejects_bugs():
    frames = _scene_frames()
    kw = dict(laser_size=360, fov=2 * np.pi, **LIMITS)
    ref = reference_scan(frames, **kw)
    assert assert_scans_match(ref, (ref.dist.astype(np.float32), ref.state)) == 0
    # float32 poses: perturbations of ~1e-7 are within the tolerance
    f32 = [dict(f, T_base_cam=f["T_base_cam"].astype(np.float32).astype(np.float64)) for f in frames]
    assert_scans_match(ref, tuple(reference_scan(f32, **kw))[1:])

    bugs = {
        "off-by-one beam": (np.roll(ref.dist, 1), np.roll(ref.state, 1)),
        "wrong sign of y": tuple(reference_scan([dict(f, depth=np.flipud(f["depth"])) for f in frames], **kw))[1:],
        "binned by round (half a beam)": tuple(reference_scan(
            [dict(f, T_base_cam=pose(ry=np.pi / 360) @ f["T_base_cam"]) for f in frames], **kw))[1:],
        "dist 2 mm short": (ref.dist - 2.0 * (ref.state == HIT), ref.state),
        "gap reported FREE": (ref.dist, np.where(ref.state == UNKNOWN, FREE, ref.state).astype(np.uint8)),
        "the blind zone claimed observed": (ref.dist, ref.state,
                                            np.where(ref.state == FREE, LIMITS["min_range"], ref.near)),
        "a near limit past the hit": (ref.dist, ref.state, np.where(ref.state == HIT, ref.dist + 50.0, ref.near)),
        "free beyond the farthest floor": (np.where(ref.state == FREE, LIMITS["max_range"], ref.dist), ref.state),
    }
    assert (ref.state == FREE).any() and (ref.near[ref.state == FREE] > LIMITS["min_range"] + 100).any()
    for name, got in bugs.items():
        with pytest.raises(AssertionError):
            assert_scans_match(ref, got)
            pytest.fail(f"the helper accepted: {name}")
    edges = beam_centres(ref.limits) - ref.limits.width / 2
    with pytest.raises(AssertionError):
        assert_scans_match(ref, (edges, ref.dist, ref.state))
