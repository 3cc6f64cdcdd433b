"""MuJoCo as a depth-image engine for the simulator's worlds: model building, z-depth images two ways
(``mj_multiRay`` and the offscreen OpenGL depth renderer) and a benchmark printing one JSON object.

    python -m rclaser.tools.bench_mujoco --world arena5x5 --sizes 80x60,160x120,320x240 --json

Frames and units
----------------
Ours (``components/simulator/world.py``, RoboComp InnerModel): millimetres; world X right, Y up,
Z forward, the floor at y = 0; a camera frame X right, Y up, Z forward (z-depth along +Z); pixel
(u, v), centres at integers, looks along ``((u - cx)/fx, -(v - cy)/fy, 1)``.

MuJoCo: metres, Z up. A point maps as ``MuJoCo (X, Y, Z) = (z, -x, y) / 1000`` (``MJ_FROM_OURS``):
MuJoCo X is our forward, Y our left, Z up. As a matrix this map has determinant -1, and that is
what keeps the scene unmirrored: InnerModel's (right, up, forward) triple is left-handed, MuJoCo's
(forward, left, up) is right-handed, so "right" stays right. (A determinant +1 map would force the
MuJoCo camera to be a reflection -- impossible -- and the rendered images would come out mirrored
relative to the ray-cast ones; the renderer-vs-rays agreement below checks exactly this.)

The model (``build_model``)
---------------------------
- The floor: a slab whose top face is y = 0, covering the arena grown by ``FLOOR_MARGIN`` on every
  side (our own caster's floor is infinite; past the arena walls it is not seen anyway).
- Pits, exactly: the floor slab is cut into convex pieces around the pit footprints (vertical
  strips split at every pit vertex; in each strip the floor between pits is a trapezoid), the slab
  is ``max pit_depth + 50`` mm thick so the pieces' sides are the pits' walls, and each pit gets a
  bottom slab whose top face is y = -pit_depth. Axis-aligned pieces are boxes, others convex meshes.
- Every convex ``Polygon`` footprint (box, table top and legs, wall segment: all rectangles) is a
  box geom between its heights y0..y1; a non-rectangular one would be a convex-hull mesh prism.
- Every ``Circle`` (cylinders, wall joints) is a cylinder geom.
- The arena walls (``arena.walls``): 100 mm thick, 1000 mm tall boxes just outside the floor
  rectangle, as ``components/simulator/render.py`` (ARENA_WALL_THICKNESS / ARENA_WALL_HEIGHT).
- People: mocap bodies, each an upright cylinder (``people.radius`` / ``people.height``), moved by
  writing ``data.mocap_pos`` and calling ``mj_kinematics``.
No geom collides (contype = conaffinity = 0): the model is only rendered and ray-cast.

Depth images (``MujocoDepthEngine``, ``mujoco_depths``)
-------------------------------------------------------
float32 z-depth in mm, 0 where there is no return: nothing hit, or a z-depth beyond ``max_range``
(8000 mm) or below ``min_range`` (0). The range is applied to the z-depth, as ``render.py``'s
max_depth, so the two engines can be compared pixel by pixel.

- ``method="rays"``: one ``mujoco.mj_multiRay(m, d, pnt, vec, None, 1, -1, geomid, dist, None, nray,
  cutoff)`` per camera from the camera origin; ``vec`` holds each pixel's direction with camera
  z = 1, so the returned ray parameter (in units of vec) IS the z-depth, in metres.
- ``method="renderer"``: ``mujoco.Renderer(m, height, width)`` with ``enable_depth_rendering()``;
  ``update_scene(d, camera=MjvCamera())`` then both eyes of ``renderer.scene.camera`` (the
  ``mjvGLCamera`` MuJoCo renders with) are set to the pinhole: pos/forward/up from the pose and the
  frustum from the intrinsics. A camera of vertical field of view ``fovy = 2 atan(height / (2 fy))``
  is the same projection when the principal point is the image centre; our ``cx = width/2`` is half a
  pixel off that centre (pixel u covers [u, u+1) in GL window coordinates), so the frustum is
  shifted: ``top = n (cy + 0.5)/fy``, ``bottom = -n (height - cy - 0.5)/fy``, ``center = n (width/2 -
  cx - 0.5)/fx`` and ``frustum_width = n width / (2 fx)``: measured on mujoco 4.0.1, a non-zero
  frustum_width is the frustum's HALF width at the near plane (0, the free camera's value, means "from
  the aspect ratio", i.e. fx = fy), despite mjvisualize.h calling it "not used for rendering"; so fx != fy
  and any principal point render right (measured against the rays: median abs diff 0.0002 mm, p99
  0.13 mm with 128-facet cylinders -- for fx from 0.8 to 1.3 fy and principal points 9 px off centre).
  ``Renderer.render()`` returns metric depth already linearised (it undoes the reversed-Z OpenGL
  projection with near = ``vis.map.znear * stat.extent``, far = ``vis.map.zfar * stat.extent``);
  pixels at the far plane are background and set to 0.

The GL backend is chosen by ``MUJOCO_GL`` when mujoco is first imported (``egl``, ``osmesa`` or
``glfw``). ``main()`` probes them in that order in subprocesses unless ``MUJOCO_GL`` is set or
``--gl`` given; library use defaults ``MUJOCO_GL`` to ``egl``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

try:
    from ..components.simulator.world import Circle, Polygon, World, load_world
except ImportError:  # run as a plain script
    from rclaser.components.simulator.world import Circle, Polygon, World, load_world

#: MuJoCo (metres) from ours (mm): (X, Y, Z) = (z, -x, y) / 1000 (rotation part; see the module doc).
MJ_FROM_OURS = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
MM = 1e-3
#: Arena walls as components/simulator/render.py draws them, mm.
ARENA_WALL_THICKNESS = 100.0
ARENA_WALL_HEIGHT = 1000.0
#: The floor slab reaches this far past the arena, mm.
FLOOR_MARGIN = 10000.0
#: Floor slab thickness below the deepest pit, mm.
FLOOR_SLAB = 50.0
#: Clipping planes of the renderer: vis.map.znear / zfar with stat.extent = 1 m.
ZNEAR_M, ZFAR_M = 0.02, 30.0
GL_BACKENDS = ("egl", "osmesa", "glfw")
#: Facets of a rendered cylinder: the renderer's error on a cylinder of radius r is up to r (1 - cos(pi/n)):
#: MuJoCo's default 28 leaves 1.6 mm on a 250 mm person, 48 leaves 0.5 mm, 128 0.08 mm -- but on llvmpipe
#: 128 made BARN's 210 cylinders render 3.4x slower (82 vs 24 ms per 3 x 160x120) than 28.
NUMSLICES = 48
DEFAULT_MAX_RANGE = 8000.0


# ----------------------------------------------------------------------------- cameras


@dataclass(frozen=True, kw_only=True)
class PinholeCamera:
    """A pinhole depth camera. pose: 4x4 world_from_camera in OUR frames (mm; camera X right, Y up, Z forward);
    width/height px; fx, fy, cx, cy px (pixel centres at integers); z-depth range [min_range, max_range] mm."""

    pose: np.ndarray
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    max_range: float = DEFAULT_MAX_RANGE
    min_range: float = 0.0

    @classmethod
    def centred(cls, pose: np.ndarray, width: int, height: int, *, focal640: float = 525.0,
                **kw: float) -> PinholeCamera:
        """fx = fy = focal640 * width / 640, cx = width/2, cy = height/2 (the Kinect-like default)."""
        f = focal640 * width / 640.0
        return cls(pose=np.asarray(pose, dtype=float), width=width, height=height, fx=f, fy=f, cx=width / 2,
                   cy=height / 2, **kw)


CameraLike = PinholeCamera | Mapping[str, Any]


def as_camera(camera: CameraLike) -> PinholeCamera:
    """A PinholeCamera from itself or from a dict with the same keys (``world_from_camera`` may stand for pose)."""
    if isinstance(camera, PinholeCamera):
        return camera
    d = dict(camera)
    if "pose" not in d and "world_from_camera" in d:
        d["pose"] = d.pop("world_from_camera")
    d["pose"] = np.asarray(d["pose"], dtype=float)
    return PinholeCamera(**d)


def rot_y(a: float) -> np.ndarray:
    """InnerModel's rotation about Y: [[c, 0, s], [0, 1, 0], [-s, 0, c]] (heading a faces (sin a, cos a))."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(a: float) -> np.ndarray:
    """Rotation about X: [[1, 0, 0], [0, c, -s], [0, s, c]]; a > 0 tilts a camera's +Z (forward) down."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def camera_pose(x: float, z: float, yaw: float, *, height: float = 900.0, tilt: float = 0.15) -> np.ndarray:
    """4x4 world_from_camera (mm, our frames): at (x, height, z), heading yaw (rad, about Y), tilted down tilt rad."""
    pose = np.eye(4)
    pose[:3, :3] = rot_y(yaw) @ rot_x(tilt)
    pose[:3, 3] = (x, height, z)
    return pose


def robot_cameras(world: World, width: int, height: int, *, count: int = 3, mount_height: float = 900.0,
                  tilt: float = 0.15) -> list[PinholeCamera]:
    """``count`` cameras on the robot's start pose, at mount_height mm, tilted down tilt rad, facing the robot's
    heading plus 2*pi*k/count (for 3: 0, +2.094, -2.094 rad); fx = fy = 525*width/640, centred."""
    r = world.robot
    yaws = [math.remainder(2 * math.pi * k / count, 2 * math.pi) for k in range(count)]
    return [PinholeCamera.centred(camera_pose(r.x, r.z, r.alpha + y, height=mount_height, tilt=tilt), width, height)
            for y in yaws]


# ----------------------------------------------------------------------------- the model


def _f(v: float) -> str:
    return f"{float(v):.9g}"


def _vec(values: Sequence[float]) -> str:
    return " ".join(_f(v) for v in values)


def _to_mj_xy(x: float, z: float) -> tuple[float, float]:
    """Ground-plane (x, z) mm -> MuJoCo (X, Y) m."""
    return z * MM, -x * MM


def _rectangle(points: np.ndarray, tol: float = 1e-6) -> tuple[float, float, float, float, float] | None:
    """(cx, cz, half_u, half_v, mj_yaw) if the 4 points (x, z) make a rectangle, else None. mj_yaw: rotation
    about MuJoCo Z of the rectangle's first edge."""
    p = np.asarray(points, dtype=float)
    if p.shape != (4, 2):
        return None
    u, v = p[1] - p[0], p[3] - p[0]
    lu, lv = float(np.hypot(*u)), float(np.hypot(*v))
    if lu <= 0 or lv <= 0:
        return None
    scale = max(lu, lv)
    if abs(float(u @ v)) > tol * scale * scale or float(np.hypot(*(p[2] - (p[1] + v)))) > tol * scale:
        return None
    c = p.mean(axis=0)
    mu = _to_mj_xy(u[0], u[1])
    return float(c[0]), float(c[1]), lu / 2, lv / 2, math.atan2(mu[1], mu[0])


