"""The clock of every stream laserrgbd fuses -- cameras, lasers, point sensors and the odometry -- measured one way:
how far the sender's clock is from this host's (from each message's transport timestamp, never its header), and
whether a message's capture stamp can be true. No I/O here.

Times: ``Arrival.wall_ns`` and ``sent_ns`` are ns since the Unix epoch (this host's clock, the sender's);
``monotonic_s`` this host's monotonic seconds.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from rclaser.components.lib.frame_checks import FrameRejected
from rclaser.components.runtime import Arrival

#: a stream whose clock is within this of this host's is on "one clock": its messages are motion-compensated
SAME_CLOCK_NS = 10_000_000
#: a capture stamp (in this host's clock) later than its arrival plus this cannot be true: dropped
FUTURE_NS = 100_000_000
#: a capture stamp (in this host's clock) older than this at arrival is not a live stream: dropped
MAX_DELAY_NS = 2_000_000_000
#: the clock offset of a stream is the lowest (arrival - sent) over this many of its latest messages
OFFSET_WINDOW = 32
#: ... and not before this many seconds of a stream (a receiver's start-up stall, its JIT compiling, delays every
#: message of a window and looks like an offset)
SETTLE_S = 3.0


@dataclass
class StreamClock:
    """One stream's clock against this host's.

    offset_ns: how far the sender's clock is ahead of this host's, the lowest (arrival - sent) over the latest
    OFFSET_WINDOW messages (the fastest message bounds it best); None until a message with a transport timestamp
    came (or set by hand)."""

    offset_ns: int | None = None
    _deltas: deque = field(default_factory=lambda: deque(maxlen=OFFSET_WINDOW))
    _seen: int = 0
    _first_s: float | None = None
    _last_s: float = 0.0

    def observe(self, arrival: Arrival) -> None:
        """One more message of the stream: the offset follows its transport timestamp (if it has one)."""
        self._seen += 1
        self._first_s = arrival.monotonic_s if self._first_s is None else self._first_s
        self._last_s = arrival.monotonic_s
        if arrival.sent_ns is not None:
            self._deltas.append(arrival.wall_ns - arrival.sent_ns)
            self.offset_ns = -min(self._deltas)

    @property
    def settled(self) -> bool:
        """Measured over a full window: OFFSET_WINDOW messages over SETTLE_S s at least (or found unmeasurable:
        messages without a timestamp), or the offset set by hand. Before that a large offset may be a start-up
        backlog, and is not reported."""
        full = self._seen >= OFFSET_WINDOW and self._first_s is not None and self._last_s - self._first_s >= SETTLE_S
        return full or (self.offset_ns is not None and not self._deltas)

    @property
    def same_clock(self) -> bool:
        """Is the offset measured within SAME_CLOCK_NS (one message that arrived fast proves it)?"""
        return self.offset_ns is not None and abs(self.offset_ns) <= SAME_CLOCK_NS

    def local(self, stamp_ns: int) -> int:
        """A stamp of the sender's clock in this host's (unmeasured: as it is)."""
        return int(stamp_ns) - (self.offset_ns or 0)

    def admit(self, stamp_ns: int, arrival: Arrival, *, unstamped_ok: bool = False) -> int:
        """Observe a message and check its capture stamp: the capture time in this host's clock, or
        FrameRejected('time') for a stamp that cannot be true (from the future, or too old for a live stream).
        ``unstamped_ok``: a stamp of 0 is taken as the arrival (the odometry), else it is rejected. The offset is
        updated either way: a bad header stamp never moves it (it comes from the transport)."""
        self.observe(arrival)
        if not stamp_ns:
            if unstamped_ok:
                return arrival.wall_ns
            raise FrameRejected("time", "no capture stamp")
        local = self.local(stamp_ns)
        if local > arrival.wall_ns + FUTURE_NS:
            raise FrameRejected("time", f"stamped {(local - arrival.wall_ns) / 1e6:.0f} ms after it arrived "
                                        f"(this host's clock{self._offset_text()})")
        if local < arrival.wall_ns - MAX_DELAY_NS:
            raise FrameRejected("time", f"stamped {(arrival.wall_ns - local) / 1e6:.0f} ms before it arrived: "
                                        f"not a live stream (this host's clock{self._offset_text()})")
        return local

    def why_not_same(self, what: str) -> str:
        """Why a stream is not on one clock with this host, for the log (``what``: 'frames', 'messages')."""
        if self.offset_ns is None:
            return f"is unmeasured (its {what} carry no timestamp)"
        return f"is {self.offset_ns / 1e6:+.0f} ms off this host's (or its {what} are delayed that long)"

    def _offset_text(self) -> str:
        return f"; its clock measured {self.offset_ns / 1e6:+.1f} ms off" if self.offset_ns else ""
