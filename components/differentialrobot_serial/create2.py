"""The iRobot Create 2 Open Interface (OI), the parts the driver uses: the bytes of its commands (wheel
speeds, mm/s) and the parsing of its sensor stream (bumps, cliffs, mode, encoder counts); no I/O here.
Only Safe mode is used, never Full. The robot has **no command timeout of its own**: the driver's
watchdog stops it, and a killed driver or a pulled cable leaves it driving its last command. The opcode
and packet tables, with their source: ``Create2``.
"""

from __future__ import annotations

import struct

from .protocol import ErrorCounts, Reading

START, SAFE, FULL, DRIVE_DIRECT, SENSORS, STREAM, QUERY_LIST, PAUSE_RESUME, STOP = \
    128, 131, 132, 145, 142, 148, 149, 150, 173
STREAM_HEADER = 19
BUMPS_WHEEL_DROPS, CLIFF_LEFT, CLIFF_FRONT_LEFT, CLIFF_FRONT_RIGHT, CLIFF_RIGHT, OI_MODE, LEFT_COUNTS, \
    RIGHT_COUNTS = 7, 9, 10, 11, 12, 35, 43, 44
#: data bytes of each packet the driver streams
PACKET_SIZES = {BUMPS_WHEEL_DROPS: 1, CLIFF_LEFT: 1, CLIFF_FRONT_LEFT: 1, CLIFF_FRONT_RIGHT: 1, CLIFF_RIGHT: 1,
                OI_MODE: 1, LEFT_COUNTS: 2, RIGHT_COUNTS: 2}
STREAMED = (BUMPS_WHEEL_DROPS, CLIFF_LEFT, CLIFF_FRONT_LEFT, CLIFF_FRONT_RIGHT, CLIFF_RIGHT, OI_MODE, LEFT_COUNTS,
            RIGHT_COUNTS)
MODES = {0: "off", 1: "passive", 2: "safe", 3: "full"}
MAX_WHEEL_SPEED = 500  # mm/s
#: the Create 2's mechanics: encoder counts per wheel revolution, wheel radius and axle length (mm)
TICKS_PER_REV, WHEEL_RADIUS, AXLE_LENGTH = 508.8, 36.0, 235.0
FRAME_BYTES = 3 + sum(1 + PACKET_SIZES[p] for p in STREAMED)  # header, n, ids and data, checksum


def drive_direct(left: float, right: float) -> bytes:
    """Drive Direct: 145, right velocity, left velocity (signed 16-bit big-endian mm/s, clamped to +-500)."""
    r = int(round(max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, right))))
    lw = int(round(max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, left))))
    return struct.pack(">Bhh", DRIVE_DIRECT, r, lw)


def stream_frame(values: dict[int, int]) -> bytes:
    """A stream frame of ``values`` (packet id -> value), as the robot sends it (the emulator's side)."""
    body = bytearray()
    for pid in STREAMED:
        body.append(pid)
        v = values.get(pid, 0)
        body += struct.pack(">h", ((v + 32768) % 65536) - 32768) if PACKET_SIZES[pid] == 2 else bytes([v & 0xFF])
    frame = bytearray([STREAM_HEADER, len(body)]) + body
    frame.append((-sum(frame)) & 0xFF)
    return bytes(frame)


