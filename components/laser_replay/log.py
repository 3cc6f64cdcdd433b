"""Reading recorded 2D laser logs (MRPT JSON lines) into RoboComp's laser convention.

RoboComp's laser angle: 0 = forward, positive towards +X (clockwise seen from above);
beams ascend in angle. MRPT/SICK scans go right to left (counter-clockwise), in metres.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rclaser.interfaces.messages import BeamState


class LaserLogError(ValueError):
    """A log line that is not a scan this reader understands (names file and line)."""


@dataclass(frozen=True)
class LoggedScan:
    """One scan: stamp_s (s since epoch), angle (N,) rad ascending, dist (N,) mm, state (N,)
    uint8 BeamState, max_range mm."""

    stamp_s: float
    angle: np.ndarray
    dist: np.ndarray
    state: np.ndarray
    max_range: float


def scan_from_record(rec: dict) -> LoggedScan:
    """Convert one ``{"type": "scan", ...}`` record (metres, right to left)."""
    ranges = np.asarray(rec["ranges"], np.float64) * 1000.0
    n = len(ranges)
    if n < 2:
        raise ValueError(f"a scan needs at least 2 readings, got {n}")
    valid = np.asarray(rec.get("valid", [True] * n), bool)
    if valid.shape != ranges.shape:
        raise ValueError(f"'valid' has {valid.size} entries for {n} ranges")
    aperture = np.deg2rad(float(rec["aperture_deg"]))
    ccw = np.linspace(-aperture / 2, aperture / 2, n)  # MRPT: first reading at the right
    if rec.get("direction", "Right->Left") == "Right->Left":
        angle = -ccw  # RoboComp: positive towards the right
    else:
        angle = ccw
    order = np.argsort(angle, kind="stable")
    max_range = float(rec["max_range"]) * 1000.0
    state = np.where(ranges >= max_range, BeamState.FREE, BeamState.HIT).astype(np.uint8)
    state[~valid] = BeamState.UNKNOWN
    dist = np.where(state == BeamState.HIT, ranges, max_range)
    return LoggedScan(float(rec["stamp"]), angle[order].astype(np.float32), dist[order].astype(np.float32),
                      state[order], max_range)


def read_laser_log(path: str | Path) -> list[LoggedScan]:
    """Every scan of a ``.scans.jsonl`` file, in order (other record types are skipped)."""
    scans = []
    with open(path, encoding="utf-8") as fh:
        for number, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if rec.get("type") == "scan":
                    scans.append(scan_from_record(rec))
            except (ValueError, KeyError, TypeError) as exc:
                raise LaserLogError(f"{path}:{number}: not a valid scan record: {exc}") from None
    if not scans:
        raise LaserLogError(f"{path}: no scan records")
    return scans
