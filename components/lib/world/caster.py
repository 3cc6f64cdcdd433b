"""Depth images ray-cast analytically from a world, exact for its shapes (compiled loops, and a numpy path):
``DepthCaster`` (one camera's z-depth and object classes), ``cast_rays`` (simulated lasers), ``DepthNoise``.

Frames: the world frame of ``shapes.py`` (mm; X right, Y up, Z forward; the floor is y = 0);
a camera frame as the InnerModel's (X right, Y up, Z forward). Pixel (u, v) -- centres at
integers -- looks along ``((u - cx)/fx, -(v - cy)/fy, 1)``, so the ray parameter t of a hit
IS its z-depth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.camera import PinholeCamera

from . import cast_kernel as ck
from .model import World
from .shapes import Box, Circle

#: Arena walls (when ``arena.walls``): boxes this thick and tall just outside the floor rectangle, mm.
ARENA_WALL_THICKNESS = 100.0
ARENA_WALL_HEIGHT = 1000.0

#: Object classes in the id image (the simple colour image shades them); ROBOT: the robot's own body.
FLOOR, OBSTACLE, PERSON, PIT, WALL, ROBOT = 1, 2, 3, 4, 5, 6


@dataclass(frozen=True)
class _Prism:
    """An oriented box: centre (x, z), unit axes ux, uz (ground plane), half sizes, heights [y0, y1]."""

    x: float
    z: float
    ux: tuple[float, float]
    uz: tuple[float, float]
    hw: float
    hd: float
    y0: float
    y1: float
    kind: int

    @property
    def aligned(self) -> bool:
        """True when its sides are parallel to the world's X and Z axes."""
        return abs(self.ux[0] * self.ux[1]) < 1e-12

    def corners(self) -> np.ndarray:
        """(8, 3) corners in the world frame."""
        out = []
        for sx in (-1, 1):
            for sz in (-1, 1):
                px = self.x + sx * self.hw * self.ux[0] + sz * self.hd * self.uz[0]
                pz = self.z + sx * self.hw * self.ux[1] + sz * self.hd * self.uz[1]
                out += [(px, self.y0, pz), (px, self.y1, pz)]
        return np.array(out)


def _prism(x: float, z: float, alpha: float, width: float, depth: float, y0: float, y1: float, kind: int) -> _Prism:
    c, s = math.cos(alpha), math.sin(alpha)
    return _Prism(x, z, (c, -s), (s, c), width / 2, depth / 2, y0, y1, kind)


@dataclass(frozen=True)
class _Cyl:
    x: float
    z: float
    r: float
    y0: float
    y1: float
    kind: int

    def corners(self) -> np.ndarray:
        """(8, 3) corners of the bounding box."""
        return _cylinder_corners(_cylinder_rows([self]))[0]


