"""rc-coverage's picture: a robot's sensor layout seen from above -- its footprint, each camera's footprint on the
floor, what two cameras see, the floor no camera sees within 2 m (the blind areas), and per azimuth the nearest
range at which the floor and an obstacle of MinHeight are seen (the paper's "threshold without information").

Frames and units: the robot's frame (mm; X right, Z forward), drawn with Z up the picture and X to the right.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from rclaser.components.lib.coverage import CameraView, Coverage, seen_by
from rclaser.components.lib.robot_body import RobotBody

#: the cameras' colours (BGR), in the InnerModel's order
CAMERA_COLOURS = ((60, 170, 60), (200, 130, 40), (40, 140, 220), (170, 80, 170), (60, 190, 190), (120, 120, 200))
BLIND = (90, 90, 230)  # light red: floor no camera sees
BODY = (90, 90, 90)
FLOOR_LINE, OBSTACLE_LINE = (200, 60, 0), (0, 0, 170)  # the nearest floor seen, the nearest MinHeight top seen


def floor_seen(views: list[CameraView], body: RobotBody, *, half: float, mm_per_px: float) -> np.ndarray:
    """(C, H, W) bool: camera c sees the floor at each pixel of a square window of ``half`` mm around the robot."""
    n = int(round(2 * half / mm_per_px))
    centres = (np.arange(n) + 0.5) * mm_per_px - half
    x, z = np.meshgrid(centres, centres[::-1])  # row 0 at the top: the farthest ahead
    pts = np.stack([x, np.zeros_like(x), z], axis=-1).reshape(-1, 3)
    return seen_by(views, pts, body=body).reshape(len(views), n, n)


def draw(cov: Coverage, views: list[CameraView], body: RobotBody, *, title: str = "") -> np.ndarray:
    """The picture (BGR uint8): the layout out to 2 m beside a close-up of the robot's surroundings (the floor
    beside its body), with a legend."""
    far = panel(cov, views, body, radius=2000.0, mm_per_px=8.0)
    near_radius = float(max(body.footprint.width, body.footprint.depth)) + 400.0
    near = panel(cov, views, body, radius=near_radius, mm_per_px=near_radius / 250.0)
    near = cv2.resize(near, (far.shape[1], far.shape[0]), interpolation=cv2.INTER_AREA)
    cv2.putText(near, f"close-up: {near_radius / 1000:.1f} m around", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (60, 60, 60), 1, cv2.LINE_AA)
    return _legend(np.hstack([far, np.full((far.shape[0], 6, 3), 255, np.uint8), near]), views, title=title)


def panel(cov: Coverage, views: list[CameraView], body: RobotBody, *, radius: float,
          mm_per_px: float) -> np.ndarray:
    """One top-down panel out to ``radius`` mm (BGR uint8, about 2.2 radius / mm_per_px pixels square)."""
    half = radius * 1.1
    seen = floor_seen(views, body, half=half, mm_per_px=mm_per_px)
    n = seen.shape[1]
    img = np.full((n, n, 3), 255, np.uint8)

    def px(x: np.ndarray, z: np.ndarray) -> np.ndarray:
        return np.stack([(np.asarray(x) + half) / mm_per_px, (half - np.asarray(z)) / mm_per_px], -1)

    centres = (np.arange(n) + 0.5) * mm_per_px - half
    xx, zz = np.meshgrid(centres, centres[::-1])
    inside = np.hypot(xx, zz) <= radius
    fp = body.footprint
    outside_body = (np.abs(xx) > fp.width / 2) | (np.abs(zz) > fp.depth / 2)
    count = seen.sum(axis=0)
    for c in range(len(views)):  # each camera's floor, blended; two or more: darker
        colour = np.array(CAMERA_COLOURS[c % len(CAMERA_COLOURS)], np.float32)
        mask = seen[c] & inside
        img[mask] = (0.55 * img[mask] + 0.45 * colour).astype(np.uint8)
    img[(count >= 2) & inside] = (img[(count >= 2) & inside] * 0.75).astype(np.uint8)
    img[(count == 0) & inside & outside_body] = BLIND
    for r in (250.0, 500.0, 1000.0, 2000.0):
        if r <= radius and r >= radius / 5:
            cv2.circle(img, tuple(int(v) for v in px(0.0, 0.0)), int(round(r / mm_per_px)), (170, 170, 170), 1,
                       cv2.LINE_AA)
            cv2.putText(img, f"{r / 1000:g} m", tuple(int(v) for v in px(r * 0.71 + 20, r * 0.71)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, (120, 120, 120), 1, cv2.LINE_AA)
    for box in body.boxes:  # the body, from above
        p0, p1 = px(box.x0, box.z1), px(box.x1, box.z0)
        cv2.rectangle(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), BODY, -1)
    for line, colour in ((cov.floor_from, FLOOR_LINE), (cov.obstacle_from, OBSTACLE_LINE)):
        ok = np.isfinite(line) & (line <= radius)
        pts = px(line * np.sin(cov.azimuths), line * np.cos(cov.azimuths))
        for a, b, good in zip(pts, np.roll(pts, -1, axis=0), ok & np.roll(ok, -1), strict=True):
            if good:
                cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), colour, 1, cv2.LINE_AA)
    for c, view in enumerate(views):  # each camera: a dot and its heading
        o = view.origin
        axis = view.robot_from_camera[:3, 2]
        heading = math.atan2(axis[0], axis[2])
        a = px(o[0], o[2])
        b = px(o[0] + 250 * math.sin(heading), o[2] + 250 * math.cos(heading))
        colour = tuple(int(v * 0.6) for v in CAMERA_COLOURS[c % len(CAMERA_COLOURS)])
        cv2.arrowedLine(img, tuple(int(v) for v in a), tuple(int(v) for v in b), colour, 2, cv2.LINE_AA,
                        tipLength=0.25)
    return img


def _legend(img: np.ndarray, views: list[CameraView], *, title: str) -> np.ndarray:
    """The picture with a legend strip below it."""
    rows = [(f"{v.node_id}: its floor", CAMERA_COLOURS[c % len(CAMERA_COLOURS)]) for c, v in enumerate(views)]
    rows += [("floor no camera sees (within 2 m)", BLIND), ("nearest floor seen", FLOOR_LINE),
             ("nearest obstacle top (MinHeight) seen", OBSTACLE_LINE), ("the robot's body", BODY)]
    line_h = 18
    strip = np.full((line_h * (len(rows) + 1) + 8, img.shape[1], 3), 255, np.uint8)
    cv2.putText(strip, title, (8, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    for k, (text, colour) in enumerate(rows):
        y = line_h * (k + 1) + 10
        cv2.rectangle(strip, (8, y - 10), (26, y + 2), colour, -1)
        cv2.putText(strip, text, (34, y), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (40, 40, 40), 1, cv2.LINE_AA)
    return np.vstack([img, strip])
