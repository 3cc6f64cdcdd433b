"""The line protocol for custom microcontroller bases (the paper's Gualzru): ASCII lines with an NMEA-style
checksum. The specification a firmware author implements is PROTOCOL.md beside this module."""

from __future__ import annotations

from .protocol import ErrorCounts, Reading

MAX_LINE = 96  # bytes: a longer run without a newline is garbage
STATUS = {"OK": "running", "WD": "watchdog", "ES": "estop", "FAULT": "fault"}


def checksum(body: str) -> str:
    """Two upper-case hex digits: the XOR of every character of ``body`` (between '$' and '*')."""
    x = 0
    for ch in body.encode("ascii"):
        x ^= ch
    return f"{x:02X}"


def sentence(body: str) -> bytes:
    """``$<body>*HH\\n``."""
    return f"${body}*{checksum(body)}\n".encode("ascii")


class LineProtocol:
    """The line protocol as a ``BaseProtocol``: ``$S,left,right`` commands, ``$E,...`` reports."""

    counts_modulo = 2**32

    def __init__(self, *, watchdog_ms: int = 300) -> None:
        self.buffer = bytearray()
        self.errors = ErrorCounts()
        self.watchdog_ms = watchdog_ms

    def start(self) -> bytes:
        """Set the firmware's own watchdog, ask for reports."""
        return sentence(f"W,{int(self.watchdog_ms)}") + sentence("R")

    def drive(self, left: float, right: float) -> bytes:
        """``$S,<left mm/s>,<right mm/s>``."""
        return sentence(f"S,{int(round(left))},{int(round(right))}")

    def keepalive(self) -> bytes:
        """Nothing: the base reports by itself at 20 Hz or more."""
        return b""

    def resume_safe(self) -> bytes:
        """Clear a firmware fault or emergency stop (``$C``), on request only."""
        return sentence("C")

    def feed(self, data: bytes) -> list[Reading]:
        """Readings of the complete lines with a good checksum."""
        self.buffer += data
        out = []
        while True:
            nl = self.buffer.find(b"\n")
            if nl < 0:
                if len(self.buffer) > MAX_LINE:
                    self.errors.skipped_bytes += len(self.buffer)
                    self.buffer.clear()
                return out
            line = bytes(self.buffer[:nl]).rstrip(b"\r")
            del self.buffer[: nl + 1]
            reading = self._parse(line)
            if reading is not None:
                out.append(reading)

    def _parse(self, line: bytes) -> Reading | None:
        start = line.rfind(b"$")
        if start < 0:
            self.errors.skipped_bytes += len(line) + 1
            return None
        if start:
            self.errors.skipped_bytes += start
        try:
            text = line[start + 1:].decode("ascii")
            body, star, cs = text.rpartition("*")
        except UnicodeDecodeError:
            self.errors.malformed += 1
            return None
        if not star or len(cs) != 2:
            self.errors.malformed += 1
            return None
        if checksum(body) != cs.upper():
            self.errors.bad_checksum += 1
            return None
        parts = body.split(",")
        if parts[0] != "E" or len(parts) != 5:
            if parts[0] != "E":
                return None  # another sentence (an echo, a firmware message): not a report
            self.errors.malformed += 1
            return None
        try:
            left, right = int(parts[2]), int(parts[3])
        except ValueError:
            self.errors.malformed += 1
            return None
        status = parts[4]
        return Reading(left % 2**32, right % 2**32, STATUS.get(status, status.lower()),
                       () if status == "OK" else (STATUS.get(status, status.lower()),))
