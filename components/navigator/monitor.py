"""The collision monitor beside the safety rule, as nav2's collision_monitor (pure; no clock): a stop zone and a
slow-down zone around the footprint, checked against the **current hits only** -- the scan's HIT beams, what a
sensor's latest frame within MaxFrameAge sees now; never remembered beams, never the local map -- so a fault in
the map cannot drive the robot into what the cameras see now.

- **Stop zone**: the footprint grown by ``stop_mm`` (at most SafetyDistance). A hit inside it, on the side the robot
  moves towards (ahead, or behind when backing up), stops it; a turn in place is refused when the footprint turned
  over ``turn_rad`` grown the same would take in a hit.
- **Slow-down zone**: the footprint grown by ``slow_mm``; a hit inside it ahead caps the advance at ``slow_adv``.

Frames and units: the base frame (x right, z forward, mm); beams in RoboComp's laser convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.footprint import Footprint

from .geometry import HIT, ScanView


@dataclass(frozen=True, kw_only=True)
class MonitorParams:
    """stop_mm, slow_mm: the zones' growth beyond the footprint, mm (0: that zone off); slow_adv mm/s: the advance
    allowed with a hit in the slow zone; turn_rad: the rotation a turn in place is checked over."""

    stop_mm: float = 60.0
    slow_mm: float = 300.0
    slow_adv: float = 150.0
    turn_rad: float = 0.3


@dataclass(frozen=True)
class Verdict:
    """adv mm/s and rot rad/s the monitor lets through, and which zone acted ("", "stop", "slow")."""

    adv: float
    rot: float
    zone: str


def current_hits(view: ScanView) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) mm of the scan's HIT beams (what is seen now), base frame."""
    hit = view.state == HIT
    a, d = view.angle[hit], view.dist[hit]
    return d * np.sin(a), d * np.cos(a)


def _ahead(x: np.ndarray, z: np.ndarray, footprint: Footprint, adv: float, rot: float) -> np.ndarray:
    """The hits on the side the robot moves towards: in front of its centre line when advancing (the arc bends
    that half towards the turn), behind it when backing up."""
    if adv < 0:
        return z < 0
    if adv == 0:
        return np.zeros(x.shape, bool)
    k = rot / adv  # curvature 1/mm
    return z + k * x * footprint.front > 0 if abs(k) > 1e-9 else z > 0


def monitor(view: ScanView, footprint: Footprint, adv: float, rot: float, *,
            params: MonitorParams = MonitorParams()) -> Verdict:
    """The command (adv mm/s, rot rad/s) as the monitor lets it through, against the scan's current hits."""
    x, z = current_hits(view)
    if x.size == 0:
        return Verdict(adv, rot, "")
    if adv != 0 and params.stop_mm > 0:
        inside = footprint.contains(x, z, margin=params.stop_mm) & _ahead(x, z, footprint, adv, rot)
        if inside.any():
            return Verdict(0.0, 0.0, "stop")
    if adv == 0 and rot != 0 and params.stop_mm > 0:
        phi = math.copysign(params.turn_rad, rot)
        for f in np.linspace(phi / 3, phi, 3):
            c, s = math.cos(f), math.sin(f)
            lx, lz = c * x - s * z, s * x + c * z  # the hits in the turned footprint's frame
            if footprint.contains(lx, lz, margin=params.stop_mm).any():
                return Verdict(0.0, 0.0, "stop")
    if adv > params.slow_adv and params.slow_mm > 0:
        inside = footprint.contains(x, z, margin=params.slow_mm) & _ahead(x, z, footprint, adv, rot)
        if inside.any():
            scale = params.slow_adv / adv
            return Verdict(params.slow_adv, rot * scale, "slow")
    return Verdict(adv, rot, "")
