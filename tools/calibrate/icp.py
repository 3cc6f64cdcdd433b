"""Planar point-to-plane ICP: the yaw and horizontal offset (3 DOF) that best lay one cloud on another.

Frames: the laser base frame (mm; X right, Y up, Z forward; yaw about Y, towards +X positive). The
correction C moves the source: p' = Ry(yaw) p + (dx, 0, dz). Heights, pitch and roll come from the
floor (``floor``); what the floor cannot see -- the heading and the position on the floor -- comes from
structure seen by two sensors. Nearest neighbours from OpenCV's FLANN k-d tree (already a dependency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

#: correspondence distances (mm), coarse to fine, one per pass of iterations
SCHEDULE_MM = (400.0, 150.0, 60.0, 30.0)
#: the residuals before and after are over the correspondences within this distance, mm
REPORT_MM = 100.0
#: Huber threshold of the point-to-plane residual, mm
HUBER_MM = 15.0
#: the largest step of one iteration: yaw rad, translation mm
MAX_STEP = (math.radians(2.0), 60.0)
#: fewest correspondences for an estimate
MIN_PAIRS = 200
#: the estimate is trusted when its standard error along its weakest direction of (yaw x 1 m, dx, dz) --
#: the residual RMS over sqrt(pairs x the smallest eigenvalue of the mean information matrix) -- is at
#: most this, mm: one flat wall leaves the slide along it unknown (an eigenvalue near 0)
MAX_SIGMA_MM = 10.0


def voxel_means(points: np.ndarray, *, voxel: float = 30.0) -> np.ndarray:
    """(V, 3) the mean of the points (K, 3) mm in each ``voxel`` mm cube: even density, less noise."""
    pts = np.asarray(points, np.float64)
    if not len(pts):
        return pts.reshape(0, 3)
    keys = np.floor(pts / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse.reshape(-1), pts)
    return sums / counts[:, None]


def local_planes(points: np.ndarray, *, origin: np.ndarray, k: int = 16,
                 max_curvature: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Each point's local plane from its ``k`` nearest neighbours (PCA): the neighbourhood's centroid (K, 3)
    and unit normal (K, 3) oriented towards ``origin`` (3,) (the sensor), mm. Points whose neighbourhood
    is not flat (curvature, the smallest eigenvalue's share, above ``max_curvature``: an edge, noise) are
    dropped; depth noise averages out over the neighbourhood, which a normal from two pixels does not."""
    pts = np.ascontiguousarray(points, np.float32)
    if len(pts) < k:
        return np.zeros((0, 3)), np.zeros((0, 3))
    index = cv2.flann_Index(pts, {"algorithm": 1, "trees": 4})
    idx, _ = index.knnSearch(pts, k, params={"checks": 32})
    nb = pts[idx].astype(np.float64)  # (K, k, 3)
    centroid = nb.mean(axis=1)
    d = nb - centroid[:, None, :]
    cov = np.einsum("kni,knj->kij", d, d) / k
    eig, vec = np.linalg.eigh(cov)
    normal = vec[:, :, 0]
    curvature = eig[:, 0] / np.maximum(eig.sum(axis=1), 1e-12)
    flip = ((np.asarray(origin, np.float64) - centroid) * normal).sum(axis=1) < 0
    normal[flip] *= -1
    ok = curvature <= max_curvature
    return centroid[ok], normal[ok]


def correction_matrix(yaw: float, dx: float, dz: float) -> np.ndarray:
    """4x4 base-frame correction: Ry(yaw), then (dx, 0, dz) mm."""
    c, s = math.cos(yaw), math.sin(yaw)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    m[0, 3], m[2, 3] = dx, dz
    return m


@dataclass(frozen=True)
class Alignment:
    """An ICP result: ``correction`` 4x4 (apply to the source's base pose), its ``yaw`` rad, ``dx``, ``dz`` mm;
    the point-to-plane RMS of the final correspondences before and after (mm), how many there are
    (``pairs``), the fraction of the source with a counterpart within 50 mm (``overlap``), the standard
    error along the weakest direction (``sigma``, mm; yaw counted at 1 m), and whether it is small enough
    to trust (``constrained``; else ``weak`` names the direction's main component)."""

    correction: np.ndarray
    yaw: float
    dx: float
    dz: float
    rms_before: float
    rms_after: float
    pairs: int
    overlap: float
    sigma: float
    constrained: bool
    weak: str = ""


class Target:
    """A reference cloud (M, 3) mm with unit normals (M, 3) and its k-d tree."""

    def __init__(self, points: np.ndarray, normals: np.ndarray) -> None:
        ok = np.isfinite(points).all(axis=1) & np.isfinite(normals).all(axis=1)
        self.points = np.ascontiguousarray(points[ok], np.float32)
        self.normals = np.asarray(normals[ok], np.float64)
        self.index = cv2.flann_Index(self.points, {"algorithm": 1, "trees": 4}) if len(self.points) else None

    def nearest(self, query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K,) index and (K,) distance (mm) of each query point's nearest target point."""
        if self.index is None or not len(query):
            return np.zeros(len(query), np.int64), np.full(len(query), np.inf)
        idx, d2 = self.index.knnSearch(np.ascontiguousarray(query, np.float32), 1, params={"checks": 16})
        return idx[:, 0].astype(np.int64), np.sqrt(np.maximum(d2[:, 0].astype(np.float64), 0.0))


