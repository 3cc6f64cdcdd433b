"""What the calibration panel draws on the floor besides the clouds: the blind areas of the cameras as they are now
placed (the floor no camera sees within 2 m, rc-coverage's), recomputed as a pose changes, and -- live -- the running
laserrgbd's local map.

Frames and units: the laser base frame (LaserBaseID: mm, X right, Y up, Z forward; floor y = 0).
"""

from __future__ import annotations

import numpy as np
import viser

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.coverage import CameraView, seen_by
from rclaser.components.lib.mapview import local_map_rgba, map_centre, world_from_odometry
from rclaser.components.lib.robot_body import RobotBody, robot_body
from rclaser.components.lib.scene3d import add_floor_image
from rclaser.interfaces import messages as m

from .session import CalibrationSession

#: the blind areas: out to this range (mm), in cells of this side (mm); their colour (RGBA)
BLIND_RADIUS, BLIND_CELL = 2000.0, 25.0
BLIND_RGBA = (230, 60, 60, 150)


def session_views(session: CalibrationSession) -> list[CameraView]:
    """Each camera of the session at its pose now (its node's intrinsics)."""
    views = []
    for cam in session.cameras:
        node = session.im.node(cam)
        views.append(CameraView(node_id=cam, camera=PinholeCamera.from_focal(
            width=int(node.width), height=int(node.height), focal=float(node.focal)),
            robot_from_camera=session.base_from_camera(cam)))
    return views


def blind_rgba(views: list[CameraView], body: RobotBody, *, radius: float = BLIND_RADIUS,
               cell: float = BLIND_CELL) -> tuple[np.ndarray, float]:
    """(rgba, fraction): (n, n, 4) uint8 RGBA, rows along Z and columns along X from -radius to +radius,
    BLIND_RGBA where no camera sees the floor (outside the body, within ``radius``), transparent elsewhere; and the
    fraction of that floor which is blind."""
    n = int(round(2 * radius / cell))
    c = (np.arange(n) + 0.5) * cell - radius
    x, z = np.meshgrid(c, c)  # row jz along Z, column ix along X
    pts = np.stack([x, np.zeros_like(x), z], axis=-1).reshape(-1, 3)
    seen = seen_by(views, pts, body=body).any(axis=0).reshape(n, n) if views else np.zeros((n, n), bool)
    fp = body.footprint
    floor = ((np.abs(x) > fp.width / 2) | (np.abs(z) > fp.depth / 2)) & (np.hypot(x, z) <= radius)
    out = np.zeros((n, n, 4), np.uint8)
    out[~seen & floor] = BLIND_RGBA
    return out, float((~seen & floor).sum() / max(int(floor.sum()), 1))


class FloorLayers:
    """The blind areas (``redraw_blind`` after a pose changed; hidden with ``show_blind(False)``) and the live local
    map (``show_local_map``) of one panel."""

    def __init__(self, scene: viser.SceneApi, session: CalibrationSession) -> None:
        self.scene, self.s = scene, session
        self.body = robot_body(session.im, session.base_id)
        self.blind_visible = True
        self.blind_fraction = 0.0

    def redraw_blind(self) -> None:
        """The blind areas of the cameras as they are placed now (nothing drawn while hidden)."""
        if not self.blind_visible:
            return
        rgba, self.blind_fraction = blind_rgba(session_views(self.s), self.body)
        add_floor_image(self.scene, "/blind", rgba, centre=np.zeros(3), frame=np.eye(4), cell=BLIND_CELL,
                        height=8.0)

    def show_blind(self, on: bool) -> None:
        """Show or hide the blind areas."""
        self.blind_visible = on
        if on:
            self.redraw_blind()
        else:
            self.scene.remove_by_name("/blind")

    def show_local_map(self, msg: m.TLocalMap) -> None:
        """The running laserrgbd's local map, in the laser base frame (the map's robot pose at its stamp)."""
        if msg.width and msg.height:
            add_floor_image(self.scene, "/local_map", local_map_rgba(msg), centre=map_centre(msg),
                            frame=world_from_odometry(msg, (0.0, 0.0, 0.0)), cell=float(msg.resolution),
                            height=10.0)
