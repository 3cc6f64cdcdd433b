"""Planar poses of a base in the InnerModel ground plane (x, z mm; alpha rad about Y).

A pose (x, z, alpha) maps base coordinates to the parent's (odometry or world):
``X = cos(a) x + sin(a) z + x0``, ``Z = -sin(a) x + cos(a) z + z0`` (p_parent = Ry(a) p + t),
so a robot at heading alpha moves along (sin alpha, cos alpha) and a positive rotation
speed turns it clockwise seen from above (RoboComp's DifferentialRobot convention).
"""

from __future__ import annotations

import math

import numpy as np

Pose = tuple[float, float, float]


def wrap(a: float) -> float:
    """An angle in [-pi, pi), rad."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def compose(a: Pose, b: Pose) -> Pose:
    """The pose a * b (b expressed in a's frame)."""
    ax, az, aa = a
    bx, bz, ba = b
    c, s = math.cos(aa), math.sin(aa)
    return (c * bx + s * bz + ax, -s * bx + c * bz + az, aa + ba)


def inverse(p: Pose) -> Pose:
    """The pose p^-1."""
    x, z, a = p
    c, s = math.cos(a), math.sin(a)
    return (-(c * x - s * z), -(s * x + c * z), -a)


def relative(pose_from: Pose, pose_to: Pose) -> Pose:
    """The motion (dx, dz, dalpha) mapping base coordinates at ``pose_from`` to base coordinates at
    ``pose_to``: pose_to^-1 * pose_from."""
    return compose(inverse(pose_to), pose_from)


def arc(pose: Pose, adv: float, rot: float, dt: float) -> Pose:
    """The pose after moving at adv mm/s and rot rad/s for dt s (exact circular arc; heading wrapped)."""
    x, z, a = pose
    if abs(rot) < 1e-9:
        return (x + adv * dt * math.sin(a), z + adv * dt * math.cos(a), a)
    r = adv / rot
    a1 = a + rot * dt
    return (x + r * (math.cos(a) - math.cos(a1)), z + r * (math.sin(a1) - math.sin(a)), wrap(a1))


def base_pose_matrix(x: float, z: float, alpha: float, *, y: float = 0.0) -> np.ndarray:
    """The 4x4 parent_from_base matrix of a ground-plane pose (mm; rotation alpha about Y, as an
    InnerModel node's ry), lifted by ``y`` mm."""
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, 0, s, x], [0, 1, 0, y], [-s, 0, c, z], [0, 0, 0, 1.0]])


def to_parent(pose: Pose, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame points (x, z) mm, arrays, in the parent frame of ``pose``."""
    x0, z0, a0 = pose
    c, s = math.cos(a0), math.sin(a0)
    return c * x + s * z + x0, -s * x + c * z + z0


def to_base(pose: Pose, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parent-frame points (x, z) mm, arrays, in the base frame at ``pose`` (``to_parent``'s inverse)."""
    x0, z0, a0 = pose
    c, s = math.cos(a0), math.sin(a0)
    dx, dz = x - x0, z - z0
    return c * dx - s * dz, s * dx + c * dz
