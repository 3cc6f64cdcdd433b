"""The fused virtual laser: depth images and point sensors binned into one planar scan.

No I/O. Frames: the LaserBaseID frame of the InnerModel (mm; X right, Y up, Z forward).
Beam i of N covers angles [-FOV/2 + i*FOV/N, -FOV/2 + (i+1)*FOV/N) and is reported at its
centre; angle 0 = forward (+Z), positive towards +X (a = atan2(x, z)).

Per camera a ``CameraProjector`` precomputes, once per pose, each pixel's ray in the base
frame with the depth factor folded in -- as an outer sum of a per-column and a per-row term,
so no per-pixel table is streamed from memory -- and bins an image in one call of a compiled
kernel (kernel.py, numba): per row, a SIMD loop computes each pixel's point, beam (a float32
polynomial atan2) and height/range class, then a scalar loop does one max-update per pixel
into an accumulator partitioned like ``BeamBinner.accumulate``'s: an obstacle candidate
updates its beam's nearest hit, any other observed point its beam's extent -- a beam with a
hit never needs its extent. Point sensors and lasers go through ``BeamBinner`` (numpy).

A source's result is a ``BeamPartial``; ``combine`` merges the partials of every fresh
source into (dist, state), so when one camera sends a new frame only it is recomputed.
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


@dataclass(frozen=True, kw_only=True)
class ScanSpec:
    """Geometry of the scan (the paper's Table I): lengths in mm, angles in rad.

    An obstacle is a point with min_height <= y <= max_height, or y < min_height_neg (a
    hole), at planar range min_range <= r <= max_range. fov within 1e-3 of 2*pi is 2*pi.
    """

    laser_size: int = 360
    fov: float = TWO_PI
    min_range: float = 100.0
    max_range: float = 4000.0
    min_height: float = 100.0
    max_height: float = 1800.0
    min_height_neg: float = -100.0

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
    """One source's contribution: hit (N,) float32 nearest obstacle range, mm (inf = none);
    extent (N,) float32 farthest observed range of the points that are not obstacles, mm
    (-inf = none). Where hit is finite the beam is a hit and extent is not used."""

    hit: np.ndarray
    extent: np.ndarray

    @classmethod
    def empty(cls, n: int) -> BeamPartial:
        """A source that saw nothing."""
        return cls(np.full(n, np.inf, np.float32), np.full(n, -np.inf, np.float32))


class BeamBinner:
    """Shared binning of planar points into beams, for cameras and point sensors."""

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
        """Bins per half of the accumulator: the power of two >= N + 1."""
        return 1 << self.n.bit_length()

    def accumulate(self, acc: np.ndarray, idx: np.ndarray, r2: np.ndarray, band: np.ndarray,
                   invalid: np.ndarray) -> None:
        """Scatter points into ``acc`` (2 * stride,) float32 with one max-reduction: bins
        [0, N] hold each beam's max r^2 over the observed points that are not candidate
        obstacles, bins [stride, stride + N] minus its min r^2 over the candidates (band
        points at r >= min_range; ``finish`` turns a nearest candidate beyond max_range into
        "free to max_range"). Signs and offsets are set with bit operations (a masked
        assignment costs several arithmetic passes): a candidate's r^2 is negated and moved
        to the second half; an invalid point's r^2 is negated in place, so it never counts
        as observed. idx and r2 are modified. (The camera kernel, kernel.py, fills the same
        layout, with a dump bin for the pixels with no depth.)"""
        obstacle = band & ~invalid
        obstacle &= r2 >= self.min_r2
        sign = np.left_shift(obstacle | invalid, 31, dtype=np.uint32)
        r2.view(np.uint32)[...] |= sign
        idx |= np.left_shift(obstacle, self.n.bit_length(), dtype=np.int32)
        np.maximum.at(acc, idx, r2)

    def new_accumulator(self) -> np.ndarray:
        """An empty accumulator for ``accumulate``."""
        return np.full(2 * self.stride, -np.inf, np.float32)

    def finish(self, acc: np.ndarray) -> BeamPartial:
        """The BeamPartial of an accumulator."""
        n, k = self.n, self.stride
        extent2, hit2 = acc[:n].copy(), -acc[k: k + n]  # -(-inf) = inf: no candidate
        beyond = (hit2 > self.max_r2) & (hit2 < np.inf)  # nearest candidate past max_range: no obstacle, but
        extent2[beyond] = self.max_r2  # the beam was observed at least that far (the cap)
        hit2[beyond] = np.inf
        # an invalid point at r = 0 leaves -0.0, which compares >= 0: test the sign bit
        extent = np.where(np.signbit(extent2), -np.inf, np.sqrt(np.abs(extent2))).astype(np.float32)
        return BeamPartial(np.sqrt(hit2).astype(np.float32), extent)

    def partial(self, x: np.ndarray, y: np.ndarray | None, z: np.ndarray, invalid: np.ndarray,
                obstacle: np.ndarray | None = None) -> BeamPartial:
        """Bin base-frame points (P,) float32 (y None: no height filter; obstacle (P,) bool:
        only these may be obstacles)."""
        acc = self.new_accumulator()
        spec = self.spec
        if y is None:
            band = np.ones(len(x), bool)
        else:
            band = (y >= spec.min_height) & (y <= spec.max_height)
            band |= y < spec.min_height_neg
        if obstacle is not None:
            band &= obstacle
        r2 = x * x
        r2 += z * z
        self.accumulate(acc, self.beam_index(x, z), r2, band, invalid)
        return self.finish(acc)


class CameraProjector:
    """Bins one camera's depth images into beams, for a fixed pose and intrinsics.

    base_from_camera: (4, 4) maps camera coordinates (X right, Y up, Z forward, mm) to
    LaserBaseID coordinates. decimation n: every n-th row and column (0 and 1: all).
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
        self._limits = np.array([spec.min_height, spec.max_height, spec.min_height_neg, b.min_r2, b.half,
                                 b.inv_width], np.float32)
        n = spec.laser_size  # out of the FOV: bin N; on the full circle a = +pi (rounded) is beam N-1
        below, above = (0, n - 1) if spec.full_circle else (n, n)
        self._bins = np.array([n, below, above, b.stride, 2 * b.stride], np.int32)  # the last: the dump bin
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
        rays, its beam and the height/range test in SIMD, then one max-update per pixel.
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
        return BeamPartial(*kernel.finish(acc, n=b.n, stride=b.stride, max_r2=b.max_r2))

    def classify(self, depth: np.ndarray, *, depth_factor: float = 1.0) -> np.ndarray:
        """Per sampled pixel label (H', W') uint8 for the debugging overlay: see PIXEL_CLASSES."""
        x, y, z, invalid = self.points(depth, depth_factor=depth_factor)
        spec = self.spec
        r2 = x * x + z * z
        idx = self.binner.beam_index(x, z)
        label = np.full(x.shape, PIXEL_CLASSES.index("floor/ceiling"), np.uint8)
        label[(y >= spec.min_height) & (y <= spec.max_height)] = PIXEL_CLASSES.index("obstacle")
        label[y < spec.min_height_neg] = PIXEL_CLASSES.index("hole")
        band = label != PIXEL_CLASSES.index("floor/ceiling")
        label[band & ((r2 < self.binner.min_r2) | (r2 > self.binner.max_r2))] = PIXEL_CLASSES.index("out of range")
        label[idx == spec.laser_size] = PIXEL_CLASSES.index("outside FOV")
        label[invalid] = PIXEL_CLASSES.index("no data")
        return label.reshape(self.shape)


#: labels of CameraProjector.classify, by value.
PIXEL_CLASSES = ("no data", "obstacle", "hole", "floor/ceiling", "out of range", "outside FOV")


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


def points_partial(points: np.ndarray, *, spec: ScanSpec, height_filter: bool = False,
                   obstacle: np.ndarray | None = None) -> BeamPartial:
    """Bin base-frame points (M, 3) mm of a laser or point sensor. Every finite point
    extends its beam's observed extent; it is an obstacle at min_range <= r <= max_range
    (with height_filter, also only inside the height band or below min_height_neg; with
    ``obstacle`` (M,) bool, only where it is True -- e.g. not a laser's no-return)."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    invalid = ~np.isfinite(pts).all(axis=1)
    x, y, z = (np.where(invalid, 0, pts[:, i]).astype(np.float32) for i in range(3))
    mask = None if obstacle is None else np.asarray(obstacle, bool).reshape(-1)
    return BeamBinner(spec).partial(x, y if height_filter else None, z, invalid, mask)


def combine(partials: list[BeamPartial], *, spec: ScanSpec,
            remembered: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Merge the partials of every fresh source (Eq. 2) into (dist (N,) float32 mm, state (N,) uint8).

    hit: nearest obstacle; free: nothing hit, dist = observed extent capped at max_range;
    unknown: nothing observed, dist = max_range. remembered: optional (N,) float32 range of
    remembered obstacles (inf = none), used only where the beam is unknown.
    """
    n = spec.laser_size
    hit = np.full(n, np.inf, np.float32)
    extent = np.full(n, -np.inf, np.float32)
    for p in partials:
        np.minimum(hit, p.hit, out=hit)
        np.maximum(extent, p.extent, out=extent)
    max_range = np.float32(spec.max_range)
    state = np.full(n, BeamState.UNKNOWN, np.uint8)
    dist = np.full(n, max_range, np.float32)
    free = extent >= 0
    state[free] = BeamState.FREE
    dist[free] = np.minimum(extent[free], max_range)
    is_hit = np.isfinite(hit)
    state[is_hit] = BeamState.HIT
    dist[is_hit] = hit[is_hit]
    if remembered is not None:
        mem = (state == BeamState.UNKNOWN) & np.isfinite(remembered)
        state[mem] = BeamState.REMEMBERED
        dist[mem] = remembered[mem]
    return dist, state
