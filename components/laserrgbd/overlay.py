"""The per-camera debugging overlay: each pixel's class as a colour image (TImage, BGR8)."""

from __future__ import annotations

import numpy as np

from rclaser.interfaces import messages as m

from .fusion import PIXEL_CLASSES

#: BGR colour of each PIXEL_CLASSES label.
CLASS_COLOURS = np.array([
    (0, 0, 0),        # no data: black
    (0, 0, 255),      # obstacle: red
    (255, 0, 255),    # hole: magenta
    (0, 160, 0),      # floor (observed free): green
    (160, 120, 0),    # ceiling: dark cyan
    (0, 200, 255),    # out of range: orange
    (200, 200, 200),  # body (nearer than MinRange): light grey
    (90, 90, 90),     # outside FOV: grey
], np.uint8)
if len(CLASS_COLOURS) != len(PIXEL_CLASSES):
    raise ImportError("overlay colours and PIXEL_CLASSES differ in length")


def overlay_image(labels: np.ndarray, *, node_id: str, stamp_ns: int) -> m.TImage:
    """A TImage of an (H, W) uint8 label image, header.nodeId = the camera's node."""
    bgr = CLASS_COLOURS[labels]
    h, w = labels.shape
    return m.TImage(header=m.THeader(stampNs=stamp_ns, nodeId=node_id), width=w, height=h, depth=3,
                    image=np.ascontiguousarray(bgr).reshape(-1))
