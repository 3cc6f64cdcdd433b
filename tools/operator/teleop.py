"""rc-teleop: drive a DifferentialRobot base from the keyboard, in a terminal.

The current command is re-sent at --rate Hz while it is not zero, so a base's watchdog stops the robot
when teleop dies; on quit teleop sends stopBase. When stdin is not a terminal, commands are read line by
line (``w``, ``w w d``, ``space``, ``q``). The manual: tools/README.md, "rc-teleop".
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import select
import shutil
import signal
import sys
import termios
import threading
import time
import tty
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

import zenoh

from rclaser.components.runtime import DifferentialRobotPrx, ProxyUnavailable, RemoteError
from rclaser.components.runtime.session import SessionError, open_session
from rclaser.interfaces import messages as m
from rclaser.interfaces.codec import DecodeError
from rclaser.interfaces.keys import check_name

from ..bus import add_session_args, remote, tool_config

FASTER, SLOWER, LEFT, RIGHT, STOP, QUIT = "faster", "slower", "left", "right", "stop", "quit"

#: Key (a character, lower case, or a name) -> action.
KEY_ACTIONS: dict[str, str] = {
    "w": FASTER, "up": FASTER,
    "s": SLOWER, "down": SLOWER,
    "a": LEFT, "left": LEFT,
    "d": RIGHT, "right": RIGHT,
    " ": STOP, "space": STOP, "x": STOP, "stop": STOP,
    "q": QUIT, "quit": QUIT, "\x03": QUIT, "ctrl-c": QUIT,
}

#: Terminal escape sequences of the arrow keys (normal and application cursor mode).
ARROWS: dict[str, str] = {
    "\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left",
    "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left",
}

KEYS_HELP = """keys:
  up, w        faster forward (+adv-step mm/s)
  down, s      slower, then backwards (-adv-step mm/s)
  left, a      turn left (-rot-step rad/s; negative rot turns left)
  right, d     turn right (+rot-step rad/s; positive rot is clockwise seen from above)
  space, x     stop: zero speeds and stopBase
  q, Ctrl-C    stop the base and quit (exit 0)

