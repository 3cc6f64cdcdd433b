"""The compiled loop behind ``CameraProjector.project``: bins one depth image in one call.

Frames and units as in fusion.py (LaserBaseID frame, mm, beam angle a = atan2(x, z)).
Per row of sampled pixels, two loops over row-sized buffers that stay in L1:

1. vectorised (numba lets LLVM compile it to 8-wide float32 SIMD): the base-frame point
   x, y, z = t + d * (col[u] + row[v]) (the per-column and per-row ray terms, depth factor
   folded in), r^2 = x^2 + z^2, the height/range test, and the beam index from a float32
   polynomial atan2 (error <= 3.5e-7 rad, 1.5 float32 steps of pi: see ATAN_MAX_ERROR).
   Out: per pixel two accumulator bins and keys, laid out as ``BeamBinner`` lays them out --
   an obstacle candidate (in the height band or a hole, MinRange <= r <= MaxRange) updates
   bin stride + i with key -r^2 (the nearest obstacle); a floor point (MinHeightNeg <= y <
   MinHeight, in range) updates bin i with r^2 (the farthest observed floor) and bin
   2 stride + i with -r^2 (the nearest observed floor); every other pixel (no depth, the
   robot's body -- inside its footprint's box, or nearer than MinRange --, ceiling, beyond MaxRange) goes to a dump
   bin, twice.
2. scalar: acc[bin] = max(acc[bin], key), two updates per pixel. Consecutive pixels mostly
   share a bin, so each update would wait for the previous store; alternate pixels go to
   LANES interleaved copies of the accumulator, merged by ``finish``.

Measured on this project's 2-core Xeon, one 640x480 frame: 0.6 ms here, against 2.3 ms for
a scalar loop that found each pixel's beam by walking cross-product tests against the beam
boundaries (a mispredicted branch at every tenth pixel), and 2.5-3.5 ms for the numpy passes.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from functools import cache

import numba
import numpy as np

from rclaser.components.lib.jit import jit_cached

#: interleaved copies of the accumulator (2 measured fastest: 4 and 8 gain nothing)
LANES = 2

#: atan(t) ~= t * P(t^2) on [0, 1], P of degree 7 (a minimax fit, float32 coefficients)
_C = tuple(np.float32(c) for c in (
    0.9999993443489075, -0.33329859375953674, 0.19946566224098206, -0.1390862911939621,
    0.0964219719171524, -0.0559123158454895, 0.021862948313355446, -0.00405456405133009))
_C0, _C1, _C2, _C3, _C4, _C5, _C6, _C7 = _C
_LOW16, _LITTLE_ENDIAN = np.uint32(0xFFFF), sys.byteorder == "little"
_HALF_PI, _PI, _TINY, _ZERO = np.float32(math.pi / 2), np.float32(math.pi), np.float32(1e-30), np.float32(0)

#: bound on |atan2_f32(x, z) - atan2(x, z)| in rad, checked by
#: tests/components/laserrgbd/test_laserrgbd_kernel.py: 1.5 float32 steps of pi (numpy's float32 arctan2, used
#: before, is off by up to 3.3e-7 on the same test grid)
ATAN_MAX_ERROR = 3.5e-7

@jit_cached(inline="always")
def _atan2_f32(x: np.float32, z: np.float32) -> np.float32:
    ax, az = abs(x), abs(z)
    t = min(ax, az) / max(max(ax, az), _TINY)  # in [0, 1]; (0, 0) gives 0
    s = t * t
    p = t * (((((((_C7 * s + _C6) * s + _C5) * s + _C4) * s + _C3) * s + _C2) * s + _C1) * s + _C0)
    a = _HALF_PI - p if ax > az else p
    a = _PI - a if z < _ZERO else a
    return -a if x < _ZERO else a


def atan2_f32(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The kernel's float32 atan2(x, z) of float32 arrays (rad, in [-pi, pi]), for tests."""
    return _atan2_array(np.ascontiguousarray(x, np.float32).ravel(),
                        np.ascontiguousarray(z, np.float32).ravel()).reshape(np.shape(x))


