"""A stand-in ``DepthDevice`` that yields recorded frames, for testing the driver without hardware.

``DeviceId = fake`` in the .conf selects it; ``FakeFrames`` names the recorded depth PNGs (as
``camerargbd-replay``'s ``Frames``) and ``FakeIntrinsics`` their intrinsics JSON: the intrinsics of the
recording at its own size, decimated as the device would (non-zero mean over Decimation x Decimation
blocks, as ``NON_ZERO_MEAN`` on the OAK). It fails on cue like a camera pulled out: after
``FakeFailAfter`` frames it raises ``DeviceError``, and stays absent (``open`` fails) for ``FakeDownS``
seconds; ``FakeAbsentS`` keeps it absent that long from start-up.
"""

from __future__ import annotations

import time

import numpy as np

from rclaser.components.lib.camera import PinholeCamera, decimate_depth
from rclaser.components.lib.depthfiles import DepthFileError, read_depth_png, read_intrinsics

from .device import DepthSettings, DeviceError, DeviceFrame, decimated

__all__ = ["FakeDevice", "decimate_depth", "load_frames"]


def load_frames(paths: tuple[str, ...], intrinsics: str) -> tuple[tuple[np.ndarray, ...], PinholeCamera]:
    """Recorded depth PNGs in mm (one size) and their camera from an intrinsics JSON (FILE or FILE#KEY, whose
    depth_units_per_meter must be 1000: the device sends mm); DepthFileError naming the file."""
    if not paths:
        raise DepthFileError("Frames", "no frames given")
    frames = tuple(read_depth_png(p) for p in paths)
    h, w = frames[0].shape
    for p, f in zip(paths, frames, strict=True):
        if f.shape != (h, w):
            raise DepthFileError("Frames", f"{p} is {f.shape[1]}x{f.shape[0]}, {paths[0]} is {w}x{h}")
    if not intrinsics:
        raise DepthFileError("Intrinsics", "FakeIntrinsics is needed: the intrinsics of the recorded frames")
    k = read_intrinsics(intrinsics)
    if float(k.get("depth_units_per_meter", 1000)) != 1000:
        raise DepthFileError("Intrinsics", f"{intrinsics}: frames in mm are needed (depth_units_per_meter 1000)")
    return frames, PinholeCamera(width=w, height=h, fx=float(k["fx"]), fy=float(k["fy"]), cx=float(k["cx"]),
                                 cy=float(k["cy"]))


class FakeDevice:
    """Yields ``frames`` (each (H, W) uint16 mm) in a loop at ``settings.fps``, as camera ``camera``."""

    def __init__(self, *, frames: tuple[np.ndarray, ...], camera: PinholeCamera, settings: DepthSettings,
                 fail_after: int = 0, down_s: float = 0.0, absent_s: float = 0.0, serial: str = "fake") -> None:
        self.serial, self.frames, self.camera, self.settings = serial, frames, camera, settings
        self.fail_after, self.down_s = fail_after, down_s
        self.absent_until = time.monotonic() + absent_s
        self.opened = False
        self.served = 0  # frames yielded since opened
        self.index = 0
        self.next_at = 0.0

    def open(self) -> PinholeCamera:
        """Fails while absent; the decimated intrinsics of the recording."""
        if time.monotonic() < self.absent_until:
            raise DeviceError(f"no OAK device {self.serial} connected (fake: absent)")
        self.opened, self.served = True, 0
        self.next_at = time.monotonic()
        return decimated(self.camera, self.settings.decimation)

    def read(self, timeout_s: float) -> DeviceFrame | None:
        """The next frame at the device's pace; DeviceError on cue."""
        if not self.opened:
            raise DeviceError("fake device not open")
        if self.fail_after and self.served >= self.fail_after:
            self.opened = False
            self.absent_until = time.monotonic() + self.down_s
            self.fail_after = 0  # once
            raise DeviceError(f"OAK {self.serial}: X_LINK_ERROR (fake: unplugged)")
        wait = self.next_at - time.monotonic()
        if wait > timeout_s:
            time.sleep(timeout_s)
            return None
        if wait > 0:
            time.sleep(wait)
        self.next_at = max(self.next_at + 1.0 / self.settings.fps, time.monotonic())
        depth = decimate_depth(self.frames[self.index % len(self.frames)], self.settings.decimation)
        self.index += 1
        self.served += 1
        return DeviceFrame(depth, None, time.time_ns(), self.index)

    def close(self) -> None:
        """Nothing to release."""
        self.opened = False
