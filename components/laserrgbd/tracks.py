"""Obstacles seen to move: clusters of occupied cells tracked from tick to tick in the local map. A cluster is seen
to move when its centre has moved more than MIN_MOVE_CELLS cells at more than MIN_SPEED over at least MIN_FRAMES
ticks, steadily (not back and forth), into cells seen free before (a wall coming into view grows into the unknown);
clusters larger than a person (a wall), smaller than a few cells (noise), and clusters whose size jumps between
ticks never are. Pure: times and the grid's origin come in as arguments.

Frames and units: the raw odometry frame (mm), times s, speeds mm/s; the grid's cells (jz, ix) ``resolution`` mm.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np

#: seen to move: more than this many cells ...
MIN_MOVE_CELLS = 2.0
#: ... at more than this speed, mm/s ...
MIN_SPEED = 150.0
#: ... over at least this many ticks (within WINDOW_S)
MIN_FRAMES = 3
WINDOW_S = 1.0
#: a cluster wider than this (radius, mm) is not a thing that walks (a wall)
MAX_RADIUS = 600.0
#: a cluster whose area changes by more than this factor between ticks is a different view, not a motion
AREA_JUMP = 2.0
#: a cluster smaller than this (cells) is not followed: a fleck of noise
MIN_AREA = 4
#: seen to move only once its clusters have entered at least this many cells seen free before (a walker enters free
#: space; a wall coming into view at a grazing angle grows into space that was unknown)
MIN_ENTERED = 4
#: a track not matched for this long is dropped, s
LOST_S = 0.5
#: fastest thing tracked, mm/s (the association's gate)
MAX_SPEED = 3000.0


@dataclass
class Track:
    """One cluster followed from tick to tick: its history of (t s, x mm, z mm, area cells, cells it entered that
    were seen free the tick before)."""

    id: int
    history: deque = field(default_factory=lambda: deque(maxlen=64))
    moving: bool = False
    has_moved: bool = False  #: seen to move at some tick (a person who stopped is still one)
    velocity: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0

    @property
    def centre(self) -> tuple[float, float]:
        """The newest centre (x, z) mm."""
        return self.history[-1][1], self.history[-1][2]

    def judge(self, *, cell: float) -> None:
        """Seen to move? Over the ticks of the last WINDOW_S: net displacement > MIN_MOVE_CELLS cells at more than
        MIN_SPEED, in at least MIN_FRAMES ticks, and steady (the net displacement at least half the path)."""
        t_end = self.history[-1][0]
        recent = [h for h in self.history if t_end - h[0] <= WINDOW_S]
        self.moving = False
        if len(recent) < MIN_FRAMES or sum(h[4] for h in recent[1:]) < MIN_ENTERED:
            return
        t0, x0, z0 = recent[0][:3]
        t1, x1, z1 = recent[-1][:3]
        dt = t1 - t0
        net = math.hypot(x1 - x0, z1 - z0)
        path = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(recent))
        if dt <= 0:
            return
        speed = net / dt
        self.moving = net > MIN_MOVE_CELLS * cell and speed > MIN_SPEED and net >= 0.5 * path
        self.has_moved |= self.moving
        self.velocity = ((x1 - x0) / dt, (z1 - z0) / dt) if self.moving else (0.0, 0.0)


@dataclass(frozen=True)
class MovingObstacle:
    """An obstacle seen to move: centre (x, z) mm, velocity (vx, vz) mm/s, radius mm (odometry frame)."""

    x: float
    z: float
    vx: float
    vz: float
    radius: float


class MovingObstacles:
    """The tracks of the local map's occupied clusters; ``update`` once per tick."""

    def __init__(self, *, resolution: float) -> None:
        self.res = resolution
        self.tracks: list[Track] = []
        self._ids = itertools.count(1)
        self._last_s = -math.inf

    def clear(self) -> None:
        """Forget every track."""
        self.tracks = []

    def update(self, occupied: np.ndarray, *, now_s: float, origin: tuple[float, float],
               was_free: np.ndarray | None = None) -> tuple[np.ndarray, set[int]]:
        """Cluster the occupied cells seen now ((n, n) bool; cell (0, 0)'s corner at ``origin`` mm) and follow the
        clusters (``was_free`` (n, n): the cells known free the tick before): (cover, moving) -- cover (n, n) int32
        the id of the track each cell's cluster belongs to (0: none), moving the ids of the tracks seen to move."""
        cover = np.zeros(occupied.shape, np.int32)
        moving: set[int] = set()
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(occupied.astype(np.uint8), connectivity=8)
        res, (x0, z0) = self.res, origin
        clusters = []
        for lab in range(1, count):
            left, top, width, height, area = (int(v) for v in stats[lab])
            radius = 0.5 * math.hypot(width, height) * res
            if radius > MAX_RADIUS or area < MIN_AREA:
                continue
            cx, cz = centroids[lab]
            entered = 0
            if was_free is not None:
                window = labels[top:top + height, left:left + width] == lab
                entered = int((window & was_free[top:top + height, left:left + width]).sum())
            clusters.append((lab, x0 + (cx + 0.5) * res, z0 + (cz + 0.5) * res, area, radius, entered))
        dt = now_s - self._last_s if math.isfinite(self._last_s) else 0.0
        self._last_s = now_s
        gate = MAX_SPEED * max(dt, 0.05) + 3 * res
        free = list(self.tracks)
        matched: list[Track] = []
        for lab, x, z, area, radius, entered in sorted(clusters, key=lambda c: -c[3]):
            best, best_d = None, gate
            for track in free:
                _, tx, tz, tarea, _ = track.history[-1]
                d = math.hypot(x - tx, z - tz)
                if d < best_d and max(area, tarea) <= AREA_JUMP * min(area, tarea):
                    best, best_d = track, d
            if best is None:
                best = Track(next(self._ids))
            else:
                free.remove(best)
            best.history.append((now_s, x, z, area, entered))
            best.radius = radius
            best.judge(cell=res)
            matched.append(best)
            cover[labels == lab] = best.id
            if best.moving:
                moving.add(best.id)
        self.tracks = matched + [t for t in free if now_s - t.history[-1][0] <= LOST_S]
        return cover, moving

    def moving(self) -> list[MovingObstacle]:
        """The obstacles seen to move at the latest tick."""
        return [MovingObstacle(*t.centre, *t.velocity, t.radius) for t in self.tracks
                if t.moving and t.history[-1][0] == self._last_s]

    def mover_ids(self) -> set[int]:
        """The tracks seen at the latest tick that were seen to move at some tick (moving or stopped since)."""
        return {t.id for t in self.tracks if t.has_moved and t.history[-1][0] == self._last_s}
