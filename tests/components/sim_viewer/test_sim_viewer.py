"""sim-viewer's page in a real browser: a real simulator, a real simulated camera and a real sim-viewer
process on loopback, the page opened in Debian's headless Chromium (software WebGL) by Playwright, and
the screenshot judged by its pixels (``rclaser.tools.docs.scene_shot``, shared with rc-docs-pictures): the scene
has contrast, the robot, the people, a camera's cloud and every beam state's colour are drawn, and the
legend naming them is in the panel.

The scan is the test's own, published on laserrgbd's Laser stream (four sectors, one per beam state), so
every state is on screen whatever the fusion would see. The screenshot is kept as ``sim-viewer.png``
beside the components' logs in the test's tmp folder. Below it, the scene's geometry without a browser
(``rclaser.components.lib.scene3d``): the heading, the scan's placement and colours, the default view's
framing, the legend.
"""

from __future__ import annotations

import math
import subprocess
import threading
import time

import cv2
import numpy as np
import pytest

from helpers import (
    LOADED_S,
    client_session,
    free_port,
    sim_robot_xml,
    start_on_loopback,
    stop_processes,
    wait_for,
)
from rclaser.components.lib import scene3d
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.tools.docs.scene_shot import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, drawn, screenshot_until

#: the robot's start in arena5x5 (mm, rad)
ROBOT = (0.0, -1500.0, 0.0)
#: the test's scan: (first angle, last angle) -> state, a ring of beam ends about the robot
SECTORS = (((-math.pi / 4, math.pi / 4), m.BeamState.HIT, 1200.0),
           ((math.pi / 4, 3 * math.pi / 4), m.BeamState.FREE, 1000.0),
           ((-3 * math.pi / 4, -math.pi / 4), m.BeamState.REMEMBERED, 1000.0))


def four_state_scan() -> m.TLaserData:
    """360 beams: ahead hit, right free, left remembered, behind unknown."""
    angle = np.linspace(-math.pi, math.pi, 360, endpoint=False).astype(np.float32)
    state = np.full(360, m.BeamState.UNKNOWN, np.uint8)
    dist = np.full(360, 900.0, np.float32)
    for (a0, a1), s, d in SECTORS:
        inside = (angle >= a0) & (angle < a1)
        state[inside], dist[inside] = s, d
    columns = {"header": m.THeader(nodeId="robot"), "angle": angle, "dist": dist, "state": state}
    # TLaserData.laser fills the near column of a scan that has one (observed from the laser on)
    return m.TLaserData.laser(**columns) if hasattr(m.TLaserData, "laser") else m.TLaserData(**columns)


#: the test's local map: the raw odometry frame is the world's shifted by ODOMETRY_SHIFT (mm) -- the robot at ROBOT
#: in the world is at ROBOT + shift in it; a 4 x 4 m map at 50 mm, free within 1 m of the robot, and an occupied
#: 1 x 0.5 m block whose centre is 1.5 m to the robot's right (world (1500, -1500))
ODOMETRY_SHIFT = (300.0, 200.0)
BLOCK = (1500.0, -1500.0)


def sample_local_map() -> m.TLocalMap:
    n, res = 80, 50.0
    rx, rz = ROBOT[0] + ODOMETRY_SHIFT[0], ROBOT[1] + ODOMETRY_SHIFT[1]
    x0, z0 = rx - n * res / 2, rz - n * res / 2
    xc, zc = np.meshgrid(x0 + (np.arange(n) + 0.5) * res, z0 + (np.arange(n) + 0.5) * res)
    state = np.full((n, n), m.localmap.UNKNOWN, np.uint8)
    state[np.hypot(xc - rx, zc - rz) <= 1000.0] = m.localmap.FREE
    bx, bz = BLOCK[0] + ODOMETRY_SHIFT[0], BLOCK[1] + ODOMETRY_SHIFT[1]
    state[(np.abs(xc - bx) <= 500.0) & (np.abs(zc - bz) <= 250.0)] = m.localmap.OCCUPIED
    return m.TLocalMap(header=m.THeader(nodeId="robot"), robotX=rx, robotZ=rz, robotAlpha=ROBOT[2], originX=x0,
                       originZ=z0, resolution=res, width=n, height=n, state=state.reshape(-1),
                       top=np.where(state == m.localmap.OCCUPIED, 800, 0).astype(np.uint16).reshape(-1),
                       freeFor=np.full(n * n, 65535, np.uint16))


def legible(stats: dict[str, float]) -> bool:
    """The thresholds a legible scene passes (about 70 luminance std, a quarter of it dark floor, some 4000
    pixels of each beam state) and the old pale scene failed (std 10, no dark floor, colours washed towards
    white: fewer than 150 pixels of any scan colour, the page's own widgets included)."""
    return (drawn(stats) and stats["map_occupied"] >= 1000
            and all(stats[f"scan_{s.name.lower()}"] >= 1000 for s in m.BeamState)
            and stats["camera_rgbd_front"] >= 1000 and stats["people"] >= 1500 and stats["robot_nose"] >= 500)


