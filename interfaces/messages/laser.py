"""RoboCompLaser: a scan (``TLaserData``), its compact form for other hosts, the laser's configuration, and what
each beam state promises (``BeamState``)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..fields import (
    Float32,
    Float32Array,
    Int32,
    String,
    UInt8Array,
    UInt16Array,
)
from .base import TBaseState
from .common import THeader
from .registry import f32 as _f32
from .registry import message
from .registry import u8 as _u8


class BeamState(enum.IntEnum):
    """Per-beam state of a TLaserData (uint8 on the wire)."""

    HIT = 0  #: obstacle at dist
    FREE = 1  #: observed free up to dist, unknown beyond
    UNKNOWN = 2  #: no fresh sensor sees this direction; dist = maxRange
    REMEMBERED = 3  #: obstacle at dist from the laser memory


@message("RoboCompLaser", version=3)
@dataclass(kw_only=True)
class TLaserData:
    """A scan: RoboComp's ``sequence<TData{angle, dist}>`` as parallel columns, plus each beam's
    state, near limit and known-free reach.

    angle: (N,) float32 rad, 0 = forward (+Z), positive towards +X (clockwise from above).
    dist: (N,) float32 mm. state: (N,) uint8 BeamState. Beam i is (angle[i], dist[i]).
    near: (N,) float32 mm, the nearest range the beam was observed at: nearer than it the beam is
    unobserved (a blind zone; hit: free from near to dist; free: free from near to dist; unknown:
    near = dist; remembered: near = dist, or nearer where the floor up to the remembered obstacle
    is known free, then free from near to dist). A 2D laser's near is its minimum range.
    freeNear: (N,) float32 mm, or empty (nothing known): how far the floor is known free along the
    beam from the scan's minimum range out, by memory rather than by this scan (laserrgbd's
    free-space grid: floor seen lately, or assumed at start-up), so a blind zone known free only in
    part is not lost; 0 where nothing is known.
    """

    MAX_BYTES = 4 * 1024 * 1024  #: a subscriber's default cap, bytes (100 000 beams)

    header: THeader = field(default_factory=THeader)
    angle: Float32Array = field(default_factory=_f32)
    dist: Float32Array = field(default_factory=_f32)
    state: UInt8Array = field(default_factory=_u8)
    near: Float32Array = field(default_factory=_f32)
    freeNear: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the four columns have one length (and freeNear it too, or none)."""
        if not (len(self.angle) == len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"angle/dist/state/near lengths differ: {len(self.angle)}/{len(self.dist)}/"
                             f"{len(self.state)}/{len(self.near)}")
        if len(self.freeNear) not in (0, len(self.angle)):
            raise ValueError(f"{len(self.freeNear)} freeNear for {len(self.angle)} beams")

    @classmethod
    def laser(cls, *, angle: np.ndarray, dist: np.ndarray, state: np.ndarray, min_range: float = 0.0,
              header: THeader | None = None) -> TLaserData:
        """A 2D laser's scan: each hit or free beam observed from ``min_range`` mm (the laser's own
        minimum range) out to dist, the others (near = dist) not at all."""
        dist = np.asarray(dist, np.float32)
        state = np.asarray(state, np.uint8)
        seen = (state == BeamState.HIT) | (state == BeamState.FREE)
        near = np.where(seen, np.minimum(np.float32(min_range), dist), dist).astype(np.float32)
        return cls(header=header or THeader(), angle=np.asarray(angle, np.float32), dist=dist, state=state,
                   near=near)

    def tdata(self) -> np.ndarray:
        """The scan as RoboComp's TLaserData: a structured (N,) array with fields angle, dist."""
        out = np.empty(len(self.angle), dtype=[("angle", "<f4"), ("dist", "<f4")])
        out["angle"], out["dist"] = self.angle, self.dist
        return out


#: the largest range a compact scan carries, mm (uint16); farther is clipped to it
COMPACT_MAX_MM = 65535