stdin not a terminal: one command per line, key names or characters separated by spaces
(w, "w w d", wwd, space, stop, q); end of input quits.
exit status: 0 after q / Ctrl-C / SIGTERM / end of input, 2 for a bad command line or a Zenoh
session that cannot be opened (as every component and tool)."""

#: After a zero command, keep re-sending it this long, s, then fall silent.
ZERO_HOLD_S = 1.0


def action_of(key: str) -> str | None:
    """The action of a key (a character or a key name), None if it is not bound."""
    return KEY_ACTIONS.get(key if key in KEY_ACTIONS else key.lower())


def _clamp(value: float, limit: float) -> float:
    return round(max(-limit, min(limit, value)), 9)  # round: steps of 0.2 add up to 0 again


@dataclass
class TeleopState:
    """The commanded speeds: adv mm/s (forward positive), rot rad/s (positive clockwise from
    above, i.e. turning right); steps and limits in the same units."""

    adv_step: float = 100.0
    rot_step: float = 0.2
    max_adv: float = 600.0
    max_rot: float = 1.2
    adv: float = 0.0
    rot: float = 0.0

    def apply(self, key: str) -> tuple[float, float]:
        """Apply one key; returns the new (adv mm/s, rot rad/s). Stop and quit zero both;
        ValueError for a key that is not bound."""
        action = action_of(key)
        if action is None:
            raise ValueError(f"unknown key {key!r}")
        if action == FASTER:
            self.adv = _clamp(self.adv + self.adv_step, self.max_adv)
        elif action == SLOWER:
            self.adv = _clamp(self.adv - self.adv_step, self.max_adv)
        elif action == LEFT:
            self.rot = _clamp(self.rot - self.rot_step, self.max_rot)
        elif action == RIGHT:
            self.rot = _clamp(self.rot + self.rot_step, self.max_rot)
        else:
            self.adv = self.rot = 0.0
        return self.adv, self.rot

    def describe(self) -> str:
        """The command, for the status line (mm/s, rad/s)."""
        return f"cmd adv {self.adv:+.0f} rot {self.rot:+.2f}"


def split_keys(data: str) -> tuple[list[str], str]:
    """Keys typed on a terminal in cbreak mode: characters and arrow names. Returns the keys
    and an unfinished escape sequence to prepend to the next read; other escapes are dropped."""
    out: list[str] = []
    i = 0
    while i < len(data):
        ch = data[i]
        if ch != "\x1b":
            out.append(ch)
            i += 1
            continue
        seq = data[i:i + 3]
        if seq in ARROWS:
            out.append(ARROWS[seq])
            i += 3
        elif len(seq) < 3 and (seq == "\x1b" or seq[1] in "[O"):
            return out, seq  # cut in the middle of a sequence
        elif seq[1] in "[O":  # another CSI / SS3 sequence (F keys, Home...): skip to its final byte
            j = i + 2
            while j < len(data) and not ("@" <= data[j] <= "~"):
                j += 1
            if j == len(data):
                return out, data[i:]  # its final byte comes with the next read
            i = j + 1
        else:  # a lone Esc
            i += 1
    return out, ""


def line_keys(line: str) -> list[str]:
    """The keys of one input line: words separated by spaces, each a key name or a run of key
    characters (``wwd``); an unknown word is kept as is (apply() refuses it)."""
    keys: list[str] = []
    for word in line.split():
        word = word.lower()
        if word in KEY_ACTIONS or not all(ch in KEY_ACTIONS for ch in word):
            keys.append(word)
        else:
            keys.extend(word)
    return keys


# ----------------------------------------------------------------------------- the base
def format_state(st: m.TBaseState) -> str:
    """A base state for the status line: odometry x, z mm, alpha rad; speeds adv mm/s, rot rad/s."""
    moving = "moving" if st.isMoving else "still"
    return f"x {st.x:+.0f} z {st.z:+.0f} alpha {st.alpha:+.2f} adv {st.advVz:+.0f} rot {st.rotV:+.2f} {moving}"


class BaseLink:
    """Talks to the base in the background so keys never wait for the bus: sends the command
    at ``rate_hz`` (a zero one only for ZERO_HOLD_S after it was set), stopBase when asked,
    and polls getBaseState every ``poll_s`` s."""

    def __init__(self, proxy: DifferentialRobotPrx, *, rate_hz: float, poll_s: float = 0.5) -> None:
        self.proxy, self.period_s, self.poll_s = proxy, 1.0 / rate_hz, poll_s
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closed = threading.Event()
        self._command = (0.0, 0.0)
        self._changed_s = -math.inf  # nothing is sent before the first key
        self._dirty = self._stop = False
        self._thread = threading.Thread(target=self._run, name="teleop-base", daemon=True)
        self.state: m.TBaseState | None = None
        self.problem: str | None = None  # None while the base answers

    def set_command(self, adv: float, rot: float, *, stop: bool = False) -> None:
        """A new command, adv mm/s, rot rad/s, sent at once; ``stop`` also sends stopBase."""
        with self._lock:
            if (adv, rot) != self._command or stop:
                self._command, self._changed_s, self._dirty = (adv, rot), time.monotonic(), True
            self._stop |= stop
        self._wake.set()

    def start(self) -> None:
        """Start talking to the base."""
        self._thread.start()

    def close(self, timeout_s: float = 2.0) -> None:
        """End the thread (waits for a call in flight)."""
        self._closed.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def status(self) -> str:
        """The base's part of the status line."""
        if self.problem is not None:
            return self.problem
        if self.state is None:
            return f"base {self.proxy.component}: waiting"
        return f"{self.proxy.component}: {format_state(self.state)}"

    def call(self, method: str, request: object | None = None) -> Any:
        """One call; records whether the base answered. Returns the response or None."""
        try:
            result = self.proxy.call(method, request)
        except ProxyUnavailable:
            self.problem = f"base {self.proxy.component} not answering"
            return None
        except (RemoteError, DecodeError) as exc:
            self.problem = f"base {self.proxy.component} error: {exc}"
            return None
        except Exception as exc:  # a closing session, a bus error: report, never end the thread
            self.problem = f"base {self.proxy.component} error: {type(exc).__name__}: {exc}"
            return None
        self.problem = None
        return result

    def _run(self) -> None:
        next_send = next_poll = 0.0
        while not self._closed.is_set():
            self._wake.clear()  # before reading the command: a key pressed from now on wakes the next wait
            with self._lock:
                (adv, rot), changed_s, dirty, stop = self._command, self._changed_s, self._dirty, self._stop
                self._dirty = self._stop = False
            now = time.monotonic()
            if stop:
                self.call("stopBase")
            if dirty or now >= next_send:
                if (adv, rot) != (0.0, 0.0) or now - changed_s < ZERO_HOLD_S:
                    self.call("setSpeedBase", m.TSpeedBase(adv=adv, rot=rot))
                next_send = now + self.period_s
            if now >= next_poll:
                state = self.call("getBaseState")
                self.state = state if state is not None else self.state
                next_poll = now + self.poll_s
            self._wake.wait(max(0.0, min(next_send, next_poll) - time.monotonic()))


def stop_base(proxy: DifferentialRobotPrx) -> str:
    """stopBase once, at quit; what happened, for the last line."""
    try:
        proxy.stopBase()
    except ProxyUnavailable:
        return f"base {proxy.component} not answering: not stopped by teleop (its watchdog stops it)"
    except Exception as exc:
        return f"stopBase on {proxy.component} failed: {exc} (its watchdog stops it)"
    return f"base {proxy.component} stopped"


# ----------------------------------------------------------------------------- terminal
class StatusLine:
    """One status line: redrawn in place on a terminal, printed when it changes otherwise."""

    def __init__(self, out: TextIO) -> None:
        self.out, self.tty, self.last = out, out.isatty(), ""

    def show(self, text: str) -> None:
        """Draw ``text`` (cut to the terminal width, so a redraw never wraps)."""
        if text == self.last:
            return
        self.last = text
        if self.tty:
            width = shutil.get_terminal_size((120, 24)).columns - 1
            self.out.write("\r" + text[:width] + "\x1b[K")
        else:
            self.out.write(text + "\n")
        self.out.flush()

    def finish(self, text: str) -> None:
        """The last line, below the status line."""
        self.out.write(("\r\x1b[K" if self.tty else "") + text + "\n")
        self.out.flush()