class Create2:
    """The Create 2 OI as a ``BaseProtocol``: Start, Safe, a stream of the packets in STREAMED.

    Source: "iRobot Create 2 Open Interface (OI) Specification based on the iRobot Roomba 600" (iRobot, April
    2015 and later revisions; https://edu.irobot.com/create2 -> Open Interface spec). Each figure below
    is from that document; the mechanics (508.8 encoder counts per wheel revolution, 72 mm wheels, 235 mm
    between them) also agree with libcreate's ``util.h`` / ``types.cpp``.

    | opcode | name | data bytes | what |
    |---|---|---|---|
    | 128 | Start | 0 | starts the OI; the robot enters Passive mode |
    | 131 | Safe | 0 | Safe mode: drive commands accepted, cliff and wheel-drop safety kept |
    | 132 | Full | 0 | Full mode: no safety -- **never sent by this driver** |
    | 145 | Drive Direct | 4 | right wheel velocity then left, each signed 16-bit big-endian mm/s, -500..500 |
    | 142 | Sensors | 1 | one packet, once |
    | 148 | Stream | 1 + n | n packet ids: a stream frame every 15 ms |
    | 149 | Query List | 1 + n | n packet ids, once |
    | 150 | Pause/Resume Stream | 1 | 0 pause, 1 resume |
    | 173 | Stop | 0 | stops the OI (the robot no longer listens) -- motion is stopped with Drive Direct 0, 0 instead |

    Stream frame: 19, n (the bytes that follow before the checksum), then each packet's id and its data,
    then a checksum byte: the sum of every byte of the frame, 19 and the checksum included, is 0 mod 256.

    | packet | bytes | what |
    |---|---|---|
    | 7 | 1 | bumps and wheel drops: bit 0 bump right, 1 bump left, 2 wheel drop right, 3 wheel drop left |
    | 9, 10, 11, 12 | 1 each | cliff left, front left, front right, right (1: cliff) |
    | 35 | 1 | OI mode: 0 Off, 1 Passive, 2 Safe, 3 Full |
    | 43, 44 | 2 each | left, right encoder counts, signed 16-bit big-endian, rolling over |

    In Safe mode a cliff or a wheel drop while moving drops the robot to Passive, where drive commands
    are silently ignored: the driver reports it (mode, flags) and re-enters Safe only on request
    (``resume_safe``).
    """

    counts_modulo = 65536

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.errors = ErrorCounts()

    def start(self) -> bytes:
        """Start, Safe, then stream the packets (never Full)."""
        return bytes([START, SAFE, STREAM, len(STREAMED), *STREAMED])

    def drive(self, left: float, right: float) -> bytes:
        """Drive Direct (right first)."""
        return drive_direct(left, right)

    def keepalive(self) -> bytes:
        """Nothing: the robot streams every 15 ms."""
        return b""

    def resume_safe(self) -> bytes:
        """Safe again (after a cliff or wheel drop dropped the robot to Passive), on request only."""
        return bytes([SAFE])

    def feed(self, data: bytes) -> list[Reading]:
        """Readings of the complete frames with a good checksum; garbage skipped and counted."""
        self.buffer += data
        out = []
        while True:
            start = self.buffer.find(bytes([STREAM_HEADER]))
            if start < 0:
                self.errors.skipped_bytes += len(self.buffer)
                self.buffer.clear()
                return out
            if start:
                self.errors.skipped_bytes += start
                del self.buffer[:start]
            if len(self.buffer) < 2:
                return out
            n = self.buffer[1]
            if n != FRAME_BYTES - 3:  # not our frame's length: a 19 inside other bytes
                self.errors.skipped_bytes += 1
                del self.buffer[:1]
                continue
            if len(self.buffer) < n + 3:
                return out
            frame = bytes(self.buffer[: n + 3])
            if sum(frame) & 0xFF:
                self.errors.bad_checksum += 1
                self.errors.skipped_bytes += 1
                del self.buffer[:1]  # resynchronise from the next byte
                continue
            reading = self._parse(frame[2:-1])
            if reading is None:
                self.errors.malformed += 1
                del self.buffer[:1]
                continue
            del self.buffer[: n + 3]
            out.append(reading)

    @staticmethod
    def _parse(body: bytes) -> Reading | None:
        values: dict[int, int] = {}
        i = 0
        while i < len(body):
            pid = body[i]
            size = PACKET_SIZES.get(pid)
            if size is None or i + 1 + size > len(body):
                return None
            raw = body[i + 1: i + 1 + size]
            values[pid] = struct.unpack(">h", raw)[0] % 65536 if size == 2 else raw[0]
            i += 1 + size
        if set(values) != set(STREAMED):
            return None
        bumps = values[BUMPS_WHEEL_DROPS]
        flags = [name for bit, name in ((3, "wheel-drop-left"), (2, "wheel-drop-right"), (1, "bump-left"),
                                        (0, "bump-right")) if bumps >> bit & 1]
        flags += [name for pid, name in ((CLIFF_LEFT, "cliff-left"), (CLIFF_FRONT_LEFT, "cliff-front-left"),
                                         (CLIFF_FRONT_RIGHT, "cliff-front-right"), (CLIFF_RIGHT, "cliff-right"))
                  if values[pid]]
        return Reading(values[LEFT_COUNTS], values[RIGHT_COUNTS], MODES.get(values[OI_MODE], "unknown"),
                       tuple(flags))
