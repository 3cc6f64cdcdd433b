"""rc-bench calibrate: how fast the calibration panel re-projects (``panel``), and how well the automatic
steps recover known poses (``accuracy``), on synthetic scenes: the simulator's renderer, Kinect-like
noise, the shipped robot with overlapping cameras in the calibration room.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import sys
import threading
import time
from pathlib import Path

import numpy as np

from innermodel import InnerModel
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.lib.world import load_world
from rclaser.components.runtime.component_conf import load_config

from ..calibrate import auto
from ..calibrate import frames as fr
from ..calibrate import mounts as mt
from ..calibrate.session import CalibrationSession

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "deploy" / "conf" / "overlap-laserrgbd.conf"
XML = ROOT / "deploy" / "innermodel" / "overlap_robot.xml"


def machine() -> str:
    """CPU model and core count of this machine."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def perturbed(im: InnerModel, mounts: dict[str, mt.Mount], rng: np.random.Generator, *, mm: float = 50.0,
              deg: float = 5.0) -> None:
    """Move every mount node by up to +-mm on tx, ty, tz and +-deg on rx, ry, rz (uniform)."""
    for mo in mounts.values():
        p = mt.node_pose(im, mo.node).as_dict()
        d = rng.uniform(-1, 1, 6)
        for k, key in enumerate(mt.POSE_KEYS):
            p[key] += d[k] * (mm if k < 3 else math.radians(deg))
        mt.set_node_pose(im, mo.node, mt.NodePose(**p))


def pose_errors(true: InnerModel, got: InnerModel, cameras: list[str], *, base_id: str,
                reference: str) -> dict[str, dict[str, float]]:
    """Per camera: height (mm), pitch and roll (deg) errors, and the error of its pose relative to the
    reference (translation mm, rotation deg)."""
    out = {}
    t_ref, g_ref = true.transformation_matrix(base_id, reference), got.transformation_matrix(base_id, reference)
    for c in cameras:
        t, g = true.transformation_matrix(base_id, c), got.transformation_matrix(base_id, c)
        _, tp, tr = mt.yaw_pitch_roll(t[:3, :3])
        _, gp, gr = mt.yaw_pitch_roll(g[:3, :3])
        d = np.linalg.inv(np.linalg.inv(t_ref) @ t) @ (np.linalg.inv(g_ref) @ g)
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(d[:3, :3]) - 1) / 2))))
        out[c] = {"height_mm": float(g[1, 3] - t[1, 3]), "pitch_deg": math.degrees(gp - tp),
                  "roll_deg": math.degrees(gr - tr), "relative_mm": float(np.linalg.norm(d[:3, 3])),
                  "relative_deg": angle}
    return out


def accuracy(*, trials: int = 5, frames_per_camera: int = 1, seed: int = 0) -> dict:
    """The synthetic check: per trial every camera's mount node perturbed by up to +-50 mm and +-5 degrees on
    each of its six values, then level + align; the errors of each camera's height, pitch and roll, and of
    each aligned camera's pose relative to the reference, against the true poses."""
    true = InnerModel.load(XML)
    world = load_world("calibration")
    cams = [n.id for n in true.nodes_of_type("rgbd")]
    runs, seconds = [], []
    for trial in range(trials):
        shots = [fr.render_frames(true, world, robot_id="robot", pose=(0.0, 0.0, 0.0), seed=seed + 100 * trial + k)
                 for k in range(frames_per_camera)]
        frames = {c: fr.median_frame([s[c] for s in shots]) for c in cams}
        im = InnerModel.load(XML)
        mounts = mt.prepare_mounts(im, base_id="robot", cameras=cams)
        perturbed(im, mounts, np.random.default_rng(seed + trial))
        t0 = time.perf_counter()
        level = auto.level(im, mounts, frames, base_id="robot")
        auto.apply(im, level)
        align = auto.align(im, mounts, frames, base_id="robot", reference=cams[0])
        auto.apply(im, align)
        seconds.append(time.perf_counter() - t0)
        errors = pose_errors(true, im, cams, base_id="robot", reference=cams[0])
        aligned = {p.camera for p in align if p.after is not None} | {cams[0]}
        runs.append({"errors": errors, "aligned": sorted(aligned),
                     "notes": {p.camera: p.note for p in align if p.after is None and p.camera != cams[0]}})
    level_worst = {k: max(abs(r["errors"][c][k]) for r in runs for c in cams) for k in
                   ("height_mm", "pitch_deg", "roll_deg")}
    rel = [r["errors"][c] for r in runs for c in r["aligned"] if c != cams[0]]
    return {"trials": trials, "frames_per_camera": frames_per_camera, "cameras": cams,
            "level_worst": level_worst,
            "relative_worst": {"mm": max((e["relative_mm"] for e in rel), default=None),
                               "deg": max((e["relative_deg"] for e in rel), default=None)},
            "aligned_per_trial": [r["aligned"] for r in runs], "not_aligned_notes": runs[0]["notes"],
            "auto_seconds_median": float(np.median(seconds)), "runs": runs}