@jit_cached
def _atan2_array(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    out = np.empty(x.shape, np.float32)
    for k in range(x.shape[0]):
        out[k] = _atan2_f32(x[k], z[k])
    return out


_F32 = numba.types.Array(numba.float32, 1, "C")
#: depth is typed read-only (frames decoded from messages are), which also accepts writable arrays
_SIGNATURE = numba.void(numba.types.Array(numba.uint16, 2, "C", readonly=True), numba.int64, *[_F32] * 8,
                        numba.types.Array(numba.int32, 1, "C"), _F32)


@cache
def _bin_image() -> Callable:
    """The compiled kernel, built (or loaded from numba's cache) on first use."""
    return jit_cached(signature=_SIGNATURE)(_bin_image_py)


def _bin_image_py(depth: np.ndarray, step: int, colx: np.ndarray, coly: np.ndarray, colz: np.ndarray,
                  rowx: np.ndarray, rowy: np.ndarray, rowz: np.ndarray, t: np.ndarray, limits: np.ndarray,
                  bins: np.ndarray, acc: np.ndarray) -> None:
    min_h, max_h, min_neg, min_r2, half, inv_w = limits[0], limits[1], limits[2], limits[3], limits[4], limits[5]
    max_r2, body_hw, body_hd, body_top = limits[6], limits[7], limits[8], limits[9]
    n, below, above, stride, dump = bins[0], bins[1], bins[2], bins[3], bins[4]
    tx, ty, tz = t[0], t[1], t[2]
    ncol = colx.shape[0]
    buf = np.empty(ncol, np.uint16)
    idx = np.empty(ncol, np.int32)
    key = np.empty(ncol, np.float32)
    idx2 = np.empty(ncol, np.int32)
    pairs = _LITTLE_ENDIAN and step == 2 and depth.shape[1] % 2 == 0
    near_base = 2 * stride
    for v in range(rowx.shape[0]):
        line = depth[v * step]
        if pairs:  # every other pixel: the low halves of the little-endian uint32 pairs (vectorises)
            line32 = line.view(np.uint32)
            for u in range(ncol):
                buf[u] = np.uint16(line32[u] & _LOW16)
            line = buf
        elif step != 1:  # a contiguous row, so that the loop below vectorises
            for u in range(ncol):
                buf[u] = line[u * step]
            line = buf
        rx, ry, rz = rowx[v], rowy[v], rowz[v]
        for u in range(ncol):
            raw = line[u]
            d = np.float32(raw)
            x = tx + d * (colx[u] + rx)
            z = tz + d * (colz[u] + rz)
            y = ty + d * (coly[u] + ry)
            r2 = x * x + z * z
            i = np.int32(math.floor((_atan2_f32(x, z) + half) * inv_w))
            i = below if i < 0 else i
            i = above if i >= n else i
            body = (abs(x) <= body_hw) & (abs(z) <= body_hd) & (y <= body_top)
            in_range = (r2 >= min_r2) & (r2 <= max_r2) & (raw != 0) & ~body
            candidate = ((y >= min_h) & (y <= max_h) | (y < min_neg)) & in_range
            floor = (y >= min_neg) & (y < min_h) & in_range
            i1 = i + stride if candidate else i
            idx[u] = i1 if candidate | floor else dump
            key[u] = -r2 if candidate else r2
            idx2[u] = i + near_base if floor else dump
        for u in range(ncol):
            lane = u & (LANES - 1)
            k = idx[u] * LANES + lane
            acc[k] = max(acc[k], key[u])
            k2 = idx2[u] * LANES + lane
            acc[k2] = max(acc[k2], -key[u])


def bin_image(depth: np.ndarray, step: int, col: tuple[np.ndarray, ...], row: tuple[np.ndarray, ...],
              t: np.ndarray, limits: np.ndarray, bins: np.ndarray, acc: np.ndarray) -> None:
    """Bin the pixels depth[v*step, u*step] into ``acc`` (see the module docstring).

    depth: (H, W) uint16 C-contiguous raw units (0 = no data); col: (colx, coly, colz) (W',)
    and row: (rowx, rowy, rowz) (H',) float32, the base-frame ray per raw unit of pixel (u, v)
    is col[:][u] + row[:][v]; t: (3,) float32 camera origin in the base frame, mm.
    limits: float32 (min_height, max_height, min_height_neg, min_range^2, fov/2, N/fov, max_range^2, body half width,
    body half depth, body top): a point inside the body's box (|x| <= hw, |z| <= hd, y <= top; hw < 0: no body)
    is the robot itself and counts nothing.
    bins: int32 (N, beam of angles below the FOV, beam of angles at or above N, stride, dump = 3 stride);
    acc: ((dump + 1) * LANES,) float32 accumulator, bin b of lane l at b * LANES + l, updated in place.
    """
    _bin_image()(depth, step, *col, *row, t, limits, bins, acc)


@jit_cached
def _finish(acc: np.ndarray, n: int, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    hit = np.empty(n, np.float32)
    far = np.empty(n, np.float32)
    near = np.empty(n, np.float32)
    for b in range(n):
        f, h, e = acc[b * LANES], acc[(stride + b) * LANES], acc[(2 * stride + b) * LANES]
        for lane in range(1, LANES):
            f = max(f, acc[b * LANES + lane])
            h = max(h, acc[(stride + b) * LANES + lane])
            e = max(e, acc[(2 * stride + b) * LANES + lane])
        hit[b] = math.sqrt(-h)  # the nearest candidate's r^2; -(-inf) = inf: none
        far[b] = math.sqrt(f) if f >= 0 else -np.inf
        near[b] = math.sqrt(-e)  # inf: no floor point
    return hit, far, near


def finish(acc: np.ndarray, *, n: int, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(hit, far, near) (n,) float32 mm of an accumulator filled by ``bin_image``, lanes merged, in one
    compiled call: the nearest obstacle (inf: none), the farthest and the nearest observed floor point
    (-inf / inf: none)."""
    return _finish(acc, n, stride)


def warm_up() -> None:
    """Compile (or load from the cache) the kernel now, so that the first frame is not late."""
    f = np.zeros(2, np.float32)
    depth = np.zeros((1, 2), np.uint16)
    depth.setflags(write=False)  # frames decoded from messages are read-only; the signature accepts both
    bin_image(depth, 1, (f, f, f), (f[:1], f[:1], f[:1]), np.zeros(3, np.float32), np.full(10, -1.0, np.float32),
              np.array([1, 0, 0, 2, 6], np.int32), np.zeros(7 * LANES, np.float32))
    finish(np.zeros(7 * LANES, np.float32), n=1, stride=2)
