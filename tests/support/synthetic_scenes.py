"""Analytic ray casting of simple scenes into z-depth images, with exact truth for hand-checked tests.

Base frame (InnerModel): X right, Y up, Z forward, mm; the floor is y = 0. A pose follows InnerModel's
``p_parent = Rx(rx) @ Ry(ry) @ Rz(rz) @ p_child + t``. Ry(yaw) maps the forward axis [0, 0, 1] to
[sin yaw, 0, cos yaw] (beam angle +yaw); Rx(pitch) maps it to [0, -sin pitch, cos pitch], so pitch > 0
tilts the camera DOWN. Camera frame: X right, Y up, Z forward; pixel (u, v) looks along
((u - cx)/fx, -(v - cy)/fy, 1), so the ray parameter is the z-depth itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


# ---------------------------------------------------------------- poses
def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def pose(tx: float = 0.0, ty: float = 0.0, tz: float = 0.0, rx: float = 0.0, ry: float = 0.0,
         rz: float = 0.0) -> np.ndarray:
    """4x4 parent<-child transform of an InnerModel transform node (mm, rad)."""
    T = np.eye(4)
    T[:3, :3] = rot_x(rx) @ rot_y(ry) @ rot_z(rz)
    T[:3, 3] = (tx, ty, tz)
    return T


def camera_pose(tx: float = 0.0, ty: float = 1000.0, tz: float = 0.0, *, yaw: float = 0.0,
                pitch: float = 0.0) -> np.ndarray:
    """T_base_cam of a camera at (tx, ty, tz) mm looking towards beam angle ``yaw`` and tilted DOWN by
    ``pitch`` rad: two nested InnerModel nodes, a yaw node (ry) holding a pitch node (rx)."""
    return pose(tx, ty, tz, ry=yaw) @ pose(rx=pitch)


# ---------------------------------------------------------------- shapes
@dataclass(frozen=True)
class Box:
    """Axis-aligned box, base frame mm."""

    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    z1: float


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder: centre (x, z), radius, height range [y0, y1], mm."""

    x: float
    z: float
    radius: float
    y0: float = 0.0
    y1: float = 1700.0


@dataclass(frozen=True)
class Pit:
    """A rectangular hole in the floor over [x0, x1] x [z0, z1], its bottom at y = -depth (mm)."""

    x0: float
    x1: float
    z0: float
    z1: float
    depth: float = 300.0


@dataclass
class Scene:
    """A floor (optional, with pits) plus boxes and cylinders."""

    floor: bool = True
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    pits: list[Pit] = field(default_factory=list)


def person(x: float, z: float) -> Cylinder:
    """A person-sized cylinder: radius 250 mm, 1700 mm tall."""
    return Cylinder(x, z, 250.0, 0.0, 1700.0)


def pole(x: float, z: float, radius: float = 20.0, height: float = 2000.0) -> Cylinder:
    """A thin pole (radius 20 mm)."""
    return Cylinder(x, z, radius, 0.0, height)


def table(x0: float, x1: float, z0: float, z1: float, *, top: tuple[float, float] = (700.0, 740.0),
          leg: float = 30.0) -> list[Box]:
    """A table top slab at top = (y0, y1) mm over [x0, x1] x [z0, z1] on four leg x leg mm legs at its corners."""
    slab = Box(x0, x1, top[0], top[1], z0, z1)
    legs = [Box(ax, ax + leg, 0.0, top[0], az, az + leg) for ax in (x0, x1 - leg) for az in (z0, z1 - leg)]
    return [slab, *legs]


# ---------------------------------------------------------------- ray casting
def _hit_box(o: np.ndarray, d: np.ndarray, b: Box) -> np.ndarray:
    """Entry parameter t > 0 of rays o + t d (d: (M, 3)) into the box, inf if missed (slab method)."""
    lo, hi = np.array([b.x0, b.y0, b.z0]), np.array([b.x1, b.y1, b.z1])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
    # a ray parallel to a slab: inside it -> (-inf, inf); outside -> nan, reject
    parallel_out = (d == 0) & ((o < lo) | (o > hi))
    tmin = np.where(d == 0, -np.inf, tmin)
    tmax = np.where(d == 0, np.inf, tmax)
    enter, leave = tmin.max(axis=1), tmax.min(axis=1)
    ok = (enter <= leave) & (enter > 0) & ~parallel_out.any(axis=1)
    return np.where(ok, enter, np.inf)


