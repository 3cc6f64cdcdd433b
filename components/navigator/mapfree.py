"""What the local map says is free around the robot, for the safety rule (``MapView``): laserrgbd's columns, each
free only while its "free for N ms" lasts past the moment the check is for, with the scan's obstacles laid over them
(the scan is newer than the map), asked in the base frame now.

The robot places itself in the map by the map's own raw pose (``LocalMapSnapshot.pose``, where it stood when the map
was stated) moved by the odometry's motion since (``pose_in_map``), whatever pose it steers by: a localiser's
correction of the steering pose never shifts the map under the robot.

Frames and units: the base frame now (x right, z forward, mm) for every question; the map's frame is the raw
odometry frame at the map's time (cell (jz, ix) covers x in [origin x + ix res, ...), z likewise).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, compose, relative, to_parent
from rclaser.components.lib.robot import LocalMapSnapshot
from rclaser.interfaces.messages.localmap import FREE, HOLE, UNKNOWN

#: freeFor's "as long as anyone can tell"
FOREVER_MS = 65535


class PoseHistory:
    """The steering poses of the last ``keep_s`` s (the robot's clock), to find how the robot moved since a map was
    stated."""

    def __init__(self, *, keep_s: float = 3.0) -> None:
        self.keep_s = keep_s
        self.items: deque[tuple[float, Pose]] = deque()

    def add(self, t_s: float, pose: Pose) -> None:
        """The pose at t_s (s); older entries beyond keep_s dropped."""
        if self.items and t_s <= self.items[-1][0]:  # the same odometry again (or out of order): nothing new
            return
        self.items.append((t_s, pose))
        while len(self.items) > 2 and self.items[1][0] < t_s - self.keep_s:
            self.items.popleft()

    def at(self, t_s: float) -> Pose | None:
        """The newest pose at or before t_s (the oldest kept when t_s is older; None: none)."""
        if not self.items:
            return None
        best = self.items[0][1]
        for t, p in self.items:
            if t > t_s:
                break
            best = p
        return best


def pose_in_map(snap: LocalMapSnapshot, *, then: Pose, now: Pose) -> Pose:
    """The robot's pose now in the map's frame: the map's own pose moved by the steering frame's motion from ``then``
    (the steering pose when the map was stated) to ``now``."""
    return compose(snap.pose, relative(now, then))


class MapView:
    """Free space by a local map, asked in the base frame now (``known_free``, as ``ScanView``'s).

    ``snap``: the map; ``pose``: the robot now in the map's frame (``pose_in_map``); ``until_ms``: the check is for
    that long after the map was stated (a column is free only if its freeFor lasts beyond it); ``unknown_free``:
    unknown columns count as free (``UnknownSpace = free``; occupied and holes never do); ``obstacles``: (x, z)
    base-frame points (mm) of the scan's obstacles, whose cells are taken as not free whatever the map says."""

    def __init__(self, snap: LocalMapSnapshot, *, pose: Pose, until_ms: float, unknown_free: bool = False,
                 obstacles: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.snap, self.pose, self.res = snap, pose, float(snap.resolution)
        ff = snap.free_for_ms
        ok = (snap.state == FREE) & ((ff >= FOREVER_MS) | (ff > until_ms))
        if unknown_free:
            ok |= snap.state == UNKNOWN
        self.h, self.w = ok.shape
        self._hits: tuple[np.ndarray, np.ndarray] = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        if obstacles is not None and len(obstacles[0]):
            jz, ix, inside = self.cells(*obstacles)
            self._hits = (jz[inside], ix[inside])  # the scan's hit cells, named by ``what_at`` only when asked
            ok[self._hits] = False
        self.ok = ok

    def what_at(self, x: np.ndarray, z: np.ndarray) -> list[str]:
        """Why each base-frame point (x, z mm; (K,) each) is not free, in words: "a hit of the scan", "an occupied
        column", "a hole", "unknown space", "space a mover may reach" (free, but not for long enough), "outside
        the local map"; "free" where it is."""
        jz, ix, inside = self.cells(x, z)
        state = self.snap.state[jz, ix]
        hit = np.zeros_like(self.ok)
        hit[self._hits] = True
        return np.select([~inside, hit[jz, ix], self.ok[jz, ix], state == FREE, state == UNKNOWN,
                          state == HOLE],
                         ["outside the local map", "a hit of the scan", "free", "space a mover may reach",
                          "unknown space", "a hole"], "an occupied column").tolist()

    def cells(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Base-frame points (mm) as map cells: (jz, ix, inside the map), (K,) each."""
        mx, mz = to_parent(self.pose, np.asarray(x, np.float64), np.asarray(z, np.float64))
        ix = np.floor((mx - self.snap.origin[0]) / self.res).astype(np.int64)
        jz = np.floor((mz - self.snap.origin[1]) / self.res).astype(np.int64)
        inside = (ix >= 0) & (ix < self.w) & (jz >= 0) & (jz < self.h)
        return np.where(inside, jz, 0), np.where(inside, ix, 0), inside

    def known_free(self, x: np.ndarray, z: np.ndarray, footprint: Footprint | None = None, *,
                   margin: float = 0.0) -> np.ndarray:
        """(K,) bool: base-frame points (x, z) mm whose column is free (outside the map: not), or inside
        ``footprint`` grown by ``margin`` (where the robot stands)."""
        jz, ix, inside = self.cells(x, z)
        ok = inside & self.ok[jz, ix]
        if footprint is not None:
            ok |= footprint.contains(np.asarray(x, np.float64), np.asarray(z, np.float64), margin=margin)
        return ok


def check_horizon_ms(snap: LocalMapSnapshot, *, now_s: float, latency_s: float, max_adv: float,
                     deceleration: float) -> float:
    """How long after the map was stated the safety rule's check is for, ms: the map's age, the latency and the
    time to stop from ``max_adv`` mm/s (the fastest the robot can be going by the next cycle) at ``deceleration``
    mm/s^2 (a column must stay free until the robot could have stopped in it)."""
    return 1000.0 * (max(0.0, now_s - snap.t_s) + latency_s + max_adv / max(deceleration, 1.0))

