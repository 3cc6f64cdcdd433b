"""What the panel draws, computed exactly as laserrgbd computes it: each camera's cloud labelled by
``CameraProjector.classify`` (the fuser's own pixel classes) and the fused scan from
``CameraProjector.project`` and ``combine`` (the fuser's kernel and merge), for the edited poses.

Frames: the laser base frame (mm; floor y = 0). A preview samples every ``stride``-th row and column
(the same rays the fuser uses at that decimation); the scan uses the ``.conf``'s DecimationLevel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rclaser.components.laserrgbd import PIXEL_CLASSES, BeamPartial, CameraProjector, ScanSpec, combine
from rclaser.interfaces import messages as m

from .frames import CameraFrame

#: the classes the panel tells apart, by PIXEL_CLASSES label: obstacle, hole, floor, and everything that
#: counts nothing (ceiling, out of range, the robot's body, outside the FOV) as "out of range"
GROUPS = {"obstacle": ("obstacle",), "hole": ("hole",), "floor": ("floor",),
          "out of range": ("ceiling", "out of range", "body", "outside FOV")}


@dataclass
class CloudPreview:
    """One camera's sampled pixels with depth: base-frame points (K, 3) float32 mm and their group."""

    points: np.ndarray
    group: dict[str, np.ndarray]  # group name -> (K,) bool


def camera_cloud(frame: CameraFrame, *, spec: ScanSpec, base_from_camera: np.ndarray, stride: int) -> CloudPreview:
    """``frame``'s pixels (every ``stride``-th) projected and classified as laserrgbd does."""
    proj = CameraProjector(spec=spec, camera=frame.camera, base_from_camera=base_from_camera, decimation=stride)
    x, y, z, invalid = proj.points(frame.depth, depth_factor=frame.depth_factor)
    label = proj.classify(frame.depth, depth_factor=frame.depth_factor).reshape(-1)
    keep = ~invalid
    pts = np.stack([x[keep], y[keep], z[keep]], axis=1).astype(np.float32)
    label = label[keep]
    groups = {name: np.isin(label, [PIXEL_CLASSES.index(c) for c in classes]) for name, classes in GROUPS.items()}
    return CloudPreview(pts, groups)


def camera_partial(frame: CameraFrame, *, spec: ScanSpec, base_from_camera: np.ndarray,
                   decimation: int) -> BeamPartial:
    """``frame``'s contribution to the scan, by the fuser's kernel."""
    proj = CameraProjector(spec=spec, camera=frame.camera, base_from_camera=base_from_camera, decimation=decimation)
    return proj.project(frame.depth, depth_factor=frame.depth_factor)


def fused_scan(partials: list[BeamPartial], *, spec: ScanSpec) -> m.TLaserData:
    """The scan of these partials (laserrgbd's ``combine``; no memory, no free-space grid: one instant)."""
    dist, state, near = combine(partials, spec=spec)
    return m.TLaserData(angle=spec.angles(), dist=dist, state=state, near=near)
