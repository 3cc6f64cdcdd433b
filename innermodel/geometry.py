"""Rotation and homogeneous 4x4 matrix helpers (right-handed, radians, mm).

RoboComp convention: a node's pose maps child coordinates to parent ones,
``p_parent = Rx(rx) @ Ry(ry) @ Rz(rz) @ p_child + t``.
"""

from __future__ import annotations

import math

import numpy as np

AXES = ("x", "y", "z")


def rot_x(a: float) -> np.ndarray:
    """3x3 right-handed rotation of ``a`` rad about X."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """3x3 right-handed rotation of ``a`` rad about Y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """3x3 right-handed rotation of ``a`` rad about Z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """3x3 matrix ``Rx(rx) @ Ry(ry) @ Rz(rz)`` (RoboComp's order)."""
    return rot_x(rx) @ rot_y(ry) @ rot_z(rz)


def axis_rotation(axis: str, angle: float) -> np.ndarray:
    """3x3 rotation of ``angle`` rad about ``axis`` ("x", "y" or "z")."""
    return {"x": rot_x, "y": rot_y, "z": rot_z}[axis](angle)


def homogeneous(rotation: np.ndarray | None = None, translation: np.ndarray | None = None) -> np.ndarray:
    """4x4 float64 matrix from a (3,3) rotation and a (3,) translation in mm."""
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = rotation
    if translation is not None:
        m[:3, 3] = translation
    return m


def pose_matrix(tx: float, ty: float, tz: float, rx: float, ry: float, rz: float) -> np.ndarray:
    """4x4 child-to-parent matrix for RoboComp pose attributes (mm, rad)."""
    return homogeneous(rotation_xyz(rx, ry, rz), np.array([tx, ty, tz], dtype=float))


def invert_rigid(m: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 matrix: ``[R^T, -R^T t]``."""
    r_t = m[:3, :3].T
    out = np.eye(4)
    out[:3, :3] = r_t
    out[:3, 3] = -r_t @ m[:3, 3]
    return out


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 matrix to points of shape (3,) or (N, 3); same shape out."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape == (3,):
        return m[:3, :3] @ pts + m[:3, 3]
    if pts.ndim == 2 and pts.shape[1] == 3:
        return pts @ m[:3, :3].T + m[:3, 3]
    raise ValueError(f"points must have shape (3,) or (N, 3), got {pts.shape}")
