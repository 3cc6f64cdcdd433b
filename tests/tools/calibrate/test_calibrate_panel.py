"""rc-calibrate's page in a real browser: the panel served by viser in this process (offline, on frames the
simulator renders for the robot with overlapping cameras), opened in Debian's headless Chromium (software
WebGL) by Playwright. The scene must render (a screenshot with contrast and every front camera's cloud
colour on it), and a slider moved in the browser with the keyboard must move that camera's cloud on the
Python side. The screenshot is kept as ``rc-calibrate.png`` in the test's tmp folder.
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import time

import cv2
import numpy as np
import pytest

from helpers import LOADED_S, REPO, free_port, wait_for
from innermodel import InnerModel
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.lib.scene3d import FLOOR_COLOUR
from rclaser.components.lib.world import load_world
from rclaser.components.runtime.component_conf import load_config
from rclaser.tools.calibrate import frames as fr
from rclaser.tools.calibrate.blind import BLIND_RGBA
from rclaser.tools.calibrate.session import CalibrationSession
from rclaser.tools.docs.scene_shot import CHROMIUM, CHROMIUM_ARGS, colour_mask

VIEWPORT = {"width": 1100, "height": 700}


@pytest.fixture
def panel(tmp_path):
    """(url, panel, session): the overlapping robot's panel on loopback, its files copied to tmp_path."""
    import viser

    from rclaser.tools.calibrate.panel import CalibrationPanel

    (tmp_path / "innermodel").mkdir()
    (tmp_path / "conf").mkdir()
    xml = REPO / "deploy" / "innermodel" / "overlap_robot.xml"
    shutil.copy(xml, tmp_path / "innermodel")
    conf = tmp_path / "conf" / "overlap-laserrgbd.conf"
    shutil.copy(REPO / "deploy" / "conf" / "overlap-laserrgbd.conf", conf)
    cfg = load_config(LaserRGBD, str(conf))
    session = CalibrationSession(cfg, load_settings(cfg))
    session.frames = fr.render_frames(InnerModel.load(xml), load_world("calibration"), robot_id="robot",
                                      pose=(0.0, 0.0, 0.0))
    port = free_port()
    with contextlib.redirect_stdout(sys.stderr):
        server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        yield f"http://127.0.0.1:{port}/", CalibrationPanel(server, session), session, tmp_path
    finally:
        server.stop()


@pytest.mark.slow
def test_the_panel_renders_and_a_slider_moves_the_cloud(panel):
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is absent (Debian's chromium package): cannot test the page in a browser")
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is absent (pip: .[dev])")
    url, p, session, folder = panel
    shot = folder / "rc-calibrate.png"
    cam = session.cameras[0]
    ty0 = session.pose(cam).ty
    centre0 = p.clouds[cam].points.mean(axis=0)
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(url)
            sliders = page.get_by_role("slider")
            sliders.first.wait_for(timeout=60_000)
            panel_left = page.evaluate("""() => {
                let e = document.querySelector('[role=slider]');
                while (e && !['absolute', 'fixed'].includes(getComputedStyle(e).position)) e = e.parentElement;
                return e ? e.getBoundingClientRect().left : window.innerWidth; }""")
            left = int(min(VIEWPORT["width"], panel_left))
            counts: dict[str, int] = {}
            end = time.monotonic() + 60
            while time.monotonic() < end:  # software WebGL draws slowly: until the clouds are on screen
                page.screenshot(path=str(shot))
                img = cv2.cvtColor(cv2.imread(str(shot)), cv2.COLOR_BGR2RGB)
                img = img[:, :left]
                counts = {c: int(colour_mask(img, p.colour(c), tol=40).sum()) for c in session.cameras[:3]}
                if float(img.std()) > 30 and all(v >= 300 for v in counts.values()):
                    break
                time.sleep(1.0)
            assert float(img.std()) > 30, "the scene is blank"
            assert all(v >= 300 for v in counts.values()), counts  # each front camera's obstacles are drawn
            # the blind areas: red on the floor (blended with it)
            alpha = BLIND_RGBA[3] / 255.0
            blind = alpha * np.array(BLIND_RGBA[:3]) + (1 - alpha) * np.array(FLOOR_COLOUR)
            assert colour_mask(img, tuple(blind), tol=40).sum() >= 300
            # the second slider of the first camera's folder is ty (mm): five steps of 1 mm to the right
            ty = sliders.nth(1)
            end = time.monotonic() + LOADED_S
            while session.pose(cam).ty < ty0 + 4.5 and time.monotonic() < end:
                # (under load the page may not take the keys yet: focus and press again until the pose moved)
                ty.focus()
                for _ in range(5):
                    page.keyboard.press("ArrowRight")
                wait_for(lambda: session.pose(cam).ty >= ty0 + 4.5, timeout=5)  # then the keys again
            assert session.pose(cam).ty >= ty0 + 4.5, session.pose(cam)
            assert wait_for(lambda: p.clouds[cam].points.mean(axis=0)[1] > centre0[1] + 4.0, timeout=LOADED_S)
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    moved = p.clouds[cam].points.mean(axis=0) - centre0
    assert np.allclose(moved, [0.0, session.pose(cam).ty - ty0, 0.0], atol=1.0)  # straight up, as far as ty


@pytest.mark.slow
def test_the_blind_areas_follow_the_cameras_poses_and_the_local_map_is_drawn(panel):
    """No browser: the panel's blind floor (within 2 m) is recomputed as a camera turns (and is back when it turns
    back), and a live local map is placed."""
    from rclaser.interfaces import messages as m

    _url, p, session, _folder = panel
    before = p.floor.blind_fraction
    assert 0.2 < before < 1.0
    cam = session.cameras[0]
    ry = float(np.degrees(session.pose(cam).ry))
    p._field_edited(cam, "ry", ry + 180.0)  # as the slider does
    assert abs(p.floor.blind_fraction - before) > 0.02, (before, p.floor.blind_fraction)
    p._field_edited(cam, "ry", ry)
    assert p.floor.blind_fraction == pytest.approx(before, abs=1e-9)
    assert "blind floor within 2 m" in p.blind_md.content
    n = 40
    p.floor.show_local_map(m.TLocalMap(resolution=50.0, width=n, height=n, originX=-1000.0, originZ=-1000.0,
                                       state=np.zeros(n * n, np.uint8), top=np.zeros(n * n, np.uint16),
                                       freeFor=np.full(n * n, 65535, np.uint16)))
