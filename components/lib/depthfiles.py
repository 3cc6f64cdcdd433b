"""Depth and colour image files and their intrinsics JSON, read and checked (recorded frames for
the replay driver and the offline fuser; ``DepthFileError.key`` names the .conf key or option at fault).

Depth pixels are sensor units, 0 = no data; ``depth_units_per_meter`` of them make a metre
(1000 = mm, 5000 = TUM). An intrinsics JSON has ``fx, fy, cx, cy`` (px) and optionally
``depth_units_per_meter``, ``width``, ``height``, at the top or one entry per frame (``FILE#KEY``).
"""

from __future__ import annotations

import glob
import json
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np


class DepthFileError(ValueError):
    """A frame or intrinsics file that cannot be used; ``key`` is the .conf key (or option) at fault."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def expand(key: str, items: Sequence[str], folder: Path) -> tuple[str, ...]:
    """Paths and glob patterns (relative to ``folder``) -> existing files, each glob sorted."""
    out: list[str] = []
    for item in items:
        path = Path(item).expanduser()
        path = path if path.is_absolute() else folder / path
        if glob.has_magic(item):
            matches = sorted(p for p in glob.glob(str(path)) if Path(p).is_file())
            if not matches:
                raise DepthFileError(key, f"no file matches {path}")
            out += matches
        elif not path.is_file():
            raise DepthFileError(key, f"no such file {path}")
        else:
            out.append(str(path))
    if not out:
        raise DepthFileError(key, "no frames listed")
    return tuple(out)


def read_intrinsics(spec: str) -> dict:
    """The entry of an intrinsics JSON: ``FILE`` (top-level fx, fy, cx, cy) or ``FILE#KEY``."""
    file, _, key = spec.partition("#") if "#" in spec else (spec, "", "")
    try:
        data = json.loads(Path(file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DepthFileError("Intrinsics", f"cannot read {file}: {exc}") from None
    if not isinstance(data, dict):
        raise DepthFileError("Intrinsics", f"{file}: expected a JSON object")
    entries = sorted(k for k, v in data.items() if isinstance(v, dict))
    if key:
        if not isinstance(data.get(key), dict):
            raise DepthFileError("Intrinsics", f"{file} has no entry {key!r} (entries: {', '.join(entries) or 'none'})")
        data = data[key]
    elif "fx" not in data and entries:
        raise DepthFileError("Intrinsics", f"{file} holds one entry per frame ({', '.join(entries)}): "
                                           f"pick one with {file}#KEY")
    missing = [k for k in ("fx", "fy", "cx", "cy") if not isinstance(data.get(k), int | float)]
    if missing:
        raise DepthFileError("Intrinsics", f"{spec}: missing or non-numeric {', '.join(missing)}")
    if data["fx"] <= 0 or data["fy"] <= 0:
        raise DepthFileError("Intrinsics", f"{spec}: fx and fy must be > 0")
    return data


def read_depth_png(path: str) -> np.ndarray:
    """A single-channel 16-bit PNG as (H, W) uint16; DepthFileError naming the file."""
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DepthFileError("Frames", f"cannot read {path} as an image")
    if img.ndim != 2 or img.dtype != np.uint16:
        shape = "x".join(map(str, img.shape))
        raise DepthFileError("Frames", f"{path} is {img.dtype} {shape}, not a single-channel 16-bit depth PNG")
    return img


def read_color(path: str) -> np.ndarray:
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DepthFileError("ColorFrames", f"cannot read {path} as an image")
    if img.dtype != np.uint8:
        raise DepthFileError("ColorFrames", f"{path} is {img.dtype}, not an 8-bit colour image")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(img)
