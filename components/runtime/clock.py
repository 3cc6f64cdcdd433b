"""The clock a component reads time from (real time live; a simulated clock in lockstep)."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Time source of a component."""

    def now_ns(self) -> int:
        """Wall-clock time, ns since the Unix epoch (message stamps)."""
        ...

    def monotonic(self) -> float:
        """Monotonic seconds (periods, ages, timeouts)."""
        ...


class RealClock:
    """The host's clocks."""

    def now_ns(self) -> int:
        """time.time_ns()."""
        return time.time_ns()

    def monotonic(self) -> float:
        """time.monotonic()."""
        return time.monotonic()