class TerminalKeys:
    """Keys from a terminal in cbreak mode (no echo, no line buffering; Ctrl-C still signals)."""

    def __init__(self, fd: int) -> None:
        self.fd, self.pending = fd, ""

    def read(self) -> list[str] | None:
        """The keys typed since the last read (stdin is readable); None at end of input."""
        data = os.read(self.fd, 1024)
        if not data:
            return None
        keys, self.pending = split_keys(self.pending + data.decode(errors="replace"))
        return keys


class LineKeys:
    """Keys from a pipe or file, one line of key names at a time."""

    def __init__(self, fd: int) -> None:
        self.fd, self.buffer = fd, b""

    def read(self) -> list[str] | None:
        """The keys of every complete line read now (stdin is readable); None at end of input."""
        data = os.read(self.fd, 4096)
        if not data:  # end of input: the last unterminated line, then quit
            rest, self.buffer = self.buffer, b""
            return line_keys(rest.decode(errors="replace")) + [QUIT] if rest else None
        self.buffer += data
        *lines, self.buffer = self.buffer.split(b"\n")
        return [key for line in lines for key in line_keys(line.decode(errors="replace"))]


@contextlib.contextmanager
def cbreak(fd: int) -> Iterator[None]:
    """Put the terminal in cbreak mode; restore it however the block ends."""
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd, termios.TCSANOW)
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


class Terminated(BaseException):
    """SIGTERM / SIGHUP: end like q (BaseException, so it crosses ordinary except clauses)."""


def _raise_terminated(signum: int, _frame: object) -> None:
    raise Terminated(signum)


# ----------------------------------------------------------------------------- main
def drive(keys: TerminalKeys | LineKeys, fd: int, state: TeleopState, link: BaseLink, line: StatusLine) -> None:
    """The key loop: apply keys, hand commands to the link, redraw; returns on quit."""
    note = ""
    while True:
        line.show(f"{state.describe()} | {link.status()}{note}")
        readable, _, _ = select.select([fd], [], [], 0.1)
        if not readable:
            continue
        got = keys.read()
        for key in [QUIT] if got is None else got:
            try:
                adv, rot = state.apply(key)
            except ValueError as exc:
                note = f" | {exc}"
                continue
            note = ""
            action = action_of(key)
            link.set_command(adv, rot, stop=action in (STOP, QUIT))
            if action == QUIT:
                return


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="rc-teleop", description=__doc__, epilog=KEYS_HELP,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("base", nargs="?", default="simulator",
                        help="the base component's name on the bus (default: simulator)")
    add_session_args(parser)
    parser.add_argument("--adv-step", type=positive, default=100.0, help="advance step per key, mm/s (100)")
    parser.add_argument("--rot-step", type=positive, default=0.2, help="rotation step per key, rad/s (0.2)")
    parser.add_argument("--max-adv", type=positive, default=600.0, help="advance limit, mm/s (600)")
    parser.add_argument("--max-rot", type=positive, default=1.2, help="rotation limit, rad/s (1.2)")
    parser.add_argument("--rate", type=positive, default=10.0, help="command re-send rate, Hz (10)")
    parser.add_argument("--timeout", type=positive, default=0.5, help="RPC timeout, s (0.5)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Drive the base until q / Ctrl-C / SIGTERM / end of input; exit status 0, 2 bad command line or no Zenoh."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        check_name(args.base)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        zc = tool_config(args)
    except Exception as exc:
        parser.error(f"bad Zenoh endpoint: {exc}")
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise_terminated)
    try:
        session = open_session(zc)
    except SessionError as exc:
        print(f"rc-teleop: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated):
        return 0
    with session:
        return run(session, args)


def run(session: zenoh.Session, args: argparse.Namespace) -> int:
    """Teleop on an open session; stops the base however the key loop ends."""
    proxy = remote(session, DifferentialRobotPrx, args.base, timeout_s=args.timeout, sender="rc-teleop")
    state = TeleopState(adv_step=args.adv_step, rot_step=args.rot_step, max_adv=args.max_adv, max_rot=args.max_rot)
    link = BaseLink(proxy, rate_hz=args.rate)
    line = StatusLine(sys.stdout)
    fd = sys.stdin.fileno()
    try:
        print(f"rc-teleop: base {args.base}; arrows/WASD speed, space/x stop, q quit; "
              "mm, mm/s, rad, rad/s", flush=True)
        link.start()
        if os.isatty(fd):
            with cbreak(fd):
                drive(TerminalKeys(fd), fd, state, link, line)
        else:
            drive(LineKeys(fd), fd, state, link, line)
    except (KeyboardInterrupt, Terminated):
        pass
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)  # let the last stopBase go out
        link.close()
        line.finish(stop_base(proxy))
    return 0


if __name__ == "__main__":
    sys.exit(main())
