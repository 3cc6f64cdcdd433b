"""rc-bench: the project's speed figures, printed as one JSON object.

    rc-bench [all|codec|latency|fuse|localmap|live|navigator|calibrate|depth-codecs|record]

``all`` (the default) is codec + latency + fuse; the others run on their own. What each measures, and
its target: tools/README.md, "rc-bench".
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Sequence

import numpy as np
import zenoh

from rclaser.components.lib.extras import require_or_exit
from rclaser.components.runtime.session import client_config
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE


def _depth_frame(width: int, height: int, seed: int = 0) -> m.TDepth:
    rng = np.random.default_rng(seed)
    depth = rng.integers(400, 6000, size=(height, width), dtype=np.uint16)
    return m.TDepth.from_array(depth, focalx=525.0, focaly=525.0, cx=width / 2 - 0.5, cy=height / 2 - 0.5,
                               header=m.THeader(nodeId="rgbd"))


def bench_codec(*, width: int = 640, height: int = 480, repeat: int = 2000) -> dict:
    """Median and p99 of encode, decode and encode+decode of one TDepth, in ms."""
    frame = _depth_frame(width, height)
    enc, dec, both = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        payload, attachment = codec.encode(frame)
        t1 = time.perf_counter()
        out = codec.decode(payload, attachment, m.TDepth)
        out.array()
        t2 = time.perf_counter()
        enc.append(t1 - t0)
        dec.append(t2 - t1)
        both.append(t2 - t0)
    ms = lambda xs, q: round(float(np.percentile(xs, q)) * 1e3, 4)  # noqa: E731
    return {"frame": f"{width}x{height} uint16", "payload_bytes": len(payload), "repeat": repeat,
            "encode_ms_p50": ms(enc, 50), "decode_ms_p50": ms(dec, 50),
            "encode_decode_ms_p50": ms(both, 50), "encode_decode_ms_p99": ms(both, 99),
            "target_ms": 0.5}


def _latency_config(endpoint: str, *, listen: bool, shm: bool) -> zenoh.Config:
    return client_config(connect=[] if listen else [endpoint], listen=[endpoint] if listen else [], scouting=False,
                         shared_memory=shm)


def run_publisher(endpoint: str, *, rate: float, seconds: float, shm: bool, width: int, height: int) -> None:
    """The far end of the latency benchmark: publish TDepth frames at ``rate`` Hz."""
    key = keys.member_key("bench-camera", CAMERA_RGBD_SIMPLE.name, "pushDepth")
    frame = _depth_frame(width, height)
    with zenoh.open(_latency_config(endpoint, listen=False, shm=shm)) as session:
        pub = session.declare_publisher(key)
        time.sleep(1.0)  # let the subscriber's interest arrive
        period, t_next = 1.0 / rate, time.monotonic()
        for seq in range(int(seconds * rate)):
            frame.header.seq, frame.header.stampNs = seq, time.time_ns()
            payload, attachment = codec.encode(frame)
            pub.put(payload, attachment=attachment)
            t_next += period
            time.sleep(max(0.0, t_next - time.monotonic()))
        pub.undeclare()


def bench_latency(*, rate: float = 30.0, seconds: float = 10.0, shm: bool = True, width: int = 640,
                  height: int = 480, port: int = 17461) -> dict:
    """One-way latency (publish -> decoded in the other process), ms, over loopback TCP.
    Percentiles are over the frames after the first second (reported apart as warm-up)."""
    endpoint = f"tcp/127.0.0.1:{port}"
    key = keys.member_key("bench-camera", CAMERA_RGBD_SIMPLE.name, "pushDepth")
    lat: list[float] = []
    seqs: list[int] = []
    done = threading.Event()
    with zenoh.open(_latency_config(endpoint, listen=True, shm=shm)) as session:
        def on_sample(sample: zenoh.Sample) -> None:
            msg = codec.decode(sample.payload.to_bytes(), sample.attachment.to_bytes(), m.TDepth)
            msg.array()
            lat.append((time.time_ns() - msg.header.stampNs) / 1e6)
            seqs.append(msg.header.seq)

        sub = session.declare_subscriber(key, on_sample)
        cmd = [sys.executable, "-m", "rclaser.tools.bench.cli", "_publisher", endpoint, str(rate), str(seconds),
               "1" if shm else "0", str(width), str(height)]
        proc = subprocess.Popen(cmd, env=dict(os.environ))
        try:
            proc.wait(timeout=seconds + 30)
        finally:
            if proc.poll() is None:
                proc.kill()
        time.sleep(0.2)
        done.set()
        sub.undeclare()
    sent = int(seconds * rate)
    warmup = int(rate)  # the first second carries link set-up and first allocations
    steady = lat[warmup:]
    arr = np.array(steady) if steady else np.array([np.nan])
    return {"frame": f"{width}x{height} uint16", "rate_hz": rate, "seconds": seconds, "shared_memory": shm,
            "sent": sent, "received": len(lat), "warmup_frames_excluded": warmup,
            "warmup_max_ms": round(max(lat[:warmup], default=float("nan")), 3),
            "latency_ms_p50": round(float(np.percentile(arr, 50)), 3),
            "latency_ms_p99": round(float(np.percentile(arr, 99)), 3),
            "latency_ms_max": round(float(arr.max()), 3), "target_p99_ms": 5.0}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the chosen benchmarks and print one JSON object."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["_publisher"]:
        endpoint, rate, seconds, shm, width, height = argv[1:7]
        run_publisher(endpoint, rate=float(rate), seconds=float(seconds), shm=shm == "1",
                      width=int(width), height=int(height))
        return 0
    parser = argparse.ArgumentParser(prog="rc-bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", nargs="?", default="all",
                        choices=["all", "codec", "latency", "fuse", "localmap", "live", "navigator", "calibrate",
                                 "depth-codecs", "record"])
    parser.add_argument("--repeat", type=int, default=10, help="fuse: fusions per side and round (21 rounds)")
    parser.add_argument("--decimation", type=int, default=1,
                        help="fuse / live: DecimationLevel (the C loop runs only at 1)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="latency / live: how long to stream (default 10 / 30)")
    parser.add_argument("--rate", type=float, default=30.0, help="latency: frames per second")
    parser.add_argument("--no-shm", action="store_true", help="latency: disable Zenoh shared memory")
    parser.add_argument("--port", type=int, default=17461, help="latency: loopback TCP port")
    parser.add_argument("--trials", type=int, default=5, help="calibrate: perturbed trials of the automatic steps")
    parser.add_argument("--against", metavar="CHECKOUT", help="live / navigator: alternate with another checkout's "
                        "laserrgbd / navigator (its .venv), e.g. the commit before a change; prints both (and their "
                        "ratio)")
    parser.add_argument("--rounds", type=int, default=2, help="live / navigator --against: rounds of (this, other)")
    args = parser.parse_args(argv)
    out: dict = {}
    if args.what in ("all", "codec"):
        out["codec"] = bench_codec()
    if args.what in ("all", "latency"):
        out["latency"] = bench_latency(rate=args.rate, seconds=args.seconds or 10.0, shm=not args.no_shm,
                                       port=args.port)
    if args.what in ("all", "fuse"):
        from .fuse import bench_fuse

        out["fuse"] = bench_fuse(repeat=args.repeat, decimation=args.decimation)
    if args.what == "localmap":
        from .localmap import bench_localmap

        out["localmap"] = bench_localmap(repeat=max(1, min(args.repeat, 10)))
    if args.what == "live" and args.against:
        from pathlib import Path

        from .live import bench_live_against

        out["live"] = bench_live_against(Path(args.against).resolve(), rounds=args.rounds,
                                         seconds=args.seconds or 20.0, decimation=args.decimation, rate=args.rate)
    elif args.what == "live":
        from .live import bench_live

        out["live"] = bench_live(seconds=args.seconds or 30.0, decimation=args.decimation, rate=args.rate)
    if args.what == "navigator":
        from pathlib import Path

        from .navigator import bench_navigator

        out["navigator"] = bench_navigator(repeat=max(1, min(args.repeat, 5)), rounds=args.rounds,
                                           against=Path(args.against).resolve() if args.against else None)
    if args.what == "depth-codecs":
        from .codecs import bench_codecs

        out["depth-codecs"] = bench_codecs(repeat=max(1, min(args.repeat, 20)))
    if args.what == "record":
        require_or_exit("rc-bench record")  # rc-record's mcap: the recording extra
        from .record import bench_record

        out["record"] = bench_record(seconds=args.seconds or 20.0, port=args.port)
    if args.what == "calibrate":
        require_or_exit("rc-bench calibrate")  # the panel's viser: the calibration extra
        from .calibrate import bench_calibrate

        out["calibrate"] = bench_calibrate(repeat=max(5, args.repeat * 3), trials=args.trials)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
