"""Moving obstacles, told from consecutive scans, so the robot yields to people (pure; no clock):
the safety rule (``safety.py``) assumes the world stands still while the robot stops, and a person
walking at 1.2 m/s covers a metre in the time a robot takes to notice and brake.

Frames and units: base and odometry frames, mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, to_base, to_parent

from .geometry import FREE, HIT, ScanView


@dataclass(frozen=True, kw_only=True)
class YieldParams:
    """still_mm: a point nearer than the previous scan saw by less is static; yield_mm ahead (within
    front rad), close_mm anywhere (from the footprint's edge); window_mm: farther hits are not compared."""

    still_mm: float = 80.0
    yield_mm: float = 900.0
    close_mm: float = 400.0
    front: float = 1.2
    window_mm: float = 2500.0


class MovingObstacles:
    """Remembers the previous scan (and its pose) and tells which of the current hits came in.

    Each scan's hit points are seen from where the previous scan was taken (the robot's own motion
    taken out by the odometry); a point that lies more than ``still_mm`` nearer than what the previous
    scan saw in that direction (free floor, or an obstacle farther) has come in: it moved. A static
    surface is where it was (even at a grazing angle, where its points shift along it), what moved away
    uncovers what stood behind (not a mover), and what the previous scan did not see (unknown) tells
    nothing. When a moved point lies within ``yield_mm`` of the footprint's edge ahead of the robot
    (within ``front`` rad of its heading), or within ``close_mm`` anywhere, the robot yields: it stops
    and waits (a person walking into a stopped robot is not its fault).
    """

    def __init__(self, params: YieldParams = YieldParams()) -> None:
        self.p = params
        self.previous: tuple[Pose, ScanView] | None = None  # the previous scan and its pose

    def reset(self) -> None:
        """Forget the previous scan."""
        self.previous = None

    def update(self, view: ScanView, pose: Pose, footprint: Footprint) -> tuple[bool, float]:
        """Learn this scan (taken at ``pose``); whether to yield, and the nearest moving point's distance
        from the footprint's edge (mm; inf: none)."""
        hit = (view.state == HIT) & (view.dist < self.p.window_mm)
        a, d = view.angle[hit], view.dist[hit]
        before, self.previous = self.previous, (pose, view)
        if before is None or not hit.any():
            return False, math.inf
        ox, oz = to_parent(pose, d * np.sin(a), d * np.cos(a))
        prev_pose, prev = before
        px, pz = to_base(prev_pose, ox, oz)  # this scan's hits seen from where the previous scan was taken
        r = np.hypot(px, pz)
        lo, hi, inside = prev.beams_at(np.arctan2(px, pz))
        # the previous scan saw free space, or an obstacle farther, where a point is now: it came in
        seen_before = np.minimum(np.where(np.isin(prev.state[lo], (HIT, FREE)), prev.dist[lo], -np.inf),
                                 np.where(np.isin(prev.state[hi], (HIT, FREE)), prev.dist[hi], -np.inf))
        moved = inside & (r < seen_before - self.p.still_mm)
        if not moved.any():
            return False, math.inf
        gap = d[moved] - footprint.edge_distance(a[moved])
        ahead = np.abs(a[moved]) <= self.p.front
        nearest = float(gap.min())
        return bool(((gap < self.p.yield_mm) & ahead).any() or (gap < self.p.close_mm).any()), nearest