def _box_xml(cx: float, cz: float, hu: float, hv: float, mj_yaw: float, y0: float, y1: float, name: str,
             rgba: str) -> str:
    px, py = _to_mj_xy(cx, cz)
    quat = (math.cos(mj_yaw / 2), 0.0, 0.0, math.sin(mj_yaw / 2))
    return (f'<geom name="{name}" type="box" pos="{_vec((px, py, (y0 + y1) / 2 * MM))}" quat="{_vec(quat)}" '
            f'size="{_vec((hu * MM, hv * MM, (y1 - y0) / 2 * MM))}" rgba="{rgba}"/>')


def _prism(points: np.ndarray, y0: float, y1: float, name: str, rgba: str, assets: list[str]) -> str:
    """A convex prism over ``points`` (x, z) between heights y0..y1 mm: a box if a rectangle, else a mesh."""
    rect = _rectangle(points)
    if rect is not None:
        return _box_xml(*rect, y0, y1, name, rgba)
    verts = []
    for x, z in np.asarray(points, dtype=float):
        X, Y = _to_mj_xy(x, z)
        verts += [X, Y, y0 * MM, X, Y, y1 * MM]
    assets.append(f'<mesh name="{name}_mesh" vertex="{_vec(verts)}"/>')  # no faces: MuJoCo takes the convex hull
    return f'<geom name="{name}" type="mesh" mesh="{name}_mesh" rgba="{rgba}"/>'


