"""rc-bench fuse: the project's fusion beside the plain C loop (../shared/bench/cfuse.c), same frames, same run."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from rclaser.components.laserrgbd import CameraProjector, ScanSpec, combine
from rclaser.components.lib.camera import PinholeCamera

from .indoor_scene import camera_pose, render_room

CFUSE = Path(__file__).resolve().parents[3] / "shared" / "bench" / "cfuse.c"


def _frames(cameras: int, width: int, height: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    yaws = [2 * math.pi * k / cameras for k in range(cameras)]
    return [(camera_pose(yaw=y), render_room(camera_pose(yaw=y), width=width, height=height, seed=seed))
            for y in yaws]


def bench_fuse(*, cameras: int = 3, width: int = 640, height: int = 480, repeat: int = 10, rounds: int = 21,
               seed: int = 1, decimation: int = 1, cfuse: Path = CFUSE) -> dict:
    """Median ms per fusion of ``cameras`` frames: the C loop and this project, and their ratio.

    The two sides alternate for ``rounds`` rounds of ``repeat`` fusions each (the machine is
    noisy: each round's ratio compares neighbours in time); the figure is the median ratio.
    """
    spec = ScanSpec(laser_size=360, fov=2 * math.pi, min_range=100.0, max_range=4000.0, min_height=100.0,
                    max_height=1800.0, min_height_neg=-100.0)
    focal = 525.0
    cam = PinholeCamera(width=width, height=height, fx=focal, fy=focal, cx=(width - 1) / 2, cy=(height - 1) / 2)
    frames = _frames(cameras, width, height, seed)
    valid = float(np.mean([(d > 0).mean() for _, d in frames]))
    out: dict = {"cameras": cameras, "frame": f"{width}x{height}", "laser_size": spec.laser_size,
                 "decimation": decimation, "valid_fraction": round(valid, 3), "repeat": repeat, "rounds": rounds}
    projectors = [CameraProjector(spec=spec, camera=cam, base_from_camera=T, decimation=decimation)
                  for T, _ in frames]

    def python_round() -> tuple[float, np.ndarray, np.ndarray]:
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            dist, state, _ = combine([p.project(d) for p, (_, d) in zip(projectors, frames, strict=True)], spec=spec)
            times.append(time.perf_counter() - t0)
        return float(np.median(times)) * 1e3, dist, state

    python_round()  # warm-up: per-pose tables, allocator
    gcc = shutil.which("gcc") or shutil.which("cc")
    if not cfuse.is_file() or gcc is None or decimation > 1:
        py = [python_round()[0] for _ in range(rounds)]
        out["rclaser_median_ms"] = round(float(np.median(py)), 3)
        out["c_median_ms"] = None
        out["note"] = "C loop not run: " + ("decimation > 1" if decimation > 1 else f"{cfuse} or gcc missing")
        return out
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "cfuse"
        subprocess.run([gcc, "-O2", "-o", str(exe), str(cfuse), "-lm"], check=True, capture_output=True)
        lines = []
        for k, (T, depth) in enumerate(frames):
            raw = Path(tmp) / f"cam{k}.raw"
            depth.astype("<u2").tofile(raw)
            m = " ".join(f"{v:.9g}" for v in T[:3, :].reshape(-1))
            lines.append(f"{cam.fx} {cam.fy} {cam.cx} {cam.cy} {m} {raw}")
        args = [str(exe), str(repeat), str(spec.laser_size), repr(spec.fov), str(spec.min_height),
                str(spec.max_height), str(spec.min_height_neg), str(spec.min_range), str(spec.max_range),
                str(width), str(height)]
        c_ms, py_ms, ratios = [], [], []
        for _ in range(rounds):
            res = subprocess.run(args, input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
            match = re.search(r"median_ms ([\d.]+) checksum ([\d.\-]+) observed (\d+) unknown (\d+)", res.stdout)
            if not match:
                raise RuntimeError(f"unexpected cfuse output: {res.stdout!r}")
            ms, dist, state = python_round()
            c_ms.append(float(match.group(1)))
            py_ms.append(ms)
            ratios.append(ms / c_ms[-1])
    out["rclaser_median_ms"] = round(float(np.median(py_ms)), 3)
    out["c_median_ms"] = round(float(np.median(c_ms)), 3)
    out["ratio"] = round(float(np.median(ratios)), 3)
    out["ratio_range"] = [round(min(ratios), 3), round(max(ratios), 3)]
    out["target_ratio"] = 0.5
    out["rclaser_checksum"] = round(float(dist.astype(np.float64).sum()), 1)
    out["c_checksum"] = float(match.group(2))
    out["checksum_rel_diff"] = abs(out["c_checksum"] - out["rclaser_checksum"]) / max(abs(out["c_checksum"]), 1)
    out["rclaser_unknown"], out["c_unknown"] = int((state == 2).sum()), int(match.group(4))
    out["checksum_note"] = ("the C loop does the former free-space rule (a beam free to its farthest valid pixel) "
                            "with one update per pixel; rclaser's beams are free only over observed floor, with its "
                            "near limit (two updates per floor pixel): free beams differ, hits are the same rule")
    return out
