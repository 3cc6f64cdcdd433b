"""rc-bench record: can rc-record keep up? Three 640x480 depth streams at 30 Hz, a 360-beam scan at 30 Hz
and odometry at 50 Hz, published by one process (real, varying depth), recorded by an ``rc-record``
process over loopback TCP for ``seconds``: messages sent and written per stream, the recorder's drops,
its CPU share of one core and the file's size, with zstd (the default) and without compression."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import zenoh

from rclaser.components.runtime.session import client_config
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.tools.recording.mcaplog import summary

STREAMS = {**{keys.member_key(f"camera-{c}", "CameraRGBDSimple", "pushDepth"): 30.0 for c in ("front", "right",
                                                                                             "left")},
           keys.member_key("laserrgbd", "Laser", "pushLaserData"): 30.0,
           keys.member_key("base", "DifferentialRobot", "pushBaseState"): 50.0}


def _messages(key: str, k: int, rng: np.random.Generator) -> object:
    if key.endswith("pushDepth"):
        depth = (1500 + 400 * np.sin(np.arange(640) / 50.0 + k / 10.0))[None, :].repeat(480, 0)
        depth = depth + rng.normal(0, 3, depth.shape)
        return m.TDepth.from_array(depth.astype(np.float32), header=m.THeader(stampNs=time.time_ns()),
                                   focalx=525.0, focaly=525.0, cx=319.5, cy=239.5)
    if key.endswith("pushLaserData"):
        n = 360
        return m.TLaserData.laser(angle=np.linspace(-np.pi, np.pi, n, endpoint=False).astype(np.float32),
                                  dist=rng.uniform(300, 4000, n).astype(np.float32),
                                  state=np.zeros(n, np.uint8), min_range=300.0)
    return m.TBaseState(x=float(k), z=0.0, alpha=0.0)


def run_publisher(endpoint: str, seconds: float) -> None:
    """The publishing end: every stream at its rate (stamps now)."""
    rng = np.random.default_rng(0)
    with zenoh.open(client_config(connect=[endpoint], scouting=False)) as session:
        pubs = {key: session.declare_publisher(key) for key in STREAMS}
        depth_payloads = [codec.encode(_messages(next(iter(STREAMS)), k, rng)) for k in range(30)]
        time.sleep(1.0)
        t0 = time.monotonic()
        due = dict.fromkeys(STREAMS, t0)
        sent = dict.fromkeys(STREAMS, 0)
        while time.monotonic() - t0 < seconds:
            now = time.monotonic()
            for key, rate in STREAMS.items():
                if now >= due[key]:
                    if key.endswith("pushDepth"):
                        payload, att = depth_payloads[sent[key] % len(depth_payloads)]
                    else:
                        payload, att = codec.encode(_messages(key, sent[key], rng))
                    pubs[key].put(payload, attachment=att)
                    sent[key] += 1
                    due[key] += 1.0 / rate
            time.sleep(max(0.0, min(due.values()) - time.monotonic()))
        print(json.dumps(sent))


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_record(*, seconds: float = 20.0, port: int = 17461) -> dict:
    """Both compressions, one after the other."""
    out = {}
    for compression in ("zstd", "none"):
        endpoint = f"tcp/127.0.0.1:{port}"
        with TemporaryDirectory() as tmp:
            path = Path(tmp) / "bench.mcap"
            rec = subprocess.Popen([sys.executable, "-m", "rclaser.tools.recording.record", str(path), "--listen",
                                    endpoint, "--no-scouting", "--json", "--compression", compression],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(1.5)
            cpu0, t0 = _cpu_s(rec.pid), time.monotonic()
            pub = subprocess.run([sys.executable, "-c", "import sys; from rclaser.tools.bench.record import "
                                  f"run_publisher; run_publisher({endpoint!r}, {seconds})"], capture_output=True,
                                 text=True, timeout=seconds + 60)
            cpu = (_cpu_s(rec.pid) - cpu0) / (time.monotonic() - t0)
            time.sleep(1.0)
            rec.send_signal(2)
            stdout, _ = rec.communicate(timeout=60)
            said = json.loads(stdout)
            sent = json.loads(pub.stdout.strip().splitlines()[-1])
            s = summary(path)
            written = {c["key"]: c["messages"] for c in s["channels"]}
            out[compression] = {"seconds": seconds, "sent": sent, "written": written, "dropped": said["dropped"],
                                "all_written": all(written.get(k, 0) >= n for k, n in sent.items()),
                                "recorder_cpu_share": round(cpu, 3), "file_MB": round(path.stat().st_size / 1e6, 1),
                                "raw_MB": round(said["bytes"] / 1e6, 1)}
        port += 1
    return out
