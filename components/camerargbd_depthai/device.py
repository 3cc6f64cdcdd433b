"""The small device interface the driver talks to, and the pure parts of a depth camera's setup.

A ``DepthDevice`` yields ``DeviceFrame``s: z-depth in mm (H, W) uint16 aligned to the colour camera, 0 =
no data, its optional colour image (H, W, 3) BGR8, the capture time (ns, this host's wall clock) and
the device's frame number; ``intrinsics`` are those of the frames it yields. ``oak.OakDevice`` is the
depthai implementation, ``fake.FakeDevice`` a stand-in that yields recorded frames (and fails on cue).
Frames: the camera's (X right, Y up, Z forward, mm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rclaser.components.lib.camera import PinholeCamera, decimated  # noqa: F401 - re-exported

#: the on-device median filter's kernels (0: off)
MEDIAN_KERNELS = (0, 3, 5, 7)


class DeviceError(RuntimeError):
    """The device is absent, was unplugged, or failed; the driver retries."""


@dataclass(frozen=True, kw_only=True)
class DepthSettings:
    """What the .conf asks of the device: the aligned depth's output size (px, before decimation), frames
    per second, the on-device filters and the decimation factor (1: none)."""

    width: int = 640
    height: int = 400
    fps: float = 30.0
    median: int = 7
    speckle: bool = True
    speckle_range: int = 50
    temporal: bool = False
    spatial: bool = False
    decimation: int = 1
    colour: bool = False

    def __post_init__(self) -> None:
        if self.median not in MEDIAN_KERNELS:
            raise ValueError(f"MedianFilter must be one of {MEDIAN_KERNELS}, got {self.median}")
        if not 1 <= self.decimation <= 4:
            raise ValueError(f"Decimation must be 1..4, got {self.decimation}")
        if self.width % self.decimation or self.height % self.decimation:
            raise ValueError(f"{self.width}x{self.height} is not divisible by Decimation {self.decimation}")

    @property
    def output_size(self) -> tuple[int, int]:
        """(width, height) px of the frames after decimation."""
        return self.width // self.decimation, self.height // self.decimation


def from_matrix(k: np.ndarray | list, *, width: int, height: int) -> PinholeCamera:
    """A camera from a 3x3 intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] at width x height px."""
    k = np.asarray(k, float)
    return PinholeCamera(width=width, height=height, fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]),
                         cy=float(k[1, 2]))


@dataclass(frozen=True)
class DeviceFrame:
    """One frame: depth (H, W) uint16 mm, colour (H, W, 3) uint8 BGR or None, capture ns (host wall
    clock), the device's frame number."""

    depth: np.ndarray
    colour: np.ndarray | None
    stamp_ns: int
    number: int


class DepthDevice(Protocol):
    """A depth camera the driver can open, read and close; every failure is a ``DeviceError``."""

    serial: str

    def open(self) -> PinholeCamera:
        """Connect and start streaming; the intrinsics of the frames it will yield."""

    def read(self, timeout_s: float) -> DeviceFrame | None:
        """The next frame, or None when none came within ``timeout_s``."""

    def close(self) -> None:
        """Stop streaming and release the device (never raises)."""


@dataclass(frozen=True)
class DeviceInfo:
    """A connected device: its serial (DeviceId), name and state as the library reports them."""

    serial: str
    name: str
    state: str
