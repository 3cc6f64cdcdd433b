"""The real depth frames in ../shared/data/rgbd (see ../shared/README.md), with their intrinsics.

Each folder's ``intrinsics.json`` holds either one set of intrinsics for all its depth images or one entry
per frame name; an entry without ``fx`` (notes only) is skipped. Depth factor = 1000 / depth_units_per_meter
mm per unit (1 for millimetres, 0.2 for TUM's 5000 units/m). The frame list is MANIFEST_depth_stats.tsv.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from helpers import shared


class RealFrame(NamedTuple):
    """name: "folder/stem"; depth: (H, W) uint16 raw units; depth_factor: mm per unit; intrinsics in px."""

    name: str
    depth: np.ndarray
    depth_factor: float
    fx: float
    fy: float
    cx: float
    cy: float


def _intrinsics_for(entries: dict, stem: str) -> dict | None:
    """The intrinsics of the image ``stem``: the folder's own, or the longest entry key naming the stem."""
    if "fx" in entries:
        return entries
    keys = [k for k, v in entries.items() if isinstance(v, dict)
            and (stem == k or stem.startswith(k + "_"))]
    if not keys:
        return None
    entry = entries[max(keys, key=len)]
    return entry if "fx" in entry else None


def iter_real_frames() -> Iterator[RealFrame]:
    """Every depth image with usable intrinsics; skips the calling test if ../shared is absent."""
    root = shared("data", "rgbd")
    manifest = (root / "MANIFEST_depth_stats.tsv").read_text().splitlines()[1:]
    for line in manifest:
        rel = Path(line.split("\t")[0])
        folder = root / rel.parts[0]
        entry = _intrinsics_for(json.loads((folder / "intrinsics.json").read_text()), rel.stem)
        if entry is None:
            continue
        depth = cv2.imread(str(root / rel), cv2.IMREAD_UNCHANGED)
        assert depth is not None and depth.dtype == np.uint16 and depth.ndim == 2, f"bad depth image {rel}"
        name = f"{rel.parts[0]}/{rel.with_suffix('').name}" if len(rel.parts) == 2 else str(rel.with_suffix(""))
        yield RealFrame(name, depth, 1000.0 / float(entry["depth_units_per_meter"]),
                        float(entry["fx"]), float(entry["fy"]), float(entry["cx"]), float(entry["cy"]))


def real_frame(name: str) -> RealFrame:
    """The frame called ``name`` (e.g. "pcl_single_frames/five_people_depth")."""
    for frame in iter_real_frames():
        if frame.name == name:
            return frame
    raise KeyError(name)
