"""RclaserLocalMap: the local map laserrgbd keeps of what the robot knows around itself (``TLocalMap``), as a grid of
columns in the raw odometry frame, with the obstacles seen to move."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..fields import Float32, Float32Array, Int32, UInt8Array, UInt16Array
from .common import THeader
from .registry import f32 as _f32
from .registry import message
from .registry import u8 as _u8

#: column states (TLocalMap.state)
FREE, OCCUPIED, HOLE, UNKNOWN = 0, 100, 101, 255
#: the most cells a map may state, per side
MAX_MAP_SIDE = 4096


def _u16() -> np.ndarray:
    return np.zeros(0, np.uint16)


@message("RclaserLocalMap")
@dataclass(kw_only=True)
class TLocalMap:
    """The local map at ``header.stampNs`` (this host's clock; ``header.nodeId``: the robot's base node).

    robotX, robotZ, robotAlpha: the robot's raw odometry pose at the stamp (mm, rad), so a navigator steering by a
    corrected pose knows where it stands in the map. originX, originZ: the odometry-frame corner (mm) of cell
    (0, 0); resolution: a cell's side, mm; width: cells along X, height: cells along Z; the columns are row-major,
    rows along Z: cell (jz, ix) = index jz * width + ix covers x in [originX + ix res, originX + (ix + 1) res).

    Per column (width * height,): ``state`` uint8 -- 0 free (its floor and every slice up to the robot's height
    known free), 100 occupied (something at some height up to MaxHeight), 101 a hole (floor below MinHeightNeg),
    255 unknown; ``top`` uint16 the top (mm) of its highest occupied slice (0: none); ``freeFor`` uint16 for how
    many ms after the stamp it stays free at least (the invasion front's arrival from unknown space or a moving
    obstacle through unobserved cells; 65535: as long as anyone can tell; 0: not free).

    The obstacles seen to move (K,) float32 each: centre ``obstacleX``/``obstacleZ`` mm, velocity ``obstacleVx``/
    ``obstacleVz`` mm/s, ``obstacleRadius`` mm (odometry frame).
    """

    MAX_BYTES = 64 * 1024 * 1024  #: a subscriber's default cap, bytes (a 2048 x 2048 map)

    header: THeader = field(default_factory=THeader)
    robotX: Float32 = 0.0
    robotZ: Float32 = 0.0
    robotAlpha: Float32 = 0.0
    originX: Float32 = 0.0
    originZ: Float32 = 0.0
    resolution: Float32 = 50.0
    width: Int32 = 0
    height: Int32 = 0
    state: UInt8Array = field(default_factory=_u8)
    top: UInt16Array = field(default_factory=_u16)
    freeFor: UInt16Array = field(default_factory=_u16)
    obstacleX: Float32Array = field(default_factory=_f32)
    obstacleZ: Float32Array = field(default_factory=_f32)
    obstacleVx: Float32Array = field(default_factory=_f32)
    obstacleVz: Float32Array = field(default_factory=_f32)
    obstacleRadius: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the size is possible, the columns have width * height entries each, the
        obstacle columns one length, and the pose, origin and resolution are finite (resolution > 0)."""
        if not (0 <= self.width <= MAX_MAP_SIDE and 0 <= self.height <= MAX_MAP_SIDE):
            raise ValueError(f"a {self.width} x {self.height} map: sides are 0..{MAX_MAP_SIDE} cells")
        n = self.width * self.height
        if not (len(self.state) == len(self.top) == len(self.freeFor) == n):
            raise ValueError(f"state/top/freeFor have {len(self.state)}/{len(self.top)}/{len(self.freeFor)} "
                             f"columns, {self.width} x {self.height} needs {n}")
        k = len(self.obstacleX)
        if not (len(self.obstacleZ) == len(self.obstacleVx) == len(self.obstacleVz) == len(self.obstacleRadius) == k):
            raise ValueError("the obstacle columns differ in length")
        values = (self.robotX, self.robotZ, self.robotAlpha, self.originX, self.originZ, self.resolution)
        if not all(np.isfinite(v) for v in values) or not self.resolution > 0:
            raise ValueError("pose, origin and resolution must be finite (resolution > 0)")

    def grid(self, column: str = "state") -> np.ndarray:
        """A per-column array (``state``, ``top``, ``freeFor``) as (height, width), rows along Z."""
        return np.asarray(getattr(self, column)).reshape(self.height, self.width)

    def cell_of(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(jz, ix, inside) of odometry-frame points (x, z) mm: their cells, and whether they lie in the map."""
        ix = np.floor((np.asarray(x, np.float64) - self.originX) / self.resolution).astype(np.int64)
        jz = np.floor((np.asarray(z, np.float64) - self.originZ) / self.resolution).astype(np.int64)
        inside = (ix >= 0) & (ix < self.width) & (jz >= 0) & (jz < self.height)
        return jz, ix, inside
