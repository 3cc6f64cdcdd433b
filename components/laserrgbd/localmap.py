"""The local map: one voxel map of what the robot knows around itself, robot-centred and rolling, in the raw odometry
frame -- what every camera's latest frame, every laser and point sensor decided, the robot's own footprint, and
how long what is known free stays so (the invasion fronts). Pure: times, poses and frames come in as arguments.

Frames and units: the raw odometry frame (mm; X right, Y up, Z forward, the floor at y = 0; a pose is (x, z, alpha)
with alpha about Y, positive clockwise from above); times in s on this host's clock; cells ``res`` mm square, the
grid ``n`` x ``n`` cells, row-major with rows along Z (cell (jz, ix)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, base_pose_matrix

from . import beams_kernel as bk
from . import localmap_kernel as kn
from .tracks import MovingObstacles

#: widths of the obstacle slices from MinHeight up, mm (the last repeats up to MaxHeight): thin near the floor, so a
#: box MinHeight + 20 mm tall keeps a slice no ray above it crosses
SLICE_WIDTHS = (20.0, 40.0, 80.0, 160.0, 300.0)
#: the octile metric of an 8-connected front overestimates a straight path by at most this factor: fronts move this
#: much faster on the grid, so they never arrive later than something moving straight at MaxObstacleSpeed
OCTILE_FACTOR = 1.0824
#: column states (TLocalMap.state)
FREE_COL, OCCUPIED_COL, HOLE_COL, UNKNOWN_COL = 0, 100, 101, 255
#: "free for" is at most this many ms (uint16): free for as long as anyone can tell
FREE_FOR_MAX_MS = 65535
#: the band beside the body (its floor hidden by the body), mm beyond the footprint's edge, and the ring around it
BAND_MM, RING_MM = 250.0, 150.0
#: a mover this near the footprint's edge (mm: the band and the ring around it) is "about": it may step into the band
#: unseen; one farther out must cross the ring, which is observed, to get there
MOVER_NEAR_MM = BAND_MM + RING_MM
#: the band is cut in azimuth sectors this wide (deg, seen from the robot's centre): a ring column no sensor observes
#: now exposes its sector of the band, and SHADOW_SECTORS on either side (about 150 mm at the ring), from the body out
SECTOR_DEG, SHADOW_SECTORS = 3.0, 4
#: a band column within this (mm) of a mover may be where the mover steps next
SHADOW_MM = 150.0
#: a camera's frames clear at most this often, s: about once per tick (a 30 Hz camera: every third frame, a 10 Hz one
#: every frame; marks: every frame, so what comes in is marked at once)
CLEAR_EVERY_S = 0.09
#: a camera's marks are at most this many cells apart at MaxRange (its pixels' stride)
MARK_SPACING = 0.9
#: clusters are tracked only this many cells inside MaxRange: at its edge the patch of a wall the cameras see slides
#: along with the robot
TRACK_EDGE_CELLS = 4


@dataclass(frozen=True, kw_only=True)
class MapSpec:
    """The local map's geometry and rules (laserrgbd's LocalMap* keys and the robot's body).

    size: side of the square map, mm; resolution: cell side, mm; min_height, max_height, min_height_neg, max_range:
    laserrgbd's height band and range, mm; robot_height: the top of the robot's body, mm (a column is free when its
    floor and every slice up to this height are); footprint and body_margin (mm): the robot's own body, removed from
    the points and free by construction; max_obstacle_speed: how fast unseen things may come, mm/s; memory_s: how
    long the marks of an obstacle seen moving stay where no camera sees them, s; margin: how far a return must lie
    beyond a voxel to see through it, mm."""

    size: float = 8000.0
    resolution: float = 50.0
    min_height: float = 100.0
    max_height: float = 1800.0
    min_height_neg: float = -100.0
    max_range: float = 4000.0
    robot_height: float = 950.0
    footprint: Footprint = field(default_factory=Footprint)
    body_margin: float = 30.0
    max_obstacle_speed: float = 2000.0
    memory_s: float = 3.0
    margin: float = 50.0

    @property
    def n(self) -> int:
        """Cells along each side."""
        return int(round(self.size / self.resolution))

    @property
    def bounds(self) -> np.ndarray:
        """(S + 2,) the slices' boundaries, mm: the floor slice [min_height_neg, min_height), then the obstacle
        slices up to max_height."""
        out = [self.min_height_neg, self.min_height]
        k = 0
        while out[-1] < self.max_height - 1e-9:
            out.append(min(out[-1] + SLICE_WIDTHS[min(k, len(SLICE_WIDTHS) - 1)], self.max_height))
            k += 1
        return np.array(out)

    @property
    def slices(self) -> int:
        """Obstacle slices S (slice 0 is the floor)."""
        return len(self.bounds) - 2

    @property
    def robot_slice(self) -> int:
        """K: the highest slice a free column must have free (the one holding the robot's top)."""
        tops = self.bounds[2:]
        return int(min(np.searchsorted(tops, self.robot_height - 1e-9) + 1, self.slices))


@dataclass
class CameraMapView:
    """A camera as the map uses it: intrinsics, robot_from_camera (4x4, mm), its depth range (min_depth, max_depth mm:
    a ray with no return says nothing beyond it), the pixels between marks,
    the ground-plane polygon its frustum covers (base frame, ``view_polygon``), and its latest frame's decisions
    (``observed``: the columns it saw fully; ``seen``: those whose obstacle or hole it sees now; ``bits``: the
    slices it decided, per column (int32); ``time_s``: its latest frame that cleared, ``cleared_s``)."""

    camera: PinholeCamera
    robot_from_camera: np.ndarray
    min_depth: float
    max_depth: float
    stride: int
    polygon: np.ndarray
    observed: np.ndarray
    seen: np.ndarray
    bits: np.ndarray
    time_s: float = -math.inf
    cleared_s: float = -math.inf
    _rays: dict = field(default_factory=dict)

    @property
    def origin32(self) -> np.ndarray:
        """(3,) float32 the camera's centre in the base frame, mm."""
        return self.robot_from_camera[:3, 3].astype(np.float32)

    def rays(self, depth_factor: float) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """The base-frame ray of every ``stride``-th pixel per raw depth unit as outer sums col[:][u] + row[:][v]
        (float32 (W',) and (H',) each), cached per depth factor."""
        got = self._rays.get(depth_factor)
        if got is None:
            R = self.robot_from_camera[:3, :3] * depth_factor
            xu, yv = self.camera.ray_terms(self.stride)
            col = (R[:, 0:1] * xu).astype(np.float32)
            row = (R[:, 1:2] * yv + R[:, 2:3]).astype(np.float32)
            got = self._rays[depth_factor] = (tuple(np.ascontiguousarray(c) for c in col),
                                              tuple(np.ascontiguousarray(r) for r in row))
        return got


@dataclass
class SensorView:
    """What a laser's latest message decided: ``observed`` (n, n) the columns it decided fully, ``seen`` those it
    marked, ``bits`` the slices it decided (int32), at ``time_s``."""

    observed: np.ndarray
    seen: np.ndarray
    bits: np.ndarray
    time_s: float = -math.inf


def sample_heights(bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The heights (mm) at which each obstacle slice is looked through, and their slices: one sample in the middle
    of a slice at most 40 mm thick, else two, 10 mm inside its ends."""
    ys, ks = [], []
    for k in range(1, len(bounds) - 1):
        lo, hi = bounds[k], bounds[k + 1]
        if hi - lo <= 40.0:
            ys.append((lo + hi) / 2)
            ks.append(k)
        else:
            ys += [lo + 10.0, hi - 10.0]
            ks += [k, k]
    return np.array(ys, np.float64), np.array(ks, np.int64)


def view_polygon(camera: PinholeCamera, robot_from_camera: np.ndarray, *, depth: float) -> np.ndarray:
    """(V, 2) the convex polygon (x, z) mm in the base frame holding the ground-plane projection of the camera's
    frustum out to z-depth ``depth`` (the hull of its apex and its far corners)."""
    corners = np.array([[-camera.cx, -camera.cy], [camera.width - camera.cx, -camera.cy],
                        [camera.width - camera.cx, camera.height - camera.cy], [-camera.cx, camera.height - camera.cy]])
    rays = np.stack([corners[:, 0] / camera.fx, -corners[:, 1] / camera.fy, np.ones(4)], axis=1) * depth
    pts = np.vstack([np.zeros(3), rays]) @ robot_from_camera[:3, :3].T + robot_from_camera[:3, 3]
    hull = cv2.convexHull(pts[:, [0, 2]].astype(np.float32)).reshape(-1, 2)
    return hull.astype(np.float64)


class LocalMap:
    """The voxel map, its fronts and its moving obstacles. See the module docstring for frames; ``spec`` its rules.

    Arrays, (n, n) unless said: ``vox`` (n, n, S+1) uint8 voxel states (localmap_kernel: UNKNOWN, FREE, OCCUPIED;
    the floor slice's OCCUPIED is a hole); ``t_obs`` when each column was last fully observed (s); ``front`` when
    the front out of unknown space reaches it, as of the last tick (s; inf: never); ``moving_mark`` when a moving
    obstacle last covered the column (s; -inf: never) and ``track_cover`` the id of the last track whose cluster
    covered it (0: none); ``state``, ``top``: the column summary (``columns``); ``free_until`` when what is known
    free may be invaded (s), as of the last ``tick``."""

    def __init__(self, spec: MapSpec) -> None:
        self.spec = spec
        n = spec.n
        self.n, self.res = n, float(spec.resolution)
        self.bounds = spec.bounds
        self.k_robot = spec.robot_slice
        self.samples, self.sample_slice = sample_heights(self.bounds)
        self.top_sample = int(np.flatnonzero(self.sample_slice == self.k_robot).max())
        #: slice k's samples are samples[first_sample[k]:first_sample[k + 1]] (slice 0, the floor, has none)
        self.first_sample = np.searchsorted(self.sample_slice, np.arange(spec.slices + 2)).astype(np.int64)
        lut = np.searchsorted(self.bounds[2:], spec.min_height + 10.0 * np.arange(
            int((spec.max_height - spec.min_height) / 10.0) + 1) + 1e-6, side="right") + 1
        self.slice_lut = np.minimum(lut, spec.slices).astype(np.int64)
        self.vox = np.zeros((n, n, spec.slices + 1), np.uint8)
        self.t_obs = np.full((n, n), -np.inf)
        self.front = np.full((n, n), np.inf)
        self.moving_mark = np.full((n, n), -np.inf)
        self.track_cover = np.zeros((n, n), np.int32)
        #: band columns invaded while a mover was about, and since when: unknown until the ring is seen again
        self.provisional = np.zeros((n, n), bool)
        self.provisional_since = np.full((n, n), np.inf)
        self.band = np.zeros((n, n), bool)
        self.band_shadowed = np.zeros((n, n), bool)  #: band columns beside a ring column not observed now
        self.cover = np.zeros((n, n), np.int32)  #: each cell's track at the last update (0: none)
        self.low_free = np.zeros((n, n), bool)  #: floor and slices up to the robot's free (columns)
        self._band_key: tuple | None = None
        self._band_cache: tuple[np.ndarray, ...] = (self.band,) * 4 + (np.zeros((n, n), np.int64),)
        self.moving_ids: set[int] = set()
        self.mover_near_s = -math.inf
        self.state = np.full((n, n), UNKNOWN_COL, np.uint8)
        self.top = np.zeros((n, n), np.uint16)
        self.free_until = np.zeros((n, n))
        self.seen_now = np.zeros((n, n), np.int32)  # the slices decided since the last tick (bits)
        self.x0 = self.z0 = 0.0
        self.centred = False
        self.cameras: dict[str, CameraMapView] = {}
        self.lasers: dict[str, SensorView] = {}
        self.moving = MovingObstacles(resolution=self.res)
        self.footprint_cells = np.zeros((n, n), bool)
        self._all = np.ones((n, n), bool)
        self._no_spans = np.zeros((n, 2), np.int32)
        self.dirty = np.zeros((n, n), bool)  #: columns whose voxels changed outside a sensor's decisions
        self.in_view = np.zeros((n, n), bool)  #: columns some fresh sensor marked, as of the last tick

    # ------------------------------------------------------------------ geometry
    @property
    def origin(self) -> tuple[float, float]:
        """(x, z) mm of cell (0, 0)'s corner."""
        return self.x0, self.z0

    def _geo(self, *, cam_y: float = 0.0) -> np.ndarray:
        s, fp = self.spec, self.spec.footprint
        m = s.body_margin
        return np.array([self.x0, self.z0, self.res, s.margin, s.max_range ** 2, s.min_height, s.max_height,
                         s.min_height_neg, fp.width / 2 + m, fp.depth / 2 + m, s.robot_height + m, cam_y,
                         self.k_robot], np.float64)

    def recentre(self, pose: Pose) -> None:
        """Keep the robot within a metre of the map's centre: the map rolls by whole cells (what leaves it is
        forgotten, what enters is unknown)."""
        x, z = pose[0], pose[1]
        half = self.n * self.res / 2
        if not self.centred:
            self.x0 = math.floor((x - half) / self.res) * self.res
            self.z0 = math.floor((z - half) / self.res) * self.res
            self.centred = True
            return
        cx, cz = self.x0 + half, self.z0 + half
        if abs(x - cx) < 1000.0 and abs(z - cz) < 1000.0:
            return
        dx = int(round((x - cx) / self.res))
        dz = int(round((z - cz) / self.res))
        self.x0 += dx * self.res
        self.z0 += dz * self.res
        for name, fill in (("vox", kn.UNKNOWN), ("t_obs", -np.inf), ("front", np.inf), ("moving_mark", -np.inf),
                           ("track_cover", 0), ("provisional", False), ("provisional_since", np.inf),
                           ("band", False), ("band_shadowed", False), ("low_free", False), ("dirty", False),
                           ("footprint_cells", False),
                           ("state", UNKNOWN_COL), ("top", 0), ("free_until", 0.0), ("seen_now", 0)):
            setattr(self, name, _shift(getattr(self, name), dz, dx, fill))
        for view in self.views():
            view.observed = _shift(view.observed, dz, dx, False)
            view.bits = _shift(view.bits, dz, dx, 0)
            view.seen = _shift(view.seen, dz, dx, False)
        self.in_view = _shift(self.in_view, dz, dx, False)

    def cell_of(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(jz, ix) int arrays of odometry-frame points (x, z) mm (outside the map: out of 0..n-1)."""
        return (np.floor((np.asarray(z) - self.z0) / self.res).astype(np.int64),
                np.floor((np.asarray(x) - self.x0) / self.res).astype(np.int64))

    # ------------------------------------------------------------------ inputs
    def add_camera(self, node_id: str, *, camera: PinholeCamera, robot_from_camera: np.ndarray,
                   min_depth: float = 250.0, max_depth: float = 5000.0) -> None:
        """Register (or re-register, after a calibration) a camera; the pixels between marks follow from its focal
        length so that marks are at most MARK_SPACING cells apart at MaxRange (every cell of a surface facing the
        camera gets one)."""
        spacing = self.spec.max_range / max(camera.fx, 1e-6)  # mm between pixels at MaxRange
        stride = max(1, int(MARK_SPACING * self.res / spacing))
        self.cameras[node_id] = CameraMapView(camera=camera, robot_from_camera=np.asarray(robot_from_camera, float),
                                              min_depth=float(min_depth), max_depth=float(max_depth),
                                              stride=stride,
                                              polygon=view_polygon(camera, robot_from_camera,
                                                                   depth=self.spec.max_range * 2.5),
                                              observed=np.zeros((self.n, self.n), bool),
                                              bits=np.zeros((self.n, self.n), np.int32),
                                              seen=np.zeros((self.n, self.n), bool))

    def camera_frame(self, node_id: str, depth: np.ndarray, *, depth_factor: float, pose: Pose, t_s: float,
                     reach: float = math.inf) -> int:
        """Decide what camera ``node_id``'s frame (uint16 (H, W), ``depth_factor`` mm per unit, taken with the robot
        at ``pose``, at ``t_s``) sees, clear before mark (``localmap_kernel.camera_frame``); ``reach``: how far from
        the robot's centre the frame sees the floor or an obstacle at most, mm (its fused beams say; no column
        beyond it can be seen free, so none is tried). Returns the voxels it freed."""
        cam = self.cameras[node_id]
        self.recentre(pose)
        odom_from_cam = base_pose_matrix(*pose) @ cam.robot_from_camera
        cam_from_odom = np.linalg.inv(odom_from_cam)
        origin = odom_from_cam[:3, 3]
        col, row = cam.rays(float(depth_factor))
        # clearing at most every CLEAR_EVERY_S per camera (its view stays current meanwhile); marking every frame
        clears = t_s - cam.cleared_s >= CLEAR_EVERY_S or t_s < cam.cleared_s
        spans = self._spans(cam, pose, origin, reach=reach) if clears else self._no_spans
        decided = np.zeros((self.n, self.n), np.int32)
        c = cam.camera
        intr = np.array([c.fx, c.fy, c.cx, c.cy, cam.min_depth, cam.max_depth], np.float64)
        depth = np.ascontiguousarray(depth, np.uint16)
        pose_t = np.array([pose[0], pose[1], math.cos(pose[2]), math.sin(pose[2])], np.float32)
        freed = kn.camera_frame(self.vox, decided, depth, float(depth_factor), intr,
                                np.ascontiguousarray(cam_from_odom[:3]), *col, *row, cam.origin32, pose_t,
                                self._geo(cam_y=float(origin[1])), spans,
                                self.samples, self.first_sample, self.bounds, self.slice_lut, cam.stride,
                                self.top_sample)
        # what it saw fully, what it marked; seen fully with nothing in it: no moving obstacle's mark is left there
        kn.frame_views(self.vox, decided, (1 << (self.k_robot + 1)) - 1, cam.observed, cam.seen, self.seen_now,
                       self.moving_mark, clears)
        if clears:
            cam.bits = decided
            cam.time_s = cam.cleared_s = t_s
        return freed

    def _spans(self, cam: CameraMapView, pose: Pose, origin: np.ndarray, *, reach: float = math.inf) -> np.ndarray:
        """(n, 2) int32 per row the columns [a, b) within max range (and ``reach`` mm of the robot, plus the camera's
        offset from it and two cells) of the camera and inside its frustum's ground-plane polygon (at the robot's
        pose), a cell and a half to spare (``localmap_kernel.view_spans``)."""
        poly = cam.polygon
        c, s = math.cos(pose[2]), math.sin(pose[2])
        px = np.ascontiguousarray(c * poly[:, 0] + s * poly[:, 1] + pose[0])
        pz = np.ascontiguousarray(-s * poly[:, 0] + c * poly[:, 1] + pose[1])
        out = np.zeros((self.n, 2), np.int32)
        offset = float(np.hypot(*cam.robot_from_camera[[0, 2], 3]))
        radius = min(self.spec.max_range, reach + offset + 2 * self.res)
        kn.view_spans(px, pz, float(origin[0]), float(origin[2]), radius, 1.5 * self.res, self.x0, self.z0, self.res,
                      out)
        return out

    def laser_scan(self, *, origin: tuple[float, float, float], heading: float, angle: np.ndarray, near: np.ndarray,
                   dist: np.ndarray, hit: np.ndarray, pose: Pose, node_id: str = "laser",
                   t_s: float = -math.inf) -> None:
        """A laser's readings (its origin (x, y, z) mm in the base frame, its heading rad in the base frame;
        angle rad, near and dist mm, hit bool, (N,) each), from each reading's near limit to its end
        (``localmap_kernel.laser_scan``): a 2D laser in the height band decides only the slice at its height; one
        at floor level is another laserrgbd's scan (hierarchical fusion, its node the base's), whose FREE promises
        the floor seen and no obstacle in the band: it decides whole columns (a hit occupies the lowest slice);
        a laser above the band decides nothing. What it decided is ``lasers[node_id]``'s view at ``t_s``."""
        self.recentre(pose)
        y = origin[1]
        if y > self.spec.max_height:
            return
        if y < self.spec.min_height:  # a fused scan: whole columns
            k_lo, k_hi, k_mark = 0, self.k_robot, 1
        else:
            k_lo = k_hi = k_mark = int(self.slice_lut[min(int((y - self.spec.min_height) / 10.0),
                                                          len(self.slice_lut) - 1)])
        p = base_pose_matrix(*pose) @ np.array([origin[0], y, origin[2], 1.0])
        decided = np.zeros((self.n, self.n), np.int32)
        kn.laser_scan(self.vox, decided, float(p[0]), float(p[2]),
                      np.asarray(angle, np.float64) + heading + pose[2], np.asarray(near, np.float64),
                      np.asarray(dist, np.float64), np.asarray(hit, np.bool_), self._geo(), k_lo, k_hi, k_mark)
        self.seen_now |= decided
        full = (1 << (self.k_robot + 1)) - 1
        self.lasers[node_id] = SensorView(observed=(decided & full) == full, seen=(decided & kn.MARKED) != 0,
                                          bits=decided, time_s=t_s)

    def points(self, pts_base: np.ndarray, *, pose: Pose) -> None:
        """Points (P, 3) mm in the base frame (a point sensor's) mark their voxels; none is cleared."""
        self.recentre(pose)
        pts = np.asarray(pts_base, np.float64).reshape(-1, 3)
        if not len(pts):
            return
        fp, m = self.spec.footprint, self.spec.body_margin
        body = (np.abs(pts[:, 0]) <= fp.width / 2 + m) & (np.abs(pts[:, 2]) <= fp.depth / 2 + m)
        pts = pts[~body]
        odom = pts @ base_pose_matrix(*pose)[:3, :3].T + base_pose_matrix(*pose)[:3, 3]
        decided = np.zeros((self.n, self.n), np.int32)
        kn.mark_points(self.vox, decided, np.ascontiguousarray(odom[:, 0]), np.ascontiguousarray(odom[:, 1]),
                       np.ascontiguousarray(odom[:, 2]), self._geo(), self.slice_lut)
        self.seen_now |= decided

    def assume_free(self, pose: Pose, radius: float, *, t_s: float, grace_s: float = 0.0) -> int:
        """The start-up assumption: the disc of ``radius`` mm around ``pose`` free (floor and every slice up to the
        robot's height) until seen otherwise, taken as observed until ``grace_s`` after ``t_s`` (every camera's
        first frame comes in that long); returns the columns assumed."""
        self.recentre(pose)
        jz, ix = np.mgrid[0:self.n, 0:self.n]
        xc, zc = self.x0 + (ix + 0.5) * self.res, self.z0 + (jz + 0.5) * self.res
        disc = np.hypot(xc - pose[0], zc - pose[1]) <= radius
        self.vox[disc, : self.k_robot + 1] = kn.FREE
        self.dirty |= disc
        self.t_obs[disc] = t_s + grace_s  # nothing comes in before the cameras had a chance to see around
        return int(disc.sum())

    # ------------------------------------------------------------------ the tick
    def views(self) -> list[CameraMapView | SensorView]:
        """What each sensor's latest message decided: the cameras', then the lasers'."""
        return [*self.cameras.values(), *self.lasers.values()]

    def observed_now(self, *, now_s: float, max_age_s: float) -> np.ndarray:
        """(n, n) bool: the columns the sensors' latest messages (within ``max_age_s``) saw fully between them (one
        camera the floor, the one beside it the slices above, at the seam of their views), and the footprint."""
        bits = np.zeros((self.n, self.n), np.int32)
        for view in self.views():
            if now_s - view.time_s <= max_age_s:
                bits |= view.bits
        full = (1 << (self.k_robot + 1)) - 1
        return self.footprint_cells | ((bits & full) == full)

    def tick(self, *, now_s: float, pose: Pose, max_age_s: float) -> None:
        """Bring the map to ``now_s`` with the robot at ``pose``: its footprint free by construction (and observed),
        the obstacles seen moving tracked, their marks where no camera sees expired after memory_s, the fronts out
        of unknown space and out of the moving obstacles relaxed, what they reached no longer free, the columns
        summarised and ``free_until`` set."""
        spec = self.spec
        self.recentre(pose)
        fp = np.zeros((self.n, self.n), bool)
        kn.rasterise_box(fp, np.ascontiguousarray(base_pose_matrix(*pose)[:3]), spec.footprint.width / 2,
                         spec.footprint.depth / 2, self._geo())
        dirty = self.dirty | fp | self.footprint_cells | (self.seen_now != 0)  # what changed since the last tick
        self.footprint_cells = fp
        self.dirty = np.zeros_like(fp)
        was_free = self.state == FREE_COL  # as of the last tick
        self.vox[fp, : self.k_robot + 1] = kn.FREE
        observed = self.observed_now(now_s=now_s, max_age_s=max_age_s)
        self.in_view = np.zeros_like(observed)
        for view in self.views():
            if now_s - view.time_s <= max_age_s:
                self.in_view |= view.seen
        self.t_obs[observed] = np.maximum(self.t_obs[observed], now_s)
        self.front[observed] = np.inf
        self._columns(dirty)
        # obstacles seen moving: occupied columns decided since the last tick, clustered and tracked; every column a
        # track's cluster ever covered is its, and all of them are marked when it is seen to move
        # marked by a point now, inside MaxRange (what is seen at its edge moves with the robot: a wall's patch)
        seen_occupied = ((self.seen_now & kn.MARKED) != 0) & (self.state == OCCUPIED_COL) & self._band_masks(pose)[3]
        if self.seen_now.any():  # new frames since the last tick: the clusters follow them
            self.cover, self.moving_ids = self.moving.update(seen_occupied, now_s=now_s, origin=self.origin,
                                                             was_free=was_free)
        cover, moving_ids = self.cover, self.moving_ids
        covered = cover > 0
        self.track_cover[covered] = cover[covered]
        movers = self.moving.mover_ids()  # seen to move at some tick, moving now or stopped: they may go on any time
        clusters = np.isin(cover, list(movers)) if movers else np.zeros_like(covered)
        if moving_ids:
            self.moving_mark[np.isin(self.track_cover, list(moving_ids))] = now_s
        self.seen_now[:] = 0
        # a moving obstacle seen gone (its column seen free up to the robot's height): its marks above go too
        mover_marked = self.moving_mark > -np.inf
        changed = False
        if mover_marked.any():
            gone = observed & self.low_free & mover_marked & ~clusters
            if gone.any():
                upper = self.vox[:, :, self.k_robot + 1:]
                upper[gone & np.any(upper == kn.OCCUPIED, axis=2)] = kn.UNKNOWN
                self.moving_mark[gone] = -np.inf
                self.track_cover[gone] = 0
                changed = True
            stale = ~observed & ~self.band & (self.moving_mark > -np.inf) & (now_s - self.moving_mark > spec.memory_s)
            if stale.any():  # a moving obstacle's marks where no camera sees: unknown, not free
                self.vox[stale, 1:] = kn.UNKNOWN
                self.moving_mark[stale] = -np.inf
                self.track_cover[stale] = 0
                changed = True
        speed = max(spec.max_obstacle_speed, 1e-6) * OCTILE_FACTOR
        if self._settle_band(pose=pose, observed=observed, now_s=now_s) or changed:
            self._columns()
        self.state[self.provisional] = UNKNOWN_COL  # what may be there now: a source like the rest of the unknown
        # the band beside the body is never observed (the body hides its floor): only where a ring column beside it
        # is not observed now can anything get into it unseen (``_settle_band``); elsewhere it keeps its state
        sealed = self.band & ~self.band_shadowed
        unknown = (self.state == UNKNOWN_COL) & ~observed & ~sealed
        # unobserved free columns let a front through, and the marks of obstacles seen to move (they are where a
        # mover may be, not walls); observed ones (seen now), other obstacles (a wall is not walked through), the
        # unknown (a source) and the sealed band do not
        passable = ~observed & ~sealed & ((self.state == FREE_COL) | (self.state == HOLE_COL) |
                                          ((self.state == OCCUPIED_COL) & (self.moving_mark > -np.inf)))
        kn.front_times(self.front, passable, unknown, self.t_obs, self.res, speed)
        invaded = passable & (self.state == FREE_COL) & (self.front <= now_s)
        if invaded.any():  # reached: what may be there now is unknown (a source from now on)
            band = invaded & self.band  # (only where the ring beside it is not observed: the band is sealed elsewhere)
            self.provisional |= band  # unknown until the ring beside it is seen again with no mover about
            self.provisional_since[band & ~np.isfinite(self.provisional_since)] = now_s
            self.vox[invaded & ~band, 1: self.k_robot + 1] = kn.UNKNOWN
            self._columns(invaded)
            self.state[self.provisional] = UNKNOWN_COL
        moving_front = np.full((self.n, self.n), np.inf)
        if clusters.any():  # the obstacles seen to move, from where they are now, through what no camera sees
            kn.front_times(moving_front, passable & ~clusters, clusters, np.full((self.n, self.n), now_s), self.res,
                           speed)
        until = np.minimum(self.front, moving_front)
        until[observed] = np.inf
        self.free_until = np.where(self.state == FREE_COL, until, now_s)

    def _columns(self, mask: np.ndarray | None = None) -> None:
        """The column summary (``state``, ``top``, ``low_free``) from the voxels, of the columns of ``mask`` (n, n)
        bool (None: every one)."""
        kn.columns(self.vox, self.k_robot, self.bounds[1:], self.state, self.top, self.low_free,
                   self._all if mask is None else mask)

    def _band_masks(self, pose: Pose) -> tuple[np.ndarray, ...]:
        """(band, ring, near, tracked, sector) (n, n) around the robot at ``pose``: bool the columns within BAND_MM
        beyond the footprint's edge (where its body hides the floor), the layer RING_MM beyond them, those within
        MOVER_NEAR_MM, and those more than TRACK_EDGE_CELLS inside MaxRange; int each column's azimuth sector
        (SECTOR_DEG wide, from -pi, in the base frame). Computed again only when the robot moved or the map
        rolled."""
        key = (pose, self.x0, self.z0)
        if self._band_key == key:
            return self._band_cache
        self._band_key = key
        n, res = self.n, self.res
        jz, ix = np.mgrid[0:n, 0:n]
        x, z, a = pose
        dx, dz = self.x0 + (ix + 0.5) * res - x, self.z0 + (jz + 0.5) * res - z
        c, s = math.cos(a), math.sin(a)
        bx, bz = c * dx - s * dz, s * dx + c * dz
        fp = self.spec.footprint
        out = np.maximum(np.abs(bx) - fp.width / 2, np.abs(bz) - fp.depth / 2)
        inside = np.hypot(dx, dz) <= self.spec.max_range - TRACK_EDGE_CELLS * res
        sector = np.floor((np.arctan2(bx, bz) + math.pi) / math.radians(SECTOR_DEG)).astype(np.int64)
        self._band_cache = ((out > 0) & (out <= BAND_MM), (out > BAND_MM) & (out <= BAND_MM + RING_MM),
                            out <= MOVER_NEAR_MM, inside, np.minimum(sector, int(round(360 / SECTOR_DEG)) - 1))
        return self._band_cache

    def _settle_band(self, *, pose: Pose, observed: np.ndarray, now_s: float) -> bool:
        """The band beside the body keeps the state it had while the ring around it is observed, locally: a column
        of it invaded (through a ring column not observed) or holding a mover's marks is restored (its floor and
        slices up to the robot's free, unknown above) once the ring columns in its azimuth sectors (SECTOR_DEG, and
        SHADOW_SECTORS either side) are observed and no mover is within SHADOW_MM (it is seen gone); when no mover
        has been about for MemoryTime and the ring beside it is still not observed (a blind sector, or no frame
        came: a starved laserrgbd), its slices are unknown, and stay so until that ring is observed again with no
        mover about, when it is restored the same way (the band is entered only through the ring: unknown for good
        would keep a robot from ever turning in place again). Returns whether a voxel changed."""
        self.band, ring, zone, _, sector = self._band_masks(pose)
        ids = self.moving.mover_ids()
        movers = (np.isin(self.cover, list(ids)) & zone) if ids else np.zeros_like(zone)
        if movers.any():
            self.mover_near_s = now_s
        marked = ~observed & self.band & (self.moving_mark > -np.inf)  # a mover's marks where the body hides them
        pending = self.provisional | marked
        # beside a ring column not seen now (neither observed free nor an obstacle a camera marks now): the band's
        # columns in its azimuth sector and the SHADOW_SECTORS on either side, from the body out through the band
        n_sectors = int(round(360 / SECTOR_DEG))
        open_ring = np.bincount(sector[ring & ~observed & ~self.in_view], minlength=n_sectors)[:n_sectors] > 0
        k = SHADOW_SECTORS
        around = np.concatenate([open_ring[-k:], open_ring, open_ring[:k]])  # circular: the sectors wrap at +-pi
        spread = np.lib.stride_tricks.sliding_window_view(around, 2 * k + 1).any(axis=1)
        shadowed = spread[sector]
        self.band_shadowed = shadowed & self.band
        reach = 2 * int(math.ceil(SHADOW_MM / self.res)) + 1
        kernel = np.ones((reach, reach), np.uint8)
        if not pending.any():
            return False
        about = cv2.dilate(movers.astype(np.uint8), kernel) > 0  # within reach of a mover
        k = self.k_robot
        changed = False
        gone = pending & ~shadowed & ~about  # seen gone: the band as it was before the mover came
        if gone.any():
            fix = gone & marked
            low = self.vox[:, :, 1: k + 1]
            low[fix & np.any(low == kn.OCCUPIED, axis=2)] = kn.FREE
            low[gone & np.any(low == kn.UNKNOWN, axis=2)] = kn.FREE  # lapsed (below): as before nothing came
            high = self.vox[:, :, k + 1:]
            high[fix & np.any(high == kn.OCCUPIED, axis=2)] = kn.UNKNOWN
            self.moving_mark[fix] = -np.inf
            self.track_cover[fix] = 0
            self.provisional[gone] = False
            self.provisional_since[gone] = np.inf
            changed = True
        if now_s - self.mover_near_s > self.spec.memory_s:  # no mover about for long, the ring there still not seen
            lapsed = pending & shadowed & (self.moving_mark > -np.inf)  # a mover's marks: unknown, still pending
            if lapsed.any():
                self.vox[lapsed, 1:] = kn.UNKNOWN
                self.moving_mark[lapsed] = -np.inf
                self.provisional[lapsed] = True
                changed = True
        return changed

    # ------------------------------------------------------------------ outputs
    def free_for_ms(self, stamp_s: float) -> np.ndarray:
        """(n, n) uint16: for how many ms after ``stamp_s`` each column stays free at least (0: not free)."""
        ms = np.clip((self.free_until - stamp_s) * 1000.0, 0, FREE_FOR_MAX_MS)
        return np.where(np.isfinite(ms), ms, FREE_FOR_MAX_MS).astype(np.uint16)

    def merge_scan(self, angle: np.ndarray, dist: np.ndarray, state: np.ndarray, near: np.ndarray, *, pose: Pose,
                   start: np.ndarray, now_s: float) -> None:
        """A scan's beams (base-frame angle rad; dist, near float32 mm and state uint8 BeamState, (N,) each, from
        ``combine``) merged with the map in place (``beams_kernel.merge_beams``, which states the rules), the robot
        at ``pose``, its footprint's edge ``start`` (N,) mm, the map's time ``now_s``."""
        bk.merge_beams(self.state, self.free_until, float(now_s), self.footprint_cells, self.in_view,
                       float(pose[0]), float(pose[1]), np.asarray(angle, np.float64) + pose[2],
                       np.asarray(start, np.float64), float(self.spec.max_range), self._geo(), dist, state, near)