def _pairs(target: Target, src: np.ndarray, limit: float,
           src_normals: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Correspondences within ``limit`` mm: source points, target points and the normal of each pair --
    the target's, or with ``src_normals`` the symmetric one (the sum of both, when they agree), which
    halves the bias of noisy normals (Rusinkiewicz, "A symmetric objective function for ICP", 2019)."""
    idx, dist = target.nearest(src)
    m = dist <= limit
    n = target.normals[idx[m]]
    if src_normals is not None:
        ns = src_normals[m]
        agree = (ns * n).sum(axis=1) > 0.5
        both = n + ns
        n = np.where(agree[:, None], both / np.linalg.norm(both, axis=1, keepdims=True), n)
    return src[m], target.points[idx[m]].astype(np.float64), n


def _residual_rms(p: np.ndarray, q: np.ndarray, n: np.ndarray) -> float:
    return float(np.sqrt(np.mean(((p - q) * n).sum(axis=1) ** 2))) if len(p) else math.nan


def _iterate(src0: np.ndarray, target: Target, T: np.ndarray, limit: float,
             iterations: int, normals0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Gauss-Newton iterations (Huber-weighted) at one correspondence distance; the new T and the mean
    information matrix (yaw per metre of lever arm), or None with too few pairs."""
    info = np.zeros((3, 3))
    for _ in range(iterations):
        src = src0 @ T[:3, :3].T + T[:3, 3]
        p, q, n = _pairs(target, src, limit, None if normals0 is None else normals0 @ T[:3, :3].T)
        if len(p) < MIN_PAIRS:
            return None
        r = ((p - q) * n).sum(axis=1)
        J = np.stack([n[:, 0] * p[:, 2] - n[:, 2] * p[:, 0], n[:, 0], n[:, 2]], axis=1)
        w = np.minimum(1.0, HUBER_MM / np.maximum(np.abs(r), 1e-9))
        A = (J * w[:, None]).T @ J
        b = -(J * w[:, None]).T @ r
        try:
            delta = np.linalg.solve(A + 1e-9 * np.eye(3), b)
        except np.linalg.LinAlgError:
            return None
        scale = min(1.0, MAX_STEP[0] / max(abs(delta[0]), 1e-12), MAX_STEP[1] / max(math.hypot(*delta[1:]), 1e-12))
        delta = delta * scale  # a trust region: wild first matches must not throw the cloud away
        T = correction_matrix(*delta) @ T
        scaled = J / np.array([1000.0, 1.0, 1.0])
        info = scaled.T @ scaled / len(p)
        if abs(delta[0]) < 1e-6 and abs(delta[1]) < 0.01 and abs(delta[2]) < 0.01:
            break
    return T, info


def align(source: np.ndarray, target: Target, *, normals: np.ndarray | None = None,
          schedule: tuple[float, ...] = SCHEDULE_MM, iterations: int = 6,
          report_mm: float = REPORT_MM) -> Alignment | None:
    """The planar correction laying ``source`` (K, 3) mm on ``target``; None with too few correspondences
    (no overlap). With the source's unit ``normals`` (K, 3) the objective is symmetric (``_pairs``). The
    RMS before and after is over the correspondences within ``report_mm``."""
    src0 = np.asarray(source, np.float64)
    ok = np.isfinite(src0).all(axis=1)
    if normals is not None:
        normals = np.asarray(normals, np.float64)
        ok &= np.isfinite(normals).all(axis=1)
        normals = normals[ok]
    src0 = src0[ok]
    before = _residual_rms(*_pairs(target, src0, report_mm))
    T = np.eye(4)
    info = np.zeros((3, 3))
    for k, limit in enumerate(schedule):
        step = _iterate(src0, target, T, limit, iterations, normals)
        if step is None:
            if k == 0:
                return None  # no overlap at the coarsest distance
            break  # too few pairs this fine: keep the coarser estimate
        T, info = step
    src = src0 @ T[:3, :3].T + T[:3, 3]
    p, q, n = _pairs(target, src, report_mm)
    _, dist = target.nearest(src)
    eig, vec = np.linalg.eigh(info)
    rms_after = _residual_rms(p, q, n)
    sigma = float(max(rms_after, 1.0) / math.sqrt(max(len(p) * eig[0], 1e-12)))
    constrained = bool(sigma <= MAX_SIGMA_MM)
    weak = ""
    if not constrained:
        v = vec[:, 0]
        weak = ("yaw", "x", "z")[int(np.argmax(np.abs(v)))]
    yaw = math.atan2(T[0, 2], T[0, 0])
    return Alignment(correction=T, yaw=yaw, dx=float(T[0, 3]), dz=float(T[2, 3]),
                     rms_before=before, rms_after=rms_after, pairs=len(p), sigma=sigma,
                     overlap=float(np.mean(dist <= 50.0)) if len(dist) else 0.0, constrained=constrained, weak=weak)
