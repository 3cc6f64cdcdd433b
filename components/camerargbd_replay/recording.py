"""Recorded depth frames (16-bit PNG) and their pinhole camera, loaded and checked once.

Depth pixels are sensor units, 0 = no data; ``units_per_meter`` of them make a metre
(1000 = mm, 5000 = TUM). The camera frame is InnerModel's: X right, Y up, Z forward (mm).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.depthfiles import DepthFileError, read_color, read_depth_png, read_intrinsics


@dataclass(frozen=True)
class Recording:
    """All frames in memory: depth (H, W) uint16 and optional colour (H, W, 3) BGR8, read-only;
    the camera's intrinsics and the depth units per metre."""

    paths: tuple[str, ...]
    depth: tuple[np.ndarray, ...]
    color: tuple[np.ndarray, ...]
    camera: PinholeCamera
    units_per_meter: float

    @property
    def depth_factor(self) -> float:
        """Millimetres per depth unit (TDepth.depthFactor)."""
        return 1000.0 / self.units_per_meter


def _frozen(img: np.ndarray) -> np.ndarray:
    img.setflags(write=False)
    return img


@functools.lru_cache(maxsize=4)
def load_recording(frames: tuple[str, ...], colors: tuple[str, ...] = (), intrinsics: str = "",
                   focal: float = 525.0, units_per_meter: float | None = None) -> Recording:
    """Read and check every frame (cached: the same arguments load once per process).

    Without ``intrinsics``: fx = fy = ``focal``, cx = W/2, cy = H/2. ``units_per_meter``
    overrides the JSON's ``depth_units_per_meter`` (default 1000). Raises DepthFileError.
    """
    depth = tuple(_frozen(read_depth_png(p)) for p in frames)
    h, w = depth[0].shape
    for path, img in zip(frames, depth, strict=True):
        if img.shape != (h, w):
            raise DepthFileError("Frames", f"{path} is {img.shape[1]}x{img.shape[0]}, {frames[0]} is {w}x{h}: "
                                           "all frames must have one size")
    entry = read_intrinsics(intrinsics) if intrinsics else {}
    units = units_per_meter or float(entry.get("depth_units_per_meter") or 1000.0)
    if units <= 0:
        raise DepthFileError("Intrinsics", f"{intrinsics}: depth_units_per_meter must be > 0")
    if entry:
        iw, ih = entry.get("width"), entry.get("height")
        if (iw is not None and iw != w) or (ih is not None and ih != h):
            raise DepthFileError("Frames", f"{frames[0]} is {w}x{h} but {intrinsics} is for {iw}x{ih}")
        camera = PinholeCamera(width=w, height=h, fx=float(entry["fx"]), fy=float(entry["fy"]), cx=float(entry["cx"]),
                               cy=float(entry["cy"]))
    else:
        camera = PinholeCamera.from_focal(width=w, height=h, focal=focal)
    if colors and len(colors) != len(frames):
        raise DepthFileError("ColorFrames", f"{len(colors)} colour images for {len(frames)} depth frames")
    color = tuple(_frozen(read_color(p)) for p in colors)
    for path, img in zip(colors, color, strict=True):
        if img.shape[:2] != (h, w):
            raise DepthFileError("ColorFrames", f"{path} is {img.shape[1]}x{img.shape[0]}, the depth is {w}x{h}")
    return Recording(tuple(frames), depth, color, camera, units)
