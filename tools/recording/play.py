"""rc-play: put a recording back on the bus as the components that recorded it.

    rc-play FILE.mcap [FILE.mcap ...] [--keys PATTERN ...] [--rate R] [--loop] [--start S] [--recorded-stamps]
            [--connect EP] [--listen EP] [--no-scouting]

Only streams are replayed, capture stamps shifted to now unless ``--recorded-stamps``. It refuses (exit 2)
to start where a recorded component or any base is alive on the bus: recorded odometry or commands must
never reach a real robot. The manual: tools/README.md, "Recordings: rc-record, rc-play, rc-import-rgbd".
"""

from __future__ import annotations

import argparse
import fnmatch
import signal
import sys
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import zenoh

from rclaser.components.lib.extras import require_or_exit
from rclaser.interfaces import keys
from rclaser.tools.bus import add_session_args, discover, open_tool_session

if TYPE_CHECKING:  # mcap, the recording extra: imported where it is used, once main has checked it is there
    from rclaser.tools.recording.mcaplog import ChannelInfo, Recording

#: interfaces of a base: a replay never runs where one is alive
BASE_INTERFACES = ("DifferentialRobot", "GenericBase", "OmniRobot")


class PlayRefused(RuntimeError):
    """The replay would impersonate a live component or reach a real base."""


def channels_of(path: str, patterns: Sequence[str]) -> tuple[dict[str, ChannelInfo], Recording]:
    """The recorded streams matching ``patterns`` (key globs) by key, and the recording's peers (one pass)."""
    from rclaser.tools.recording.mcaplog import Recording, read_messages

    rec = Recording()
    for _ in read_messages(path, recording=rec):
        pass
    chosen = {c.key: c for c in rec.channels.values()
              if not patterns or any(fnmatch.fnmatchcase(c.key, p) for p in patterns)}
    return chosen, rec


def check_bus(session: zenoh.Session, components: set[str]) -> None:
    """PlayRefused when a recorded component, or any base, is alive on the bus."""
    alive = discover(session, timeout_s=1.0)
    same = sorted({p.component for p in alive if p.component in components})
    if same:
        raise PlayRefused(f"{', '.join(same)} {'is' if len(same) == 1 else 'are'} alive on this bus: the replay "
                          "would impersonate them")
    bases = sorted({f"{p.component} ({p.interface})" for p in alive if p.interface in BASE_INTERFACES})
    if bases:
        raise PlayRefused(f"a base is alive on this bus ({', '.join(bases)}): recorded data must never reach a "
                          "real robot")


