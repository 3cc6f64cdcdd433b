"""The compiled fusion kernel (rclaser.components.laserrgbd.kernel) on its own terms: its float32 atan2, its
accumulator layout at awkward beam counts, motion folded into the rays, the input layouts it accepts, and the
disk-cache fallback. The scans themselves are compared with the float64 reference (tests/fusion_reference.py)
here and, through CameraProjector, in tests/test_fusion.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fusion_reference import assert_scans_match, reference_scan
from rclaser.components.laserrgbd import fusion, kernel
from rclaser.components.lib.camera import PinholeCamera
from rgbd_data import iter_real_frames
from synthetic_scenes import Box, Scene, camera_pose, person, pole, render_depth

LIMITS = dict(min_range=100.0, max_range=4000.0, min_height=100.0, max_height=1800.0, min_height_neg=-100.0)
K = dict(fx=525.0, fy=525.0, cx=319.5, cy=239.5)
W, H = 640, 480


def frame(depth: np.ndarray, T: np.ndarray, *, depth_factor: float = 1.0, **k) -> dict:
    """A reference frame dict (intrinsics default to K)."""
    return dict(depth=depth, depth_factor=depth_factor, T_base_cam=T, **(k or K))


def synthetic_frame(scene: Scene, T: np.ndarray) -> dict:
    return frame(render_depth(scene, T_base_cam=T, width=W, height=H, **K), T)


def compare(frames: list[dict], *, laser_size: int, fov: float, decimation: int = 1) -> None:
    """CameraProjector.project + combine = the float64 reference, for the same frames."""
    spec = fusion.ScanSpec(laser_size=laser_size, fov=fov, **LIMITS)
    parts = []
    for f in frames:
        cam = PinholeCamera(width=W, height=H, fx=f["fx"], fy=f["fy"], cx=f["cx"], cy=f["cy"])
        proj = fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=f["T_base_cam"], decimation=decimation)
        parts.append(proj.project(f["depth"], depth_factor=f["depth_factor"]))
    ref = reference_scan(frames, laser_size=laser_size, fov=fov, decimation=decimation, **LIMITS)
    assert_scans_match(ref, (spec.angles(), *fusion.combine(parts, spec=spec)))


def _scene() -> Scene:
    return Scene(boxes=[Box(-400, 600, 0, 1000, 1500, 1900), Box(-2300, -2000, 0, 1500, -800, 900)],
                 cylinders=[person(-900, 2400), pole(900, 1300), pole(0, -2500)])


def test_atan2_f32_error_is_within_float32_rounding():
    a = np.linspace(-np.pi, np.pi, 400_001)
    for r in (1e-3, 1.0, 137.0, 4000.0, 6.5e4):
        x, z = (r * np.sin(a)).astype(np.float32), (r * np.cos(a)).astype(np.float32)
        got = kernel.atan2_f32(x, z).astype(np.float64)
        exact = np.arctan2(x.astype(np.float64), z.astype(np.float64))
        err = np.abs(got - exact)
        err = np.minimum(err, 2 * np.pi - err)  # -pi and +pi are the same direction
        assert err.max() <= kernel.ATAN_MAX_ERROR, (r, err.max())
    assert kernel.ATAN_MAX_ERROR <= 1.5 * np.spacing(np.float32(np.pi))  # 1.5 float32 steps at the seam
    axes = np.array([[0, 1], [1, 0], [0, -1], [-1, 0], [1, 1], [-1, -1], [0, 0]], np.float32)
    got = kernel.atan2_f32(axes[:, 0], axes[:, 1])
    np.testing.assert_allclose(got[:6], [0, np.pi / 2, np.pi, -np.pi / 2, np.pi / 4, -3 * np.pi / 4], atol=2e-7)
    assert got[6] == 0.0  # atan2(0, 0) = 0, as in the reference


@pytest.mark.slow
@pytest.mark.parametrize(("fov", "laser_size"), [(2 * np.pi, 1), (2 * np.pi, 2), (2 * np.pi, 255), (2 * np.pi, 256),
                                                 (2 * np.pi, 1023), (math.radians(200), 255), (0.3, 1), (1.0, 7)])
def test_beam_counts_around_the_accumulator_sizes(fov, laser_size):
    """Beam counts at and around powers of two (the dump bin must never alias a beam), one beam, tiny FOVs."""
    frames = [synthetic_frame(_scene(), camera_pose(0, 800, 0, yaw=y)) for y in (0.0, 2.1, -2.1)]
    compare(frames, laser_size=laser_size, fov=fov)
    compare(frames, laser_size=laser_size, fov=fov, decimation=2)


def _motion_matrix(dx: float, dz: float, da: float) -> np.ndarray:
    """The base-frame 4x4 of a planar motion as CameraProjector.points applies it."""
    c, s = math.cos(da), math.sin(da)
    return np.array([[c, 0, s, dx], [0, 1, 0, 0], [-s, 0, c, dz], [0, 0, 0, 1]], np.float64)


@pytest.mark.parametrize("decimation", [1, 3])
@pytest.mark.parametrize(("fov", "laser_size"), [(2 * np.pi, 360), (math.radians(240), 100)])
def test_motion_folded_into_the_rays_equals_the_moved_pose(fov, laser_size, decimation):
    """project(motion=m) = the reference of the same image seen from the pose moved by m (also across +-pi)."""
    spec = fusion.ScanSpec(laser_size=laser_size, fov=fov, **LIMITS)
    T = camera_pose(120, 900, -60, yaw=math.radians(150), pitch=math.radians(10))
    depth = render_depth(_scene(), T_base_cam=T, width=W, height=H, **K)
    proj = fusion.CameraProjector(spec=spec, camera=PinholeCamera(width=W, height=H, **K), base_from_camera=T,
                                  decimation=decimation)
    for motion in ((0.0, 0.0, 0.0), (35.0, -120.0, 0.0), (-80.0, 260.0, 0.4), (10.0, 5.0, -1.3)):
        got = fusion.combine([proj.project(depth, motion=motion)], spec=spec)
        ref = reference_scan([frame(depth, _motion_matrix(*motion) @ T)], laser_size=laser_size, fov=fov,
                             decimation=decimation, **LIMITS)
        assert_scans_match(ref, got)


def test_input_layouts_give_the_same_partial():
    """A read-only frame (as decoded from a message), non-contiguous and unaligned views, and a depth factor."""
    f = next(iter_real_frames())
    spec = fusion.ScanSpec(**LIMITS)
    cam = PinholeCamera(width=f.depth.shape[1], height=f.depth.shape[0], fx=f.fx, fy=f.fy, cx=f.cx, cy=f.cy)
    proj = fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=camera_pose(0, 1000, 0))
    base = proj.project(f.depth, depth_factor=f.depth_factor)
    ro = f.depth.copy()
    ro.setflags(write=False)
    wide = np.zeros((f.depth.shape[0], 2 * f.depth.shape[1]), np.uint16)
    wide[:, ::2] = f.depth
    raw = bytearray(1) + f.depth.tobytes()
    unaligned = np.frombuffer(raw, np.uint16, count=f.depth.size, offset=1).reshape(f.depth.shape)
    assert not unaligned.flags.aligned
    for depth in (ro, wide[:, ::2], np.asfortranarray(f.depth), unaligned):
        p = proj.project(depth, depth_factor=f.depth_factor)
        np.testing.assert_array_equal(p.hit, base.hit)
        np.testing.assert_array_equal(p.far, base.far)
        np.testing.assert_array_equal(p.near, base.near)
    ref = reference_scan([frame(f.depth, camera_pose(0, 1000, 0), depth_factor=2.5, fx=f.fx, fy=f.fy, cx=f.cx,
                                cy=f.cy)], laser_size=360, fov=2 * np.pi, **LIMITS)
    assert_scans_match(ref, fusion.combine([proj.project(f.depth, depth_factor=2.5)], spec=spec))


def test_no_writable_cache_folder_falls_back_to_no_disk_cache(monkeypatch):
    """numba raises at decoration when cache=True finds no writable folder; jit_cached then compiles without it."""
    from rclaser.components.lib import jit

    real = jit.numba.njit
    seen = []

    def njit(*args, cache=False, **options):
        seen.append(cache)
        if cache:
            raise RuntimeError("cannot cache function: no locator available")
        return real(*args, cache=cache, **options)

    monkeypatch.setattr(jit.numba, "njit", njit)

    def add(a, b):
        return a + b

    assert jit.jit_cached(add)(2, 3) == 5 and seen == [True, False]


def test_unusable_geometry_is_refused_before_the_kernel():
    """The kernel turns angles into indices: a pose, depth factor or motion giving inf or nan points is an error."""
    spec = fusion.ScanSpec(**LIMITS)
    cam = PinholeCamera(width=8, height=6, **K)
    bad = camera_pose()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=bad)
    proj = fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=camera_pose())
    depth = np.full((6, 8), 1000, np.uint16)
    for kw in (dict(depth_factor=np.inf), dict(depth_factor=1e30), dict(motion=(np.nan, 0.0, 0.0))):
        with pytest.raises(ValueError, match="usable geometry"):
            proj.project(depth, **kw)
    assert np.isfinite(proj.project(depth).hit).any()


@pytest.mark.parametrize("width", [W, W - 1])
def test_decimation_2_reads_pixel_pairs_or_single_pixels(width):
    """DecimationLevel 2 takes the low halves of uint32 pixel pairs when the width is even, else single pixels."""
    T = camera_pose(0, 800, 0, yaw=0.3)
    depth = np.ascontiguousarray(render_depth(_scene(), T_base_cam=T, width=W, height=H, **K)[:, :width])
    spec = fusion.ScanSpec(**LIMITS)
    cam = PinholeCamera(width=width, height=H, **K)
    proj = fusion.CameraProjector(spec=spec, camera=cam, base_from_camera=T, decimation=2)
    ref = reference_scan([frame(depth, T)], laser_size=360, fov=2 * np.pi, decimation=2, **LIMITS)
    assert_scans_match(ref, fusion.combine([proj.project(depth)], spec=spec))
