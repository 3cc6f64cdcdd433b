"""Per-pose tables: each pixel's obstacle test as integer intervals of its raw depth.

For a fixed camera pose, pixel p's base-frame point is ``d * ray_p + t`` (d: raw depth,
the depth factor folded into the ray), so as functions of d its height is linear and
its planar range a convex quadratic. "MinHeight <= y <= MaxHeight or y < MinHeightNeg,
and r <= MaxRange" is then ``d in [lo1, hi1] U [lo2, hi2]`` -- four uint16 compares per
pixel instead of computing and testing y and r. "r >= MinRange" folds in too, unless some
ray of the camera dips into the MinRange circle and out again (a camera looking back at
the robot); then ``min_range_test`` is True and the caller tests r itself.
Bounds are computed in float64; they agree with a float32 evaluation of y and r except
within float rounding of a threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

D_MAX = 65535  # the largest raw depth


@dataclass
class BandTables:
    """(P,) uint16 obstacle depth intervals per sampled pixel (an empty one has lo > hi)."""

    lo1: np.ndarray
    hi1: np.ndarray
    lo2: np.ndarray
    hi2: np.ndarray
    min_range_test: bool = False

    def obstacle(self, raw: np.ndarray, sl: slice = slice(None)) -> np.ndarray:
        """(P,) bool: raw depths (of pixels ``sl``) inside the height band or the hole test."""
        band = (raw >= self.lo1[sl]) & (raw <= self.hi1[sl])
        band |= (raw >= self.lo2[sl]) & (raw <= self.hi2[sl])
        return band


def _interval(q_lo: np.ndarray, q_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer depths within [q_lo, q_hi], clipped to [1, D_MAX], as uint16 (lo, hi)."""
    lo = np.clip(np.ceil(np.nan_to_num(q_lo, nan=np.inf, posinf=np.inf, neginf=-np.inf)), 1, D_MAX + 1)
    hi = np.clip(np.floor(np.nan_to_num(q_hi, nan=-np.inf, posinf=np.inf, neginf=-np.inf)), 0, D_MAX)
    empty = lo > hi
    return np.where(empty, D_MAX, lo).astype(np.uint16), np.where(empty, 0, hi).astype(np.uint16)


def _roots(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real roots (lo, hi) of a d^2 + b d + c = 0 (a > 0); (nan, nan) where there are none."""
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        return (-b - sq) / (2 * a), (-b + sq) / (2 * a)


def band_tables(rays: np.ndarray, t: np.ndarray, *, min_height: float, max_height: float, min_height_neg: float,
                min_range: float, max_range: float) -> BandTables:
    """Obstacle intervals for rays (3, P) float64 (base frame, mm per raw unit) from origin t (3,) mm."""
    rx, ry, rz = rays
    tx, ty, tz = (float(v) for v in t)
    with np.errstate(divide="ignore", invalid="ignore"):
        q_min, q_max, q_neg = ((h - ty) / ry for h in (min_height, max_height, min_height_neg))
    up, down = ry > 0, ry < 0
    in_band = min_height <= ty <= max_height  # a horizontal ray keeps its height
    band_lo = np.where(up, q_min, np.where(down, q_max, 1 if in_band else np.inf))
    band_hi = np.where(up, q_max, np.where(down, q_min, D_MAX if in_band else -np.inf))
    # y < min_height_neg is strict: the integer bound steps one unit inside
    in_hole = ty < min_height_neg
    hole_lo = np.where(up, 1, np.where(down, np.floor(q_neg) + 1, 1 if in_hole else np.inf))
    hole_hi = np.where(up, np.ceil(q_neg) - 1, np.where(down, D_MAX, D_MAX if in_hole else -np.inf))

    # planar range: r^2 = A d^2 + B d + C, A > 0 unless the ray is vertical
    A, B, C = rx * rx + rz * rz, 2 * (rx * tx + rz * tz), tx * tx + tz * tz
    flat = A < 1e-18
    f1, f2 = _roots(np.where(flat, 1, A), np.where(flat, 0, B), np.full(A.shape, C - max_range**2))
    reach = np.where(flat, C <= max_range**2, np.isfinite(f2))  # some depth is within max_range
    lo_r = np.where(flat, -np.inf, np.nan_to_num(f1, nan=np.inf))
    hi_r = np.where(flat, np.inf, np.nan_to_num(f2, nan=-np.inf))
    lo_r, hi_r = np.where(reach, lo_r, np.inf), np.where(reach, hi_r, -np.inf)
    e1, e2 = _roots(np.where(flat, 1, A), np.where(flat, 0, B), np.full(A.shape, C - min_range**2))
    inside = np.isfinite(e2) & (e2 > 0)  # depths (e1, e2) are closer than min_range
    min_range_test = bool(np.any(inside & (e1 > 0))) or bool(np.any(flat) and C < min_range**2)
    if not min_range_test:
        lo_r = np.where(inside, np.maximum(lo_r, np.floor(e2) + 1), lo_r)  # r >= min_range: d >= e2
    lo1, hi1 = _interval(np.maximum(band_lo, lo_r), np.minimum(band_hi, hi_r))
    lo2, hi2 = _interval(np.maximum(hole_lo, lo_r), np.minimum(hole_hi, hi_r))
    return BandTables(lo1, hi1, lo2, hi2, min_range_test)