class Player:
    """Publishes a recording's chosen channels on ``session`` (see the module docstring)."""

    def __init__(self, session: zenoh.Session, path: str, channels: dict[str, ChannelInfo],
                 peers: list[tuple[str, str, str]], *, rate: float = 1.0, start_s: float = 0.0,
                 recorded_stamps: bool = False) -> None:
        self.session, self.path, self.channels = session, path, channels
        self.rate, self.start_s, self.recorded_stamps = rate, start_s, recorded_stamps
        self.pubs = {key: session.declare_publisher(key) for key in channels}
        wanted = {(c.interface, c.component) for c in channels.values()}
        tokens = {(i, comp, node) for i, comp, node in peers if (i, comp) in wanted}
        tokens |= {(c.interface, c.component, c.node) for c in channels.values()}
        self.tokens = [session.liveliness().declare_token(keys.alive_key(i, comp, node)) for i, comp, node in
                       sorted(tokens)]
        self.stamp_id = session.new_timestamp().get_id()
        self.sent = 0

    def play_once(self, stop: threading.Event) -> bool:
        """One pass; False when stopped."""
        from rclaser.tools.recording.mcaplog import header_stamp, read_messages

        first: int | None = None
        wall0 = 0
        for info, msg in read_messages(self.path):
            if info.key not in self.pubs:
                continue
            if first is None:
                first = msg.log_time + int(self.start_s * 1e9)
                wall0 = time.time_ns()
            if msg.log_time < first:
                continue
            due = wall0 + int((msg.log_time - first) / self.rate)
            while True:
                wait = (due - time.time_ns()) / 1e9
                if wait <= 0:
                    break
                if stop.wait(min(wait, 0.1)):
                    return False
            if stop.is_set():
                return False
            payload = msg.data
            cls = info.message_class
            if not self.recorded_stamps and cls is not None:
                stamp = header_stamp(cls, payload)
                if stamp:
                    new = wall0 + int((stamp - first) / self.rate)
                    payload = payload[:4] + new.to_bytes(8, "little", signed=True) + payload[12:]
            wire = info.wire.encode("ascii")
            now = time.time_ns()
            ts = zenoh.Timestamp(zenoh.NTP64(now // 1_000_000_000, now % 1_000_000_000), self.stamp_id)
            self.pubs[info.key].put(payload, attachment=wire, timestamp=ts)
            self.sent += 1
        return True

    def close(self) -> None:
        """Withdraw the tokens and publishers."""
        for t in self.tokens:
            t.undeclare()
        for p in self.pubs.values():
            p.undeclare()


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the recording extra is missing)."""
    require_or_exit("rc-play")
    parser = argparse.ArgumentParser(prog="rc-play", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="+", help="MCAP recordings (rc-record, rc-import-rgbd), played together")
    parser.add_argument("--keys", nargs="*", default=[], help="key globs to play (default: every stream)")
    parser.add_argument("--rate", type=float, default=1.0, help="R times the recorded pace (default 1)")
    parser.add_argument("--loop", action="store_true", help="play again from the start, until stopped")
    parser.add_argument("--start", type=float, default=0.0, help="start S seconds into the recording")
    parser.add_argument("--recorded-stamps", action="store_true", help="keep the recorded capture stamps")
    add_session_args(parser)
    args = parser.parse_args(argv)
    if not args.rate > 0 or args.start < 0:
        print("rc-play: --rate must be > 0 and --start >= 0", file=sys.stderr)
        return 2
    plans = []
    for path in args.files:
        try:
            channels, rec = channels_of(path, args.keys)
        except OSError as exc:
            print(f"rc-play: cannot read {path}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        if not rec.channels:
            print(f"rc-play: {path}: no stream of this project in it ({rec.problem or 'empty'})", file=sys.stderr)
            return 2
        if not channels:
            print(f"rc-play: {path}: no recorded stream matches {' '.join(args.keys)} (streams: "
                  f"{', '.join(sorted(c.key for c in rec.channels.values()))})", file=sys.stderr)
            return 2
        if not rec.complete:
            print(f"rc-play: {path} was not closed ({rec.problem}); playing what it holds", file=sys.stderr)
        plans.append((path, channels, rec))
    keys_seen: dict[str, str] = {}
    for path, channels, _ in plans:
        for key in channels:
            if key in keys_seen:
                print(f"rc-play: {key} is in both {keys_seen[key]} and {path}", file=sys.stderr)
                return 2
            keys_seen[key] = path
    try:
        session = open_tool_session(args)
    except Exception as exc:  # noqa: BLE001 - one line
        print(f"rc-play: {exc}", file=sys.stderr)
        return 2
    try:
        check_bus(session, {c.component for _, channels, _ in plans for c in channels.values()})
    except PlayRefused as exc:
        session.close()
        print(f"rc-play: refused: {exc}. Replay on its own bus: rc-play FILE --listen tcp/127.0.0.1:7460 "
              "--no-scouting, with its consumers connected there", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    players = [Player(session, path, channels, rec.peers, rate=args.rate, start_s=args.start,
                      recorded_stamps=args.recorded_stamps) for path, channels, rec in plans]
    print(f"rc-play: playing {sum(len(p.channels) for p in players)} streams of {len(players)} file(s) at "
          f"{args.rate:g}x{' (looping)' if args.loop else ''}", file=sys.stderr, flush=True)

    def run(player: Player) -> None:
        while player.play_once(stop) and args.loop:
            pass

    threads = [threading.Thread(target=run, args=(p,), daemon=True) for p in players]
    for t in threads:
        t.start()
    try:
        while any(t.is_alive() for t in threads) and not stop.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    stop.set()
    for t in threads:
        t.join(2.0)
    print(f"rc-play: {sum(p.sent for p in players)} messages sent", file=sys.stderr)
    for p in players:
        p.close()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