def panel(*, repeat: int = 30) -> dict:
    """The panel's re-projection time for one 640x480 camera whose pose is changed as a slider does: the
    re-projection (cloud classified by laserrgbd's projector, the camera's part of the scan by its kernel,
    the scan merged) plus handing the decimated preview to viser (``reproject_ms``), and until a connected
    websocket client (viser's own protocol, standing in for the browser, which only draws) has received
    it (``received_ms``)."""
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    from ..calibrate.panel import CalibrationPanel

    cfg = load_config(LaserRGBD, str(CONF))
    session = CalibrationSession(cfg, load_settings(cfg))
    true = InnerModel.load(XML)
    session.frames = fr.render_frames(true, load_world("calibration"), robot_id="robot", pose=(0.0, 0.0, 0.0))
    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout carries the JSON
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    received = {"bytes": 0, "at": 0.0}
    stop = threading.Event()

    def client() -> None:
        with connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[f"viser-v{viser.__version__}"],
                     max_size=None) as ws:
            while not stop.is_set():
                try:
                    msg = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except ConnectionClosed:
                    return
                received["bytes"] += len(msg)
                received["at"] = time.perf_counter()

    threading.Thread(target=client, daemon=True).start()
    time.sleep(1.0)
    p = CalibrationPanel(server, session)
    time.sleep(1.0)
    cam = session.cameras[0]
    reproject, arrival, sizes = [], [], []
    for k in range(repeat):
        pose = session.pose(cam).as_dict()
        pose["ty"] += 5.0 if k % 2 == 0 else -5.0
        before = received["bytes"]
        t0 = time.perf_counter()
        session.set_pose(cam, mt.NodePose(**pose))
        reproject.append(p.redraw_camera(cam))
        p.redraw_scan()
        end = t0 + 2.0
        while time.perf_counter() < end:  # until the client has had everything (no bytes for 50 ms)
            time.sleep(0.002)
            if received["bytes"] > before and time.perf_counter() - received["at"] > 0.05:
                break
        arrival.append((received["at"] - t0) * 1000)
        sizes.append(received["bytes"] - before)
        time.sleep(0.05)
    stop.set()
    with contextlib.redirect_stdout(sys.stderr):
        server.stop()
    frame = session.frames[cam]
    return {"camera": f"{frame.camera.width}x{frame.camera.height}", "repeat": repeat,
            "reproject_ms_median": float(np.median(reproject)), "reproject_ms_p90": float(np.percentile(reproject, 90)),
            "received_ms_median": float(np.median(arrival)), "received_ms_p90": float(np.percentile(arrival, 90)),
            "bytes_per_change_median": float(np.median(sizes)), "target_ms": 100.0}


def bench_calibrate(*, repeat: int = 30, trials: int = 5) -> dict:
    """Both parts, and the machine they ran on."""
    return {"machine": machine(), "panel": panel(repeat=repeat), "accuracy": accuracy(trials=trials)}