@message("RoboCompLaser")
@dataclass(kw_only=True)
class TLaserDataCompact:
    """A TLaserData for another host (``pushLaserDataRemote``, hierarchical fusion between hosts): the
    constant angle column sent as ``angleMin`` + i * ``angleIncrement`` (rad, RoboComp's convention), and
    dist, near and freeNear rounded to whole mm as uint16 (at most 0.5 mm off; beyond COMPACT_MAX_MM
    clipped). 7 bytes a beam instead of 17: a 360-beam scan is ~2.6 kB, 30 of them ~80 kB/s.

    dist, near, freeNear: (N,) uint16 mm (freeNear empty: nothing known). state: (N,) uint8 BeamState.
    """

    MAX_BYTES = 4 * 1024 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    angleMin: Float32 = 0.0
    angleIncrement: Float32 = 0.0
    dist: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))
    state: UInt8Array = field(default_factory=_u8)
    near: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))
    freeNear: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))

    def validate(self) -> None:
        """Raise ValueError unless the columns have one length (freeNear it too, or none) and the angles are
        finite."""
        if not (len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"dist/state/near lengths differ: {len(self.dist)}/{len(self.state)}/{len(self.near)}")
        if len(self.freeNear) not in (0, len(self.dist)):
            raise ValueError(f"{len(self.freeNear)} freeNear for {len(self.dist)} beams")
        if not (np.isfinite(self.angleMin) and np.isfinite(self.angleIncrement)):
            raise ValueError("angleMin/angleIncrement must be finite")

    @classmethod
    def of(cls, scan: TLaserData, *, tolerance: float = 1e-5) -> TLaserDataCompact:
        """The compact form of ``scan``; ValueError if its angles are not evenly spaced (within ``tolerance``
        rad: such a scan cannot be sent compact)."""
        n = len(scan.angle)
        a0 = float(scan.angle[0]) if n else 0.0
        step = (float(scan.angle[-1]) - a0) / (n - 1) if n > 1 else 0.0
        if n > 1 and np.abs(scan.angle - (a0 + step * np.arange(n))).max() > tolerance:
            raise ValueError("the scan's angles are not evenly spaced")

        def mm(v: np.ndarray) -> np.ndarray:
            return np.clip(np.rint(v), 0, COMPACT_MAX_MM).astype(np.uint16)

        return cls(header=scan.header, angleMin=a0, angleIncrement=step, dist=mm(scan.dist), state=scan.state,
                   near=mm(scan.near), freeNear=mm(scan.freeNear))

    def laser_data(self) -> TLaserData:
        """Back to a TLaserData (float32 columns, the angles recomputed)."""
        n = len(self.dist)
        angle = (np.float64(self.angleMin) + np.float64(self.angleIncrement) * np.arange(n)).astype(np.float32)
        return TLaserData(header=self.header, angle=angle, dist=self.dist.astype(np.float32), state=self.state,
                          near=self.near.astype(np.float32), freeNear=self.freeNear.astype(np.float32))


@message("RoboCompLaser")
@dataclass(kw_only=True)
class LaserConfData:
    """RoboComp's LaserConfData, with the unit of every field fixed.

    maxMeasures: beams per scan. maxDegrees: field of view, degrees. maxRange, minRange: mm.
    iniRange, endRange: first and last beam index (0, maxMeasures-1). cluster: readings
    merged per beam (1). sampleRate: scans per second (Hz). angleRes: rad between beams.
    angleIni: rad, angle of beam 0 (its centre).
    """

    driver: String = ""
    device: String = ""
    staticConf: Int32 = 1
    maxMeasures: Int32 = 0
    maxDegrees: Int32 = 0
    maxRange: Int32 = 0
    minRange: Int32 = 0
    iniRange: Int32 = 0
    endRange: Int32 = 0
    cluster: Int32 = 1
    sampleRate: Int32 = 0
    angleRes: Float32 = 0.0
    angleIni: Float32 = 0.0


@message("RoboCompLaser")
@dataclass(kw_only=True)
class TLaserAndBState:
    """getLaserAndBStateData: the latest scan with the base state at its time."""

    laserData: TLaserData = field(default_factory=TLaserData)
    bState: TBaseState = field(default_factory=TBaseState)

    def validate(self) -> None:
        """Validate the scan."""
        self.laserData.validate()
