"""The pinhole camera model, once for every camera (recorded, simulated, live, offline).

Pixel (u, v): column, row, centres at integers. The camera frame is InnerModel's: X right,
Y up, Z forward, mm. A pixel with z-depth d (mm) is the point
``x = (u - cx) d / fx, y = -(v - cy) d / fy, z = d``; its ray ``((u - cx)/fx, -(v - cy)/fy, 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class PinholeCamera:
    """Pinhole intrinsics: width, height px; fx, fy focal lengths px; cx, cy principal point px."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_focal(cls, *, width: int, height: int, focal: float) -> PinholeCamera:
        """An InnerModel ``rgbd`` node's camera: fx = fy = focal, principal point at the image centre."""
        return cls(width=int(width), height=int(height), fx=float(focal), fy=float(focal), cx=width / 2,
                   cy=height / 2)

    def ray_terms(self, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Normalised ray components of every ``step``-th column and row, float64:
        xu (W',) = (u - cx) / fx and yv (H',) = -(v - cy) / fy."""
        u = np.arange(0, self.width, step, dtype=np.float64)
        v = np.arange(0, self.height, step, dtype=np.float64)
        return (u - self.cx) / self.fx, -(v - self.cy) / self.fy

    def back_project(self, depth: np.ndarray, *, depth_factor: float = 1.0, step: int = 1) -> np.ndarray:
        """The valid pixels (depth > 0) of an (H, W) depth image, every ``step``-th row and column, as an
        (N, 3) float32 cloud, mm, camera frame, row-major pixel order; depth_factor mm per depth unit."""
        img = np.asarray(depth)[::step, ::step]
        v, u = np.nonzero(img)
        z = img[v, u].astype(np.float64) * depth_factor
        xyz = np.empty((len(z), 3), np.float32)
        xyz[:, 0] = (u * step - self.cx) * z / self.fx
        xyz[:, 1] = -(v * step - self.cy) * z / self.fy
        xyz[:, 2] = z
        return xyz


def decimated(camera: PinholeCamera, factor: int) -> PinholeCamera:
    """The intrinsics of a camera's image decimated by ``factor`` (each output pixel a factor x factor block):
    focal lengths divided, the principal point moved so that pixel centres stay where they were,
    c' = (c + 0.5) / factor - 0.5."""
    if factor == 1:
        return camera
    return PinholeCamera(width=camera.width // factor, height=camera.height // factor, fx=camera.fx / factor,
                         fy=camera.fy / factor, cx=(camera.cx + 0.5) / factor - 0.5,
                         cy=(camera.cy + 0.5) / factor - 0.5)


def decimate_depth(depth: np.ndarray, factor: int) -> np.ndarray:
    """(H, W) uint16 -> (H/f, W/f): each block's mean of its non-zero pixels (0 where all are 0)."""
    if factor == 1:
        return depth
    h, w = depth.shape[0] // factor * factor, depth.shape[1] // factor * factor
    blocks = depth[:h, :w].reshape(h // factor, factor, w // factor, factor).astype(np.float64)
    total = blocks.sum(axis=(1, 3))
    count = (blocks > 0).sum(axis=(1, 3))
    return np.where(count > 0, np.rint(total / np.maximum(count, 1)), 0).astype(np.uint16)
