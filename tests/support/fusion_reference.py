"""A plain float64 reference of the fused virtual laser scan, written from the spec alone.

Frames: the camera frame is X right, Y up, Z forward; the base frame (InnerModel) is X right, Y up,
Z forward with the floor at y = 0. Units: mm and rad. A beam angle is ``a = atan2(x, z)`` of the
base-frame point: 0 straight ahead (+Z), positive towards +X.

``reference_scan`` returns a :class:`RefScan` that unpacks as ``angle, dist, state`` and keeps every
point's angle, planar range and height, which :func:`assert_scans_match` uses to tell a float32
rounding at a beam boundary or a threshold from a real disagreement.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

HIT, FREE, UNKNOWN = 0, 1, 2
TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Limits:
    """The scan's parameters: N beams over ``fov`` rad; ranges and heights in mm."""

    laser_size: int
    fov: float
    min_range: float
    max_range: float
    min_height: float
    max_height: float
    min_height_neg: float

    @property
    def full_circle(self) -> bool:
        """A FOV within 1e-3 rad of 2*pi counts as the full circle (angles wrap into [-pi, pi))."""
        return abs(self.fov - TWO_PI) <= 1e-3

    @property
    def span(self) -> float:
        """The FOV actually covered, rad (exactly 2*pi for the full circle)."""
        return TWO_PI if self.full_circle else float(self.fov)

    @property
    def width(self) -> float:
        """One beam's angular width, rad."""
        return self.span / self.laser_size


@dataclass
class Points:
    """Every point fed to the scan (all sources concatenated), for diagnostics.

    angle: rad (wrapped into [-pi, pi) for the full circle); r: planar range mm; y: base-frame height mm;
    camera: True for a camera pixel (height filter applies), False for a laser point (always an obstacle).
    """

    angle: np.ndarray
    r: np.ndarray
    y: np.ndarray
    camera: np.ndarray
    near_r: np.ndarray  #: the range from which the point's beam is observed (a pixel: its own; a laser ray: its start)


