"""Laser memory (the paper's Fig. 7): recent obstacles fill beams no sensor observes now.

Obstacle points (the hit of each beam of the scans it learns from) are kept in the odometry
frame with their time (this host's clock); each scan they are moved into the current base
frame, those older than ``memory_ms`` are dropped, those whose very place a sensor now
observes free are cleared -- inside its beam's observed interval, from the beam's near limit
to its free extent or to just before its hit -- and the rest give each beam its nearest
remembered obstacle. A point in a blind zone (nearer than its beam's near limit) is never
cleared: that is where a low obstacle stands unseen as the robot closes in.
"""

from __future__ import annotations

import numpy as np

from rclaser.interfaces.messages import BeamState

from .fusion import BeamBinner, ScanSpec, points_partial


class LaserMemory:
    """Remembered obstacle points: (M,) x, z in the odometry frame (mm) and stamps (ns)."""

    def __init__(self, *, spec: ScanSpec, memory_ms: int, max_points: int = 200_000) -> None:
        self.spec, self.memory_ns, self.max_points = spec, int(memory_ms) * 1_000_000, max_points
        self._binner = BeamBinner(spec)
        self.x = np.zeros(0, np.float64)
        self.z = np.zeros(0, np.float64)
        self.t = np.zeros(0, np.int64)

    def __len__(self) -> int:
        return len(self.t)

    def use_spec(self, spec: ScanSpec) -> None:
        """Report into the beams of a new scan geometry (LaserSize, FOV, ranges): the points are kept, in
        the odometry frame, and binned into the new beams from the next scan on."""
        self.spec, self._binner = spec, BeamBinner(spec)

    def clear(self) -> None:
        """Forget every remembered point (what counts as an obstacle changed)."""
        self.x, self.z, self.t = np.zeros(0, np.float64), np.zeros(0, np.float64), np.zeros(0, np.int64)

    def remembered(self, *, now_ns: int, pose: tuple[float, float, float]) -> np.ndarray:
        """(N,) float32 nearest remembered obstacle per beam in the base frame at ``pose``
        (inf = none), after dropping points older than memory_ms."""
        keep = self.t >= now_ns - self.memory_ns
        self.x, self.z, self.t = self.x[keep], self.z[keep], self.t[keep]
        if not len(self.t):
            return np.full(self.spec.laser_size, np.inf, np.float32)
        bx, bz = self._to_base(pose)
        pts = np.stack([bx, np.zeros_like(bx), bz], axis=1)
        return points_partial(pts, spec=self.spec).hit

    def forget_seen(self, *, pose: tuple[float, float, float], dist: np.ndarray, state: np.ndarray,
                    near: np.ndarray) -> None:
        """Forget the points whose very place this scan observed free: inside their beam's observed
        interval (near <= r <= dist for a free beam, near <= r < dist for a hit beyond them)."""
        if not len(self.t):
            return
        bx, bz = self._to_base(pose)
        r = np.hypot(bx, bz)
        idx = self._binner.beam_index(bx.astype(np.float32), bz.astype(np.float32))
        inside = idx < self.spec.laser_size  # N: outside the FOV
        i = np.where(inside, idx, 0)
        observed = inside & (r >= near[i])
        seen_free = observed & (state[i] == BeamState.FREE) & (r <= dist[i])
        seen_hit_beyond = observed & (state[i] == BeamState.HIT) & (r < dist[i] - 1.0)
        keep = ~(seen_free | seen_hit_beyond)
        self.x, self.z, self.t = self.x[keep], self.z[keep], self.t[keep]

    def learn(self, *, now_ns: int, pose: tuple[float, float, float], angle: np.ndarray, dist: np.ndarray,
              state: np.ndarray) -> None:
        """Remember this scan's hits (at most ``max_points``, the newest kept)."""
        hits = state == BeamState.HIT
        if hits.any():
            bx = dist[hits] * np.sin(angle[hits])
            bz = dist[hits] * np.cos(angle[hits])
            x0, z0, a0 = pose
            c, s = np.cos(a0), np.sin(a0)
            self.x = np.concatenate([self.x, c * bx + s * bz + x0])
            self.z = np.concatenate([self.z, -s * bx + c * bz + z0])
            self.t = np.concatenate([self.t, np.full(hits.sum(), now_ns, np.int64)])
        if len(self.t) > self.max_points:
            self.x, self.z, self.t = (v[-self.max_points:] for v in (self.x, self.z, self.t))

    def update(self, *, now_ns: int, pose: tuple[float, float, float], angle: np.ndarray, dist: np.ndarray,
               state: np.ndarray, near: np.ndarray) -> None:
        """Forget what this scan observed free, then learn its hits."""
        self.forget_seen(pose=pose, dist=dist, state=state, near=near)
        self.learn(now_ns=now_ns, pose=pose, angle=angle, dist=dist, state=state)

    def _to_base(self, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        x0, z0, a0 = pose
        c, s = np.cos(a0), np.sin(a0)
        dx, dz = self.x - x0, self.z - z0
        return c * dx - s * dz, s * dx + c * dz
