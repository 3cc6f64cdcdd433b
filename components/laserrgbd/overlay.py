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
    (0, 160, 0),      # floor/ceiling: green
    (0, 200, 255),    # out of range: orange
    (90, 90, 90),     # outside FOV: grey
], np.uint8)
assert len(CLASS_COLOURS) == len(PIXEL_CLASSES)


def overlay_image(labels: np.ndarray, *, node_id: str, stamp_ns: int) -> m.TImage:
    """A TImage of an (H, W) uint8 label image, header.nodeId = the camera's node."""
    bgr = CLASS_COLOURS[labels]
    h, w = labels.shape
    return m.TImage(header=m.THeader(stampNs=stamp_ns, nodeId=node_id), width=w, height=h, depth=3,
                    image=np.ascontiguousarray(bgr).reshape(-1))
