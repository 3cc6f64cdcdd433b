"""Level a camera from the floor: fit the floor plane in its cloud (RANSAC), then set its height, pitch
and roll in the laser base frame (whose floor is y = 0), keeping its yaw and horizontal position.

Frames: the camera's (mm; X right, Y up, Z forward) and the base frame (mm; floor y = 0, Y up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mounts import from_yaw_pitch_roll, yaw_pitch_roll

#: a point this close to a candidate plane (mm) is its inlier (or 3 sigma of its depth noise, if more)
INLIER_MM = 20.0
#: a candidate floor's normal is at most this far (rad) from the up the current pose predicts
MAX_TILT_ERROR = math.radians(25.0)
#: only points this near (mm, z-depth) are used: depth noise grows with the square of the range
MAX_DEPTH_MM = 4500.0
#: depth noise model, mm per m^2 of z-depth (see depth_sigma)
SIGMA_PER_M2 = 1.4
#: fewest inliers for a floor (too few: not estimated, and said so)
MIN_INLIERS = 300


@dataclass(frozen=True)
class FloorFit:
    """The floor in a camera's frame: unit ``normal`` (3,) pointing from the floor towards the camera and
    ``height`` (mm) of the camera above it, i.e. the plane n . p + height = 0; ``inliers`` (K, 3) float32
    its points (camera frame, mm); ``rms`` their distance to the plane, mm."""

    normal: np.ndarray
    height: float
    inliers: np.ndarray
    rms: float


def depth_sigma(z: np.ndarray) -> np.ndarray:
    """A structured-light camera's depth noise (mm) at z-depth z (mm): 1.4 mm per m^2 (Khoshelham and
    Elberink, 2012), at least 3 mm."""
    return np.maximum(3.0, SIGMA_PER_M2 * (np.asarray(z, np.float64) / 1000.0) ** 2)


def plane_of(points: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(Weighted) least-squares plane of (K, 3) points: unit normal (3,) and offset d with n . p + d = 0."""
    w = np.ones(len(points)) if weights is None else np.asarray(weights, np.float64)
    c = (points * w[:, None]).sum(axis=0) / w.sum()
    _, _, vt = np.linalg.svd((points - c) * np.sqrt(w)[:, None], full_matrices=False)
    n = vt[-1]
    return n, float(-n @ c)


def fit_floor(points: np.ndarray, *, up: np.ndarray, height: float | None = None, seed: int = 0,
              iterations: int = 1000,
              inlier_mm: float = INLIER_MM, max_tilt_error: float = MAX_TILT_ERROR,
              max_depth: float = MAX_DEPTH_MM, max_points: int = 30000) -> FloorFit | None:
    """The floor in a camera's cloud (N, 3) mm (camera frame), or None when none is found.

    ``up`` (3,): the base frame's up in the camera frame as the current pose has it (the prior: the floor's
    normal is within ``max_tilt_error`` rad of it). RANSAC over planes through three points; of the planes
    that pass the prior, the one with most inliers wins -- but a lower parallel one (within 3 degrees, farther below the
    camera by 100 mm or more) with at least a third as many inliers is preferred (a table top is not the floor).
    Refined by least squares on its inliers, twice.
    """
    pts = np.asarray(points, np.float64)
    pts = pts[np.isfinite(pts).all(axis=1) & (pts[:, 2] > 0) & (pts[:, 2] <= max_depth)]
    if len(pts) < MIN_INLIERS:
        return None
    rng = np.random.default_rng(seed)
    if len(pts) > max_points:
        pts = pts[rng.choice(len(pts), max_points, replace=False)]
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    cos_max = math.cos(max_tilt_error)
    pool = pts
    if height is not None:
        near_floor = np.abs(pts @ up + height) <= 150.0 + 0.1 * np.linalg.norm(pts, axis=1)
        if near_floor.sum() >= 3 * MIN_INLIERS:
            pool = pts[near_floor]
    sample = rng.integers(0, len(pool), size=(iterations, 3))
    a, b, c = pool[sample[:, 0]], pool[sample[:, 1]], pool[sample[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-6
    n[ok] /= norm[ok, None]
    n *= np.where(n @ up < 0, -1.0, 1.0)[:, None]  # towards the camera's up
    d = -(n * a).sum(axis=1)  # n . p + d = 0; d = height of the camera above the plane
    ok &= (n @ up >= cos_max) & (d > 0)
    if not ok.any():
        return None
    n, d = n[ok], d[ok]
    tol = np.maximum(inlier_mm, 3.0 * depth_sigma(pts[:, 2]))  # a point's inlier distance grows with its noise
    counts = np.zeros(len(n), np.int64)
    chunk = max(1, 2_000_000 // len(pts))
    for s in range(0, len(n), chunk):
        counts[s:s + chunk] = (np.abs(pts @ n[s:s + chunk].T + d[s:s + chunk]) <= tol[:, None]).sum(axis=0)
    best = int(np.argmax(counts))
    parallel = n @ n[best] >= math.cos(math.radians(3.0))
    lower = parallel & (d >= d[best] + 100.0) & (counts * 3 >= counts[best])
    if lower.any():
        cand = np.flatnonzero(lower)
        best = int(cand[np.argmax(counts[cand])])
    if counts[best] < MIN_INLIERS:
        return None
    normal, height = n[best], float(d[best])
    weights = 1.0 / depth_sigma(pts[:, 2]) ** 2
    for _ in range(3):
        keep = np.abs(pts @ normal + height) <= tol
        if keep.sum() < MIN_INLIERS:
            return None
        normal, height = plane_of(pts[keep], weights[keep])
        if normal @ up < 0:
            normal, height = -normal, -height
    if normal @ up < cos_max or height <= 0:
        return None  # the refinement left the prior: what was found is not a floor (a wall, a ramp)
    keep = np.abs(pts @ normal + height) <= tol
    inl = pts[keep]
    rms = float(np.sqrt(np.mean((inl @ normal + height) ** 2)))
    return FloorFit(normal=normal, height=height, inliers=inl.astype(np.float32), rms=rms)


def level(base_from_camera: np.ndarray, fit: FloorFit) -> np.ndarray:
    """The camera's 4x4 base pose with the floor of ``fit`` at y = 0: height and pitch, roll from the
    floor; yaw (optical axis heading) and the horizontal position (x, z) kept."""
    m = np.array(base_from_camera, float)
    yaw, _, _ = yaw_pitch_roll(m[:3, :3])
    nx, ny, nz = (float(v) for v in fit.normal)
    # the floor's normal seen from the camera is R^T e_y = (sin r cos p, cos r cos p, -sin p)
    pitch = math.asin(max(-1.0, min(1.0, -nz)))
    roll = math.atan2(nx, ny)
    out = np.eye(4)
    out[:3, :3] = from_yaw_pitch_roll(yaw, pitch, roll)
    out[:3, 3] = (m[0, 3], fit.height, m[2, 3])
    return out


def floor_heights(points_cam: np.ndarray, base_from_camera: np.ndarray) -> np.ndarray:
    """(K,) base-frame heights y (mm) of camera-frame points: the floor residual when they are floor."""
    m = np.asarray(base_from_camera, float)
    return np.asarray(points_cam, np.float64) @ m[1, :3] + m[1, 3]
