"""A history of base poses by time, interpolated: where the base was when a frame was captured
(poses as ``pose.py``: x, z mm and alpha rad in the odometry frame)."""

from __future__ import annotations

import bisect
import math
from collections import deque

from .pose import Pose


class OdometryBuffer:
    """Recent base poses by time (ns, any one clock), interpolated linearly."""

    def __init__(self, *, horizon_ns: int = 5_000_000_000, maxlen: int = 2000) -> None:
        self._t: deque[int] = deque(maxlen=maxlen)
        self._p: deque[Pose] = deque(maxlen=maxlen)
        self.horizon_ns = horizon_ns

    def add(self, t_ns: int, pose: Pose) -> None:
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

    def latest(self) -> tuple[int, Pose] | None:
        """The newest (t_ns, pose); None if empty."""
        return (self._t[-1], self._p[-1]) if self._t else None

    def clear(self) -> None:
        """Forget every pose (the odometry restarted)."""
        self._t.clear()
        self._p.clear()

    def pose_at(self, t_ns: int) -> Pose | None:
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
