"""sim-viewer's page in headless Chromium, and what a screenshot of it shows.

Debian's Chromium (``/usr/bin/chromium``) driven by Playwright, WebGL in software (swiftshader: viser's
scene draws in headless Chromium only with ``--enable-unsafe-swiftshader``; ``chromium --screenshot`` can
hang where Playwright works). A screenshot is judged by its pixels (``judge``): its contrast, the dark
floor's share, and how many pixels have each colour of ``rclaser.components.lib.scene3d`` (beam states,
camera clouds, people, the robot's black nose). Used by ``rc-docs-pictures`` and
tests/components/sim_viewer/test_sim_viewer.py.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rclaser.components.lib import scene3d
from rclaser.components.lib.mapview import OCCUPIED_RGBA
from rclaser.interfaces import messages as m

CHROMIUM = Path("/usr/bin/chromium")
#: Debian's Chromium, headless, WebGL in software (swiftshader), as root, with no network to reach
CHROMIUM_ARGS = ["--no-sandbox", "--headless=new", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                 "--no-first-run", "--disable-sync", "--disable-gpu-sandbox"]
VIEWPORT = {"width": 1280, "height": 800}
#: the simulated robot's cameras (deploy/innermodel/sim_robot.xml), in the order that gives their colours
SIM_CAMERAS = ("rgbd_front", "rgbd_right", "rgbd_left")
#: where the GUI panel (which floats over the canvas) begins, px from the page's left (its width without one)
PANEL_LEFT_JS = """() => {
    let e = document.querySelector('.rc-legend');
    while (e && !['absolute', 'fixed'].includes(getComputedStyle(e).position)) e = e.parentElement;
    return e ? e.getBoundingClientRect().left : window.innerWidth; }"""


def browser_missing() -> str | None:
    """Why sim-viewer's page cannot be shot here (Chromium or the playwright package absent), or None."""
    if not CHROMIUM.exists():
        return f"{CHROMIUM} is absent (Debian's chromium package: apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is absent (pip install -e '.[dev]')"
    return None


def colour_mask(img: np.ndarray, rgb: tuple[int, int, int], tol: float = 45.0) -> np.ndarray:
    """Pixels of ``img`` (H, W, 3) within ``tol`` (RGB distance) of ``rgb``."""
    return np.linalg.norm(img.astype(np.float32) - np.asarray(rgb, np.float32), axis=-1) < tol


def judge(img: np.ndarray, *, cameras: Sequence[str] = SIM_CAMERAS) -> dict[str, float]:
    """Pixel statistics of a screenshot of the scene (RGB, the GUI panel cut off): luminance spread, the
    dark floor's share, and pixel counts of each beam state's colour (``scan_hit``, ...), each camera's cloud
    colour (``camera_<node>``, colours by the node's index in ``cameras``), people orange and the robot's
    black nose."""
    lum = img.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    stats = {"luminance_std": float(lum.std()), "dark_fraction": float((lum < 110).mean())}
    for state, rgb in scene3d.STATE_COLOURS.items():
        stats[f"scan_{state.name.lower()}"] = float(colour_mask(img, rgb).sum())
    for k, node in enumerate(cameras):
        stats[f"camera_{node}"] = float(colour_mask(img, scene3d.CAMERA_COLOURS[k % len(scene3d.CAMERA_COLOURS)]).sum())
    # the local map's occupied columns (over the dark floor: mapview's alpha blends them with it)
    occupied = np.asarray(OCCUPIED_RGBA[:3], np.float32)
    alpha = OCCUPIED_RGBA[3] / 255.0
    stats["map_occupied"] = float(colour_mask(img, tuple(alpha * occupied + (1 - alpha) * np.asarray(
        scene3d.FLOOR_COLOUR, np.float32))).sum())
    r, g, b = (img[..., k].astype(np.int32) for k in range(3))
    stats["people"] = float(((r > 180) & (g > 60) & (g < 175) & (b < 70) & (r - g > 60)).sum())
    stats["robot_nose"] = float((lum < 45).sum())
    return stats


def drawn(stats: dict[str, float]) -> bool:
    """The scene is drawn, not a blank or washed-out page: about 70 luminance std and a quarter of the picture
    dark floor in a legible scene; the old pale scene had std 10 and no dark floor."""
    return stats["luminance_std"] > 40 and stats["dark_fraction"] > 0.15


def shows_the_run(stats: dict[str, float], *, cameras: Sequence[str] = SIM_CAMERAS) -> bool:
    """A screenshot of the running robot shows it all: the scene drawn (contrast, some dark floor: the arena
    seen whole from rc-docs-pictures' 3/4 view fills less of the picture than the default view, 0.14 of it dark
    against 0.25), every camera's points, the fused scan (whatever its beams' states), the people and the robot
    (measured at 1280 x 720 from that view: thousands of pixels of each, some 500 of the robot's nose)."""
    scan = [stats[f"scan_{s.name.lower()}"] for s in m.BeamState]
    return (stats["luminance_std"] > 40 and stats["dark_fraction"] > 0.08
            and all(stats[f"camera_{node}"] >= 300 for node in cameras)
            and sum(scan) >= 800 and max(scan) >= 300 and stats["people"] >= 300 and stats["robot_nose"] >= 100)


def screenshot_until(page: Any, accept: Callable[[dict[str, float]], bool], *, timeout_s: float = 40.0,
                     cameras: Sequence[str] = SIM_CAMERAS, every_s: float = 1.0, panel_left: float | None = None,
                     should_stop: Callable[[], bool] = lambda: False) -> tuple[np.ndarray, dict[str, float], bool]:
    """Screenshot a Playwright ``page`` showing sim-viewer until its statistics (``judge`` of the part left of
    the GUI panel, which begins ``panel_left`` px from the left: asked of the page unless given) pass ``accept``,
    or ``timeout_s`` passes (software WebGL draws slowly), or ``should_stop()``: (the last screenshot, BGR as
    OpenCV keeps it; its statistics; accepted)."""
    if panel_left is None:
        panel_left = page.evaluate(PANEL_LEFT_JS)
    end = time.monotonic() + timeout_s
    while True:
        png = page.screenshot()
        bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        left = int(min(bgr.shape[1], panel_left))
        stats = judge(cv2.cvtColor(bgr[:, :left], cv2.COLOR_BGR2RGB), cameras=cameras)
        if accept(stats):
            return bgr, stats, True
        if time.monotonic() >= end or should_stop():
            return bgr, stats, False
        time.sleep(every_s)