def _hit_cylinder(o: np.ndarray, d: np.ndarray, c: Cylinder) -> np.ndarray:
    """First t > 0 of the rays on the cylinder's side or caps, inf if missed."""
    px, pz = o[0] - c.x, o[2] - c.z
    a = d[:, 0] ** 2 + d[:, 2] ** 2
    bq = 2 * (px * d[:, 0] + pz * d[:, 2])
    cq = px * px + pz * pz - c.radius**2
    disc = bq * bq - 4 * a * cq
    best = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = (-bq - np.sqrt(disc)) / (2 * a)
        y = o[1] + t_side * d[:, 1]
        side = (disc >= 0) & (a > 0) & (t_side > 0) & (y >= c.y0) & (y <= c.y1)
        best = np.where(side, t_side, best)
        for yc in (c.y0, c.y1):
            t = (yc - o[1]) / d[:, 1]
            x, z = o[0] + t * d[:, 0] - c.x, o[2] + t * d[:, 2] - c.z
            cap = (t > 0) & (x * x + z * z <= c.radius**2)
            best = np.where(cap & (t < best), t, best)
    return best


def _hit_floor_and_pits(o: np.ndarray, d: np.ndarray, scene: Scene) -> np.ndarray:
    """First t > 0 on the floor (y = 0 outside the pits) or inside a pit (bottom and inner walls)."""
    best = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[1] / d[:, 1]
        x, z = o[0] + t * d[:, 0], o[2] + t * d[:, 2]
        on_floor = t > 0
        for p in scene.pits:
            on_floor &= ~((x > p.x0) & (x < p.x1) & (z > p.z0) & (z < p.z1))
        best = np.where(on_floor, t, best)
        for p in scene.pits:
            # bottom
            tb = (-p.depth - o[1]) / d[:, 1]
            xb, zb = o[0] + tb * d[:, 0], o[2] + tb * d[:, 2]
            ok = (tb > 0) & (xb >= p.x0) & (xb <= p.x1) & (zb >= p.z0) & (zb <= p.z1)
            best = np.where(ok & (tb < best), tb, best)
            # inner walls: x = x0, x = x1 (span z), z = z0, z = z1 (span x), for -depth <= y <= 0
            for axis, value, other, (lo, hi) in ((0, p.x0, 2, (p.z0, p.z1)), (0, p.x1, 2, (p.z0, p.z1)),
                                                 (2, p.z0, 0, (p.x0, p.x1)), (2, p.z1, 0, (p.x0, p.x1))):
                tw = (value - o[axis]) / d[:, axis]
                yw, ow = o[1] + tw * d[:, 1], o[other] + tw * d[:, other]
                ok = (tw > 0) & (yw >= -p.depth) & (yw <= 0) & (ow >= lo) & (ow <= hi)
                best = np.where(ok & (tw < best), tw, best)
    return best


