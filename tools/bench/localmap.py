"""rc-bench localmap: the local map's time per 640x480 frame beside the fusion kernel's, on the same frames, in one
run (the two alternate round by round: the machine is noisy, each round's ratio compares neighbours in time).

The frames are rc-bench fuse's (three cameras of a synthetic room, tools/bench/indoor_scene.py). Per frame the map does
what laserrgbd does with it: ``LocalMap.camera_frame`` (clear, then mark), then the scan that frame triggers merged
with it (``LocalMap.merge_scan``); its tick (fronts, moving obstacles,
columns) runs at most every 100 ms, so with three cameras at 30 Hz it is shared by 9 frames -- counted per frame as
tick / 9. The kernel is ``CameraProjector.project``. Target: the map at most 0.5 x the kernel.
"""

from __future__ import annotations

import math
import time

import numpy as np

from rclaser.components.laserrgbd import TICK_EVERY_S, CameraProjector, LocalMap, MapSpec, ScanSpec, combine
from rclaser.components.lib.camera import PinholeCamera

from .indoor_scene import camera_pose, render_room

#: frames sharing one tick: three cameras at 30 Hz, a tick every 100 ms (laserrgbd's policy.TICK_EVERY_S)
FRAMES_PER_TICK = 3 * 30 * TICK_EVERY_S


def bench_localmap(*, cameras: int = 3, width: int = 640, height: int = 480, repeat: int = 9, rounds: int = 21,
                   seed: int = 1) -> dict:
    """ms per frame of the local map (a frame's mean, its scan's merge and its share of the tick; medians over rounds)
    and of the fusion kernel (median), their ratio."""
    spec = ScanSpec(laser_size=360, fov=2 * math.pi, min_range=100.0, max_range=4000.0, min_height=100.0,
                    max_height=1800.0, min_height_neg=-100.0)
    cam = PinholeCamera(width=width, height=height, fx=525.0, fy=525.0, cx=(width - 1) / 2, cy=(height - 1) / 2)
    yaws = [2 * math.pi * k / cameras for k in range(cameras)]
    frames = [(camera_pose(yaw=y), render_room(camera_pose(yaw=y), width=width, height=height, seed=seed))
              for y in yaws]
    projectors = [CameraProjector(spec=spec, camera=cam, base_from_camera=T) for T, _ in frames]
    lm = LocalMap(MapSpec(min_height=spec.min_height, max_height=spec.max_height,
                          min_height_neg=spec.min_height_neg, max_range=spec.max_range, robot_height=300.0))
    for k, (T, _) in enumerate(frames):
        lm.add_camera(f"cam{k}", camera=cam, robot_from_camera=T)
    clock, frames_in = [0.0], [0]

    def kernel_round() -> float:
        times = []
        for _ in range(repeat):
            for p, (_, d) in zip(projectors, frames, strict=True):
                t0 = time.perf_counter()
                p.project(d)
                times.append(time.perf_counter() - t0)
        return float(np.median(times)) * 1e3

    angles = spec.angles()
    edge = lm.spec.footprint.edge_distance(angles.astype(np.float64))
    scan = combine([p.project(d) for p, (_, d) in zip(projectors, frames, strict=True)], spec=spec)

    def map_round() -> tuple[float, float, float]:
        frame_t, merge_t, tick_t = [], [], []
        for _ in range(repeat):
            for k, (_, d) in enumerate(frames):
                clock[0] += TICK_EVERY_S / FRAMES_PER_TICK
                t0 = time.perf_counter()
                lm.camera_frame(f"cam{k}", d, depth_factor=1.0, pose=(0.0, 0.0, 0.0), t_s=clock[0])
                t1 = time.perf_counter()
                dist, state, near = (a.copy() for a in scan)
                t2 = time.perf_counter()
                lm.merge_scan(angles, dist, state, near, pose=(0.0, 0.0, 0.0), start=edge, now_s=clock[0])
                frame_t.append(t1 - t0)
                merge_t.append(time.perf_counter() - t2)
                frames_in[0] += 1
                if frames_in[0] >= FRAMES_PER_TICK - 1e-9:  # a tick per TICK_EVERY_S, as laserrgbd's policy
                    frames_in[0] = 0
                    t0 = time.perf_counter()
                    lm.tick(now_s=clock[0], pose=(0.0, 0.0, 0.0), max_age_s=0.2)
                    tick_t.append(time.perf_counter() - t0)
        # the mean per frame: a camera's frames clear once in a while (CLEAR_EVERY_S), a median would pick one kind
        return (float(np.mean(frame_t)) * 1e3, float(np.median(merge_t)) * 1e3,
                float(np.median(tick_t)) * 1e3)

    kernel_round()  # warm-up: compilation, per-pose tables
    map_round()
    kernel_ms, frame_ms, merge_ms, tick_ms, ratios = [], [], [], [], []
    for _ in range(rounds):
        k_ms = kernel_round()
        f_ms, m_ms, t_ms = map_round()
        kernel_ms.append(k_ms)
        frame_ms.append(f_ms)
        merge_ms.append(m_ms)
        tick_ms.append(t_ms)
        ratios.append((f_ms + m_ms + t_ms / FRAMES_PER_TICK) / k_ms)
    known = int((lm.state != 255).sum())
    return {"cameras": cameras, "frame": f"{width}x{height}", "map": f"{lm.n} x {lm.n} cells of {lm.res:g} mm, "
            f"{lm.vox.shape[2]} slices", "repeat": repeat, "rounds": rounds,
            "kernel_ms_per_frame_p50": round(float(np.median(kernel_ms)), 3),
            "map_frame_ms_mean": round(float(np.median(frame_ms)), 3),
            "map_merge_ms_p50": round(float(np.median(merge_ms)), 3),
            "map_tick_ms_p50": round(float(np.median(tick_ms)), 3),
            "map_ms_per_frame": round(float(np.median(frame_ms)) + float(np.median(merge_ms))
                                      + float(np.median(tick_ms)) / FRAMES_PER_TICK, 3),
            "ratio": round(float(np.median(ratios)), 3), "ratio_range": [round(min(ratios), 3),
                                                                        round(max(ratios), 3)],
            "target_ratio": 0.5, "map_columns_known": known}
