"""What a robot's cameras can see around it, from its InnerModel alone (the paper's sensor-layout compromise, Fig. 3):
which points each camera sees (in its image, within its depth range, not hidden by the robot's own body), and the
figures ``rc-coverage`` prints -- the angle covered, the overlap, the blind sectors and, per azimuth, the nearest
range at which the floor and an obstacle are seen. Pure geometry, vectorised; no frames are read.

Frames and units: the robot node's frame (mm; X right, Y up, Z forward, the floor at y = 0); azimuths in rad,
RoboComp's laser convention (0 ahead, positive towards +X); ranges measured from the robot's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from innermodel import InnerModel

from .camera import PinholeCamera
from .robot_body import RobotBody

#: a camera's depth range, mm: nearer or farther returns are not seen (a time-of-flight camera's)
MIN_DEPTH, MAX_DEPTH = 250.0, 8000.0


@dataclass(frozen=True, kw_only=True)
class CameraView:
    """One camera as the coverage model sees it: its node, intrinsics, pose (robot_from_camera 4x4, mm) and depth
    range (mm)."""

    node_id: str
    camera: PinholeCamera
    robot_from_camera: np.ndarray
    min_depth: float = MIN_DEPTH
    max_depth: float = MAX_DEPTH

    @property
    def origin(self) -> np.ndarray:
        """(3,) the camera's centre in the robot frame, mm."""
        return self.robot_from_camera[:3, 3]


def camera_views(im: InnerModel, robot_id: str, *, min_depth: float = MIN_DEPTH,
                 max_depth: float = MAX_DEPTH) -> list[CameraView]:
    """Every rgbd node of ``im`` as a CameraView in ``robot_id``'s frame."""
    return [CameraView(node_id=n.id, camera=PinholeCamera.from_focal(width=int(n.width), height=int(n.height),
                                                                       focal=float(n.focal)),
                       robot_from_camera=im.transformation_matrix(robot_id, n.id), min_depth=min_depth,
                       max_depth=max_depth) for n in im.nodes_of_type("rgbd")]


def _segment_hits_box(origin: np.ndarray, points: np.ndarray, box: tuple[float, ...]) -> np.ndarray:
    """(N,) bool: the open segment from ``origin`` (3,) to each of ``points`` (N, 3) passes through the axis-aligned
    box (x0, x1, y0, y1, z0, z1) mm (slab test; the end point itself excluded by a 1 mm margin)."""
    d = points - origin
    length = np.linalg.norm(d, axis=1)
    t_end = np.where(length > 0, 1.0 - 1.0 / np.maximum(length, 1e-9), 0.0)  # stop 1 mm short of the point
    lo = np.zeros(len(points))
    hi = t_end.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (b0, b1) in enumerate(((box[0], box[1]), (box[2], box[3]), (box[4], box[5]))):
            o, da = origin[axis], d[:, axis]
            t0, t1 = (b0 - o) / da, (b1 - o) / da
            near, far = np.minimum(t0, t1), np.maximum(t0, t1)
            parallel = np.abs(da) < 1e-12
            inside = (o >= b0) & (o <= b1)
            near = np.where(parallel, np.where(inside, -np.inf, np.inf), near)
            far = np.where(parallel, np.where(inside, np.inf, -np.inf), far)
            lo, hi = np.maximum(lo, near), np.minimum(hi, far)
    return lo <= hi


