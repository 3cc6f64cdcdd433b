"""What a scan says about the space around the robot, for the navigation cores: the footprint
(``Footprint``) and which space a scan knows free and where its obstacles are (``ScanView``).

Frames and units: the base frame (x right, z forward, mm), RoboComp's laser convention for
beams (angle rad, 0 ahead, positive towards +X, i.e. clockwise seen from above). A beam's
``near`` limit is where it starts to be observed (nearer is a blind zone).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from rclaser.interfaces import messages as m

HIT, FREE, UNKNOWN, REMEMBERED = (int(s) for s in (m.BeamState.HIT, m.BeamState.FREE, m.BeamState.UNKNOWN,
                                                     m.BeamState.REMEMBERED))
#: mm beyond the footprint's edge taken as the body band (a sensor's minimum range covers the body)
BODY_BAND = 60.0


@dataclass(frozen=True, kw_only=True)
class Footprint:
    """The robot's footprint centred on the base origin: a width (X) x depth (Z) rectangle, mm, or a
    disc of ``radius`` mm when radius > 0."""

    width: float = 500.0
    depth: float = 500.0
    radius: float = 0.0

    @property
    def sweep_radius(self) -> float:
        """The radius the footprint sweeps turning in place, mm (354 for 500 x 500)."""
        return self.radius if self.radius > 0 else math.hypot(self.width / 2, self.depth / 2)

    @property
    def half_width(self) -> float:
        """Half the footprint's width across its motion, mm (the radius for a disc)."""
        return self.radius if self.radius > 0 else self.width / 2

    @property
    def front(self) -> float:
        """The distance from the centre to the front edge, mm."""
        return self.radius if self.radius > 0 else self.depth / 2

    def outline(self, *, margin: float = 0.0, step: float = 40.0) -> np.ndarray:
        """(P, 2) points (x, z) mm on the footprint's edge grown by ``margin`` mm, at most ``step`` mm apart
        (computed once per footprint and margin; read-only)."""
        return _outline(self.width, self.depth, self.radius, float(margin), float(step))

    def contains(self, x: np.ndarray, z: np.ndarray, *, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: points (x, z) mm inside the footprint grown by ``margin`` mm (base frame)."""
        if self.radius > 0:
            return np.hypot(x, z) <= self.radius + margin
        return (np.abs(x) <= self.width / 2 + margin) & (np.abs(z) <= self.depth / 2 + margin)

    def clearance(self, x: np.ndarray, z: np.ndarray) -> float:
        """mm from the footprint's edge to the nearest of the base-frame points (x, z) mm (inf: none)."""
        if not np.size(x):
            return math.inf
        return float(np.min(np.hypot(x, z) - self.edge_distance(np.arctan2(x, z))))

    def edge_distance(self, angle: np.ndarray) -> np.ndarray:
        """(N,) mm from the centre to the footprint's edge along each angle (rad, laser convention)."""
        if self.radius > 0:
            return np.full(np.shape(angle), self.radius)
        s, c = np.abs(np.sin(angle)), np.abs(np.cos(angle))
        with np.errstate(divide="ignore"):
            return np.minimum(np.where(s > 1e-9, self.width / 2 / s, np.inf),
                              np.where(c > 1e-9, self.depth / 2 / c, np.inf))


@functools.lru_cache(maxsize=64)
def _outline(width: float, depth: float, radius: float, margin: float, step: float) -> np.ndarray:
    if radius > 0:
        r = radius + margin
        n = max(12, int(math.ceil(2 * math.pi * r / step)))
        a = np.arange(n) * (2 * math.pi / n)
        out = np.stack([r * np.sin(a), r * np.cos(a)], axis=1)
    else:
        hx, hz = width / 2 + margin, depth / 2 + margin
        nx, nz = max(2, int(math.ceil(2 * hx / step)) + 1), max(2, int(math.ceil(2 * hz / step)) + 1)
        xs, zs = np.linspace(-hx, hx, nx), np.linspace(-hz, hz, nz)
        out = np.concatenate([np.stack([xs, np.full(nx, hz)], 1), np.stack([xs, np.full(nx, -hz)], 1),
                              np.stack([np.full(nz, hx), zs], 1), np.stack([np.full(nz, -hx), zs], 1)])
    out.setflags(write=False)
    return out


class ScanView:
    """A scan prepared for the cores: its columns checked, sorted by angle, and indexable by direction.

    angle, dist, state, near: (N,) arrays as in ``TLaserData``. Raises ValueError when the columns
    differ in length or the scan is empty. A beam with a non-finite or negative distance or near
    limit, or a state that is none of the four, is taken as unknown (never free, never an obstacle).

    The beam states are used honestly (``messages.BeamState``):

    - *hit* and *remembered* beams are obstacles at their dist;
    - a *hit* or *free* beam is known free from its near limit out to its dist, nothing else is;
    - an *unknown* beam is not free anywhere; a *remembered* beam is free only from a near limit below
      its dist (laserrgbd's free-space grid knew the floor up to the remembered obstacle) to its dist;
    - the robot's own footprint is free (the robot stands there);
    - a beam is also known free from the sensor's minimum range out to its ``freeNear`` (laserrgbd's
      free-space grid: floor seen lately or assumed at start-up), never past its obstacle;
    - the *body band*, the BODY_BAND (60 mm) beyond the footprint's edge, is where a sensor's minimum
      range ends (laserrgbd's MinRange 300 mm around a 500 mm base): never observed by design, it is
      taken as free along a beam observed (or known free by memory) from within it (nothing can stand in
      a band that thin that the floor beyond was seen from); along any other beam it is not.
    """

    def __init__(self, angle: np.ndarray, dist: np.ndarray, state: np.ndarray, near: np.ndarray,
                 free_near: np.ndarray | None = None, *, footprint: Footprint | None = None,
                 band: float = BODY_BAND) -> None:
        angle = np.asarray(angle, np.float64)
        dist, near = np.asarray(dist, np.float64), np.asarray(near, np.float64)
        free_near = np.zeros(len(angle)) if free_near is None or len(free_near) == 0 else \
            np.asarray(free_near, np.float64)
        state = np.asarray(state).astype(np.int64, copy=False)
        if not len(angle) == len(dist) == len(state) == len(near) == len(free_near) or len(angle) == 0:
            raise ValueError(f"scan of {len(angle)} angles, {len(dist)} dists, {len(state)} states, "
                             f"{len(near)} near limits")
        bad = ~(np.isfinite(angle) & np.isfinite(dist) & np.isfinite(near) & (dist >= 0) & (near >= 0)
                & (state >= HIT) & (state <= REMEMBERED))
        state = np.where(bad, UNKNOWN, state)
        angle = np.where(np.isfinite(angle), angle, 0.0)
        if len(angle) > 1 and not bool((np.diff(angle) >= 0).all()):
            order = np.argsort(angle, kind="stable")
            angle, state, dist, near, bad = angle[order], state[order], dist[order], near[order], bad[order]
            free_near = free_near[order]
        self.angle, self.state = angle, state
        self.dist = np.where(bad, 0.0, dist)
        self.near = np.where(bad, np.inf, near)
        n = len(self.angle)
        steps = np.diff(self.angle)
        self.resolution = float(steps.mean()) if n > 1 else 2 * math.pi
        #: evenly spaced beams: a direction's beam is found by arithmetic, not by search
        self.uniform = n > 1 and bool(np.abs(steps - self.resolution).max() < 1e-4)
        span = float(self.angle[-1] - self.angle[0]) + self.resolution
        self.full_circle = span >= 2 * math.pi - 1e-3
        seen = (self.state == HIT) | (self.state == FREE) | ((self.state == REMEMBERED) & (self.near < self.dist))
        #: (N,) how far from the centre the body band reaches along each beam, mm
        self.band_to = (footprint.edge_distance(self.angle) if footprint is not None else np.zeros(n)) + band
        #: (N,) known free from free_lo to free_hi mm along each beam (empty where free_hi < free_lo)
        self.free_lo = np.where(seen, np.where(self.near <= self.band_to, 0.0, self.near), np.inf)
        self.free_hi = np.where(seen, self.dist, -np.inf)
        #: (N,) known free by memory from the sensor's minimum range (and the body band before it) out to
        #: grid_hi mm (laserrgbd's freeNear)
        self.grid_hi = np.where(np.isfinite(free_near) & (free_near > 0), np.minimum(free_near, np.where(
            (self.state == HIT) | (self.state == REMEMBERED), self.dist, np.inf)), -np.inf)
        #: (N,) obstacle distance per beam (hit, remembered), inf elsewhere
        self.obstacle = np.where((self.state == HIT) | (self.state == REMEMBERED), self.dist, np.inf)

    @classmethod
    def of(cls, scan: object, *, footprint: Footprint | None = None) -> ScanView:
        """From anything with angle, dist, state, near (a TLaserData, a ``lib.robot.Scan``); with the
        footprint, the body band is taken as free where the scan is observed from it."""
        free_near = getattr(scan, "free_near", None)
        if free_near is None:
            free_near = getattr(scan, "freeNear", None)
        return cls(scan.angle, scan.dist, scan.state, scan.near, free_near,  # type: ignore[attr-defined]
                   footprint=footprint)

    def beams_at(self, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For directions (rad): the two beams around each (indices, (K,) each) and whether the
        direction lies within the scan's field of view at all."""
        a = np.asarray(angle, np.float64)
        n = len(self.angle)
        if self.full_circle:
            a = (a - self.angle[0]) % (2 * math.pi) + self.angle[0]
        if self.uniform:
            hi = np.floor((a - self.angle[0]) / self.resolution).astype(np.int64) + 1
        else:
            hi = np.searchsorted(self.angle, a)
        lo = hi - 1
        inside = np.ones(a.shape, bool)
        if self.full_circle:
            lo, hi = lo % n, hi % n
        else:
            half = self.resolution / 2
            inside = (a >= self.angle[0] - half) & (a <= self.angle[-1] + half)
            lo, hi = np.clip(lo, 0, n - 1), np.clip(hi, 0, n - 1)
        return lo, hi, inside

    def known_free(self, x: np.ndarray, z: np.ndarray, footprint: Footprint | None = None, *,
                   margin: float = 0.0) -> np.ndarray:
        """(K,) bool: base-frame points (x, z) mm that the scan knows free -- free along both beams
        around their direction -- or inside ``footprint`` grown by ``margin`` (where the robot stands)."""
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        r = np.hypot(x, z)
        lo, hi, inside = self.beams_at(np.arctan2(x, z))
        def free(i: np.ndarray) -> np.ndarray:
            observed = (self.free_lo[i] <= r) & (r <= self.free_hi[i])
            remembered = r <= self.grid_hi[i]  # from the sensor's minimum range out, the body band before it
            return observed | remembered

        ok = inside & free(lo) & free(hi)
        if footprint is not None:
            ok |= footprint.contains(x, z, margin=margin)
        return ok

    def obstacle_ranges(self, *, unknown_range: float = 0.0) -> np.ndarray:
        """(N,) mm per beam: its obstacle (hit, remembered), with ``unknown_range`` > 0 a virtual obstacle
        that far along every unknown beam (what a direction planner must steer away from; the safety
        rule keeps the robot out of unknown space anyway); inf where there is none."""
        if unknown_range > 0:
            return np.where(self.state == UNKNOWN, np.minimum(self.obstacle, unknown_range), self.obstacle)
        return self.obstacle

    def obstacle_points(self, *, unknown_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) mm of the beams' ``obstacle_ranges``."""
        d = self.obstacle_ranges(unknown_range=unknown_range)
        keep = np.isfinite(d)
        a = self.angle[keep]
        return d[keep] * np.sin(a), d[keep] * np.cos(a)