def pixel_rays(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """(H*W, 3) camera-frame ray directions with z = 1, row-major (v, u)."""
    v, u = np.meshgrid(np.arange(height, dtype=np.float64), np.arange(width, dtype=np.float64), indexing="ij")
    return np.stack([(u - cx) / fx, -(v - cy) / fy, np.ones_like(u)], axis=-1).reshape(-1, 3)


def render_depth_float(scene: Scene, *, T_base_cam: np.ndarray, width: int, height: int, fx: float, fy: float,
                       cx: float, cy: float) -> np.ndarray:
    """(H, W) exact float64 z-depth mm of the first surface hit (inf where nothing is hit)."""
    rays = pixel_rays(width, height, fx, fy, cx, cy)
    T = np.asarray(T_base_cam, dtype=np.float64)
    o, d = T[:3, 3], rays @ T[:3, :3].T  # base-frame origin and directions; t stays the z-depth
    t = np.full(len(d), np.inf)
    if scene.floor:
        t = np.minimum(t, _hit_floor_and_pits(o, d, scene))
    for b in scene.boxes:
        t = np.minimum(t, _hit_box(o, d, b))
    for c in scene.cylinders:
        t = np.minimum(t, _hit_cylinder(o, d, c))
    return t.reshape(height, width)


def render_depth(scene: Scene, *, T_base_cam: np.ndarray, width: int, height: int, fx: float, fy: float,
                 cx: float, cy: float, max_depth_mm: float = 10000.0) -> np.ndarray:
    """(H, W) uint16 z-depth in mm (rounded), 0 where nothing is hit or beyond max_depth_mm."""
    t = render_depth_float(scene, T_base_cam=T_base_cam, width=width, height=height, fx=fx, fy=fy, cx=cx, cy=cy)
    out = np.where(np.isfinite(t) & (t <= max_depth_mm), np.rint(t), 0.0)
    return out.astype(np.uint16)


# ---------------------------------------------------------------- analytic truth
def _in_sector(angle: float, a0: float, a1: float) -> bool:
    return (angle - a0) % (2 * np.pi) < (a1 - a0)


def ray_rect_range(x0: float, x1: float, z0: float, z1: float, angle: float) -> float:
    """Planar range mm at which the base-origin ray along ``angle`` (direction (sin, cos)) enters the
    rectangle [x0, x1] x [z0, z1], inf if it misses (0 if the origin is inside)."""
    d = np.array([np.sin(angle), np.cos(angle)])
    lo, hi = np.array([x0, z0]), np.array([x1, z1])
    enter, leave = 0.0, np.inf
    for k in range(2):
        if abs(d[k]) < 1e-15:
            if not lo[k] <= 0 <= hi[k]:
                return np.inf
            continue
        t1, t2 = sorted((lo[k] / d[k], hi[k] / d[k]))
        enter, leave = max(enter, t1), min(leave, t2)
    return enter if enter <= leave else np.inf


def ray_disk_range(x: float, z: float, radius: float, angle: float) -> float:
    """Planar range mm at which the base-origin ray along ``angle`` enters the disk, inf if it misses."""
    d = np.array([np.sin(angle), np.cos(angle)])
    c = np.array([x, z])
    along = c @ d
    perp2 = c @ c - along**2
    if perp2 > radius**2 or along < 0:
        return np.inf
    return max(along - np.sqrt(radius**2 - perp2), 0.0)


def rect_min_range_in_sector(x0: float, x1: float, z0: float, z1: float, a0: float, a1: float) -> float:
    """Minimum planar range mm of the rectangle's points whose angle lies in the sector [a0, a1) (< pi wide);
    inf if none. Convexity: the minimum is the rectangle's nearest point if it is in the sector, otherwise
    on one of the sector's two edge rays."""
    near = np.array([np.clip(0.0, x0, x1), np.clip(0.0, z0, z1)])
    if _in_sector(np.arctan2(near[0], near[1]), a0, a1):
        return float(np.hypot(*near))
    return min(ray_rect_range(x0, x1, z0, z1, a0), ray_rect_range(x0, x1, z0, z1, a1))


def disk_min_range_in_sector(x: float, z: float, radius: float, a0: float, a1: float) -> float:
    """Minimum planar range mm of the disk's points whose angle lies in the sector [a0, a1); inf if none."""
    if _in_sector(np.arctan2(x, z), a0, a1):
        return max(float(np.hypot(x, z)) - radius, 0.0)
    return min(ray_disk_range(x, z, radius, a0), ray_disk_range(x, z, radius, a1))


def beam_sectors(laser_size: int, fov: float) -> np.ndarray:
    """(N, 2) beam sectors [a0, a1) rad."""
    w = fov / laser_size
    a0 = -fov / 2 + np.arange(laser_size) * w
    return np.stack([a0, a0 + w], axis=1)


def pit_near_edge_range(edge_range: float, camera_height: float, pit_depth: float) -> float:
    """Planar range mm of the nearest visible pit-bottom point behind a near edge at planar range edge_range,
    from a camera at camera_height over the base origin: the ray grazing the edge lands at
    edge_range * (h + depth) / h."""
    return edge_range * (camera_height + pit_depth) / camera_height


def floor_extent_top_row(*, T_base_cam: np.ndarray, width: int, fx: float, fy: float, cx: float, cy: float,
                         sector: tuple[float, float]) -> float:
    """Largest planar range mm of the floor points seen by the image's top row (v = 0) within the sector,
    -inf if none; for a camera tilted so that its whole image sees the floor, that is the beam's free extent."""
    d_cam = np.stack([(np.arange(width) - cx) / fx, np.full(width, cy / fy), np.ones(width)], axis=1)
    T = np.asarray(T_base_cam, dtype=np.float64)
    d = d_cam @ T[:3, :3].T
    t = -T[1, 3] / d[:, 1]
    p = T[:3, 3] + t[:, None] * d
    ok = (t > 0) & np.array([_in_sector(a, *sector) for a in np.arctan2(p[:, 0], p[:, 2])])
    return float(np.hypot(p[ok, 0], p[ok, 2]).max()) if ok.any() else -np.inf