@dataclass
class RefScan:
    """The reference scan. Unpacks as ``angle, dist, state``.

    angle: (N,) beam centres rad; dist: (N,) mm; state: (N,) uint8 (0 HIT, 1 FREE, 2 UNKNOWN); near: (N,)
    mm, the near limit; hit: (N,) min obstacle range mm (inf = none); far / floor_near: (N,) the farthest
    and the nearest floor point's range mm (-inf / inf = none).
    """

    angle: np.ndarray
    dist: np.ndarray
    state: np.ndarray
    near: np.ndarray
    hit: np.ndarray
    far: np.ndarray
    floor_near: np.ndarray
    points: Points
    limits: Limits

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter((self.angle, self.dist, self.state))


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi) (+pi becomes -pi)."""
    w = np.mod(np.asarray(a, dtype=np.float64) + np.pi, TWO_PI) - np.pi
    return np.where(w >= np.pi, w - TWO_PI, w)


def beam_centres(lim: Limits) -> np.ndarray:
    """(N,) beam centre angles rad: -FOV/2 + (i + 0.5) * FOV/N."""
    return -lim.span / 2 + (np.arange(lim.laser_size) + 0.5) * lim.width


def beam_index(angle: np.ndarray, lim: Limits) -> np.ndarray:
    """The beam of each angle (rad), or -1 outside the FOV. Beam i covers [-FOV/2 + i*w, -FOV/2 + (i+1)*w)."""
    a = np.asarray(angle, dtype=np.float64)
    if lim.full_circle:
        a = wrap_angle(a)
        inside = np.ones(a.shape, dtype=bool)
    else:
        inside = (a >= -lim.span / 2) & (a < lim.span / 2)
    idx = np.floor((a + lim.span / 2) / lim.width).astype(np.int64)
    idx = np.clip(idx, 0, lim.laser_size - 1)  # a just below FOV/2 may round up to N
    return np.where(inside, idx, -1)


def camera_points(depth: np.ndarray, depth_factor: float, fx: float, fy: float, cx: float, cy: float,
                  T_base_cam: np.ndarray, decimation: int = 1) -> np.ndarray:
    """(M, 3) base-frame points mm of the valid pixels (depth != 0 and finite), rows/cols 0, n, 2n..."""
    step = max(int(decimation), 1)
    rows = np.arange(0, depth.shape[0], step)
    cols = np.arange(0, depth.shape[1], step)
    v, u = np.meshgrid(rows, cols, indexing="ij")
    d = depth[v, u].astype(np.float64) * float(depth_factor)
    valid = np.isfinite(d) & (d != 0)
    u, v, d = u[valid].astype(np.float64), v[valid].astype(np.float64), d[valid]
    cam = np.stack([(u - cx) * d / fx, -(v - cy) * d / fy, d, np.ones_like(d)])
    base = np.asarray(T_base_cam, dtype=np.float64) @ cam
    return base[:3].T


def is_obstacle(r: np.ndarray, y: np.ndarray, camera: np.ndarray, lim: Limits, margin: float = 0.0) -> np.ndarray:
    """Obstacle test. margin > 0: certainly an obstacle (thresholds tightened); margin < 0: possibly one."""
    in_range = (r >= lim.min_range + margin) & (r <= lim.max_range - margin)
    in_band = (y >= lim.min_height + margin) & (y <= lim.max_height - margin)
    hole = y < lim.min_height_neg - margin
    return in_range & (~camera | in_band | hole)


def is_floor(r: np.ndarray, y: np.ndarray, camera: np.ndarray, lim: Limits, margin: float = 0.0) -> np.ndarray:
    """Observed-floor test (a camera pixel with MinHeightNeg <= y < MinHeight, in range); margin as is_obstacle."""
    in_range = (r >= lim.min_range + margin) & (r <= lim.max_range - margin)
    return camera & in_range & (y >= lim.min_height_neg + margin) & (y < lim.min_height - margin)


def _frame_fields(frame: Mapping[str, Any] | Sequence[Any]) -> tuple:
    """(depth, depth_factor, fx, fy, cx, cy, T_base_cam) of a dict or a tuple in that order."""
    if isinstance(frame, Mapping):
        T = frame["T_base_cam"] if "T_base_cam" in frame else frame["T"]
        return (frame["depth"], frame.get("depth_factor", 1.0), frame["fx"], frame["fy"], frame["cx"], frame["cy"], T)
    return tuple(frame)


def reference_scan(frames: Iterable[Mapping[str, Any] | Sequence[Any]], *, laser_size: int, fov: float,
                   min_range: float, max_range: float, min_height: float, max_height: float,
                   min_height_neg: float, decimation: int = 1, points: Iterable[np.ndarray] = (),
                   lasers: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]] = ()) -> RefScan:
    """The fused scan of camera frames, base-frame obstacle points and laser rays, per the spec, in float64.

    frames: dicts with keys depth (H, W depth units), depth_factor (mm/unit), fx, fy, cx, cy (px),
    T_base_cam (4x4, camera -> base), or tuples in that order. points: (M, 3) base-frame arrays, mm, each
    point an obstacle (no ray: out of range it proves nothing). lasers: (origin (3,), points (M, 3),
    obstacle (M,) bool) base frame, mm: rays from the laser's origin, observed from there; an obstacle
    reading in range is an obstacle, the others show free space out to them (capped at MaxRange).
    """
    lim = Limits(int(laser_size), float(fov), float(min_range), float(max_range), float(min_height),
                 float(max_height), float(min_height_neg))
    xyz, camera, near_r = [np.zeros((0, 3))], [np.zeros(0, dtype=bool)], [np.zeros(0)]
    for frame in frames:
        depth, factor, fx, fy, cx, cy, T = _frame_fields(frame)
        p = camera_points(np.asarray(depth), factor, fx, fy, cx, cy, T, decimation)
        xyz.append(p)
        camera.append(np.ones(len(p), dtype=bool))
        near_r.append(np.hypot(p[:, 0], p[:, 2]))
    for p in points:
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        xyz.append(p)
        camera.append(np.zeros(len(p), dtype=bool))
        near_r.append(np.hypot(p[:, 0], p[:, 2]))
    for origin, p, obst in lasers:
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        r = np.hypot(p[:, 0], p[:, 2])
        free = ~(np.asarray(obst, bool) & (r <= lim.max_range))
        scale = np.where(free & (r > lim.max_range), lim.max_range / np.maximum(r, 1e-9), 1.0)
        q = p.copy()
        q[:, 0] *= scale
        q[:, 2] *= scale
        q[free, 1] = 0.5 * (lim.min_height_neg + lim.min_height)  # a free reading is seen floor (mid-band height)
        xyz.append(q)
        camera.append(free)  # free readings classified as floor, obstacle readings as (camera-less) obstacles
        start = max(float(np.hypot(origin[0], origin[2])), lim.min_range)
        near_r.append(np.full(len(q), start))
    p, cam, near_r_all = np.concatenate(xyz), np.concatenate(camera), np.concatenate(near_r)

    angle = np.arctan2(p[:, 0], p[:, 2])
    if lim.full_circle:
        angle = wrap_angle(angle)
    r = np.hypot(p[:, 0], p[:, 2])
    pts = Points(angle=angle, r=r, y=p[:, 1], camera=cam, near_r=near_r_all)

    idx = beam_index(angle, lim)
    seen = idx >= 0
    obstacle = seen & is_obstacle(r, pts.y, cam, lim)
    floor = seen & is_floor(r, pts.y, cam, lim)
    hit = np.full(lim.laser_size, np.inf)
    far = np.full(lim.laser_size, -np.inf)
    floor_near = np.full(lim.laser_size, np.inf)
    np.minimum.at(hit, idx[obstacle], r[obstacle])
    np.maximum.at(far, idx[floor], r[floor])
    np.minimum.at(floor_near, idx[floor], pts.near_r[floor])
    laser = ~cam | (pts.near_r < r - 1e-6)  # laser readings: their beam observed from the laser on
    ray = seen & (obstacle | floor) & laser
    np.minimum.at(floor_near, idx[ray], pts.near_r[ray])

    state = np.full(lim.laser_size, UNKNOWN, dtype=np.uint8)
    dist = np.full(lim.laser_size, lim.max_range)
    near = np.full(lim.laser_size, lim.max_range)
    free = np.isfinite(far) & ~np.isfinite(hit)
    state[free] = FREE
    dist[free] = far[free]
    near[free] = floor_near[free]
    hits = np.isfinite(hit)
    state[hits] = HIT
    dist[hits] = hit[hits]
    near[hits] = np.minimum(floor_near[hits], hit[hits])
    return RefScan(beam_centres(lim), dist, state, near, hit, far, floor_near, pts, lim)


@dataclass
class Bounds:
    """Per beam, what an implementation may report given float32 rounding at boundaries and thresholds.

    hit_lo/hit_hi: the hit dist range mm (inf = cannot / need not hit); far_lo/far_hi: the farthest floor
    point's range mm (-inf = no floor point); near_lo/near_hi: the nearest floor point's range (inf = none).
    must_hit / must_see: a HIT / an observed floor point is certain.
    """

    hit_lo: np.ndarray
    hit_hi: np.ndarray
    far_lo: np.ndarray
    far_hi: np.ndarray
    near_lo: np.ndarray
    near_hi: np.ndarray

    @property
    def can_hit(self) -> np.ndarray:
        return np.isfinite(self.hit_lo)

    @property
    def must_hit(self) -> np.ndarray:
        return np.isfinite(self.hit_hi)

    @property
    def can_see(self) -> np.ndarray:
        return np.isfinite(self.far_hi)

    @property
    def must_see(self) -> np.ndarray:
        return np.isfinite(self.far_lo)


def scan_bounds(ref: RefScan, *, angle_eps: float = 1e-5, value_eps: float = 1e-3) -> Bounds:
    """Bounds of each beam when any point within angle_eps rad of a beam boundary may fall on either side and
    any point within value_eps mm of a range or height threshold may be classified either way."""
    lim, pts = ref.limits, ref.points
    n = lim.laser_size
    idx = beam_index(pts.angle, lim)
    lo, hi = beam_index(pts.angle - angle_eps, lim), beam_index(pts.angle + angle_eps, lim)
    sure_beam = (idx >= 0) & (lo == idx) & (hi == idx)
    sure_obst = is_obstacle(pts.r, pts.y, pts.camera, lim, margin=value_eps)
    maybe_obst = is_obstacle(pts.r, pts.y, pts.camera, lim, margin=-value_eps)
    sure_floor = is_floor(pts.r, pts.y, pts.camera, lim, margin=value_eps)
    maybe_floor = is_floor(pts.r, pts.y, pts.camera, lim, margin=-value_eps)
    r = pts.r

    hit_hi = np.full(n, np.inf)
    far_lo = np.full(n, -np.inf)
    near_hi = np.full(n, np.inf)
    m = sure_beam & sure_obst
    np.minimum.at(hit_hi, idx[m], r[m])
    m = sure_beam & sure_floor
    np.maximum.at(far_lo, idx[m], r[m])
    np.minimum.at(near_hi, idx[m], pts.near_r[m])
    ray = sure_beam & (sure_obst | sure_floor) & (pts.near_r < r - 1e-6)
    np.minimum.at(near_hi, idx[ray], pts.near_r[ray])

    hit_lo = np.full(n, np.inf)
    far_hi = np.full(n, -np.inf)
    near_lo = np.full(n, np.inf)
    for cand in (lo, idx, hi):  # every beam a point may land in
        ok = (cand >= 0) & maybe_floor
        np.maximum.at(far_hi, cand[ok], r[ok])
        np.minimum.at(near_lo, cand[ok], pts.near_r[ok])
        ok = (cand >= 0) & (maybe_floor | maybe_obst)
        np.minimum.at(near_lo, cand[ok], pts.near_r[ok])
        ok = (cand >= 0) & maybe_obst
        np.minimum.at(hit_lo, cand[ok], r[ok])
    return Bounds(hit_lo, hit_hi, far_lo, far_hi, near_lo, near_hi)


def assert_scans_match(ref: RefScan, got: Sequence[np.ndarray], *, atol_mm: float = 1.0, angle_eps: float = 1e-5,
                       value_eps: float = 1e-3, max_report: int = 12) -> int:
    """Assert that ``got`` = (dist, state[, near]) or (angle, dist, state[, near]) matches the reference scan.

    A beam matches if its state equals the reference and its dist (and near, when given) are within
    atol_mm; otherwise it must be explained by a point within angle_eps rad of a beam boundary or
    value_eps mm of a threshold, i.e. lie within :func:`scan_bounds`. Returns how many beams differed
    but were explained this way.
    """
    got = tuple(got)
    if len(got) >= 3 and np.asarray(got[0]).dtype.kind == "f" and np.asarray(got[2]).dtype.kind == "u":
        np.testing.assert_allclose(np.asarray(got[0], dtype=np.float64), ref.angle, atol=1e-5, err_msg="beam angles")
        got = got[1:]
    dist, state = np.asarray(got[0], dtype=np.float64), np.asarray(got[1])
    near = np.asarray(got[2], dtype=np.float64) if len(got) > 2 else None
    n = ref.limits.laser_size
    assert dist.shape == (n,) and state.shape == (n,), f"shapes {dist.shape}, {state.shape}, expected ({n},)"

    exact = (state == ref.state) & (np.abs(dist - ref.dist) <= atol_mm)
    if near is not None:
        exact &= np.abs(near - ref.near) <= atol_mm
    if exact.all():
        return 0
    b = scan_bounds(ref, angle_eps=angle_eps, value_eps=value_eps)
    with np.errstate(invalid="ignore"):
        near_ok = np.ones(n, bool) if near is None else (near >= np.minimum(b.near_lo, b.hit_lo) - atol_mm)
        if near is not None:  # never nearer than any floor point or obstacle could be; never past the dist
            near_ok &= near <= dist + atol_mm
        ok_hit = (state == HIT) & b.can_hit & (dist >= b.hit_lo - atol_mm) & (dist <= b.hit_hi + atol_mm)
        ok_free = ((state == FREE) & ~b.must_hit & b.can_see
                   & (dist >= b.far_lo - atol_mm) & (dist <= b.far_hi + atol_mm))
        if near is not None:
            ok_free &= near <= b.near_hi + atol_mm
            ok_hit &= near <= np.minimum(b.near_hi, b.hit_hi) + atol_mm
        ok_unknown = (state == UNKNOWN) & ~b.must_see & (np.abs(dist - ref.limits.max_range) <= atol_mm)
        ok_hit &= near_ok
        ok_free &= near_ok
    explained = ~exact & (ok_hit | ok_free | ok_unknown)
    bad = np.flatnonzero(~exact & ~explained)
    if bad.size:
        names = {HIT: "HIT", FREE: "FREE", UNKNOWN: "UNKNOWN"}
        lines = [f"{bad.size} of {n} beams disagree with the reference (atol {atol_mm} mm):"]
        for i in bad[:max_report]:
            lines.append(
                f"  beam {i} (centre {ref.angle[i]:+.6f} rad): ref {names.get(int(ref.state[i]), ref.state[i])} "
                f"{ref.dist[i]:.3f} mm, got {names.get(int(state[i]), state[i])} {dist[i]:.3f} mm; "
                f"{'' if near is None else f'near {near[i]:.3f} (ref {ref.near[i]:.3f}); '}"
                f"allowed hit [{b.hit_lo[i]:.3f}, {b.hit_hi[i]:.3f}], floor [{b.far_lo[i]:.3f}, {b.far_hi[i]:.3f}] "
                f"from [{b.near_lo[i]:.3f}, {b.near_hi[i]:.3f}]")
        raise AssertionError("\n".join(lines))
    return int(explained.sum())
