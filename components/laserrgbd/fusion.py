"""The fused virtual laser: depth images and point sensors binned into one planar scan.

No I/O. Frames: the LaserBaseID frame of the InnerModel (mm; X right, Y up, Z forward).
Beam i of N covers angles [-FOV/2 + i*FOV/N, -FOV/2 + (i+1)*FOV/N) and is reported at its
centre; angle 0 = forward (+Z), positive towards +X (a = atan2(x, z)).

What a beam claims is only what was observed in it (the paper's height band, MinRange <= r
<= MaxRange): an *obstacle* is a point with MinHeight <= y <= MaxHeight or y < MinHeightNeg
(a hole); a *floor* point, MinHeightNeg <= y < MinHeight, shows the band free above it out to
its range. A beam is a **hit** at its nearest obstacle; else **free** from its nearest to its
farthest floor point; else **unknown** (no floor and no obstacle: a ceiling, a wall beyond
MaxRange, the robot's body or nothing at all prove nothing). Each beam also carries its
**near** limit: the nearest floor point (for a hit, the nearest floor point before it, else
the hit itself): nearer than it the beam was not observed -- the blind zone under the
cameras, where a low box can stand unseen.

Per camera a ``CameraProjector`` precomputes, once per pose, each pixel's ray in the base
frame with the depth factor folded in -- as an outer sum of a per-column and a per-row term,
so no per-pixel table is streamed from memory -- and bins an image in one call of a compiled
kernel (kernel.py, numba): per row, a SIMD loop computes each pixel's point, beam (a float32
polynomial atan2) and class, then a scalar loop does two max-updates per pixel into an
accumulator partitioned like ``BeamBinner``'s (farthest floor, nearest obstacle, nearest
floor). Point sensors and lasers go through ``BeamBinner`` (numpy).

A source's result is a ``BeamPartial``; ``combine`` merges the partials of every fresh
source into (dist, state, near), so when one camera sends a new frame only it is recomputed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.scan import bin_centre_angles
from rclaser.interfaces.messages import BeamState

from . import kernel

TWO_PI = 2.0 * math.pi


#: the robot's own body as the fusion removes it: (half width, half depth, top) mm in the base frame -- the footprint's
#: box grown by a margin, up to the body's top plus it
Body = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class ScanSpec:
    """Geometry of the scan (the paper's Table I): lengths in mm, angles in rad.

    An obstacle is a point with min_height <= y <= max_height, or y < min_height_neg (a
    hole), at planar range min_range <= r <= max_range, outside the robot's ``body`` (None: no body).
    fov within 1e-3 of 2*pi is 2*pi.
    """

    laser_size: int = 360
    fov: float = TWO_PI
    min_range: float = 100.0
    max_range: float = 4000.0
    min_height: float = 100.0
    max_height: float = 1800.0
    min_height_neg: float = -100.0
    body: Body | None = None

    def __post_init__(self) -> None:
        if self.laser_size <= 0:
            raise ValueError(f"LaserSize must be > 0, got {self.laser_size}")
        if not 0 < self.fov <= TWO_PI + 1e-3:
            raise ValueError(f"FOV must be in (0, 2*pi], got {self.fov}")
        if abs(self.fov - TWO_PI) <= 1e-3:
            object.__setattr__(self, "fov", TWO_PI)
        if not 0 <= self.min_range < self.max_range:
            raise ValueError(f"need 0 <= MinRange < MaxRange, got {self.min_range}, {self.max_range}")
        if self.min_height > self.max_height:
            raise ValueError(f"MinHeight {self.min_height} > MaxHeight {self.max_height}")

    @property
    def full_circle(self) -> bool:
        """True when the beams cover the whole circle (angles wrap at +-pi)."""
        return self.fov == TWO_PI

    @property
    def beam_width(self) -> float:
        """Angle covered by one beam, rad."""
        return self.fov / self.laser_size

    def angles(self) -> np.ndarray:
        """(N,) float32 centre angle of each beam, rad, ascending."""
        return bin_centre_angles(self.laser_size, self.fov)


@dataclass
class BeamPartial:
    """One source's contribution, (N,) float32 mm each: hit, the nearest obstacle (inf = none); far,
    the farthest observed floor point (-inf = none); near, the nearest one (inf = none)."""

    hit: np.ndarray
    far: np.ndarray
    near: np.ndarray

    @classmethod
    def empty(cls, n: int) -> BeamPartial:
        """A source that saw nothing."""
        return cls(np.full(n, np.inf, np.float32), np.full(n, -np.inf, np.float32), np.full(n, np.inf, np.float32))


class BeamBinner:
    """Binning of planar points into beams (numpy), for point sensors, lasers and the memory; the same
    accumulator layout as the camera kernel: bins [0, N] the farthest floor r^2 (max of r^2), bins
    [stride, stride + N] the nearest obstacle (max of -r^2), bins [2 stride, 2 stride + N] the nearest
    floor (max of -r^2); bin N of each section collects points outside the FOV."""

    def __init__(self, spec: ScanSpec) -> None:
        self.spec = spec
        self.n = spec.laser_size
        self.half = np.float32(spec.fov / 2)
        self.inv_width = np.float32(spec.laser_size / spec.fov)
        self.min_r2 = np.float32(spec.min_range) ** 2
        self.max_r2 = np.float32(spec.max_range) ** 2

    def beam_index(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(P,) int32 beam of each point; N (a spare bin) for points outside the FOV."""
        a = np.arctan2(x, z)
        a += self.half
        a *= self.inv_width  # in [0, N] on the full circle
        if self.spec.full_circle:
            # a = +pi sits exactly on the wrap boundary between beam N-1 and beam 0: N-1;
            # the min and the cast to int32 in one pass
            idx = np.empty(a.shape, np.int32)
            np.minimum(a, np.float32(self.n - 1), out=idx, casting="unsafe")
            return idx
        np.floor(a, out=a)  # points left of the FOV must go negative, not truncate to 0
        idx = a.astype(np.int32)
        u = idx.view(np.uint32)  # negative -> >= 2**31
        np.minimum(u, np.uint32(self.n), out=u)
        return idx

    @property
    def stride(self) -> int:
        """Bins per section of the accumulator: the power of two >= N + 1."""
        return 1 << self.n.bit_length()

    def partial(self, x: np.ndarray, z: np.ndarray, *, obstacle: np.ndarray, floor: np.ndarray) -> BeamPartial:
        """Bin base-frame points (P,) float32: ``obstacle`` (P,) bool ones are obstacle candidates,
        ``floor`` ones observed floor; both only at MinRange <= r <= MaxRange (others count nothing)."""
        acc = np.full(3 * self.stride, -np.inf, np.float32)
        r2 = x * x
        r2 += z * z
        in_range = (r2 >= self.min_r2) & (r2 <= self.max_r2)
        idx = self.beam_index(x, z)
        k = self.stride
        for section, mask, key in ((0, floor, r2), (k, obstacle, -r2), (2 * k, floor, -r2)):
            m = mask & in_range
            np.maximum.at(acc, idx[m] + section, key[m])
        n = self.n
        hit = np.sqrt(-acc[k: k + n]).astype(np.float32)
        far2 = acc[:n]
        far = np.where(far2 >= 0, np.sqrt(np.abs(far2)), -np.inf).astype(np.float32)
        near = np.sqrt(-acc[2 * k: 2 * k + n]).astype(np.float32)
        return BeamPartial(hit, far, near)


class CameraProjector:
    """Bins one camera's depth images into beams, for a fixed pose and intrinsics.

    base_from_camera: (4, 4) maps camera coordinates (X right, Y up, Z forward, mm) to
    LaserBaseID coordinates. decimation n: every n-th row and column (0 and 1: all). The spec's body: the robot's
    own points, which count nothing.
    """

    def __init__(self, *, spec: ScanSpec, camera: PinholeCamera, base_from_camera: np.ndarray,
                 decimation: int = 1) -> None:
        self.spec, self.camera = spec, camera
        self.step = max(1, int(decimation))
        self.binner = BeamBinner(spec)
        T = np.asarray(base_from_camera, np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"base_from_camera must be 4x4, got {T.shape}")
        if not np.isfinite(T).all():
            raise ValueError("base_from_camera must be finite")
        self.base_from_camera = T
        self.shape = (len(range(0, camera.height, self.step)), len(range(0, camera.width, self.step)))
        self._t = T[:3, 3].astype(np.float32)
        self._factor: float | None = None
        b = self.binner
        self.body = spec.body
        hw, hd, top = spec.body if spec.body is not None else (-1.0, -1.0, -1.0)
        self._limits = np.array([spec.min_height, spec.max_height, spec.min_height_neg, b.min_r2, b.half,
                                 b.inv_width, b.max_r2, hw, hd, top], np.float32)
        n = spec.laser_size  # out of the FOV: bin N; on the full circle a = +pi (rounded) is beam N-1
        below, above = (0, n - 1) if spec.full_circle else (n, n)
        self._bins = np.array([n, below, above, b.stride, 3 * b.stride], np.int32)  # the last: the dump bin
        kernel.warm_up()

    def _rays(self, depth_factor: float) -> tuple[np.ndarray, np.ndarray]:
        """Base-frame rays per raw depth unit as outer sums, ray[:, v, u] = col[:, u] + row[:, v]:
        col (3, W') and row (3, H') float32, cached per depth factor."""
        if depth_factor != self._factor:
            if not math.isfinite(depth_factor):
                raise ValueError(f"depth factor {depth_factor}: not a usable geometry")
            R = self.base_from_camera[:3, :3] * depth_factor
            xu, yv = self.camera.ray_terms(self.step)
            col, row = (R[:, 0:1] * xu).astype(np.float32), (R[:, 1:2] * yv + R[:, 2:3]).astype(np.float32)
            _check_reach(col, row, self._t, f"depth factor {depth_factor}")
            self._col, self._row, self._factor = col, row, depth_factor
        return self._col, self._row

    def _check(self, depth: np.ndarray) -> None:
        cam = self.camera
        if depth.shape != (cam.height, cam.width):
            raise ValueError(f"depth is {depth.shape[1]}x{depth.shape[0]}, the camera is {cam.width}x{cam.height}")
        if depth.dtype != np.uint16:
            raise ValueError(f"depth must be uint16 raw units, got {depth.dtype}")

    def points(self, depth: np.ndarray, *, depth_factor: float = 1.0,
               motion: tuple[float, float, float] | None = None) -> tuple[np.ndarray, ...]:
        """Base-frame (x, y, z) float32 (P,) of every sampled pixel, and (P,) bool where it
        has no data.

        motion: optional planar (dx, dz, dalpha) applied after the pose (mm, rad), as
        x' = cos*x + sin*z + dx, z' = -sin*x + cos*z + dz (motion compensation).
        """
        self._check(depth)
        raw = depth[:: self.step, :: self.step]
        d = raw.astype(np.float32)
        col, row = self._rays(depth_factor)
        tx, ty, tz = self._t
        x, y, z = ((col[i] + row[i, :, None]) * d + t for i, t in enumerate((tx, ty, tz)))
        x, y, z = x.reshape(-1), y.reshape(-1), z.reshape(-1)
        if motion is not None:
            x, z = _move(x, z, motion)
        return x, y, z, raw.reshape(-1) == 0

    def project(self, depth: np.ndarray, *, depth_factor: float = 1.0,
                motion: tuple[float, float, float] | None = None) -> BeamPartial:
        """Bin one (H, W) uint16 depth image (raw units; depth_factor mm per unit; 0 = no data).

        One call of the compiled kernel (kernel.py): per pixel the point from the outer-sum
        rays, its beam and the height/range test in SIMD, then two max-updates per pixel.
        motion: optional planar (dx, dz, dalpha) moving the points after the pose (see points);
        it is folded into the rays and the origin, so it costs nothing per pixel.
        """
        self._check(depth)
        col, row = self._rays(depth_factor)
        t = self._t
        if motion is not None:
            col, row, t = _move_rays(col, row, t, motion)
            _check_reach(col, row, t, f"motion {motion}")
        acc = np.full((self._bins[4] + 1) * kernel.LANES, -np.inf, np.float32)
        if not (depth.flags.c_contiguous and depth.flags.aligned):
            depth = np.array(depth, order="C")  # the kernel takes C-contiguous, aligned images
        kernel.bin_image(depth, self.step, tuple(col), tuple(row), t, self._limits,
                         self._bins, acc)
        b = self.binner
        return BeamPartial(*kernel.finish(acc, n=b.n, stride=b.stride))

    def classify(self, depth: np.ndarray, *, depth_factor: float = 1.0) -> np.ndarray:
        """Per sampled pixel label (H', W') uint8 for the debugging overlay: see PIXEL_CLASSES."""
        x, y, z, invalid = self.points(depth, depth_factor=depth_factor)
        spec = self.spec
        r2 = x * x + z * z
        idx = self.binner.beam_index(x, z)
        label = np.full(x.shape, PIXEL_CLASSES.index("ceiling"), np.uint8)
        label[(y >= spec.min_height_neg) & (y < spec.min_height)] = PIXEL_CLASSES.index("floor")
        label[(y >= spec.min_height) & (y <= spec.max_height)] = PIXEL_CLASSES.index("obstacle")
        label[y < spec.min_height_neg] = PIXEL_CLASSES.index("hole")
        label[r2 > self.binner.max_r2] = PIXEL_CLASSES.index("out of range")
        body = r2 < self.binner.min_r2
        if self.body is not None:
            hw, hd, top = self.body
            body |= (np.abs(x) <= hw) & (np.abs(z) <= hd) & (y <= top)
        label[body] = PIXEL_CLASSES.index("body")
        label[idx == spec.laser_size] = PIXEL_CLASSES.index("outside FOV")
        label[invalid] = PIXEL_CLASSES.index("no data")
        return label.reshape(self.shape)


#: labels of CameraProjector.classify, by value: what each pixel counts for (obstacle and hole: a hit;
#: floor: observed free space; ceiling, out of range (beyond MaxRange), body (the robot itself: inside its footprint's
#: box, or nearer than MinRange),
#: outside FOV and no data: nothing)
PIXEL_CLASSES = ("no data", "obstacle", "hole", "floor", "ceiling", "out of range", "body", "outside FOV")


def _move(x: np.ndarray, z: np.ndarray, motion: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    dx, dz, da = motion
    c, s = np.float32(math.cos(da)), np.float32(math.sin(da))
    return c * x + s * z + np.float32(dx), c * z - s * x + np.float32(dz)


def _check_reach(col: np.ndarray, row: np.ndarray, t: np.ndarray, what: str) -> None:
    """ValueError unless every point t + d * (col + row), d <= 65535, has a finite float32 r^2
    (the kernel turns each point's angle into an array index: it must never see inf or nan)."""
    reach = (np.abs(col).max(initial=0) + np.abs(row).max(initial=0)) * 65535.0 + np.abs(t).max()
    if not reach < 1e18:
        raise ValueError(f"{what}: points would reach {reach} mm, not a usable geometry")


def _move_rays(col: np.ndarray, row: np.ndarray, t: np.ndarray,
               motion: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rays (3, W'), (3, H') and origin (3,) float32 after the planar motion of ``_move``:
    a point t + d * ray moves to move(t) + d * rotate(ray), so the motion is applied once per
    frame to the tables instead of per pixel."""
    dx, dz, da = motion
    c, s = math.cos(da), math.sin(da)

    def rotate(a: np.ndarray, shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        a = a.astype(np.float64)
        out = a.copy()
        out[0] = c * a[0] + s * a[2] + shift[0]
        out[2] = c * a[2] - s * a[0] + shift[1]
        return out.astype(np.float32)

    return rotate(col), rotate(row), rotate(t, (dx, dz))


def points_partial(points: np.ndarray, *, spec: ScanSpec, obstacle: np.ndarray | None = None,
                   height_filter: bool = False, origin: np.ndarray | None = None,
                   near: np.ndarray | None = None) -> BeamPartial:
    """Bin base-frame points (M, 3) mm of a point sensor or a laser; non-finite points count nothing.

    height_filter (a point sensor): classified as camera pixels -- in the band or a hole an obstacle,
    MinHeightNeg <= y < MinHeight floor. Without it (a laser, the memory): every point is an obstacle,
    or with ``obstacle`` (M,) bool only those. A laser gives its rays: it observes each from ``near``
    (M,) mm along it (its reading's near limit) from ``origin`` (3,) mm, its position in the base frame,
    so the beam of a reading is observed from the planar range of that point on, and its free readings
    and its obstacles beyond MaxRange show free space out to them (clipped to MaxRange). Points with no
    ray (no ``origin``) that are not obstacles in range count nothing.
    """
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    valid = np.isfinite(pts).all(axis=1)
    x, y, z = (np.where(valid, pts[:, i], 0.0) for i in range(3))
    if spec.body is not None:  # the robot's own points count nothing
        hw, hd, top = spec.body
        valid &= ~((np.abs(x) <= hw) & (np.abs(z) <= hd) & (y <= top))
    if height_filter:
        obst = valid & (((y >= spec.min_height) & (y <= spec.max_height)) | (y < spec.min_height_neg))
        floor = valid & (y >= spec.min_height_neg) & (y < spec.min_height)
    else:
        r = np.hypot(x, z)
        obst = valid & (r <= spec.max_range)
        if obstacle is not None:
            obst &= np.asarray(obstacle, bool).reshape(-1)
        rays = near is not None and origin is not None
        floor = valid & ~obst if rays else np.zeros(len(x), bool)
        beyond = floor & (r > spec.max_range)  # seen free beyond MaxRange: free to MaxRange
        scale = np.where(beyond, spec.max_range / np.where(beyond, r, 1.0), 1.0)
        x, z = x * scale, z * scale
    binner = BeamBinner(spec)
    xf, zf = x.astype(np.float32), z.astype(np.float32)
    part = binner.partial(xf, zf, obstacle=obst, floor=floor)
    if near is not None and origin is not None and len(pts):
        o = np.asarray(origin, np.float64).reshape(3)
        d = pts - o
        length = np.linalg.norm(d, axis=1)
        along = np.clip(np.asarray(near, np.float64).reshape(-1), 0.0, length)
        with np.errstate(invalid="ignore", divide="ignore"):
            start = o + d * np.where(length > 0, along / length, 0.0)[:, None]
        r_from = np.maximum(np.hypot(start[:, 0], start[:, 2]), spec.min_range)
        idx = binner.beam_index(xf, zf)
        r2 = xf * xf + zf * zf
        counted = (obst | floor) & (r2 >= binner.min_r2) & (r2 <= binner.max_r2)  # what the binner counted
        m = valid & counted & (idx < spec.laser_size)
        np.minimum.at(part.near, idx[m], r_from[m].astype(np.float32))
    return part


def combine(partials: list[BeamPartial], *, spec: ScanSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge the partials of every fresh source (Eq. 2) into (dist, state, near), (N,) float32 mm and uint8.

    hit: the nearest obstacle; near = the nearest floor point before it, else the hit itself.
    free: nothing hit, floor observed: dist = the farthest floor point, near = the nearest.
    unknown: neither: dist = near = max_range. (The memory and the free-space grid are applied after
    this, by the publication policy: policy.py.)
    """
    n = spec.laser_size
    hit = np.full(n, np.inf, np.float32)
    far = np.full(n, -np.inf, np.float32)
    near = np.full(n, np.inf, np.float32)
    for p in partials:
        np.minimum(hit, p.hit, out=hit)
        np.maximum(far, p.far, out=far)
        np.minimum(near, p.near, out=near)
    max_range = np.float32(spec.max_range)
    state = np.full(n, BeamState.UNKNOWN, np.uint8)
    dist = np.full(n, max_range, np.float32)
    near_out = np.full(n, max_range, np.float32)
    free = far >= 0
    state[free] = BeamState.FREE
    dist[free] = far[free]
    near_out[free] = near[free]
    is_hit = np.isfinite(hit)
    state[is_hit] = BeamState.HIT
    dist[is_hit] = hit[is_hit]
    near_out[is_hit] = np.minimum(near[is_hit], hit[is_hit])
    return dist, state, near_out