def _shift(a: np.ndarray, dz: int, dx: int, fill: object) -> np.ndarray:
    """``a`` (rows along Z, columns along X) moved so that cell (jz, ix) becomes (jz - dz, ix - dx); new cells
    ``fill``."""
    out = np.full_like(a, fill)
    n0, n1 = a.shape[0], a.shape[1]
    sz0, sz1 = max(dz, 0), n0 + min(dz, 0)
    sx0, sx1 = max(dx, 0), n1 + min(dx, 0)
    if sz0 < sz1 and sx0 < sx1:
        out[sz0 - dz: sz1 - dz, sx0 - dx: sx1 - dx] = a[sz0:sz1, sx0:sx1]
    return out


def warm_up() -> None:
    """Compile (or load from the cache) every map kernel now, on a small map run through a camera frame, a laser
    scan, a point set, a tick and a scan merge, so that the first real frame is not late (numba compiles lazily)."""
    spec = MapSpec(size=1000.0)
    lm = LocalMap(spec)
    cam = PinholeCamera.from_focal(width=8, height=6, focal=8.0)
    lm.add_camera("warm-up", camera=cam, robot_from_camera=np.eye(4))
    depth = np.full((6, 8), 1000, np.uint16)
    depth.setflags(write=False)  # frames decoded from messages are read-only
    pose = (0.0, 0.0, 0.0)
    lm.assume_free(pose, 200.0, t_s=0.0)
    lm.camera_frame("warm-up", depth, depth_factor=1.0, pose=pose, t_s=0.0)
    a = np.linspace(-1.0, 1.0, 4)
    lm.laser_scan(origin=(0.0, 300.0, 0.0), heading=0.0, angle=a, near=np.zeros(4), dist=np.full(4, 400.0),
                  hit=np.ones(4, bool), pose=pose, t_s=0.0)
    lm.points(np.array([[0.0, 300.0, 400.0]]), pose=pose)
    lm.tick(now_s=0.1, pose=pose, max_age_s=0.2)
    start = np.full(4, 100.0)
    lm.merge_scan(a, np.full(4, 400.0, np.float32), np.zeros(4, np.uint8), np.full(4, 100.0, np.float32),
                  pose=pose, start=start, now_s=0.1)
