"""rc-record: write streams of the bus to an MCAP file.

    rc-record OUT.mcap [KEYS ...] [--compression zstd|lz4|none] [--foxglove] [--seconds S] [--connect EP]
              [--no-scouting]

KEYS are Zenoh key expressions of this project's streams (default ``rc/**``). Ctrl-C (or SIGTERM, or
--seconds) closes a complete, indexed file; samples the disk cannot keep up with are dropped and counted,
never blocking the bus. The manual: tools/README.md, "Recordings: rc-record, rc-play, rc-import-rgbd".
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING

import zenoh

from rclaser.components.lib.extras import require_or_exit
from rclaser.interfaces import keys
from rclaser.tools.bus import add_session_args, open_tool_session

if TYPE_CHECKING:  # mcap, the recording extra: imported once main has checked it is there
    from rclaser.tools.recording.mcaplog import RecordingWriter


class Recorder:
    """Subscribes ``patterns`` on ``session`` and writes what arrives to ``writer`` from its own thread."""

    def __init__(self, session: zenoh.Session, writer: RecordingWriter, patterns: Sequence[str], *,
                 queue_bytes: int = 512 * 1024 * 1024, foxglove: bool = False) -> None:
        self.writer, self.queue_bytes, self.foxglove = writer, queue_bytes, foxglove
        self.queue: deque[tuple[str, bytes, bytes | None, int, int | None]] = deque()
        self.queued = 0
        self.dropped = 0
        self.ignored = 0
        self.nodes: dict[tuple[str, str], str] = {}  # (interface, component) -> node id
        self.cv = threading.Condition()
        self.stopping = False

        def on_token(sample: zenoh.Sample) -> None:
            try:
                peer = keys.parse_alive_key(str(sample.key_expr))
            except ValueError:
                return
            if sample.kind == zenoh.SampleKind.PUT:
                self.nodes[(peer.interface, peer.component)] = peer.node_id
                writer.peers.add(peer)

        def on_sample(sample: zenoh.Sample) -> None:
            now = time.time_ns()
            stamp = sample.timestamp
            sent = stamp.get_time_as_ntp64().as_nanos() if stamp is not None else None
            payload = sample.payload.to_bytes()
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            with self.cv:
                if self.queued + len(payload) > self.queue_bytes:
                    self.dropped += 1
                    return
                self.queue.append((str(sample.key_expr), payload, att, now, sent))
                self.queued += len(payload)
                self.cv.notify()

        self._tokens = session.liveliness().declare_subscriber(f"{keys.PREFIX}/{keys.ALIVE}/**", on_token,
                                                               history=True)
        self._subs = [session.declare_subscriber(p, on_sample) for p in patterns]
        self._thread = threading.Thread(target=self._write_loop, name="rc-record writer", daemon=True)
        self._thread.start()

    def _write_loop(self) -> None:
        while True:
            with self.cv:
                while not self.queue and not self.stopping:
                    self.cv.wait(0.5)
                if not self.queue and self.stopping:
                    return
                key, payload, att, now, sent = self.queue.popleft()
                self.queued -= len(payload)
            parts = key.split("/")
            if len(parts) == 4 and parts[1] != keys.ALIVE:
                node = self.nodes.get((parts[2], parts[1]), "")
                if not self.writer.write(key, payload, att, log_ns=now, sent_ns=sent, node=node):
                    self.ignored += 1
                elif self.foxglove:
                    from .foxglove_out import convert

                    for topic, schema, data, stamp in convert(key, payload, att, log_ns=now):
                        self.writer.write_foxglove(topic, schema, data, log_ns=now, publish_ns=stamp)
            else:
                self.ignored += 1

    def close(self) -> None:
        """Stop listening, write what is queued, close the file."""
        for s in self._subs:
            s.undeclare()
        self._tokens.undeclare()
        with self.cv:
            self.stopping = True
            self.cv.notify()
        self._thread.join()
        self.writer.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the recording extra is missing)."""
    require_or_exit("rc-record")
    from rclaser.tools.recording.mcaplog import COMPRESSION, RecordingWriter

    parser = argparse.ArgumentParser(prog="rc-record", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", help="the MCAP file to write")
    parser.add_argument("keys", nargs="*", default=[f"{keys.PREFIX}/**"], help="key expressions (default rc/**)")
    parser.add_argument("--compression", choices=list(COMPRESSION), default="zstd",
                        help="chunk compression (default zstd, lossless)")
    parser.add_argument("--seconds", type=float, default=0.0, help="record this long, then close (0: until Ctrl-C)")
    parser.add_argument("--queue-mb", type=float, default=512.0, help="most bytes waiting for the disk, MB")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--foxglove", action="store_true", help="also write scans, depth and odometry in Foxglove's "
                        "own schemas (foxglove.LaserScan, RawImage, FrameTransform), REP-103 frames")
    add_session_args(parser)
    args = parser.parse_args(argv)
    # Ctrl-C and SIGTERM from here on, even while the session opens: stop, and close a complete file
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        writer = RecordingWriter(args.out, compression=args.compression)
    except OSError as exc:
        print(f"rc-record: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    try:
        session = open_tool_session(args)
    except Exception as exc:  # noqa: BLE001 - SessionError and zenoh's own: one line
        writer.close()
        print(f"rc-record: {exc}", file=sys.stderr)
        return 2
    rec = Recorder(session, writer, args.keys, queue_bytes=int(args.queue_mb * 1024 * 1024), foxglove=args.foxglove)
    print(f"rc-record: recording {' '.join(args.keys)} to {args.out} (Ctrl-C stops)", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    while not stop.wait(0.2):
        if args.seconds and time.monotonic() - t0 >= args.seconds:
            break
    rec.close()
    session.close()
    out = {"file": args.out, "seconds": round(time.monotonic() - t0, 3), "messages": sum(writer.counts.values()),
           "bytes": writer.bytes, "dropped": rec.dropped, "ignored": rec.ignored, "channels": writer.counts}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"rc-record: {out['messages']} messages ({out['bytes'] / 1e6:.1f} MB) in {out['seconds']:.1f} s "
              f"to {args.out}; {rec.dropped} dropped (disk too slow), {rec.ignored} not this project's")
        for key, n in sorted(writer.counts.items()):
            print(f"  {key}: {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
