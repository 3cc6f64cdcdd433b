"""Recorded depth frames (16-bit PNG) and their pinhole intrinsics, loaded and checked once.

Depth pixels are sensor units, 0 = no data; ``units_per_meter`` of them make a metre
(1000 = mm, 5000 = TUM). Pixel (u, v): column, row; centres at integers. The camera frame
is InnerModel's: X right, Y up, Z forward (mm).
"""

from __future__ import annotations

import functools
import glob
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np


class RecordingError(ValueError):
    """A frame or intrinsics file that cannot be used; ``key`` is the .conf key at fault."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole model: fx, fy focal lengths (px), cx, cy principal point (px), depth units
    per metre; width/height in px when the source states them (else None)."""

    fx: float
    fy: float
    cx: float
    cy: float
    units_per_meter: float
    width: int | None = None
    height: int | None = None

    @property
    def depth_factor(self) -> float:
        """Millimetres per depth unit (TDepth.depthFactor)."""
        return 1000.0 / self.units_per_meter


@dataclass(frozen=True)
class Recording:
    """All frames in memory: depth (H, W) uint16 and optional colour (H, W, 3) BGR8, read-only."""

    paths: tuple[str, ...]
    depth: tuple[np.ndarray, ...]
    color: tuple[np.ndarray, ...]
    intrinsics: Intrinsics

    @property
    def height(self) -> int:
        """Rows, px."""
        return int(self.depth[0].shape[0])

    @property
    def width(self) -> int:
        """Columns, px."""
        return int(self.depth[0].shape[1])


def expand(key: str, items: Sequence[str], folder: Path) -> tuple[str, ...]:
    """Paths and glob patterns (relative to ``folder``) -> existing files, each glob sorted."""
    out: list[str] = []
    for item in items:
        path = Path(item).expanduser()
        path = path if path.is_absolute() else folder / path
        if glob.has_magic(item):
            matches = sorted(p for p in glob.glob(str(path)) if Path(p).is_file())
            if not matches:
                raise RecordingError(key, f"no file matches {path}")
            out += matches
        elif not path.is_file():
            raise RecordingError(key, f"no such file {path}")
        else:
            out.append(str(path))
    if not out:
        raise RecordingError(key, "no frames listed")
    return tuple(out)


def read_intrinsics(spec: str) -> dict:
    """The entry of an intrinsics JSON: ``FILE`` (top-level fx, fy, cx, cy) or ``FILE#KEY``."""
    file, _, key = spec.partition("#") if "#" in spec else (spec, "", "")
    try:
        data = json.loads(Path(file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RecordingError("Intrinsics", f"cannot read {file}: {exc}") from None
    if not isinstance(data, dict):
        raise RecordingError("Intrinsics", f"{file}: expected a JSON object")
    entries = sorted(k for k, v in data.items() if isinstance(v, dict))
    if key:
        if not isinstance(data.get(key), dict):
            raise RecordingError("Intrinsics", f"{file} has no entry {key!r} (entries: {', '.join(entries) or 'none'})")
        data = data[key]
    elif "fx" not in data and entries:
        raise RecordingError("Intrinsics", f"{file} holds one entry per frame ({', '.join(entries)}): "
                                           f"pick one with {file}#KEY")
    missing = [k for k in ("fx", "fy", "cx", "cy") if not isinstance(data.get(k), int | float)]
    if missing:
        raise RecordingError("Intrinsics", f"{spec}: missing or non-numeric {', '.join(missing)}")
    if data["fx"] <= 0 or data["fy"] <= 0:
        raise RecordingError("Intrinsics", f"{spec}: fx and fy must be > 0")
    return data


def read_depth_png(path: str) -> np.ndarray:
    """A single-channel 16-bit PNG as (H, W) uint16; RecordingError naming the file."""
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise RecordingError("Frames", f"cannot read {path} as an image")
    if img.ndim != 2 or img.dtype != np.uint16:
        shape = "x".join(map(str, img.shape))
        raise RecordingError("Frames", f"{path} is {img.dtype} {shape}, not a single-channel 16-bit depth PNG")
    return img


def _read_color(path: str) -> np.ndarray:
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise RecordingError("ColorFrames", f"cannot read {path} as an image")
    if img.dtype != np.uint8:
        raise RecordingError("ColorFrames", f"{path} is {img.dtype}, not an 8-bit colour image")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(img)


def _frozen(img: np.ndarray) -> np.ndarray:
    img.setflags(write=False)
    return img


@functools.lru_cache(maxsize=4)
def load_recording(frames: tuple[str, ...], colors: tuple[str, ...] = (), intrinsics: str = "",
                   focal: float = 525.0, units_per_meter: float | None = None) -> Recording:
    """Read and check every frame (cached: the same arguments load once per process).

    Without ``intrinsics``: fx = fy = ``focal``, cx = W/2, cy = H/2. ``units_per_meter``
    overrides the JSON's ``depth_units_per_meter`` (default 1000). Raises RecordingError.
    """
    depth = tuple(_frozen(read_depth_png(p)) for p in frames)
    h, w = depth[0].shape
    for path, img in zip(frames, depth, strict=True):
        if img.shape != (h, w):
            raise RecordingError("Frames", f"{path} is {img.shape[1]}x{img.shape[0]}, {frames[0]} is {w}x{h}: "
                                           "all frames must have one size")
    entry = read_intrinsics(intrinsics) if intrinsics else {}
    units = units_per_meter or float(entry.get("depth_units_per_meter") or 1000.0)
    if units <= 0:
        raise RecordingError("Intrinsics", f"{intrinsics}: depth_units_per_meter must be > 0")
    if entry:
        iw, ih = entry.get("width"), entry.get("height")
        if (iw is not None and iw != w) or (ih is not None and ih != h):
            raise RecordingError("Frames", f"{frames[0]} is {w}x{h} but {intrinsics} is for {iw}x{ih}")
        intr = Intrinsics(float(entry["fx"]), float(entry["fy"]), float(entry["cx"]), float(entry["cy"]),
                          units, iw, ih)
    else:
        intr = Intrinsics(focal, focal, w / 2, h / 2, units)
    if colors and len(colors) != len(frames):
        raise RecordingError("ColorFrames", f"{len(colors)} colour images for {len(frames)} depth frames")
    color = tuple(_frozen(_read_color(p)) for p in colors)
    for path, img in zip(colors, color, strict=True):
        if img.shape[:2] != (h, w):
            raise RecordingError("ColorFrames", f"{path} is {img.shape[1]}x{img.shape[0]}, the depth is {w}x{h}")
    return Recording(tuple(frames), depth, color, intr)


def back_project(depth: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """Valid pixels of an (H, W) uint16 depth image as a flat (3N,) float32 cloud, mm, camera
    frame, row-major pixel order: x = (u - cx) d / fx, y = -(v - cy) d / fy, z = d."""
    v, u = np.nonzero(depth)
    z = depth[v, u].astype(np.float64) * intr.depth_factor
    xyz = np.empty((len(z), 3), np.float32)
    xyz[:, 0] = (u - intr.cx) * z / intr.fx
    xyz[:, 1] = -(v - intr.cy) * z / intr.fy
    xyz[:, 2] = z
    return xyz.reshape(-1)
