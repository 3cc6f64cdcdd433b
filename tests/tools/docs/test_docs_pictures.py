"""rc-docs-pictures makes the top README's pictures: the console script, run as ``bash docs/build`` runs it but
for 3 s into the test's folder, starts the main job's robot on free ports (real components, a real Chromium),
writes both PNGs, and leaves no process behind; each picture is judged by its pixels (the viewer's scene shows
every camera's points, the scan, the people and the robot; the run's picture shows the arena, its walls and the
robot) and stays small.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from helpers import LOADED_S
from rclaser.components.lib.world import picture
from rclaser.tools.docs.pictures import MAX_BYTES, WINDOW, png_bytes
from rclaser.tools.docs.scene_shot import browser_missing, colour_mask, judge, shows_the_run

TOOL = Path(sys.executable).parent / "rc-docs-pictures"


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_a_picture_over_the_budget_keeps_its_size():
    # flat colours with noise in their low 2 bits, over twice the budget as a PNG: coarser colours fit, the size
    # stays (a tenth of the window each way, the budget likewise: the same compression, 1/100 of the time)
    rng = np.random.default_rng(0)
    flat = np.repeat(np.repeat(rng.integers(0, 64, (9, 16, 3)) * 4, 8, axis=0), 8, axis=1)
    img = (flat + rng.integers(0, 4, flat.shape)).astype(np.uint8)
    budget = MAX_BYTES // 100
    ok, raw = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    assert ok and raw.size > 2 * budget
    data = png_bytes(img, max_bytes=budget)
    back = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert len(data) <= budget and back.shape == img.shape == (WINDOW["height"] // 10, WINDOW["width"] // 10, 3)
    assert np.abs(back.astype(int) - img).max() <= 2
    # noise fits at no depth: written at the coarsest colours, still at its size
    noise = rng.integers(0, 256, img.shape).astype(np.uint8)
    assert cv2.imdecode(np.frombuffer(png_bytes(noise, max_bytes=budget), np.uint8), cv2.IMREAD_COLOR).shape \
        == img.shape


@pytest.mark.slow
def test_the_pictures_are_made_and_legible(tmp_path):
    missing = browser_missing()
    if missing:
        pytest.skip(f"cannot shoot sim-viewer's page: {missing}")
    out = tmp_path / "out"
    t0 = time.monotonic()
    # the tool's own deadlines (the components up, the shot, the stop) all come before this bound
    proc = subprocess.run([str(TOOL), "--out", str(out), "--seconds", "3", "--keep", str(tmp_path / "run")],
                          capture_output=True, text=True, timeout=600)
    took = time.monotonic() - t0
    assert proc.returncode == 0, proc.stderr[-3000:]
    print(f"rc-docs-pictures --seconds 3: {took:.1f} s")
    # progress on stderr, nothing on stdout; every component it started has stopped
    assert proc.stdout == ""
    assert "every component is alive" in proc.stderr and "wrote" in proc.stderr
    pids = [int(p) for p in re.findall(r"\[robot\] started \S+: .*\(pid (\d+)\)", proc.stderr)]
    assert len(pids) == 8, proc.stderr
    assert all(gone(pid) for pid in pids), pids

    viewer, run = out / "viewer.png", out / "run.png"
    assert viewer.stat().st_size <= MAX_BYTES and run.stat().st_size <= MAX_BYTES
    img = cv2.imread(str(viewer))
    assert img.shape[:2] == (WINDOW["height"], WINDOW["width"])
    # the GUI panel floats over the right quarter of the window: judge the scene left of it
    stats = judge(cv2.cvtColor(img[:, : int(img.shape[1] * 0.72)], cv2.COLOR_BGR2RGB))
    assert shows_the_run(stats), stats

    top = cv2.imread(str(run))  # BGR, as picture.py's colours
    assert min(top.shape[:2]) >= 400
    walls = colour_mask(top, picture.WALL_COLOUR, tol=20).mean()
    robot = colour_mask(top, picture.ROBOT_END_COLOUR, tol=30).sum() + colour_mask(top, picture.ROBOT_COLOUR,
                                                                                   tol=30).sum()
    floor = colour_mask(top, picture.FLOOR_COLOUR, tol=12).mean()
    assert walls > 0.02 and floor > 0.2 and robot > 200, (walls, floor, robot)
    assert np.asarray(top, np.float32).std() > 30


@pytest.mark.slow
def test_help_and_a_bad_command_line():
    done = subprocess.run([str(TOOL), "--help"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "--out DIR" in done.stdout and "--seconds N" in done.stdout
    bad = subprocess.run([str(TOOL), "--seconds", "-1"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--seconds" in bad.stderr


@pytest.mark.slow
def test_ctrl_c_stops_every_component(tmp_path):
    """Interrupted while the robot comes up: every component started is stopped, no picture written."""
    missing = browser_missing()
    if missing:
        pytest.skip(f"cannot shoot sim-viewer's page: {missing}")
    proc = subprocess.Popen([str(TOOL), "--out", str(tmp_path / "out"), "--seconds", "60", "--keep",
                             str(tmp_path / "run")], stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        for line in proc.stderr:
            lines.append(line)
            if "[robot] started laserrgbd" in line:  # the simulator, the viewer, the cameras, the browser
                break
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=LOADED_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == 130, text
    pids = [int(p) for p in re.findall(r"\[robot\] started \S+: .*\(pid (\d+)\)", text)]
    assert pids and all(gone(pid) for pid in pids), text
    assert not (tmp_path / "out").exists() and (tmp_path / "run" / "logs" / "simulator.log").exists()