def _z_range(poly: np.ndarray, x: float) -> tuple[float, float] | None:
    """(zmin, zmax) where the vertical line X = x crosses the convex polygon (x, z), or None."""
    zs = []
    n = len(poly)
    for i in range(n):
        (xa, za), (xb, zb) = poly[i], poly[(i + 1) % n]
        lo, hi = min(xa, xb), max(xa, xb)
        if x < lo - 1e-9 or x > hi + 1e-9:
            continue
        if abs(xb - xa) < 1e-12:
            zs += [za, zb]
        else:
            zs.append(za + (x - xa) / (xb - xa) * (zb - za))
    return (min(zs), max(zs)) if zs else None


def floor_pieces(bounds: tuple[float, float, float, float], holes: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The rectangle ``bounds`` (x0, z0, x1, z1) mm minus convex ``holes`` (pits; assumed not to overlap), as
    convex quadrilaterals (4, 2) of (x, z): vertical strips split at every hole vertex, in each strip the
    floor below, between and above the holes' crossings."""
    x0, z0, x1, z1 = bounds
    xs = {x0, x1}
    for h in holes:
        xs.update(float(v) for v in h[:, 0] if x0 < v < x1)
    xs_sorted = sorted(xs)
    pieces: list[np.ndarray] = []
    for xa, xb in zip(xs_sorted[:-1], xs_sorted[1:], strict=True):
        if xb - xa < 1e-6:
            continue
        cuts = []
        for h in holes:
            if h[:, 0].min() >= xb or h[:, 0].max() <= xa:
                continue
            ra, rb = _z_range(h, xa), _z_range(h, xb)
            if ra is None or rb is None:
                continue
            cuts.append((np.clip(ra, z0, z1), np.clip(rb, z0, z1)))
        cuts.sort(key=lambda c: c[0][0] + c[1][0])
        lower_a, lower_b = z0, z0
        for (ha_lo, ha_hi), (hb_lo, hb_hi) in [*cuts, ((z1, z1), (z1, z1))]:
            if ha_lo - lower_a > 1e-6 or hb_lo - lower_b > 1e-6:
                pieces.append(np.array([[xa, lower_a], [xb, lower_b], [xb, max(hb_lo, lower_b)],
                                        [xa, max(ha_lo, lower_a)]]))
            lower_a, lower_b = max(lower_a, ha_hi), max(lower_b, hb_hi)
    return pieces


def default_people(world: World) -> list[tuple[float, float]]:
    """The world's people start positions (x, z) mm (seeded), or none."""
    return world.people_starts() if world.people is not None else []


def build_model(world: World, *, people_xz: Sequence[Sequence[float]] | np.ndarray | None = None,
                image_size: tuple[int, int] = (640, 480), numslices: int = NUMSLICES) -> str:
    """The world as an MJCF XML string (MuJoCo frame and units: see the module doc).

    people_xz: person centres (x, z) mm, one mocap body each (default: ``world.people_starts()``); their count
    fixes the model's number of people. image_size: (width, height) px of the largest offscreen image.
    numslices: facets of a rendered cylinder (``visual/quality/numslices``; rays see exact cylinders).
    """
    people = default_people(world) if people_xz is None else [tuple(map(float, p)) for p in people_xz]
    assets: list[str] = []
    geoms: list[str] = []
    footprints = world.obstacle_footprints()
    pits = [fp for fp in footprints if isinstance(fp, Polygon) and fp.kind == "pit"]
    # the floor, with the pits cut out
    ax0, az0, ax1, az1 = world.arena.bounds
    bounds = (ax0 - FLOOR_MARGIN, az0 - FLOOR_MARGIN, ax1 + FLOOR_MARGIN, az1 + FLOOR_MARGIN)
    bottom = -(max((-p.y0 for p in pits), default=0.0) + FLOOR_SLAB)
    for i, piece in enumerate(floor_pieces(bounds, [np.asarray(p.points, dtype=float) for p in pits])):
        geoms.append(_prism(piece, bottom, 0.0, f"floor{i}", "0.6 0.6 0.6 1", assets))
    for i, pit in enumerate(pits):
        geoms.append(_prism(pit.points, pit.y0 - FLOOR_SLAB, pit.y0, f"pit{i}_bottom", "0.2 0.2 0.2 1", assets))
    # obstacles
    for i, fp in enumerate(footprints):
        if isinstance(fp, Circle):
            px, py = _to_mj_xy(fp.x, fp.z)
            geoms.append(f'<geom name="{fp.kind}{i}" type="cylinder" pos="{_vec((px, py, (fp.y0 + fp.y1) / 2 * MM))}" '
                         f'size="{_vec((fp.radius * MM, (fp.y1 - fp.y0) / 2 * MM))}" rgba="0.3 0.4 0.7 1"/>')
        elif fp.kind != "pit" and fp.y1 > fp.y0:
            geoms.append(_prism(fp.points, fp.y0, fp.y1, f"{fp.kind}{i}", "0.3 0.4 0.7 1", assets))
    if world.arena.walls:
        t, h = ARENA_WALL_THICKNESS, ARENA_WALL_HEIGHT
        walls = (((ax0 + ax1) / 2, az0 - t / 2, (ax1 - ax0) / 2 + t, t / 2),
                 ((ax0 + ax1) / 2, az1 + t / 2, (ax1 - ax0) / 2 + t, t / 2),
                 (ax0 - t / 2, (az0 + az1) / 2, t / 2, (az1 - az0) / 2),
                 (ax1 + t / 2, (az0 + az1) / 2, t / 2, (az1 - az0) / 2))
        for i, (cx, cz, hx, hz) in enumerate(walls):  # half sizes along our x, z: MuJoCo X is our z
            geoms.append(_box_xml(cx, cz, hz, hx, 0.0, 0.0, h, f"arena_wall{i}", "0.8 0.8 0.8 1"))
    bodies = []
    radius = world.people.radius if world.people is not None else 250.0
    height = world.people.height if world.people is not None else 1700.0
    for i, (x, z) in enumerate(people):
        px, py = _to_mj_xy(x, z)
        bodies.append(f'<body name="person{i}" mocap="true" pos="{_vec((px, py, 0.0))}"><geom name="person{i}" '
                      f'type="cylinder" pos="0 0 {_f(height / 2 * MM)}" size="{_vec((radius * MM, height / 2 * MM))}" '
                      f'rgba="0.8 0.3 0.3 1"/></body>')
    width, img_h = image_size
    return "\n".join([
        f'<mujoco model="{world.name}">',
        '  <compiler angle="radian"/>',
        '  <option gravity="0 0 0"/>',
        '  <statistic extent="1" center="0 0 0"/>',
        f'  <visual><global offwidth="{int(width)}" offheight="{int(img_h)}"/>'
        f'<map znear="{_f(ZNEAR_M)}" zfar="{_f(ZFAR_M)}"/>'
        f'<quality shadowsize="0" numslices="{int(numslices)}"/></visual>',
        '  <default><geom contype="0" conaffinity="0"/></default>',
        "  <asset>", *("    " + a for a in assets), "  </asset>",
        "  <worldbody>", *("    " + g for g in geoms), *("    " + b for b in bodies), "  </worldbody>",
        "</mujoco>", ""])


# ----------------------------------------------------------------------------- depth images


def _import_mujoco() -> Any:
    """mujoco, with MUJOCO_GL defaulting to egl (it is read once, at mujoco's first import)."""
    if "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    return mujoco


class MujocoDepthEngine:
    """One world compiled into MuJoCo; z-depth images of pinhole cameras by rays or by the renderer.

    Build once per world (``build_ms`` says how long it took), then move people with ``set_people`` and
    render any cameras. Images: (height, width) float32 mm z-depth, 0 = no return.
    """

    def __init__(self, world: World, *, people_xz: Sequence[Sequence[float]] | np.ndarray | None = None,
                 image_size: tuple[int, int] = (640, 480), numslices: int = NUMSLICES) -> None:
        mj = self.mj = _import_mujoco()
        t0 = time.perf_counter()
        self.xml = build_model(world, people_xz=people_xz, image_size=image_size, numslices=numslices)
        t1 = time.perf_counter()
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        mj.mj_kinematics(self.model, self.data)
        t2 = time.perf_counter()
        self.timing = {"xml_ms": (t1 - t0) * 1e3, "compile_ms": (t2 - t1) * 1e3, "build_ms": (t2 - t0) * 1e3}
        self.world = world
        self.image_size = image_size
        self._rays: dict[tuple, np.ndarray] = {}
        self._renderers: dict[tuple[int, int], Any] = {}

    @property
    def n_people(self) -> int:
        """Number of people (mocap bodies) in the model."""
        return int(self.model.nmocap)

    def set_people(self, people_xz: Sequence[Sequence[float]] | np.ndarray) -> None:
        """Move the people to (x, z) mm (as many as the model has; missing ones are parked far below the floor)."""
        xz = np.asarray(people_xz, dtype=float).reshape(-1, 2)
        if len(xz) > self.n_people:
            raise ValueError(f"the model has {self.n_people} people, got {len(xz)} positions")
        pos = np.zeros((self.n_people, 3))
        pos[:, 2] = -1000.0  # parked: 1 km below the floor
        pos[: len(xz), 0], pos[: len(xz), 1], pos[: len(xz), 2] = xz[:, 1] * MM, -xz[:, 0] * MM, 0.0
        self.data.mocap_pos[:] = pos
        self.mj.mj_kinematics(self.model, self.data)

    def _camera_rays(self, cam: PinholeCamera) -> np.ndarray:
        key = (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy)
        rays = self._rays.get(key)
        if rays is None:
            u = (np.arange(cam.width) - cam.cx) / cam.fx
            v = -(np.arange(cam.height) - cam.cy) / cam.fy
            rays = np.empty((cam.height, cam.width, 3))
            rays[..., 0], rays[..., 1], rays[..., 2] = u[None, :], v[:, None], 1.0
            rays = self._rays[key] = rays.reshape(-1, 3)
        return rays

    @staticmethod
    def _mask(z_mm: np.ndarray, cam: PinholeCamera) -> np.ndarray:
        keep = (z_mm > 0) & (z_mm >= cam.min_range) & (z_mm <= cam.max_range)
        return np.where(keep, z_mm, 0.0).astype(np.float32)

    def depth_rays(self, camera: CameraLike) -> np.ndarray:
        """z-depth by ``mj_multiRay`` from the camera origin through every pixel centre (mm, 0 = no return)."""
        cam = as_camera(camera)
        mj = self.mj
        rays = self._camera_rays(cam)
        rot = MJ_FROM_OURS @ cam.pose[:3, :3]
        vec = np.ascontiguousarray(rays @ rot.T).ravel()  # camera z = 1: the ray parameter is the z-depth
        pnt = MJ_FROM_OURS @ cam.pose[:3, 3] * MM
        n = len(rays)
        geomid = np.empty(n, dtype=np.int32)
        dist = np.empty(n, dtype=np.float64)
        corner = math.hypot((max(cam.cx, cam.width - cam.cx) + 1) / cam.fx,
                            (max(cam.cy, cam.height - cam.cy) + 1) / cam.fy, 1.0)
        cutoff = cam.max_range * MM * corner  # a culling bound only: hits beyond it may still be returned
        mj.mj_multiRay(self.model, self.data, pnt, vec, None, 1, -1, geomid, dist, None, n, cutoff)
        z = np.where(dist >= 0, dist * 1e3, 0.0)
        return self._mask(z, cam).reshape(cam.height, cam.width)

    def renderer(self, width: int, height: int) -> Any:
        """The (cached) ``mujoco.Renderer`` of that size in depth mode."""
        key = (width, height)
        if key not in self._renderers:
            r = self.mj.Renderer(self.model, height=height, width=width)
            r.enable_depth_rendering()
            self._renderers[key] = r
        return self._renderers[key]

    def depth_render(self, camera: CameraLike) -> np.ndarray:
        """z-depth by the offscreen OpenGL depth renderer (mm, 0 = no return)."""
        cam = as_camera(camera)
        mj = self.mj
        r = self.renderer(cam.width, cam.height)
        r.update_scene(self.data, camera=mj.MjvCamera())
        rot = MJ_FROM_OURS @ cam.pose[:3, :3]
        pos = MJ_FROM_OURS @ cam.pose[:3, 3] * MM
        near = float(self.model.vis.map.znear * self.model.stat.extent)
        far = float(self.model.vis.map.zfar * self.model.stat.extent)
        for eye in (r.scene.camera[0], r.scene.camera[1]):
            eye.pos[:] = pos
            eye.forward[:] = rot[:, 2]
            eye.up[:] = rot[:, 1]
            eye.orthographic = 0
            eye.frustum_near, eye.frustum_far = near, far
            eye.frustum_top = near * (cam.cy + 0.5) / cam.fy
            eye.frustum_bottom = -near * (cam.height - cam.cy - 0.5) / cam.fy
            eye.frustum_center = near * (cam.width / 2 - cam.cx - 0.5) / cam.fx
            eye.frustum_width = near * cam.width / (2 * cam.fx)  # half width; 0 would mean 'from the aspect'
        depth_m = r.render()
        z = np.where(depth_m < far * (1 - 1e-4), depth_m.astype(np.float64) * 1e3, 0.0)
        return self._mask(z, cam)

    def depths(self, cameras: Sequence[CameraLike], *, method: str = "rays") -> list[np.ndarray]:
        """One z-depth image per camera (mm, 0 = no return); method ``rays`` (mj_multiRay) or ``renderer``."""
        if method == "rays":
            return [self.depth_rays(c) for c in cameras]
        if method == "renderer":
            return [self.depth_render(c) for c in cameras]
        raise ValueError(f"method must be 'rays' or 'renderer', got {method!r}")

    def close(self) -> None:
        """Free the renderers' GL contexts. (mujoco 4.0.1's OSMesa context fails to release itself with PyOpenGL
        3.1.10 -- ``OSMesaMakeCurrent(None, None, ...)`` raises, after PyOpenGL prints to stdout -- so that error
        is swallowed, the context left to the process's end.)"""
        for r in self._renderers.values():
            try:
                with contextlib.redirect_stdout(io.StringIO()):
                    r.close()
            except Exception:  # noqa: BLE001 - see the docstring
                r._gl_context = None  # do not let Renderer.__del__ fail the same way at exit
        self._renderers.clear()

    def __enter__(self) -> MujocoDepthEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def mujoco_depths(world: World, cameras: Sequence[CameraLike], *,
                  people_xz: Sequence[Sequence[float]] | np.ndarray | None = None, method: str = "rays",
                  engine: MujocoDepthEngine | None = None) -> list[np.ndarray]:
    """z-depth images (float32 mm, 0 = no return) of ``cameras`` (PinholeCamera or dicts: pose = 4x4
    world_from_camera mm in our frames, width, height, fx, fy, cx, cy[, max_range, min_range]) in ``world`` with
    people at ``people_xz`` (x, z) mm (default: their starts). method: ``rays`` (mj_multiRay) or ``renderer``
    (OpenGL depth). Pass an ``engine`` (a MujocoDepthEngine of this world) to skip building the model."""
    cams = [as_camera(c) for c in cameras]
    if engine is None:
        size = (max(c.width for c in cams), max(c.height for c in cams)) if cams else (640, 480)
        engine = MujocoDepthEngine(world, people_xz=people_xz, image_size=(max(size[0], 640), max(size[1], 480)))
    elif people_xz is not None:
        engine.set_people(people_xz)
    return engine.depths(cams, method=method)


# ----------------------------------------------------------------------------- the benchmark


def compare(a: Sequence[np.ndarray], b: Sequence[np.ndarray]) -> dict[str, float | int]:
    """Agreement of two sets of depth images (mm, 0 = none): median/p99/max abs difference over pixels valid in
    both, and the fractions of all pixels valid in exactly one (and in only a / only b)."""
    da = np.concatenate([np.ravel(x) for x in a])
    db = np.concatenate([np.ravel(x) for x in b])
    va, vb = da > 0, db > 0
    both = va & vb
    diff = np.abs(da[both].astype(np.float64) - db[both])
    n = max(len(da), 1)
    return {"pixels": int(len(da)), "valid_both": int(both.sum()),
            "median_abs_mm": float(np.median(diff)) if diff.size else float("nan"),
            "p99_abs_mm": float(np.percentile(diff, 99)) if diff.size else float("nan"),
            "max_abs_mm": float(diff.max()) if diff.size else float("nan"),
            "frac_valid_in_one_only": float((va ^ vb).sum() / n),
            "frac_only_first": float((va & ~vb).sum() / n), "frac_only_second": float((vb & ~va).sum() / n)}


def _time(fn: Any, repeat: int, warmup: int = 2) -> tuple[dict[str, float], Any]:
    out = None
    for _ in range(warmup):
        out = fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return {"median_ms": float(np.median(times)), "min_ms": float(np.min(times)),
            "max_ms": float(np.max(times))}, out


def _probe_gl(backend: str, timeout: float = 60.0) -> str:
    """'ok' if a mujoco.Renderer depth image can be made with MUJOCO_GL=backend (in a subprocess), else why not."""
    code = ("import mujoco\nm = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody>"
            "</mujoco>')\nr = mujoco.Renderer(m, 8, 8)\nr.enable_depth_rendering()\nr.update_scene(mujoco.MjData(m))\n"
            "r.render()\nr.close()\nprint('ok')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["MUJOCO_GL"] = backend
    try:
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"timed out after {timeout:g} s"
    if p.returncode == 0 and p.stdout.strip().endswith("ok"):
        return "ok"
    lines = [ln for ln in (p.stderr or p.stdout).strip().splitlines() if ln.strip()]
    return lines[-1][:300] if lines else f"exit {p.returncode}"


def _gl_strings() -> dict[str, str]:
    try:
        from OpenGL import GL

        return {k: (GL.glGetString(e) or b"").decode() for k, e in
                (("gl_renderer", GL.GL_RENDERER), ("gl_version", GL.GL_VERSION), ("gl_vendor", GL.GL_VENDOR))}
    except Exception as exc:  # noqa: BLE001 - informational only
        return {"gl_renderer": f"unknown ({type(exc).__name__}: {exc})"}


def _numpy_caster(world: World, cams: Sequence[PinholeCamera], people: Sequence[Sequence[float]],
                  reference: Sequence[np.ndarray], repeat: int) -> dict[str, Any]:
    """components/simulator/render.py's numpy caster on the same cameras, if it is there: time and agreement."""
    try:
        try:
            from ..components.simulator import render as npr
        except ImportError:
            from rclaser.components.simulator import render as npr
        scene = npr.Scene(world)
        casters = [npr.DepthCaster(npr.DepthCameraModel(width=c.width, height=c.height, fx=c.fx, fy=c.fy, cx=c.cx,
                                                        cy=c.cy, min_depth=c.min_range, max_depth=c.max_range))
                   for c in cams]
        kw: dict[str, Any] = {"people": np.asarray(people, dtype=float).reshape(-1, 2)}
        if world.people is not None:
            kw.update(person_radius=world.people.radius, person_height=world.people.height)

        def run() -> list[np.ndarray]:
            return [k.cast(scene, c.pose, **kw)[0] for k, c in zip(casters, cams, strict=True)]

        stats, images = _time(run, repeat)
        return {**stats, "vs_multiray": compare(images, reference)}
    except Exception as exc:  # noqa: BLE001 - the caster is being written concurrently; report, do not fail
        return {"unavailable": f"{type(exc).__name__}: {exc}"}


def bench(world_spec: str = "arena5x5", *, sizes: Sequence[tuple[int, int]] = ((160, 120),), cameras: int = 3,
          repeat: int = 10, numpy_caster: bool = True, numslices: int = NUMSLICES) -> dict[str, Any]:
    """The benchmark: model build, per size mj_multiRay and renderer ms per set of ``cameras`` images, rays/s,
    their agreement (and the numpy caster's, if present). Returns a JSON-able dict."""
    mj = _import_mujoco()
    world = load_world(world_spec)
    people = default_people(world)
    size = (max(max(w for w, _ in sizes), 640), max(max(h for _, h in sizes), 480))
    engine = MujocoDepthEngine(world, people_xz=people, image_size=size, numslices=numslices)
    m = engine.model
    result: dict[str, Any] = {
        "world": world.name, "cameras": cameras, "repeat": repeat,
        "versions": {"mujoco": mj.__version__, "numpy": np.__version__, "python": platform.python_version()},
        "frames": "MuJoCo (X, Y, Z) = (z, -x, y) / 1000 of ours (mm, X right, Y up, Z forward)",
        "model": {**{k: round(v, 3) for k, v in engine.timing.items()}, "ngeom": int(m.ngeom), "nmesh": int(m.nmesh),
                  "people": engine.n_people, "cylinder_facets": numslices},
        "gl": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "")},
        "sizes": {},
    }
    for width, height in sizes:
        cams = robot_cameras(world, width, height, count=cameras)
        entry: dict[str, Any] = {}
        stats, rays_imgs = _time(lambda cams=cams: engine.depths(cams, method="rays"), repeat)
        nrays = width * height * cameras
        entry["multiray"] = {**stats, "rays_per_set": nrays, "rays_per_s": nrays / (stats["median_ms"] * 1e-3)}
        try:
            t0 = time.perf_counter()
            engine.renderer(width, height)
            init_ms = (time.perf_counter() - t0) * 1e3
            stats, render_imgs = _time(lambda cams=cams: engine.depths(cams, method="renderer"), repeat)
            entry["renderer"] = {**stats, "init_ms": init_ms}
            entry["agreement_renderer_vs_multiray"] = compare(render_imgs, rays_imgs)
            if "gl_renderer" not in result["gl"]:
                result["gl"].update(_gl_strings())
        except Exception as exc:  # noqa: BLE001 - report why the renderer is unavailable
            entry["renderer"] = {"unavailable": f"{type(exc).__name__}: {exc}"}
        if numpy_caster:
            entry["numpy_caster"] = _numpy_caster(world, cams, people, rays_imgs, repeat)
        entry["valid_fraction_multiray"] = float(np.mean([np.mean(x > 0) for x in rays_imgs]))
        result["sizes"][f"{width}x{height}"] = entry
    engine.close()
    return result