@pytest.fixture
def viewer(tmp_path):
    """(url, tmp folder): simulator (arena5x5), camera rgbd_front and sim-viewer on loopback, the test's scan
    published on laserrgbd's stream five times a second."""
    port, web = free_port(), free_port()
    sim_robot_xml(tmp_path / "robot.xml", width=160)
    ep = f"tcp/127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []

    def start(name: str, module: str, text: str, *, listen: bool = False) -> None:
        procs.append(start_on_loopback(tmp_path, name, module, text, endpoint=ep, listen=listen))

    start("simulator", "rclaser.components.simulator.worker", "World = arena5x5\nInnerModelPath = robot.xml\n"
          "EmergencyStopFile = estop.json\n", listen=True)
    time.sleep(0.3)
    session = client_session(port)
    stop = threading.Event()
    try:
        start("camera-rgbd_front", "rclaser.components.camerargbd_sim",
              "World = arena5x5\nInnerModelPath = robot.xml\nCameraID = rgbd_front\nPeriod = 200\n")
        start("sim-viewer", "rclaser.components.sim_viewer",
              f"World = arena5x5\nInnerModelPath = robot.xml\nPort = {web}\n")
        publisher = session.declare_publisher(keys.member_key("laserrgbd", "Laser", "pushLaserData"))
        map_publisher = session.declare_publisher(keys.member_key("laserrgbd", "LocalMap", "pushLocalMap"))
        scan = four_state_scan()
        local_map = sample_local_map()

        def publish() -> None:
            payload, attachment = codec.encode(scan)
            map_payload, map_attachment = codec.encode(local_map)
            while not stop.wait(0.2):
                publisher.put(payload, attachment=attachment)
                map_publisher.put(map_payload, attachment=map_attachment)

        threading.Thread(target=publish, daemon=True).start()
        log = tmp_path / "sim-viewer.log"
        assert wait_for(lambda: "open http://" in log.read_text(), timeout=LOADED_S), log.read_text()
        yield f"http://127.0.0.1:{web}/", tmp_path, session
    finally:
        stop.set()
        stop_processes(procs, timeout=5)
        session.close()


