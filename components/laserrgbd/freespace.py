"""Free space seen recently, so a blind zone the cameras saw before is known (in the spirit of STVL's
decaying voxels, in 2D). Pure: times and poses come in as arguments.

A rolling square grid of ``cell`` mm cells in the odometry frame (x, z mm), recentred around the
robot as it moves. Each cell keeps the time its floor was last seen free and the time an obstacle
was last seen in it. A cell is free while it was seen free within ``keep_ns`` and no obstacle was
seen in it since; cells assumed free at start-up (``assume_free``) stay free until an obstacle is
seen in them. An obstacle's mark stays until the cell is seen free again (a mark that expired would
turn an assumed cell free again under a low box the robot stands beside, seen once from afar).
Only what a scan observed is learnt (a beam's interval from its near limit to its free extent, or
to just before its hit), never what the grid itself filled in.
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.jit import jit_cached
from rclaser.components.lib.pose import Pose

#: the free cells read by free_reach are recomputed (expiry applied) at least this often, ns
REFRESH_NS = 100_000_000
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
        self.known = np.zeros((self.n, self.n), bool)  # free as of the last refresh()
        self.refreshed_ns: int | None = None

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
        self.refreshed_ns = None

    def _samples(self, pose: Pose, angle: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells of base-frame polar samples at ``pose``: beams angle (M,) rad, ranges r (M, K) or (K,) mm.
        The trigonometry is per beam; per sample only a multiply-add (float32)."""
        heading = np.asarray(angle, np.float64) + pose[2]  # a beam's direction in the odometry frame
        ux = (np.sin(heading) / self.cell).astype(np.float32)[:, None]
        uz = (np.cos(heading) / self.cell).astype(np.float32)[:, None]
        r = np.asarray(r, np.float32)
        gi = np.floor(np.float32((pose[0] - self.x0) / self.cell) + ux * r).astype(np.int32)
        gj = np.floor(np.float32((pose[1] - self.z0) / self.cell) + uz * r).astype(np.int32)
        inside = (gi >= 0) & (gi < self.n) & (gj >= 0) & (gj < self.n)
        return np.where(inside, gi, 0), np.where(inside, gj, 0), inside

    def assume_free(self, pose: Pose, radius: float) -> None:
        """Take the disc of ``radius`` mm around ``pose`` as free until an obstacle is seen in it."""
        self._follow(pose)
        centres = (np.arange(self.n) + 0.5) * self.cell
        x, z = self.x0 + centres[:, None], self.z0 + centres[None, :]
        self.free_ns[(x - pose[0]) ** 2 + (z - pose[1]) ** 2 <= radius * radius] = ASSUMED
        self.refreshed_ns = None

    def forget_observed(self) -> int:
        """Forget the floor seen free (learnt from scans whose geometry or camera poses are no longer the
        ones in use); cells assumed free at start-up and obstacle marks stay. Returns how many cells held a
        sighting of free floor."""
        seen = (self.free_ns != NEVER) & (self.free_ns != ASSUMED)
        self.free_ns[seen] = NEVER
        self.refreshed_ns = None
        return int(seen.sum())

    def observe(self, *, now_ns: int, pose: Pose, angle: np.ndarray, near: np.ndarray, free_to: np.ndarray,
                hit: np.ndarray) -> None:
        """Learn one scan: per beam (angle (N,) rad) the floor seen free from ``near`` to ``free_to`` mm
        (free_to <= near: nothing), and an obstacle at ``hit`` mm (inf: none)."""
        self._follow(pose)
        heading = np.asarray(angle, np.float64) + pose[2]
        _mark(self.free_ns, (pose[0] - self.x0) / self.cell, (pose[1] - self.z0) / self.cell,
              np.sin(heading) / self.cell, np.cos(heading) / self.cell, np.asarray(near, np.float64),
              np.asarray(free_to, np.float64), self.cell / 2, now_ns)
        seen = np.isfinite(hit)
        if seen.any():
            i, j, inside = self._samples(pose, angle[seen], (hit[seen] + self.cell / 4)[:, None])  # inside the surface
            self.hit_ns[i[inside], j[inside]] = now_ns
        self.refresh(now_ns)

    def refresh(self, now_ns: int) -> None:
        """Which cells are free now (what ``free_reach`` reads: expiry is applied at each refresh)."""
        self.known = self._free(self.free_ns, self.hit_ns, now_ns)
        self.refreshed_ns = now_ns

    def free_reach(self, *, now_ns: int, pose: Pose, angle: np.ndarray, start: float,
                   end: np.ndarray) -> np.ndarray:
        """Per beam (angle (M,) rad), how far (mm) the floor is known free from ``start`` outwards, up to
        ``end`` (M,): ``start`` when the first cell is not known free. Reads the cells as of the last
        ``refresh`` (at most REFRESH_NS old: refreshed here otherwise), two samples per cell, marching
        each beam outwards until its first cell not known free (a compiled loop)."""
        if not len(angle):
            return np.zeros(0)
        if self.refreshed_ns is None or now_ns - self.refreshed_ns >= REFRESH_NS:
            self.refresh(now_ns)
        heading = np.asarray(angle, np.float64) + pose[2]
        return _march(self.known, (pose[0] - self.x0) / self.cell, (pose[1] - self.z0) / self.cell,
                      np.sin(heading) / self.cell, np.cos(heading) / self.cell, float(start),
                      np.asarray(end, np.float64), self.cell / 2)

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


@jit_cached
def _march(known: np.ndarray, gx: float, gz: float, ux: np.ndarray, uz: np.ndarray, start: float,
           end: np.ndarray, step: float) -> np.ndarray:
    """For each beam, the range (mm) of the last sample, from ``start`` in ``step`` mm, whose cell is known
    free before the first that is not (or ``end``); ``start`` if the first is not. Grid coordinates: the
    robot at cell (gx, gz) (fractional), the beam along (ux, uz) cells per mm."""
    n = known.shape[0]
    out = np.empty(end.shape[0])
    for b in range(end.shape[0]):
        reach = start
        r = start
        while r <= end[b]:
            i = int(math.floor(gx + ux[b] * r))
            j = int(math.floor(gz + uz[b] * r))
            if i < 0 or i >= n or j < 0 or j >= n or not known[i, j]:
                break
            reach = r
            r += step
        out[b] = min(reach, end[b])
    return out


@jit_cached
def _mark(cells: np.ndarray, gx: float, gz: float, ux: np.ndarray, uz: np.ndarray, start: np.ndarray,
          end: np.ndarray, step: float, value: int) -> None:
    """Set every cell a beam passes from start[b] to end[b] mm (in ``step`` mm samples) to ``value``; the robot
    at cell (gx, gz), each beam along (ux, uz) cells per mm; samples outside the grid are skipped."""
    n = cells.shape[0]
    for b in range(start.shape[0]):
        r = start[b]
        while r <= end[b]:
            i = int(math.floor(gx + ux[b] * r))
            j = int(math.floor(gz + uz[b] * r))
            if 0 <= i < n and 0 <= j < n:
                cells[i, j] = value
            r += step
