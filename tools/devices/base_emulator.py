"""rc-base-emulator: a differential base on a pseudo-terminal, speaking the Create 2 Open Interface or the line
protocol, driven by simple wheel physics -- so ``differentialrobot-serial`` (and rc-teleop, the navigator
through it) can be run and tested end to end without hardware.

    rc-base-emulator --protocol create2|line --link PATH [--seconds S] [--garbage BYTES_PER_S] [--cliff-after S]

PATH is a symlink to the pty's slave: use it as the driver's ``Device``. What each emulator does:
``BaseEmulator``; how it is used: components/differentialrobot_serial/README.md, "Without hardware".
"""

from __future__ import annotations

import argparse
import os
import random
import struct
import sys
import threading
import time
import tty
from collections.abc import Sequence
from pathlib import Path

from rclaser.components.differentialrobot_serial import create2 as c2
from rclaser.components.differentialrobot_serial.line import checksum, sentence


class BaseEmulator:
    """One emulated base behind ``link``; ``start()`` runs it in a thread, ``close()`` removes the pty.

    It creates a pty pair and points the symlink PATH at its slave (use PATH as the driver's ``Device``).
    Wheels follow their commanded speeds with a bounded acceleration (``accel`` mm/s^2) and move the
    encoders. The Create 2 emulator starts Off, obeys Start / Safe / Full / Drive Direct / Stream / Pause /
    Stop, streams a frame every 15 ms, ignores Drive Direct unless in Safe or Full, and -- like the real
    robot -- has no command timeout: it drives its last command until told otherwise; ``--cliff-after S``
    makes it see a cliff (Safe -> Passive, wheels stopped). The line emulator reports every 20 ms and stops
    by its own firmware watchdog. ``--garbage`` writes random bytes between reports.
    """

    def __init__(self, *, protocol: str, link: str | Path, mm_per_tick: float | None = None, accel: float = 2000.0,
                 garbage_per_s: float = 0.0, cliff_after_s: float | None = None, seed: int = 0) -> None:
        if protocol not in ("create2", "line"):
            raise ValueError(f"protocol must be create2 or line, got {protocol!r}")
        self.protocol, self.link = protocol, Path(link)
        self.mm_per_tick = mm_per_tick or (2 * 3.141592653589793 * c2.WHEEL_RADIUS / c2.TICKS_PER_REV)
        self.accel, self.garbage_per_s, self.cliff_after_s = accel, garbage_per_s, cliff_after_s
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.cmd = [0.0, 0.0]  # commanded wheel speeds (left, right), mm/s
        self.speed = [0.0, 0.0]  # actual
        self.ticks = [0.0, 0.0]
        self.mode = "off" if protocol == "create2" else "running"
        self.streaming = False
        self.flags = 0
        self.cliff = False
        self.watchdog_s = 0.3
        self.last_cmd_s = time.monotonic()
        self.received = bytearray()  # every byte the host sent
        self.commands: list[tuple[float, float, float]] = []  # (time, left, right) of every drive command
        self.stopping = threading.Event()
        self._open_pty()

    def _open_pty(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        name = os.ttyname(self.slave)
        tmp = self.link.with_name(self.link.name + ".tmp")
        if tmp.exists() or tmp.is_symlink():
            tmp.unlink()
        tmp.symlink_to(name)
        os.replace(tmp, self.link)
        os.set_blocking(self.master, False)

    def recreate(self) -> None:
        """Close the pty and open a new one behind the same link (a cable pulled and plugged back)."""
        with self.lock:
            os.close(self.master)
            os.close(self.slave)
            self._open_pty()

    def start(self) -> BaseEmulator:
        """Run in a daemon thread."""
        self.thread = threading.Thread(target=self.run, name="base emulator", daemon=True)
        self.thread.start()
        return self

    def close(self) -> None:
        """Stop and remove the pty and the link."""
        self.stopping.set()
        if hasattr(self, "thread"):
            self.thread.join(2.0)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link.is_symlink():
            self.link.unlink()

    # ------------------------------------------------------------------ the loop
    def run(self) -> None:
        """Physics at 200 Hz, reports at the protocol's rate, until closed."""
        t0 = last = time.monotonic()
        next_report = t0
        inbuf = bytearray()
        period = 0.015 if self.protocol == "create2" else 0.02
        while not self.stopping.is_set():
            now = time.monotonic()
            dt, last = now - last, now
            with self.lock:
                try:
                    data = os.read(self.master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                if data:
                    self.received += data
                    inbuf += data
                    self._handle(inbuf, now)
                if self.cliff_after_s is not None and not self.cliff and now - t0 > self.cliff_after_s:
                    self.cliff = True
                    if self.mode == "safe":
                        self.mode, self.cmd = "passive", [0.0, 0.0]
                if self.protocol == "line" and self.mode == "running" and now - self.last_cmd_s > self.watchdog_s \
                        and self.cmd != [0.0, 0.0]:
                    self.cmd, self.mode = [0.0, 0.0], "watchdog"
                for k in (0, 1):
                    step = self.accel * dt
                    v, target = self.speed[k], self.cmd[k]
                    self.speed[k] = min(v + step, target) if target > v else max(v - step, target)
                    self.ticks[k] += self.speed[k] * dt / self.mm_per_tick
                if now >= next_report:
                    next_report = now + period
                    self._report()
                    if self.garbage_per_s and self.rng.random() < self.garbage_per_s * period / 8:
                        self._write(bytes(self.rng.randrange(256) for _ in range(8)))
            time.sleep(0.005)

    def _write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except OSError:
            pass  # nobody has the port open: bytes are lost, as on a real line

    def _report(self) -> None:
        left, right = (int(round(t)) for t in self.ticks)
        if self.protocol == "create2":
            if not self.streaming:
                return
            values = {c2.LEFT_COUNTS: left, c2.RIGHT_COUNTS: right, c2.OI_MODE: {"off": 0, "passive": 1, "safe": 2,
                                                                                     "full": 3}[self.mode],
                      c2.BUMPS_WHEEL_DROPS: self.flags, c2.CLIFF_FRONT_LEFT: int(self.cliff)}
            self._write(c2.stream_frame(values))
        else:
            status = {"running": "OK", "watchdog": "WD"}.get(self.mode, "OK")
            self._write(sentence(f"E,0,{left % 2**32 - (2**32 if left % 2**32 >= 2**31 else 0)},"
                                 f"{right % 2**32 - (2**32 if right % 2**32 >= 2**31 else 0)},{status}"))

    def _handle(self, buf: bytearray, now: float) -> None:
        if self.protocol == "create2":
            self._handle_create2(buf, now)
        else:
            self._handle_line(buf, now)

    def _handle_create2(self, buf: bytearray, now: float) -> None:
        while buf:
            op = buf[0]
            need = {c2.DRIVE_DIRECT: 5, c2.PAUSE_RESUME: 2, c2.SENSORS: 2}.get(op, 1)
            if op in (c2.STREAM, c2.QUERY_LIST):
                if len(buf) < 2 or len(buf) < 2 + buf[1]:
                    return
                need = 2 + buf[1]
            if len(buf) < need:
                return
            cmd = bytes(buf[:need])
            del buf[:need]
            if op == c2.START:
                self.mode = "passive"
            elif op == c2.SAFE and self.mode != "off":
                self.mode = "safe"
                self.cliff = False if self.cliff_after_s is None else self.cliff
            elif op == c2.FULL and self.mode != "off":
                self.mode = "full"
            elif op == c2.STOP:
                self.mode, self.streaming, self.cmd = "off", False, [0.0, 0.0]
            elif op == c2.STREAM:
                self.streaming = True
            elif op == c2.PAUSE_RESUME:
                self.streaming = bool(cmd[1])
            elif op == c2.DRIVE_DIRECT:
                right, left = struct.unpack(">hh", cmd[1:5])
                self.commands.append((now, float(left), float(right)))
                if self.mode in ("safe", "full"):
                    self.cmd = [float(left), float(right)]

    def _handle_line(self, buf: bytearray, now: float) -> None:
        while True:
            nl = buf.find(b"\n")
            if nl < 0:
                return
            line = bytes(buf[:nl]).strip()
            del buf[: nl + 1]
            if not line.startswith(b"$") or b"*" not in line:
                continue
            body, _, cs = line[1:].decode("ascii", "replace").rpartition("*")
            if checksum(body) != cs.upper():
                continue
            parts = body.split(",")
            if parts[0] == "S" and len(parts) == 3:
                left, right = float(parts[1]), float(parts[2])
                self.commands.append((now, left, right))
                self.cmd, self.last_cmd_s, self.mode = [left, right], now, "running"
            elif parts[0] == "W" and len(parts) == 2:
                self.watchdog_s = int(parts[1]) / 1000
            elif parts[0] == "C":
                self.mode = "running"


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-base-emulator", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--protocol", choices=("create2", "line"), default="create2")
    parser.add_argument("--link", required=True, help="the symlink to create, pointing at the pty (the Device)")
    parser.add_argument("--seconds", type=float, default=0.0, help="run this long (0: until Ctrl-C)")
    parser.add_argument("--garbage", type=float, default=0.0, help="random garbage bytes a second")
    parser.add_argument("--cliff-after", type=float, help="see a cliff after S s (Create 2: Safe -> Passive)")
    args = parser.parse_args(argv)
    emu = BaseEmulator(protocol=args.protocol, link=args.link, garbage_per_s=args.garbage,
                       cliff_after_s=args.cliff_after).start()
    print(f"rc-base-emulator: {args.protocol} base on {args.link} -> {os.ttyname(emu.slave)}", flush=True)
    try:
        end = time.monotonic() + args.seconds if args.seconds else float("inf")
        while time.monotonic() < end:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    emu.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