class Scene:
    """A world's static geometry in the caster's form (built once per world)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.prisms: list[_Prism] = []
        self.cylinders: list[_Cyl] = []
        self.pits: list[_Prism] = []
        for fp in world.obstacle_outlines():
            if isinstance(fp, Circle):
                self.cylinders.append(_Cyl(fp.x, fp.z, fp.radius, fp.y0, fp.y1, OBSTACLE))
                continue
            p = fp.points  # rectangle corners in order (-,-), (+,-), (+,+), (-,+)
            ux, uz = p[1] - p[0], p[3] - p[0]
            w, d = float(np.hypot(*ux)), float(np.hypot(*uz))
            centre = p.mean(axis=0)
            prism = _Prism(float(centre[0]), float(centre[1]), tuple(ux / w), tuple(uz / d), w / 2, d / 2,
                           fp.y0, fp.y1, WALL if fp.kind == "wall" else OBSTACLE)
            (self.pits if fp.kind == "pit" else self.prisms).append(prism)
        a = world.arena
        #: the arena's inside (x0, z0, x1, z1) when walled: seen from in there, the four wall prisms are
        #: cast at once as the room's inner faces (and their tops), one pass over the image
        self.room: tuple[float, float, float, float] | None = a.bounds if a.walls else None
        self.walls: list[_Prism] = []
        if a.walls:
            x0, z0, x1, z1 = a.bounds
            t, h = ARENA_WALL_THICKNESS, ARENA_WALL_HEIGHT
            for box in (Box(x=(x0 + x1) / 2, z=z0 - t / 2, width=x1 - x0 + 2 * t, depth=t, height=h),
                        Box(x=(x0 + x1) / 2, z=z1 + t / 2, width=x1 - x0 + 2 * t, depth=t, height=h),
                        Box(x=x0 - t / 2, z=(z0 + z1) / 2, width=t, depth=z1 - z0, height=h),
                        Box(x=x1 + t / 2, z=(z0 + z1) / 2, width=t, depth=z1 - z0, height=h)):
                self.walls.append(_prism(box.x, box.z, 0.0, box.width, box.depth, 0.0, box.height, WALL))


        self._rows()

    def _rows(self) -> None:
        """The shapes as the compiled caster's rows (see cast_kernel.py) and their corners."""
        def prism_rows(ps: list[_Prism]) -> np.ndarray:
            return np.array([[p.x, p.z, *p.ux, *p.uz, p.hw, p.hd, p.y0, p.y1, p.kind] for p in ps],
                            dtype=np.float64).reshape(-1, 11)

        self.pit_rows = prism_rows(self.pits)
        self.prism_rows = prism_rows(self.prisms)
        self.wall_rows = prism_rows(self.walls)
        self.prism_corners = np.array([p.corners() for p in self.prisms]).reshape(-1, 8, 3)
        self.wall_corners = np.array([p.corners() for p in self.walls]).reshape(-1, 8, 3)
        self.cylinder_rows = _cylinder_rows(self.cylinders)
        self.room_row = np.array(self.room if self.room is not None else (0.0, 0.0, 0.0, 0.0), dtype=np.float64)


def body_rows(boxes: list[tuple[float, float, float, float, float, float]], pose: tuple[float, float, float]
              ) -> np.ndarray:
    """(B, 11) prism rows (the compiled caster's) of the robot's body boxes at its pose: each box (x0, x1, y0, y1,
    z0, z1) mm in the robot's frame, the pose (x, z mm, alpha rad) in the world frame; kind ROBOT."""
    x, z, alpha = pose
    c, s = math.cos(alpha), math.sin(alpha)
    rows = []
    for x0, x1, y0, y1, z0, z1 in boxes:
        bx, bz = (x0 + x1) / 2, (z0 + z1) / 2  # the box centre in the robot frame, then in the world
        rows.append([x + c * bx + s * bz, z - s * bx + c * bz, c, -s, s, c, (x1 - x0) / 2, (z1 - z0) / 2, y0, y1,
                     ROBOT])
    return np.array(rows, dtype=np.float64).reshape(-1, 11)


def _row_corners(rows: np.ndarray) -> np.ndarray:
    """(K, 8, 3) corners of prism rows."""
    return np.array([_Prism(r[0], r[1], (r[2], r[3]), (r[4], r[5]), r[6], r[7], r[8], r[9], int(r[10])).corners()
                     for r in rows]).reshape(-1, 8, 3)


def _cylinder_rows(cs: list[_Cyl]) -> np.ndarray:
    return np.array([[c.x, c.z, c.r, c.y0, c.y1, c.kind] for c in cs], dtype=np.float64).reshape(-1, 6)


def _cylinder_corners(rows: np.ndarray) -> np.ndarray:
    """(C, 8, 3) bounding-box corners of cylinder rows."""
    out = np.empty((len(rows), 8, 3))
    k = 0
    for sx in (-1, 1):
        for sz in (-1, 1):
            for top in (False, True):
                out[:, k, 0] = rows[:, 0] + sx * rows[:, 2]
                out[:, k, 1] = rows[:, 4] if top else rows[:, 3]
                out[:, k, 2] = rows[:, 1] + sz * rows[:, 2]
                k += 1
    return out