def _parse_sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for part in text.split(","):
        w, _, h = part.strip().lower().partition("x")
        if not (w.isdigit() and h.isdigit()) or int(w) <= 0 or int(h) <= 0:
            raise argparse.ArgumentTypeError(f"expected sizes like 80x60,160x120, got {part!r}")
        out.append((int(w), int(h)))
    return out


def _summary(r: dict[str, Any]) -> str:
    lines = [f"world {r['world']}: model built in {r['model']['build_ms']:.1f} ms ({r['model']['ngeom']} geoms), "
             f"mujoco {r['versions']['mujoco']}, MUJOCO_GL={r['gl'].get('MUJOCO_GL')} "
             f"({r['gl'].get('gl_renderer', '?')})"]
    for size, e in r["sizes"].items():
        mr = e["multiray"]
        line = (f"{size} x{r['cameras']}: mj_multiRay {mr['median_ms']:.2f} ms/set "
                f"({mr['rays_per_s'] / 1e6:.2f} Mrays/s)")
        if "median_ms" in e["renderer"]:
            a = e["agreement_renderer_vs_multiray"]
            line += (f", renderer {e['renderer']['median_ms']:.2f} ms/set; |diff| median {a['median_abs_mm']:.3f} mm "
                     f"p99 {a['p99_abs_mm']:.2f} mm, valid in one only {a['frac_valid_in_one_only']:.4f}")
        else:
            line += f", renderer unavailable: {e['renderer']['unavailable']}"
        nc = e.get("numpy_caster")
        if nc and "median_ms" in nc:
            line += (f"; numpy caster {nc['median_ms']:.2f} ms/set (|diff| vs rays p99 "
                     f"{nc['vs_multiray']['p99_abs_mm']:.2f} mm)")
        lines.append(line)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: benchmark MuJoCo depth images of a world; prints a summary or (--json) one JSON object."""
    ap = argparse.ArgumentParser(prog="bench_mujoco", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--world", default="arena5x5", help="world: shipped name, YAML path or barn:N (default arena5x5)")
    ap.add_argument("--width", type=int, default=160, help="image width px (default 160)")
    ap.add_argument("--height", type=int, default=120, help="image height px (default 120)")
    ap.add_argument("--sizes", type=_parse_sizes, default=None,
                    help="comma-separated WxH list, e.g. 80x60,160x120,320x240 (overrides --width/--height)")
    ap.add_argument("--cameras", type=int, default=3, help="cameras on the robot (default 3)")
    ap.add_argument("--repeat", type=int, default=10, help="timed sets per measurement (default 10)")
    ap.add_argument("--gl", choices=GL_BACKENDS, default=None,
                    help="GL backend (MUJOCO_GL); default: $MUJOCO_GL, else the first of egl, osmesa, glfw that works")
    ap.add_argument("--no-numpy-caster", action="store_true",
                    help="skip the comparison with components/simulator/render.py")
    ap.add_argument("--numslices", type=int, default=NUMSLICES,
                    help=f"facets of a rendered cylinder (default {NUMSLICES}; MuJoCo's own default is 28)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.cameras < 1 or args.repeat < 1:
        ap.error("--cameras and --repeat must be >= 1")
    probes: dict[str, str] = {}
    if "mujoco" not in sys.modules:
        if args.gl:
            os.environ["MUJOCO_GL"] = args.gl
        elif not os.environ.get("MUJOCO_GL"):
            for backend in GL_BACKENDS:
                probes[backend] = _probe_gl(backend)
                if probes[backend] == "ok":
                    os.environ["MUJOCO_GL"] = backend
                    break
            else:
                os.environ["MUJOCO_GL"] = "egl"
    try:
        _import_mujoco()
    except ImportError as exc:
        print(f"bench_mujoco: mujoco is not importable ({exc}); install it with "
              f"'{sys.executable} -m pip install mujoco'", file=sys.stderr)
        return 2
    sizes = args.sizes or [(args.width, args.height)]
    result = bench(args.world, sizes=sizes, cameras=args.cameras, repeat=args.repeat,
                   numpy_caster=not args.no_numpy_caster, numslices=args.numslices)
    if probes:
        result["gl"]["probes"] = probes
    print(json.dumps(result, indent=2) if args.json else _summary(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
