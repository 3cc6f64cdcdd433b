"""Event counters with rates: what a component received, dropped (and why) and published."""

from __future__ import annotations

import threading
import time
from collections import defaultdict, deque


class Stats:
    """Thread-safe named counters; ``rate(name)`` is events/s over the last ``window_s``."""

    def __init__(self, *, window_s: float = 5.0) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = defaultdict(int)
        self._recent: dict[str, deque[float]] = defaultdict(deque)
        self._window = window_s
        self._gauges: dict[str, float] = {}

    def gauge(self, name: str, value: float) -> None:
        """Set a current value (e.g. 'camera/rgbd1/age_ms')."""
        with self._lock:
            self._gauges[name] = float(value)

    def gauges(self) -> dict[str, float]:
        """Every gauge, by name."""
        with self._lock:
            return dict(sorted(self._gauges.items()))

    def count(self, name: str, n: int = 1) -> None:
        """Add ``n`` events to counter ``name`` (e.g. 'received/rgbd1/CameraRGBDSimple/pushDepth')."""
        now = time.monotonic()
        with self._lock:
            self._counts[name] += n
            recent = self._recent[name]
            recent.append(now)
            while recent and recent[0] < now - self._window:
                recent.popleft()
            if len(recent) > 10000:  # bounded memory at any rate
                recent.popleft()

    def get(self, name: str) -> int:
        """Events counted under ``name`` since start."""
        with self._lock:
            return self._counts.get(name, 0)

    def snapshot(self) -> list[tuple[str, int, float]]:
        """(name, count, rate/s) of every counter, sorted by name."""
        now = time.monotonic()
        with self._lock:
            out = []
            for name in sorted(self._counts):
                recent = self._recent[name]
                while recent and recent[0] < now - self._window:
                    recent.popleft()
                span = min(self._window, max(now - recent[0], 1e-3)) if len(recent) > 1 else self._window
                out.append((name, self._counts[name], len(recent) / span if recent else 0.0))
            return out
