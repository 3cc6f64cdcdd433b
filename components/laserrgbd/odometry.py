"""Odometry history and planar rigid motions (x, z mm; alpha rad about Y, InnerModel's Ry).

A pose (x, z, alpha) maps base coordinates to odometry coordinates:
``X = cos(a) x + sin(a) z + x0``, ``Z = -sin(a) x + cos(a) z + z0`` (p_parent = Ry(a) p + t).
"""

from __future__ import annotations

import bisect
import math
from collections import deque


def compose(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """The pose a * b (b expressed in a's frame)."""
    ax, az, aa = a
    bx, bz, ba = b
    c, s = math.cos(aa), math.sin(aa)
    return (c * bx + s * bz + ax, -s * bx + c * bz + az, aa + ba)


def inverse(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """The pose p^-1."""
    x, z, a = p
    c, s = math.cos(a), math.sin(a)
    return (-(c * x - s * z), -(s * x + c * z), -a)


def relative(pose_from: tuple[float, float, float], pose_to: tuple[float, float, float]) -> tuple[float, float, float]:
    """The motion (dx, dz, dalpha) mapping base coordinates at ``pose_from`` to base
    coordinates at ``pose_to``: pose_to^-1 * pose_from."""
    return compose(inverse(pose_to), pose_from)


class OdometryBuffer:
    """Recent base poses by time (ns, any one clock), interpolated linearly."""

    def __init__(self, *, horizon_ns: int = 5_000_000_000, maxlen: int = 2000) -> None:
        self._t: deque[int] = deque(maxlen=maxlen)
        self._p: deque[tuple[float, float, float]] = deque(maxlen=maxlen)
        self.horizon_ns = horizon_ns

    def add(self, t_ns: int, pose: tuple[float, float, float]) -> None:
        """Append a pose; out-of-order stamps are ignored."""
        if self._t and t_ns <= self._t[-1]:
            return
        self._t.append(t_ns)
        self._p.append(pose)
        while self._t and self._t[0] < t_ns - self.horizon_ns:
            self._t.popleft()
            self._p.popleft()

    def __len__(self) -> int:
        return len(self._t)

    @property
    def latest(self) -> tuple[float, float, float] | None:
        """The newest pose, or None."""
        return self._p[-1] if self._p else None

    def pose_at(self, t_ns: int) -> tuple[float, float, float] | None:
        """The pose at t_ns, interpolated (clamped to the ends); None if empty."""
        if not self._t:
            return None
        times = list(self._t)
        i = bisect.bisect_left(times, t_ns)
        if i <= 0:
            return self._p[0]
        if i >= len(times):
            return self._p[-1]
        t0, t1 = times[i - 1], times[i]
        w = (t_ns - t0) / (t1 - t0)
        (x0, z0, a0), (x1, z1, a1) = self._p[i - 1], self._p[i]
        da = math.remainder(a1 - a0, 2 * math.pi)
        return (x0 + w * (x1 - x0), z0 + w * (z1 - z0), a0 + w * da)
