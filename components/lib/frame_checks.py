"""The checks a depth frame's geometry must pass before it is used (laserrgbd applies them to every frame; a
driver applies them to its own intrinsics at start-up, so that it never sends frames that would all be
dropped; the calibration panel to the frames it shows).

Frames and units: pixels; focal lengths px; depthFactor mm per depth unit.
"""

from __future__ import annotations

import math

from innermodel import Node
from rclaser.components.lib.camera import PinholeCamera
from rclaser.interfaces import messages as m

#: depthFactor (mm per depth unit) of real depth cameras: from 0.05 (20 units per mm) to 10 mm per unit
DEPTH_FACTOR_RANGE = (0.05, 10.0)
#: a frame's focal length may differ from its InnerModel node's (scaled by decimation) by this factor at most
FOCAL_FACTOR = 2.0
#: fx and fy may differ by this fraction at most
FOCAL_ASPECT = 0.1
#: a driver may send frames decimated by an integer factor up to this, with intrinsics scaled to match
MAX_FRAME_DECIMATION = 8


class FrameRejected(ValueError):
    """A message this source cannot use; ``reason`` is the drop counter's name."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


def plausible_camera(msg: m.TDepth, node: Node) -> PinholeCamera:
    """The pinhole camera of a frame, checked against its InnerModel rgbd node; FrameRejected naming what
    cannot be true: a size that is not the node's (or the node's divided by an integer up to
    MAX_FRAME_DECIMATION), focal lengths not finite and positive, off the node's (scaled) by more than
    FOCAL_FACTOR, or fx and fy differing by more than FOCAL_ASPECT, a principal point outside the
    image, a depthFactor outside DEPTH_FACTOR_RANGE. A focal of 0 means "the node's" (cx, cy the
    image centre)."""
    nw, nh, nf = int(node.width), int(node.height), float(node.focal)
    w, h = int(msg.width), int(msg.height)
    k = nw // w if w > 0 and nw % w == 0 else 0
    if not (1 <= k <= MAX_FRAME_DECIMATION and nh == h * k):
        raise FrameRejected("size", f"{w}x{h} frame, node {node.id} is {nw}x{nh} (or that divided by 2..."
                                    f"{MAX_FRAME_DECIMATION})")
    factor = float(msg.depthFactor)
    lo, hi = DEPTH_FACTOR_RANGE
    if not (math.isfinite(factor) and lo <= factor <= hi):
        raise FrameRejected("intrinsics", f"depthFactor {factor} mm per unit: real depth cameras use {lo}..{hi}")
    expected = nf / k
    fx = float(msg.focalx) or expected
    fy = float(msg.focaly) or expected
    cx = float(msg.cx) if msg.focalx else w / 2
    cy = float(msg.cy) if msg.focaly else h / 2
    for name, f in (("focalx", fx), ("focaly", fy)):
        if not (math.isfinite(f) and expected / FOCAL_FACTOR <= f <= expected * FOCAL_FACTOR):
            raise FrameRejected("intrinsics", f"{name} {f} px: node {node.id}'s focal is {nf} px"
                                              f"{f' ({expected:g} px at 1/{k} size)' if k > 1 else ''}; at most "
                                              f"{FOCAL_FACTOR:g}x off is accepted")
    if abs(fx / fy - 1.0) > FOCAL_ASPECT:
        raise FrameRejected("intrinsics", f"focalx {fx} and focaly {fy} px differ by more than "
                                          f"{FOCAL_ASPECT:.0%}")
    if not (math.isfinite(cx) and math.isfinite(cy) and 0 <= cx <= w and 0 <= cy <= h):
        raise FrameRejected("intrinsics", f"principal point ({cx}, {cy}) px is outside the {w}x{h} image")
    return PinholeCamera(width=w, height=h, fx=fx, fy=fy, cx=cx, cy=cy)
