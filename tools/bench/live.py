"""rc-bench live: laserrgbd fusing three replayed 640x480 cameras at 30 Hz, as processes.

Measures the laserrgbd process's CPU (share of one core, from /proc), its resident memory
over the run (start, end, and the growth per minute fitted over the second half), and
the time from a frame's arrival to the scan's publication (p50/p99, measured inside the
process from the sample's arrival before decoding). Frames: synthetic rooms
(tools/bench/indoor_scene.py) written as 16-bit PNGs and served by camerargbd-replay.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import zenoh

from rclaser.components.runtime import CommonBehaviorPrx, ProxyUnavailable
from rclaser.components.runtime.session import client_config

from ..bus import remote
from .indoor_scene import render_room

CAMS = {"rgbd_front": 0.0, "rgbd_right": 2.0943951, "rgbd_left": -2.0943951}

XML = """<innerModel><transform id="world"><differentialrobot id="robot">
{cams}
</differentialrobot></transform></innerModel>
"""
CAM = """<transform id="{id}_pose" tx="{tx:.3f}" ty="900" tz="{tz:.3f}" ry="{ry}"><transform id="{id}_tilt" rx="0.15">
<rgbd id="{id}" width="{w}" height="{h}" focal="525" /></transform></transform>"""


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _proc_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def bench_live(*, seconds: float = 30.0, decimation: int = 1, rate: float = 30.0, width: int = 640,
               height: int = 480, port: int = 17471, warmup_s: float = 5.0, python: str = sys.executable) -> dict:
    """Run laserrgbd (with ``python``: another checkout's interpreter runs that checkout's laserrgbd) + three
    camerargbd-replay processes; return the figures."""
    from rclaser.components.laserrgbd import LaserRGBD  # noqa: F401 - fail early if not installed

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        cams = []
        for cam, yaw in CAMS.items():
            cams.append(CAM.format(id=cam, tx=150 * math.sin(yaw), tz=150 * math.cos(yaw), ry=yaw, w=width, h=height))
        (root / "robot.xml").write_text(XML.format(cams="\n".join(cams)))
        from innermodel import InnerModel

        im = InnerModel.load(root / "robot.xml")
        endpoint = f"tcp/127.0.0.1:{port}"
        zen = f"Zenoh.Connect = {endpoint}\nZenoh.Scouting = false\n"
        procs: list[subprocess.Popen] = []
        logs = []

        def start(module: str, name: str, text: str, listen: bool = False,
                  interpreter: str = sys.executable) -> subprocess.Popen:
            conf = root / f"{name}.conf"
            z = f"Zenoh.Listen = {endpoint}\nZenoh.Scouting = false\n" if listen else zen
            conf.write_text(f"Name = {name}\n{text}{z}")
            log = open(root / f"{name}.log", "wb")  # noqa: SIM115 - closed below
            logs.append(log)
            proc = subprocess.Popen([interpreter, "-m", module, str(conf), "--log-level", "WARNING"],
                                    stdout=log, stderr=subprocess.STDOUT)
            procs.append(proc)
            return proc

        lrgbd = start("rclaser.components.laserrgbd", "vlaser",
                      f"InnerModelPath = {root / 'robot.xml'}\nLaserBaseID = robot\nLaserSize = 360\n"
                      f"MinRange = 300\nMaxRange = 4000\nDecimationLevel = {decimation}\nRGBDProxies = auto\n"
                      "MaxFrameAge = 200\n", listen=True, interpreter=python)
        time.sleep(1.0)
        for k, cam in enumerate(CAMS):
            depth = render_room(im.transformation_matrix("robot", cam), width=width, height=height, seed=k + 1)
            cv2.imwrite(str(root / f"{cam}.png"), depth)
            start("rclaser.components.camerargbd_replay", f"cam{k}",
                  f"CameraID = {cam}\nFrames = {root / (cam + '.png')}\nFocal = 525\nPeriod = {round(1000 / rate)}\n")
        try:
            with zenoh.open(client_config(connect=[endpoint], scouting=False)) as session:
                behavior = remote(session, CommonBehaviorPrx, "vlaser", timeout_s=2.0)
                time.sleep(warmup_s)
                t0, cpu0 = time.monotonic(), _proc_cpu_s(lrgbd.pid)
                rss = [(0.0, _proc_rss_mb(lrgbd.pid))]
                frames0 = _frames(behavior)
                while time.monotonic() - t0 < seconds:
                    time.sleep(min(5.0, max(0.5, seconds / 20)))
                    rss.append((time.monotonic() - t0, _proc_rss_mb(lrgbd.pid)))
                t1, cpu1 = time.monotonic(), _proc_cpu_s(lrgbd.pid)
                state = behavior.getState()
                frames1 = _frames(behavior)
        finally:
            for proc in procs:
                proc.send_signal(signal.SIGTERM)
            for proc in procs:
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    proc.kill()
            for log in logs:
                log.close()
    gauges, counters = state.gauge_values(), state.counters()
    scans = counters.get("published/Laser/pushLaserData", (0, 0.0))
    half = [(t, r) for t, r in rss if t >= seconds / 2]
    slope = float(np.polyfit([t for t, _ in half], [r for _, r in half], 1)[0]) * 60 if len(half) >= 3 else None
    elapsed = t1 - t0
    return {"cameras": len(CAMS), "frame": f"{width}x{height}", "rate_hz": rate, "decimation": decimation,
            "seconds": round(elapsed, 1), "frames_fused_per_s": round((frames1 - frames0) / elapsed, 1),
            "scans_per_s": round(scans[1], 1),
            "cpu_percent_of_one_core": round(100 * (cpu1 - cpu0) / elapsed, 1),
            "fuse_ms_per_frame_p50": round(float(np.mean([v for k, v in gauges.items() if k.endswith("fuse_ms_p50")]
                                                          or [float("nan")])), 3),
            "latency_ms_p50": round(gauges.get("scan/latency_ms_p50", float("nan")), 3),
            "latency_ms_p99": round(gauges.get("scan/latency_ms_p99", float("nan")), 3),
            "rss_mb_start": round(rss[0][1], 1), "rss_mb_end": round(rss[-1][1], 1),
            "rss_mb_per_min_second_half": None if slope is None else round(slope, 3),
            "dropped": {k: v[0] for k, v in counters.items() if k.startswith("dropped/")},
            "targets": {"cpu_percent": 35 if decimation <= 1 else 15, "latency_ms_p99": 10}}


def bench_live_against(other: Path, *, rounds: int = 2, seconds: float = 20.0, decimation: int = 1,
                       rate: float = 30.0) -> dict:
    """This checkout's laserrgbd and ``other``'s (a checkout of another commit with its own ``.venv``: e.g. the
    commit before a change, ``git worktree add ../old COMMIT`` and ``bash -c 'source deploy/env.sh'`` in it), one
    after the other for ``rounds`` rounds (the machine is noisy: each round compares neighbours in time); each side's
    runs, the medians and the ratio of their CPU shares (this / other)."""
    python = other / ".venv" / "bin" / "python"
    if not python.is_file():
        raise SystemExit(f"rc-bench live --against {other}: no {python} (make it: cd {other} && bash -c "
                         "'source deploy/env.sh')")
    runs: dict[str, list[dict]] = {"this": [], "other": []}
    for _ in range(rounds):
        for side, interpreter in (("this", sys.executable), ("other", str(python))):
            runs[side].append(bench_live(seconds=seconds, decimation=decimation, rate=rate, python=interpreter))

    def median(side: str, key: str) -> float:
        return float(np.median([r[key] for r in runs[side]]))

    cpu = {side: median(side, "cpu_percent_of_one_core") for side in runs}
    ratios = [a["cpu_percent_of_one_core"] / max(b["cpu_percent_of_one_core"], 1e-9)
              for a, b in zip(runs["this"], runs["other"], strict=True)]
    return {"other": str(other), "rounds": rounds, "seconds_each": seconds,
            "cpu_percent_this": cpu["this"], "cpu_percent_other": cpu["other"],
            "cpu_ratio": round(float(np.median(ratios)), 3), "cpu_ratio_rounds": [round(r, 3) for r in ratios],
            "latency_ms_p99_this": median("this", "latency_ms_p99"),
            "latency_ms_p99_other": median("other", "latency_ms_p99"),
            "frames_fused_per_s_this": median("this", "frames_fused_per_s"),
            "frames_fused_per_s_other": median("other", "frames_fused_per_s"),
            "target_cpu_ratio": 1.5, "runs": runs}


def _frames(behavior: CommonBehaviorPrx) -> int:
    try:
        counters = behavior.getState().counters()
    except ProxyUnavailable:
        return 0
    return sum(c for name, (c, _) in counters.items() if name.startswith("camera/") and name.endswith("/frames"))


if __name__ == "__main__":
    print(json.dumps(bench_live(seconds=float(sys.argv[1]) if len(sys.argv) > 1 else 30.0), indent=2))
