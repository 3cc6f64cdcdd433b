"""Synthetic indoor depth frames for benchmarks: a room with boxes, seen by 1-4 cameras.

Analytic ray casting (floor, four walls, axis-aligned boxes), vectorised with numpy.
Base frame of the robot: mm, X right, Y up (floor at y = 0), Z forward.
"""

from __future__ import annotations

import math

import numpy as np


def camera_pose(*, yaw: float, height: float = 900.0, radius: float = 150.0, pitch: float = 0.15) -> np.ndarray:
    """4x4 base_from_camera of a camera on the robot's rim at ``yaw`` (rad, clockwise from
    forward), ``height`` mm, tilted down by ``pitch`` rad (InnerModel Ry(yaw)·Rx(pitch))."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    T = np.eye(4)
    T[:3, :3] = ry @ rx
    T[:3, 3] = [radius * sy, height, radius * cy]
    return T


def _box_hits(origin: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Ray parameter of the first hit with an axis-aligned box (slab method), inf if none."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        t1 = (lo[:, None] - origin[:, None]) * inv
        t2 = (hi[:, None] - origin[:, None]) * inv
    tmin = np.nanmax(np.minimum(t1, t2), axis=0)
    tmax = np.nanmin(np.maximum(t1, t2), axis=0)
    hit = (tmax >= np.maximum(tmin, 0)) & (tmin > 0)
    return np.where(hit, tmin, np.inf)


def render_room(T: np.ndarray, *, width: int = 640, height: int = 480, focal: float = 525.0,
                room: tuple[float, float] = (6000.0, 6000.0), boxes: int = 6, seed: int = 0,
                dropout: float = 0.03) -> np.ndarray:
    """(H, W) uint16 z-depth, mm, of a room centred on the robot, with random boxes (some
    table-high, some person-sized) and a fraction ``dropout`` of missing pixels."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    cam = np.stack([(u - (width - 1) / 2) / focal, -(v - (height - 1) / 2) / focal, np.ones_like(u)]).reshape(3, -1)
    dirs = T[:3, :3] @ cam  # per unit of z-depth
    origin = T[:3, 3]
    t = np.full(dirs.shape[1], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        floor = -origin[1] / dirs[1]
    t = np.where(floor > 0, np.minimum(t, floor), t)
    half_x, half_z = room[0] / 2, room[1] / 2
    for axis, wall in ((0, -half_x), (0, half_x), (2, -half_z), (2, half_z)):
        with np.errstate(divide="ignore", invalid="ignore"):
            tw = (wall - origin[axis]) / dirs[axis]
        t = np.where(tw > 0, np.minimum(t, tw), t)
    for _ in range(boxes):
        cx, cz = rng.uniform(-half_x + 400, half_x - 400), rng.uniform(-half_z + 400, half_z - 400)
        if math.hypot(cx, cz) < 900:
            continue
        size = rng.uniform(200, 600)
        top = rng.choice([450.0, 750.0, 1700.0])
        lo = np.array([cx - size / 2, 0.0, cz - size / 2])
        hi = np.array([cx + size / 2, top, cz + size / 2])
        t = np.minimum(t, _box_hits(origin, dirs, lo, hi))
    depth = np.where(np.isfinite(t) & (t < 65000), t, 0)
    depth[rng.random(depth.shape) < dropout] = 0
    return np.rint(depth).astype(np.uint16).reshape(height, width)
