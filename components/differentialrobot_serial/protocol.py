"""The one interface a base's serial protocol implements, and what it reads back.

A protocol turns wheel speed commands (mm/s, each wheel, forward positive) into bytes, and bytes from the
base into ``Reading``s (cumulative encoder ticks per wheel, and the base's status). ``feed`` takes any
chunk of bytes (a frame may arrive split, garbage may come between frames) and returns the readings of
the complete, valid frames; everything else is skipped and counted in ``errors`` by kind.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol


@dataclass(frozen=True)
class Reading:
    """One report from the base: raw encoder counts (left, right; 16-bit on the Create 2, rolling over),
    and its status: ``mode`` (the Create 2's OI mode: 'off', 'passive', 'safe', 'full'; the line protocol's
    'running' or 'watchdog'), ``flags`` (e.g. 'wheel-drop-left', 'cliff-front-right', 'bump-left')."""

    left: int
    right: int
    mode: str = ""
    flags: tuple[str, ...] = ()


@dataclass
class ErrorCounts:
    """Bytes skipped while resynchronising, frames with a bad checksum, frames that do not parse."""

    skipped_bytes: int = 0
    bad_checksum: int = 0
    malformed: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)


class BaseProtocol(Protocol):
    """A base's serial protocol."""

    #: encoder counts roll over at this (Create 2: 65536), 0: they do not
    counts_modulo: int
    errors: ErrorCounts

    def start(self) -> bytes:
        """Bytes that put the base under control and start its reports (sent at connection)."""

    def drive(self, left: float, right: float) -> bytes:
        """Bytes commanding the wheel speeds, mm/s (clamped to the protocol's range)."""

    def keepalive(self) -> bytes:
        """Bytes asking for a report now (b'' when the base streams them)."""

    def feed(self, data: bytes) -> list[Reading]:
        """The readings of the complete valid frames in the bytes so far."""

    def resume_safe(self) -> bytes:
        """Bytes putting a base that fell to a passive state back under control (only on request)."""