@pytest.mark.slow
def test_the_scene_is_legible_in_headless_chromium(viewer):
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is absent (Debian's chromium package): cannot test the page in a browser")
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is absent (pip: .[dev])")
    url, folder, session = viewer
    shot = folder / "sim-viewer.png"
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(url)
            page.wait_for_selector(".rc-legend", timeout=30_000)
            legend = page.inner_text(".rc-legend")
            # software WebGL draws slowly: until every part is on screen (judged left of the GUI panel)
            bgr, stats, _ = screenshot_until(page, legible, timeout_s=40)
            cv2.imwrite(str(shot), bgr)
            # the base's emergency stop shows in the panel
            assert "emergency stop released" in page.inner_text("body")
            payload, attachment = codec.encode(m.TEmergencyStop(engaged=True, reason="test"))
            session.put(keys.member_key("estop", "EmergencyStop", "pushEmergencyStop"), payload,
                        attachment=attachment)
            page.wait_for_function("() => document.body.innerText.includes('EMERGENCY STOP engaged')",
                                   timeout=10_000)
        finally:
            browser.close()
    for name in ("scan hit", "scan free", "scan unknown", "scan remembered", "camera rgbd_front",
                 "camera rgbd_right", "camera rgbd_left", "robot", "heading", "people", "obstacles", "walls",
                 "pits", "floor"):
        assert name in legend, f"the legend does not name {name!r}: {legend!r}"
    assert legible(stats), f"{shot}: {stats}"
    # the map's block is where the map says: to the robot's right (+X, right of its nose on screen), not mirrored
    from rclaser.components.lib.mapview import OCCUPIED_RGBA
    from rclaser.tools.docs.scene_shot import colour_mask

    rgb = bgr[..., ::-1]
    alpha = OCCUPIED_RGBA[3] / 255.0
    block = colour_mask(rgb, tuple(alpha * np.array(OCCUPIED_RGBA[:3]) + (1 - alpha) * np.array(
        scene3d.FLOOR_COLOUR)))
    nose = rgb.sum(axis=2) < 3 * 45
    nose[:, int(rgb.shape[1] * 0.7):] = False  # the scene, left of the GUI panel
    assert block.any() and nose.any()
    assert np.argwhere(block)[:, 1].mean() > np.argwhere(nose)[:, 1].mean() + 50, shot


# ----------------------------------------------------------------------------- the scene's geometry, no browser


def test_the_robot_marker_heading_matches_the_pose_convention():
    from rclaser.components.lib.pose import base_pose_matrix

    for alpha in (0.0, 0.7, math.pi / 2, -2.5):
        w, x, y, z = scene3d.yaw_quat(alpha)
        # viser's rotation of the marker's local +X (its nose) ...
        nose = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        # ... is the robot's forward (+Z of its base) in the world, drawn in viser's frame
        forward = base_pose_matrix(0.0, 0.0, alpha)[:3, 2] * 1000.0
        assert np.allclose(nose, scene3d.to_viser(forward), atol=1e-6)
    # unmirrored: our +X is viser's -Y (to the right seen from above with our +Z up the screen)
    assert np.allclose(scene3d.to_viser(np.array([1000.0, 0.0, 0.0])), (0.0, -1.0, 0.0))


def test_scan_ends_are_coloured_by_state_and_placed_by_the_pose():
    from rclaser.components.lib.pose import base_pose_matrix

    scan = four_state_scan()
    ends, colours = scene3d.scan_ends(scan, base_pose_matrix(*ROBOT))
    ahead = int(np.argmin(np.abs(scan.angle)))
    assert np.allclose(ends[ahead], (0.0, scene3d.SCAN_HEIGHT, ROBOT[1] + 1200.0), atol=1e-3)
    for state, rgb in scene3d.STATE_COLOURS.items():
        assert (colours[np.asarray(scan.state) == state] == rgb).all()
    assert len({tuple(c) for c in scene3d.STATE_COLOURS.values()}) == len(m.BeamState)


def test_the_default_view_frames_the_whole_floor():
    for bounds in ((-2500, -2500, 2500, 2500), (-5000, -4000, 5000, 4000), (0, 0, 3000, 12000)):
        fov, aspect = math.radians(75), 1.4
        position, look_at = scene3d.default_view(bounds, fov=fov, aspect=aspect)
        forward = (look_at - position) / np.linalg.norm(look_at - position)
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        x0, z0, x1, z1 = bounds
        for cx, cz in ((x0, z0), (x1, z0), (x0, z1), (x1, z1)):
            p = scene3d.to_viser(np.array([cx, 0.0, cz])) - position
            depth = p @ forward
            u, v = (p @ right) / depth, (p @ up) / depth
            assert abs(v) < math.tan(fov / 2) and abs(u) < aspect * math.tan(fov / 2), (bounds, cx, cz)
        # our +X is to the right on the screen, our +Z up it
        p0, px, pz = (scene3d.to_viser(np.array(q)) - position for q in ([0, 0, 0], [1000, 0, 0], [0, 0, 1000]))
        assert (px - p0) @ right > 0 and (pz - p0) @ up > 0


def test_the_legend_names_every_colour_of_the_scene():
    text = scene3d.legend_html(["rgbd_front", "rgbd_left"])
    for state in m.BeamState:
        assert f"scan {state.name.lower()}" in text and scene3d.hex_colour(scene3d.STATE_COLOURS[state]) in text
    for name in ("camera rgbd_front", "camera rgbd_left", "robot", "people", "obstacles", "walls", "pits"):
        assert name in text
    assert scene3d.hex_colour(scene3d.CAMERA_COLOURS[1]) in text and scene3d.hex_colour(scene3d.PERSON_COLOUR) in text


def test_the_local_map_is_placed_in_the_world_by_the_robots_two_poses():
    """mapview: the map's odometry frame put in the world by the robot's odometry pose (the map's) and its world
    pose (the truth); the RGBA image has the map's rows along Z, its block where the message put it."""
    from rclaser.components.lib import mapview

    msg = sample_local_map()
    world_from_odom = mapview.world_from_odometry(msg, ROBOT)
    # the odometry frame is the world's shifted by ODOMETRY_SHIFT: the block's odometry point lands on BLOCK
    block_odom = np.array([BLOCK[0] + ODOMETRY_SHIFT[0], 0.0, BLOCK[1] + ODOMETRY_SHIFT[1], 1.0])
    assert np.allclose((world_from_odom @ block_odom)[[0, 2]], BLOCK, atol=1e-6)
    rgba = mapview.local_map_rgba(msg)
    jz = int((BLOCK[1] + ODOMETRY_SHIFT[1] - msg.originZ) // msg.resolution)
    ix = int((BLOCK[0] + ODOMETRY_SHIFT[0] - msg.originX) // msg.resolution)
    assert tuple(rgba[jz, ix]) == mapview.OCCUPIED_RGBA and rgba[0, 0, 3] == 0  # unknown: transparent
    centre = mapview.map_centre(msg)
    assert np.allclose((world_from_odom[:3, :3] @ centre + world_from_odom[:3, 3])[[0, 2]], ROBOT[:2])