def sees(view: CameraView, points: np.ndarray, *, body: RobotBody | None = None) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 3) mm, robot frame, ``view``'s camera sees -- in its image, with a z-depth
    within its range, and (with ``body``) not hidden by one of the body's boxes."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    camera_from_robot = np.linalg.inv(view.robot_from_camera)
    q = pts @ camera_from_robot[:3, :3].T + camera_from_robot[:3, 3]
    cam = view.camera
    z = q[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.fx * q[:, 0] / z + cam.cx
        v = -cam.fy * q[:, 1] / z + cam.cy
    ok = (z >= view.min_depth) & (z <= view.max_depth) & (u >= -0.5) & (u < cam.width - 0.5) & (v >= -0.5) & \
        (v < cam.height - 0.5)
    if body is not None and ok.any():
        idx = np.flatnonzero(ok)
        for box in body.boxes:
            hidden = _segment_hits_box(view.origin, pts[idx], (box.x0, box.x1, box.y0, box.y1, box.z0, box.z1))
            ok[idx[hidden]] = False
    return ok


def seen_by(views: list[CameraView], points: np.ndarray, *, body: RobotBody | None = None) -> np.ndarray:
    """(C, N) bool: camera c sees point n."""
    return np.array([sees(v, points, body=body) for v in views]).reshape(len(views), -1)


@dataclass(frozen=True)
class Coverage:
    """The coverage figures of one layout (see ``coverage``); angles in degrees, ranges mm (inf: never)."""

    azimuths: np.ndarray  #: (A,) rad
    edge: np.ndarray  #: (A,) the footprint's edge along each azimuth, mm from the centre
    floor_from: np.ndarray  #: (A,) the nearest range at which the floor is seen, mm from the centre
    obstacle_from: np.ndarray  #: (A,) the nearest range at which an obstacle of MinHeight (its top) is seen
    tall_gap: np.ndarray  #: (A,) the farthest range (to ``tall_range``) where nothing up to ``tall_height`` is seen
    angle_floor: dict[float, float]  #: range mm -> degrees of azimuth where the floor is seen
    angle_band: dict[float, float]  #: range mm -> degrees where some height in [MinHeight, MaxHeight] is seen
    overlap: dict[float, float]  #: range mm -> degrees where two cameras or more see the band
    blind_sectors: list[tuple[float, float]]  #: (from, to) degrees where nothing of the band is seen at 1 m

    def as_dict(self) -> dict:
        """JSON-able figures."""
        beyond = self.floor_from - self.edge
        return {
            "angle_covered_deg": {"floor": {str(int(r)): round(a, 1) for r, a in self.angle_floor.items()},
                                  "band": {str(int(r)): round(a, 1) for r, a in self.angle_band.items()}},
            "overlap_deg": {str(int(r)): round(a, 1) for r, a in self.overlap.items()},
            "blind_sectors_deg": [[round(a, 1), round(b, 1)] for a, b in self.blind_sectors],
            "floor_seen_beyond_edge_mm": {"max": _round(np.max(beyond)), "median": _round(np.median(beyond))},
            "obstacle_seen_beyond_edge_mm": {"max": _round(np.max(self.obstacle_from - self.edge))},
            "tall_unseen_to_beyond_edge_mm": {"max": _round(np.max(self.tall_gap - self.edge))},
        }


def _round(v: float) -> float | None:
    return None if not math.isfinite(v) else round(float(v), 1)


def _nearest_seen(views: list[CameraView], body: RobotBody, az: np.ndarray, ranges: np.ndarray,
                  y: float) -> np.ndarray:
    """(A,) the nearest of ``ranges`` at which a point at height ``y`` along each azimuth is seen (inf: none)."""
    a, r = np.meshgrid(az, ranges, indexing="ij")
    pts = np.stack([r * np.sin(a), np.full_like(r, y), r * np.cos(a)], axis=-1).reshape(-1, 3)
    seen = seen_by(views, pts, body=body).any(axis=0).reshape(a.shape)
    return np.where(seen.any(axis=1), ranges[np.argmax(seen, axis=1)], np.inf)


def coverage(views: list[CameraView], body: RobotBody, *, min_height: float = 100.0, max_height: float = 1800.0,
             tall_height: float = 1700.0, tall_range: float = 2000.0, azimuth_step_deg: float = 1.0,
             range_step: float = 10.0, at_ranges: tuple[float, ...] = (500.0, 1000.0, 2000.0)) -> Coverage:
    """The coverage of cameras ``views`` on a robot whose ``body`` hides what is behind it.

    Per azimuth: the footprint's edge; the nearest range (from the centre, every ``range_step`` mm) at which the
    floor (y = 0) and the top of an obstacle ``min_height`` tall are seen; and the farthest range out to
    ``tall_range`` at which nothing of a ``tall_height`` obstacle (a person) is seen. At each of ``at_ranges``: the
    degrees of azimuth in which the floor, and some height in [min_height, max_height], are seen, and in which two
    cameras or more see that band. The blind sectors: azimuth intervals where no height of the band is seen at
    1 m."""
    az = np.radians(np.arange(-180.0, 180.0, azimuth_step_deg))
    edge = body.footprint.edge_distance(az)
    ranges = np.arange(range_step, tall_range + 2 * range_step, range_step)
    floor_from = _nearest_seen(views, body, az, ranges, 0.0)
    obstacle_from = _nearest_seen(views, body, az, ranges, min_height)
    heights = np.linspace(0.0, tall_height, 18)
    a, r, h = np.meshgrid(az, ranges, heights, indexing="ij")
    pts = np.stack([r * np.sin(a), h, r * np.cos(a)], axis=-1).reshape(-1, 3)
    tall_seen = seen_by(views, pts, body=body).any(axis=0).reshape(a.shape).any(axis=2)  # (A, R)
    outside = ranges[None, :] > edge[:, None]
    unseen = outside & ~tall_seen
    tall_gap = np.where(unseen.any(axis=1), np.max(np.where(unseen, ranges[None, :], -np.inf), axis=1), edge)
    band = np.linspace(min_height, max_height, 12)
    step = azimuth_step_deg
    angle_floor, angle_band, overlap = {}, {}, {}
    band_at_1m = None
    for rr in at_ranges:
        fl = np.stack([rr * np.sin(az), np.zeros_like(az), rr * np.cos(az)], axis=1)
        angle_floor[rr] = float(seen_by(views, fl, body=body).any(axis=0).sum() * step)
        aa, hh = np.meshgrid(az, band, indexing="ij")
        bp = np.stack([rr * np.sin(aa), hh, rr * np.cos(aa)], axis=-1).reshape(-1, 3)
        per_cam = seen_by(views, bp, body=body).reshape(len(views), len(az), len(band)).any(axis=2)  # (C, A)
        angle_band[rr] = float(per_cam.any(axis=0).sum() * step)
        overlap[rr] = float((per_cam.sum(axis=0) >= 2).sum() * step)
        if rr == 1000.0:
            band_at_1m = per_cam.any(axis=0)
    if band_at_1m is None:
        bp = np.stack([1000 * np.sin(az), np.full_like(az, (min_height + max_height) / 2), 1000 * np.cos(az)], 1)
        band_at_1m = seen_by(views, bp, body=body).any(axis=0)
    return Coverage(azimuths=az, edge=edge, floor_from=floor_from, obstacle_from=obstacle_from, tall_gap=tall_gap,
                    angle_floor=angle_floor, angle_band=angle_band, overlap=overlap,
                    blind_sectors=_sectors(~band_at_1m, np.degrees(az), step))


def _sectors(blind: np.ndarray, deg: np.ndarray, step: float) -> list[tuple[float, float]]:
    """Runs of True in a circular (A,) mask as (from, to) degrees."""
    if not blind.any():
        return []
    if blind.all():
        return [(-180.0, 180.0)]
    start = int(np.argmin(blind))  # a seen azimuth: runs do not wrap past it
    order = np.roll(np.arange(len(blind)), -start)
    out, run = [], None
    for i in order:
        if blind[i] and run is None:
            run = i
        elif not blind[i] and run is not None:
            out.append((float(deg[run]), float(deg[(i - 1) % len(blind)] + step)))
            run = None
    if run is not None:
        out.append((float(deg[run]), float(deg[order[-1]] + step)))
    return out