class _Rays:
    """World-frame ray directions of one camera pose over a pixel window, as outer sums.

    Every direction component along a ground-plane axis (ex, 0, ez) or along Y is
    ``a * u_n[u] + b_v[v]``: a (W,) and an (H,) term, broadcast only where needed.
    """

    def __init__(self, rot: np.ndarray, un: np.ndarray, vn: np.ndarray) -> None:
        self.rot, self.un, self.vn = rot, un, vn
        self._inv: dict[int, np.ndarray] = {}

    def inverse(self, axis: int, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        """1 / (direction component along world axis 0 = X, 1 = Y, 2 = Z) over the window (cached per
        pose over the whole image: shared by every axis-aligned prism)."""
        inv = self._inv.get(axis)
        if inv is None:
            e = [0.0, 0.0, 0.0]
            e[axis] = 1.0
            inv = self._inv[axis] = 1.0 / self.along(*e, 0, len(self.vn), 0, len(self.un))
        return inv[v0:v1, u0:u1]

    def along(self, ex: float, ey: float, ez: float, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        """(v1-v0, u1-u0) component of the directions along the unit vector (ex, ey, ez)."""
        r = self.rot
        cu = ex * r[0, 0] + ey * r[1, 0] + ez * r[2, 0]
        cv = ex * r[0, 1] + ey * r[1, 1] + ez * r[2, 1]
        c0 = ex * r[0, 2] + ey * r[1, 2] + ez * r[2, 2]
        return (float(cv) * self.vn[v0:v1] + float(c0))[:, None] + float(cu) * self.un[None, u0:u1]


class DepthCaster:
    """Renders one camera's z-depth (and object-class) images of a scene.

    Every shape is a prism (an oriented box between two heights) or an upright cylinder; a pit is the
    floor removed over its rectangle, a ray falling in it ending on the pit's walls or bottom. Each shape
    is cast only over the pixels of its projected bounding box (culled when behind the camera or beyond
    ``max_depth``), so cost follows coverage. ``cast`` runs the compiled loops of ``cast_kernel.py``
    (float64); the vectorised numpy path (float32: ``cast_numpy``, ``cast_rays``) casts ray lists
    (simulated lasers) and checks the compiled loops in the tests.
    """

    def __init__(self, camera: PinholeCamera, *, min_depth: float = 300.0, max_depth: float = 8000.0) -> None:
        self.camera, self.min_depth, self.max_depth = camera, float(min_depth), float(max_depth)
        # float32: at 8 m its rounding is 0.5 um, and the SIMD work halves
        self._un = ((np.arange(camera.width) - camera.cx) / camera.fx).astype(np.float32)
        self._vn = (-(np.arange(camera.height) - camera.cy) / camera.fy).astype(np.float32)
        self._un64 = (np.arange(camera.width) - camera.cx) / camera.fx  # the compiled loops work in float64
        self._vn64 = -(np.arange(camera.height) - camera.cy) / camera.fy

    def cast(self, scene: Scene, world_from_camera: np.ndarray, *,
             people: np.ndarray | None = None, person_radius: float = 250.0,
             person_height: float = 1700.0, with_ids: bool = True,
             body: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """(depth (H, W) float32 mm z-depth, 0 = no return; ids (H, W) uint8 object class, 0 = none,
        or None without ``with_ids``).

        world_from_camera: 4x4 (mm). people: (P, 2) person centres (x, z) mm, upright cylinders. body: the
        robot's own body as prism rows in the world frame (``body_rows``), seen from outside only (a camera
        inside a box does not see it). A return nearer than min_depth or beyond max_depth is no return.
        """
        cam = self.camera
        w2c = np.ascontiguousarray(world_from_camera, dtype=np.float64)
        rot, origin = np.ascontiguousarray(w2c[:3, :3]), np.ascontiguousarray(w2c[:3, 3])
        camera_from_world = np.linalg.inv(w2c)
        tbuf = np.empty((cam.height, cam.width))
        ids = np.empty((cam.height, cam.width), dtype=np.uint8)
        use_room = scene.room is not None and _inside_room(scene.room, [float(v) for v in origin])
        ck.background(tbuf, ids, rot, self._un64, self._vn64, origin, scene.pit_rows, scene.room_row,
                      ARENA_WALL_HEIGHT, ARENA_WALL_THICKNESS, use_room, FLOOR, PIT, WALL)
        rows, corners = scene.prism_rows, scene.prism_corners
        if not use_room and len(scene.wall_rows):
            rows, corners = np.concatenate([scene.wall_rows, rows]), np.concatenate([scene.wall_corners, corners])
        if body is not None and len(body):
            rows, corners = np.concatenate([rows, body]), np.concatenate([corners, _row_corners(body)])
        ck.prisms(tbuf, ids, rot, self._un64, self._vn64, origin, rows, self._windows(corners, camera_from_world))
        cyl = scene.cylinder_rows
        if people is not None and len(people):
            cyl = np.concatenate([cyl, _cylinder_rows(_people(people, person_radius, person_height))])
        ck.cylinders(tbuf, ids, rot, self._un64, self._vn64, origin, cyl,
                     self._windows(_cylinder_corners(cyl), camera_from_world))
        tbuf = tbuf.astype(np.float32)
        ids = ids if with_ids else None
        valid = (tbuf >= self.min_depth) & (tbuf <= self.max_depth)
        if ids is not None:
            ids[~valid] = 0
        tbuf[~valid] = 0.0
        return tbuf, ids

    def cast_numpy(self, scene: Scene, world_from_camera: np.ndarray, *, people: np.ndarray | None = None,
                   person_radius: float = 250.0, person_height: float = 1700.0) -> tuple[np.ndarray, np.ndarray]:
        """``cast`` by the vectorised numpy path (the one lasers use): the compiled loops are checked
        against it."""
        cam = self.camera
        origin = [float(v) for v in world_from_camera[:3, 3]]  # python floats keep the arrays float32
        rays = _Rays(world_from_camera[:3, :3], self._un, self._vn)
        ids = np.zeros((cam.height, cam.width), dtype=np.uint8)
        camera_from_world = np.linalg.inv(world_from_camera)
        tbuf = _cast(scene, rays, origin, (0, cam.height, 0, cam.width),
                     lambda corners: self._window(corners, camera_from_world), ids,
                     _people(people, person_radius, person_height))
        valid = (tbuf >= self.min_depth) & (tbuf <= self.max_depth)
        ids[~valid] = 0
        tbuf[~valid] = 0.0
        return tbuf, ids

    def _windows(self, corners: np.ndarray, camera_from_world: np.ndarray) -> np.ndarray:
        """(K, 4) int64 pixel windows v0, v1, u0, u1 of K shapes' (K, 8, 3) corners (empty: not seen);
        the whole image for a shape partly behind the camera (``_window`` for one shape)."""
        cam = self.camera
        out = np.zeros((len(corners), 4), dtype=np.int64)
        if not len(corners):
            return out
        pc = corners @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
        z = pc[..., 2]
        front = z > 1e-6
        seen = front.any(axis=1) & (z.min(axis=1) <= self.max_depth)
        zs = np.where(front, z, 1.0)
        u = pc[..., 0] / zs * cam.fx + cam.cx
        v = -pc[..., 1] / zs * cam.fy + cam.cy
        out[:, 0] = np.clip(np.floor(v.min(axis=1)), 0, cam.height)
        out[:, 1] = np.clip(np.ceil(v.max(axis=1)) + 1, 0, cam.height)
        out[:, 2] = np.clip(np.floor(u.min(axis=1)), 0, cam.width)
        out[:, 3] = np.clip(np.ceil(u.max(axis=1)) + 1, 0, cam.width)
        partly = seen & ~front.all(axis=1)
        out[partly] = (0, cam.height, 0, cam.width)
        out[~seen] = 0
        return out

    def _window(self, corners: np.ndarray, camera_from_world: np.ndarray) -> tuple[int, int, int, int] | None:
        """Pixel rows/columns [v0, v1) x [u0, u1) one shape's (8, 3) corners can cover; None if not seen."""
        v0, v1, u0, u1 = (int(c) for c in self._windows(corners[None], camera_from_world)[0])
        return (v0, v1, u0, u1) if v0 < v1 and u0 < u1 else None


class _RayList:
    """Arbitrary world-frame ray directions (N, 3) in the ``_Rays`` interface: one row of N."""

    def __init__(self, dirs: np.ndarray) -> None:
        self.dirs = np.asarray(dirs, dtype=np.float32)
        self._inv: dict[int, np.ndarray] = {}

    def along(self, ex: float, ey: float, ez: float, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        """(1, u1-u0) component of the directions along (ex, ey, ez)."""
        d = self.dirs[u0:u1]
        return (float(ex) * d[:, 0] + float(ey) * d[:, 1] + float(ez) * d[:, 2])[None, :]

    def inverse(self, axis: int, v0: int, v1: int, u0: int, u1: int) -> np.ndarray:
        """1 / (direction component along world axis ``axis``) over the window."""
        inv = self._inv.get(axis)
        if inv is None:
            inv = self._inv[axis] = (1.0 / self.dirs[:, axis])[None, :]
        return inv[:, u0:u1]


Window = tuple[int, int, int, int]


def _people(people: np.ndarray | None, radius: float, height: float) -> list[_Cyl]:
    return [] if people is None else [_Cyl(float(px), float(pz), radius, 0.0, height, PERSON) for px, pz in people]


def _cast(scene: Scene, rays: _Rays | _RayList, origin: list[float], full: Window,
          window_of: Callable[[np.ndarray], Window | None], ids: np.ndarray | None, extra: list[_Cyl]) -> np.ndarray:
    """The ray parameters of the first hits over ``full`` (inf: none): the floor and its pits, then every
    shape over the window ``window_of(its corners)`` (None: not seen); ``ids`` gets each pixel's class."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tbuf = _floor(scene, rays, origin, full, window_of, ids)
        walls = scene.walls
        if scene.room is not None and _inside_room(scene.room, origin):
            t = _hit_room(scene.room, rays, full, origin)
            if ids is not None:
                ids[t < tbuf] = WALL
            np.minimum(tbuf, t, out=tbuf)
            walls = []
        for shape in [*walls, *scene.prisms, *scene.cylinders, *extra]:
            window = window_of(shape.corners())
            if window is None:
                continue
            hit = _hit_prism if isinstance(shape, _Prism) else _hit_cylinder
            t = hit(shape, rays, window, origin)
            v0, v1, u0, u1 = window
            tb = tbuf[v0:v1, u0:u1]
            if ids is not None:
                ids[v0:v1, u0:u1][t < tb] = shape.kind
            np.minimum(tb, t, out=tb)
    return tbuf


def _inside_room(room: tuple[float, float, float, float], origin: list[float]) -> bool:
    x0, z0, x1, z1 = room
    return x0 < origin[0] < x1 and z0 < origin[2] < z1 and 0.0 <= origin[1] < ARENA_WALL_HEIGHT


def _hit_room(room: tuple[float, float, float, float], rays: _Rays | _RayList, full: Window,
              origin: list[float]) -> np.ndarray:
    """First hit on the arena walls from inside (inf: none): the inner face a ray leaves the room by, if
    below the walls' top; a ray leaving above it may come down on a wall's top face."""
    x0, z0, x1, z1 = room
    _, fx = _slab_inv(origin[0], rays.inverse(0, *full), x0, x1)
    _, fz = _slab_inv(origin[2], rays.inverse(2, *full), z0, z1)
    t = np.minimum(fx, fz)
    dy = rays.along(0.0, 1.0, 0.0, *full)
    y = origin[1] + t * dy
    over = y > ARENA_WALL_HEIGHT
    t[over] = np.inf
    down = over & (dy < 0)
    if down.any():  # the tops, ARENA_WALL_THICKNESS wide around the room
        tt = (ARENA_WALL_HEIGHT - origin[1]) * rays.inverse(1, *full)
        hx = origin[0] + tt * rays.along(1.0, 0.0, 0.0, *full)
        hz = origin[2] + tt * rays.along(0.0, 0.0, 1.0, *full)
        w = ARENA_WALL_THICKNESS
        top = down & (hx >= x0 - w) & (hx <= x1 + w) & (hz >= z0 - w) & (hz <= z1 + w)
        t[top] = tt[top]
    return t


def _floor(scene: Scene, rays: _Rays | _RayList, origin: list[float], full: Window,
           window_of: Callable[[np.ndarray], Window | None], ids: np.ndarray | None) -> np.ndarray:
    """The depth buffer with the floor plane y = 0 in it, the pits cut out of it (a ray into a pit
    ends on its walls or bottom)."""
    dy = rays.along(0.0, 1.0, 0.0, *full)
    t = -float(origin[1]) / dy if origin[1] > 0 else np.full(dy.shape, np.inf, dtype=np.float32)
    t[~(t > 0)] = np.inf
    if ids is not None:
        ids[np.isfinite(t)] = FLOOR
    for pit in scene.pits:
        window = window_of(pit.corners()[1::2])  # its rim at y = 0
        if window is None:
            continue
        v0, v1, u0, u1 = window
        tw = t[v0:v1, u0:u1]
        dlx, dlz, olx, olz = _local(pit, rays, window, origin)
        inside = np.isfinite(tw) & (np.abs(olx + tw * dlx) < pit.hw) & (np.abs(olz + tw * dlz) < pit.hd)
        if inside.any():
            _, fx = _slab(olx, dlx, -pit.hw, pit.hw)
            _, fz = _slab(olz, dlz, -pit.hd, pit.hd)
            _, fy = _slab(origin[1], dy[v0:v1, u0:u1], pit.y0, pit.y1)
            tw[inside] = np.minimum(np.minimum(fx, fz), fy)[inside]
            if ids is not None:
                ids[v0:v1, u0:u1][inside] = PIT
    return t


def cast_rays(scene: Scene, origin: np.ndarray, dirs: np.ndarray, *, people: np.ndarray | None = None,
              person_radius: float = 250.0, person_height: float = 1700.0) -> np.ndarray:
    """(N,) float32 distance to the first hit along each unit direction (inf: none) from ``origin``
    (3,) mm; dirs (N, 3) world frame. For simulated lasers: every shape is tested against every ray."""
    n = len(dirs)
    full = (0, 1, 0, n)
    return _cast(scene, _RayList(dirs), [float(v) for v in origin], full, lambda corners: full, None,
                 _people(people, person_radius, person_height))[0]


def _local(p: _Prism, rays: _Rays, window: tuple[int, int, int, int],
           origin: list[float]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Ray direction components along the prism's axes over the window, and the origin's local coordinates."""
    ox, oz = origin[0] - p.x, origin[2] - p.z
    dlx = rays.along(p.ux[0], 0.0, p.ux[1], *window)
    dlz = rays.along(p.uz[0], 0.0, p.uz[1], *window)
    return dlx, dlz, ox * p.ux[0] + oz * p.ux[1], ox * p.uz[0] + oz * p.uz[1]


def _slab(o: float, dd: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit ray parameters of the slab lo <= o + t*dd <= hi (a ray parallel to it: -inf/inf
    inside, never outside). Call under np.errstate(divide/invalid ignored)."""
    return _slab_inv(o, 1.0 / dd, lo, hi)


def _slab_inv(o: float, inv: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """``_slab`` given 1 / dd."""
    t0, t1 = (lo - o) * inv, (hi - o) * inv
    near, far = np.minimum(t0, t1), np.maximum(t0, t1)
    if o in (lo, hi):  # a parallel ray on the slab's face: 0 * inf is NaN; it is inside (as the kernel says)
        parallel = np.isinf(inv)
        near[parallel], far[parallel] = -np.inf, np.inf
    return near, far


def _hit_prism(p: _Prism, rays: _Rays, window: tuple[int, int, int, int], origin: list[float]) -> np.ndarray:
    """Ray parameter of the first hit with the prism from outside (inf: none), over the window."""
    if p.aligned:  # an axis-aligned box: world-axis slabs, their inverses shared
        ex = abs(p.hw * p.ux[0]) + abs(p.hd * p.uz[0])
        ez = abs(p.hw * p.ux[1]) + abs(p.hd * p.uz[1])
        nx, fx = _slab_inv(origin[0], rays.inverse(0, *window), p.x - ex, p.x + ex)
        nz, fz = _slab_inv(origin[2], rays.inverse(2, *window), p.z - ez, p.z + ez)
    else:
        dlx, dlz, olx, olz = _local(p, rays, window, origin)
        nx, fx = _slab(olx, dlx, -p.hw, p.hw)
        nz, fz = _slab(olz, dlz, -p.hd, p.hd)
    ny, fy = _slab_inv(origin[1], rays.inverse(1, *window), p.y0, p.y1)
    near = np.maximum(np.maximum(nx, nz), ny)
    far = np.minimum(np.minimum(fx, fz), fy)
    near[~((near <= far) & (near > 0))] = np.inf
    return near


def _hit_cylinder(c: _Cyl, rays: _Rays, window: tuple[int, int, int, int], origin: list[float]) -> np.ndarray:
    """Ray parameter of the first hit with an upright cylinder (side or caps) from outside (inf: none)."""
    ox, oy, oz = origin[0] - c.x, origin[1], origin[2] - c.z
    dx = rays.along(1.0, 0.0, 0.0, *window)
    dy = rays.along(0.0, 1.0, 0.0, *window)
    dz = rays.along(0.0, 0.0, 1.0, *window)
    a = dx * dx + dz * dz
    b = ox * dx + oz * dz
    disc = b * b - a * (ox * ox + oz * oz - c.r * c.r)
    t = (-b - np.sqrt(disc)) / a
    y = oy + t * dy
    t[~((t > 0) & (y >= c.y0) & (y <= c.y1))] = np.inf  # NaN (no real root) fails every test
    for yc in (c.y0, c.y1):
        if yc == oy:
            continue
        tc = (yc - oy) / dy
        hx, hz = ox + tc * dx, oz + tc * dz
        cap = (tc > 0) & (hx * hx + hz * hz <= c.r * c.r) & (tc < t)
        t[cap] = tc[cap]
    return t


@dataclass(frozen=True, kw_only=True)
class DepthNoise:
    """Kinect-like noise: z-depth std ``sigma_per_m2`` mm per m^2 of depth (sigma = k*z^2), and
    dropout: pixels next to a depth edge (relative jump > ``edge_jump``) go missing with
    probability ``edge_dropout``, any pixel with probability ``dropout``."""

    sigma_per_m2: float = 1.4
    edge_jump: float = 0.05
    edge_dropout: float = 0.5
    dropout: float = 0.0

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of ``depth`` (mm, 0 = no return)."""
        valid = depth > 0
        zm = depth * 1e-3
        out = np.where(valid, depth + rng.standard_normal(depth.shape) * self.sigma_per_m2 * zm * zm, 0.0)
        if self.edge_dropout > 0:
            edge = np.zeros_like(valid)
            for axis in (0, 1):
                jump = np.abs(np.diff(depth, axis=axis)) > self.edge_jump * np.maximum(
                    depth[:-1, :] if axis == 0 else depth[:, :-1], depth[1:, :] if axis == 0 else depth[:, 1:])
                if axis == 0:
                    edge[:-1, :] |= jump
                    edge[1:, :] |= jump
                else:
                    edge[:, :-1] |= jump
                    edge[:, 1:] |= jump
            out[edge & (rng.random(depth.shape) < self.edge_dropout)] = 0.0
        if self.dropout > 0:
            out[rng.random(depth.shape) < self.dropout] = 0.0
        return np.maximum(out, 0.0)


PALETTE = np.array([[0, 0, 0], [150, 150, 150], [40, 90, 170], [60, 60, 200], [30, 30, 30], [200, 200, 210],
                    [40, 160, 230]],
                   dtype=np.float32)  # BGR per object class


def colour_image(depth: np.ndarray, ids: np.ndarray, *, max_depth: float = 8000.0) -> np.ndarray:
    """(H, W, 3) uint8 BGR: each object class in its colour, darker with distance."""
    shade = 1.0 - 0.6 * np.clip(depth / max_depth, 0.0, 1.0)
    return (PALETTE[ids] * shade[..., None]).astype(np.uint8)


def to_depth16(depth: np.ndarray) -> np.ndarray:
    """mm z-depth (0 = none) as the uint16 image a CameraRGBDSimple sends (depthFactor 1)."""
    return np.clip(np.rint(depth), 0, 65535).astype(np.uint16)


__all__ = ["DepthCaster", "DepthNoise", "Scene", "body_rows", "cast_rays", "colour_image", "to_depth16"]
