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
    """Per-beam state of a TLaserData (uint8 on the wire), and what each promises about the beam's ray from the
    scan's origin (every reader -- navigator, ROS 2 bridge, Foxglove export, viewer -- takes these promises from
    ``known_free`` and ``obstacle_range`` rather than re-deriving them):

    - HIT: an obstacle seen now (by a sensor's latest reading) at ``dist`` -- the beam's own, or one of the local
      map's columns a sensor marks now that the ray crosses (its cells are coarser than a beam: nearer, never
      farther); the ray is known free from ``near`` up to it.
    - FREE: no obstacle seen, and the ray known free from ``near`` out to ``dist``; beyond ``dist`` unknown.
    - UNKNOWN: nothing is known along the ray (no fresh sensor sees it and nothing known free reaches it); ``dist``
      is the maximum range and ``near`` = ``dist``: free nowhere.
    - REMEMBERED: an obstacle at ``dist`` that no sensor sees now but the local map still holds (the paper's laser
      memory, Fig. 7: a low box in a blind zone, a person who walked out of view); the ray is known free from
      ``near`` up to it when ``near`` < ``dist``.

    ``near``, for every state: where the known-free part of the ray begins. 0 means known free from the robot
    itself out (the footprint is free by construction); a larger value leaves a stretch nearer than it that is not
    known free (a blind zone: a sensor's minimum range, the floor its body hides). A 2D laser's near is its minimum
    range.
    """

    HIT = 0
    FREE = 1
    UNKNOWN = 2
    REMEMBERED = 3


def known_free(state: np.ndarray, dist: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (N,) float64 mm per beam: the stretch of its ray known free, from lo to hi (empty, lo > hi, where
    nothing is: unknown beams, remembered ones with near >= dist, malformed ones -- a non-finite or negative
    range, a state that is none of the four)."""
    state = np.asarray(state).astype(np.int64, copy=False)
    dist, near = np.asarray(dist, np.float64), np.asarray(near, np.float64)
    ok = np.isfinite(dist) & np.isfinite(near) & (dist >= 0) & (near >= 0)
    seen = ok & ((state == BeamState.HIT) | (state == BeamState.FREE) | ((state == BeamState.REMEMBERED)
                                                                          & (near < dist)))
    return np.where(seen, near, np.inf), np.where(seen, dist, -np.inf)


def obstacle_range(state: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """(N,) float64 mm per beam: its obstacle (hit: seen now; remembered: held by the map), inf where there is
    none (free, unknown, malformed)."""
    state = np.asarray(state).astype(np.int64, copy=False)
    dist = np.asarray(dist, np.float64)
    ok = np.isfinite(dist) & (dist >= 0)
    return np.where(ok & ((state == BeamState.HIT) | (state == BeamState.REMEMBERED)), dist, np.inf)


@message("RoboCompLaser", version=4)
@dataclass(kw_only=True)
class TLaserData:
    """A scan: RoboComp's ``sequence<TData{angle, dist}>`` as parallel columns, plus each beam's state and near
    limit (what they promise: ``BeamState``).

    angle: (N,) float32 rad, 0 = forward (+Z), positive towards +X (clockwise from above).
    dist: (N,) float32 mm. state: (N,) uint8 BeamState. Beam i is (angle[i], dist[i]).
    near: (N,) float32 mm, where the known-free stretch of the beam begins (0: from the robot out).
    """

    MAX_BYTES = 4 * 1024 * 1024  #: a subscriber's default cap, bytes (100 000 beams)

    header: THeader = field(default_factory=THeader)
    angle: Float32Array = field(default_factory=_f32)
    dist: Float32Array = field(default_factory=_f32)
    state: UInt8Array = field(default_factory=_u8)
    near: Float32Array = field(default_factory=_f32)

    def validate(self) -> None:
        """Raise ValueError unless the four columns have one length."""
        if not (len(self.angle) == len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"angle/dist/state/near lengths differ: {len(self.angle)}/{len(self.dist)}/"
                             f"{len(self.state)}/{len(self.near)}")

    def known_free(self) -> tuple[np.ndarray, np.ndarray]:
        """Per beam the stretch known free, (lo, hi) mm (``known_free``)."""
        return known_free(self.state, self.dist, self.near)

    def obstacle_range(self) -> np.ndarray:
        """Per beam its obstacle, mm, inf where none (``obstacle_range``)."""
        return obstacle_range(self.state, self.dist)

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


@message("RoboCompLaser", version=2)
@dataclass(kw_only=True)
class TLaserDataCompact:
    """A TLaserData for another host (``pushLaserDataRemote``, hierarchical fusion between hosts): the
    constant angle column sent as ``angleMin`` + i * ``angleIncrement`` (rad, RoboComp's convention), and
    dist and near rounded to whole mm as uint16 (at most 0.5 mm off; beyond COMPACT_MAX_MM clipped). 5 bytes
    a beam instead of 13: a 360-beam scan is ~1.9 kB.

    dist, near: (N,) uint16 mm. state: (N,) uint8 BeamState.
    """

    MAX_BYTES = 4 * 1024 * 1024  #: a subscriber's default cap, bytes

    header: THeader = field(default_factory=THeader)
    angleMin: Float32 = 0.0
    angleIncrement: Float32 = 0.0
    dist: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))
    state: UInt8Array = field(default_factory=_u8)
    near: UInt16Array = field(default_factory=lambda: np.zeros(0, np.uint16))

    def validate(self) -> None:
        """Raise ValueError unless the columns have one length and the angles are finite."""
        if not (len(self.dist) == len(self.state) == len(self.near)):
            raise ValueError(f"dist/state/near lengths differ: {len(self.dist)}/{len(self.state)}/{len(self.near)}")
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
                   near=mm(scan.near))

    def laser_data(self) -> TLaserData:
        """Back to a TLaserData (float32 columns, the angles recomputed)."""
        n = len(self.dist)
        angle = (np.float64(self.angleMin) + np.float64(self.angleIncrement) * np.arange(n)).astype(np.float32)
        return TLaserData(header=self.header, angle=angle, dist=self.dist.astype(np.float32), state=self.state,
                          near=self.near.astype(np.float32))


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
