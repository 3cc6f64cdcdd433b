"""Free space seen recently, so a blind zone the cameras saw before is known (in the spirit of STVL's
decaying voxels, in 2D). Pure: times and poses come in as arguments.

A rolling square grid of ``cell`` mm cells in the odometry frame (x, z mm), recentred around the
robot as it moves. Each cell keeps the time its floor was last seen free and the time an obstacle
was last seen in it. A cell is free while it was seen free within ``keep_ns`` and no obstacle was
seen in it since; cells assumed free at start-up (``assume_free``) stay free until an obstacle is
seen in them. Only what a scan observed is learnt (a beam's interval from its near limit to its
free extent, or to just before its hit), never what the grid itself filled in.
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.pose import Pose, to_parent

#: a cell assumed free (at start-up): free until an obstacle is seen in it
ASSUMED = np.iinfo(np.int64).max
NEVER = np.iinfo(np.int64).min


class FreeSpaceGrid:
    """Recently observed free floor around the robot (see the module docstring)."""

    def __init__(self, *, keep_ms: int, cell: float = 50.0, size: float = 12000.0) -> None:
        self.keep_ns, self.cell = int(keep_ms) * 1_000_000, float(cell)
        self.n = int(math.ceil(size / cell))
        self.free_ns = np.full((self.n, self.n), NEVER, np.int64)
        self.hit_ns = np.full((self.n, self.n), NEVER, np.int64)
        self.x0 = self.z0 = -self.n * self.cell / 2  # odometry coordinates of cell (0, 0)'s corner

    def _follow(self, pose: Pose) -> None:
        """Recentre the window (by whole cells) when the robot leaves its central half."""
        half = self.n * self.cell / 2
        cx, cz = self.x0 + half, self.z0 + half
        x, z = pose[0], pose[1]
        if abs(x - cx) < half / 2 and abs(z - cz) < half / 2:
            return
        dx, dz = int(round((x - cx) / self.cell)), int(round((z - cz) / self.cell))
        for arr, fill in ((self.free_ns, NEVER), (self.hit_ns, NEVER)):
            shifted = np.full_like(arr, fill)
            src = arr[max(dx, 0): self.n + min(dx, 0), max(dz, 0): self.n + min(dz, 0)]
            shifted[max(-dx, 0): max(-dx, 0) + src.shape[0], max(-dz, 0): max(-dz, 0) + src.shape[1]] = src
            arr[...] = shifted
        self.x0 += dx * self.cell
        self.z0 += dz * self.cell

    def _cells(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell indices (i, j) of odometry points and whether each lies in the window."""
        i = np.floor((x - self.x0) / self.cell).astype(np.int64)
        j = np.floor((z - self.z0) / self.cell).astype(np.int64)
        inside = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        return np.where(inside, i, 0), np.where(inside, j, 0), inside

    def _samples(self, pose: Pose, angle: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells of base-frame polar samples (angle, r) (any shape) at ``pose``."""
        bx, bz = r * np.sin(angle), r * np.cos(angle)
        return self._cells(*to_parent(pose, bx, bz))

    def assume_free(self, pose: Pose, radius: float) -> None:
        """Take the disc of ``radius`` mm around ``pose`` as free until an obstacle is seen in it."""
        self._follow(pose)
        centres = (np.arange(self.n) + 0.5) * self.cell
        x, z = self.x0 + centres[:, None], self.z0 + centres[None, :]
        self.free_ns[(x - pose[0]) ** 2 + (z - pose[1]) ** 2 <= radius * radius] = ASSUMED

    def observe(self, *, now_ns: int, pose: Pose, angle: np.ndarray, near: np.ndarray, free_to: np.ndarray,
                hit: np.ndarray) -> None:
        """Learn one scan: per beam (angle (N,) rad) the floor seen free from ``near`` to ``free_to`` mm
        (free_to <= near: nothing), and an obstacle at ``hit`` mm (inf: none)."""
        self._follow(pose)
        step = self.cell / 2
        span = np.maximum(free_to - near, 0.0)
        k = int(np.ceil(span.max(initial=0.0) / step)) + 1
        t = np.arange(k) * step
        r = near[:, None] + t[None, :]
        ok = r <= free_to[:, None]
        i, j, inside = self._samples(pose, np.broadcast_to(angle[:, None], r.shape), r)
        m = ok & inside
        self.free_ns[i[m], j[m]] = now_ns  # seen now: an assumption becomes an observation
        seen = np.isfinite(hit)
        if seen.any():
            i, j, inside = self._samples(pose, angle[seen], hit[seen] + self.cell / 4)  # just inside the surface
            self.hit_ns[i[inside], j[inside]] = now_ns

    def free_reach(self, *, now_ns: int, pose: Pose, angle: np.ndarray, start: float,
                   end: np.ndarray) -> np.ndarray:
        """Per beam (angle (M,) rad), how far (mm) the floor is known free from ``start`` outwards, up to
        ``end`` (M,): ``start`` when the first cell is not known free."""
        if not len(angle):
            return np.zeros(0)
        step = self.cell / 2
        k = int(np.ceil(max(float(end.max()) - start, 0.0) / step)) + 1
        r = start + np.arange(k)[None, :] * step + np.zeros((len(angle), 1))
        i, j, inside = self._samples(pose, np.broadcast_to(angle[:, None], r.shape), r)
        free = inside & self._free(self.free_ns[i, j], self.hit_ns[i, j], now_ns)
        free |= r > end[:, None]  # past the end: not asked
        blocked = ~free
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), k)
        reach = start + np.maximum(first - 1, 0) * step
        return np.where(first == 0, start, np.minimum(reach, end))

    def _free(self, free_t: np.ndarray, hit_t: np.ndarray, now_ns: int) -> np.ndarray:
        """Cells known free now: assumed, or seen free within keep_ns; and no obstacle seen since (in an
        assumed cell: ever)."""
        assumed = free_t == ASSUMED
        recent = assumed | ((free_t != NEVER) & (free_t >= now_ns - self.keep_ns))
        blocked = (hit_t != NEVER) & (assumed | (hit_t >= free_t))
        return recent & ~blocked

    def free_cells(self, now_ns: int) -> int:
        """How many cells are known free now (a gauge)."""
        return int(self._free(self.free_ns, self.hit_ns, now_ns).sum())
