"""What a scan says about the space around the robot, for the navigation cores: which space it knows free and
where its obstacles are (``ScanView``), as its beam states promise (``messages.BeamState``).

Frames and units: the base frame (x right, z forward, mm), RoboComp's laser convention for
beams (angle rad, 0 ahead, positive towards +X, i.e. clockwise seen from above). A beam's
``near`` limit is where it starts to be observed (nearer is a blind zone).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.interfaces import messages as m

HIT, FREE, UNKNOWN, REMEMBERED = (int(s) for s in (m.BeamState.HIT, m.BeamState.FREE, m.BeamState.UNKNOWN,
                                                     m.BeamState.REMEMBERED))


class FreeSpace(Protocol):
    """What the safety rule asks of a view of the space around the robot (a ``ScanView``, a ``mapfree.MapView``)."""

    def known_free(self, x: np.ndarray, z: np.ndarray, footprint: Footprint | None = None, *,
                   margin: float = 0.0) -> np.ndarray:
        """(K,) bool: base-frame points (x, z) mm known free, or inside ``footprint`` grown by ``margin``."""


class ScanView:
    """A scan prepared for the cores: its columns checked, sorted by angle, and indexable by direction.

    angle, dist, state, near: (N,) arrays as in ``TLaserData``. Raises ValueError when the columns
    differ in length or the scan is empty. What each beam knows is what its state promises
    (``messages.BeamState``: ``known_free`` and ``obstacle_range``), nothing else -- a malformed beam is
    unknown; and the robot's own footprint is free (the robot stands there). With ``unknown_free``
    (``UnknownSpace = free``) every beam is taken as free from the robot out to its obstacle (an unknown beam:
    out to its dist), as the paper's navigator did.
    """

    def __init__(self, angle: np.ndarray, dist: np.ndarray, state: np.ndarray, near: np.ndarray, *,
                 unknown_free: bool = False) -> None:
        angle = np.asarray(angle, np.float64)
        dist, near = np.asarray(dist, np.float64), np.asarray(near, np.float64)
        state = np.asarray(state).astype(np.int64, copy=False)
        if not len(angle) == len(dist) == len(state) == len(near) or len(angle) == 0:
            raise ValueError(f"scan of {len(angle)} angles, {len(dist)} dists, {len(state)} states, "
                             f"{len(near)} near limits")
        bad = ~(np.isfinite(angle) & np.isfinite(dist) & np.isfinite(near) & (dist >= 0) & (near >= 0)
                & (state >= HIT) & (state <= REMEMBERED))
        state = np.where(bad, UNKNOWN, state)
        angle = np.where(np.isfinite(angle), angle, 0.0)
        if len(angle) > 1 and not bool((np.diff(angle) >= 0).all()):
            order = np.argsort(angle, kind="stable")
            angle, state, dist, near, bad = angle[order], state[order], dist[order], near[order], bad[order]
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
        #: (N,) known free from free_lo to free_hi mm along each beam (empty where free_hi < free_lo)
        self.free_lo, self.free_hi = m.known_free(self.state, self.dist, self.near)
        #: (N,) obstacle distance per beam (hit, remembered), inf elsewhere
        self.obstacle = m.obstacle_range(self.state, self.dist)
        self.unknown_free = unknown_free
        if unknown_free:
            self.free_lo = np.zeros(n)
            self.free_hi = np.where(np.isfinite(self.obstacle), self.obstacle, self.dist)

    @classmethod
    def of(cls, scan: object, *, unknown_free: bool = False) -> ScanView:
        """From anything with angle, dist, state, near (a TLaserData, a ``lib.robot.Scan``)."""
        return cls(scan.angle, scan.dist, scan.state, scan.near,  # type: ignore[attr-defined]
                   unknown_free=unknown_free)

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
            return (self.free_lo[i] <= r) & (r <= self.free_hi[i])

        ok = inside & free(lo) & free(hi)
        if footprint is not None:
            ok |= footprint.contains(x, z, margin=margin)
        return ok

    def obstacle_ranges(self, *, unknown_range: float = 0.0) -> np.ndarray:
        """(N,) mm per beam: its obstacle (hit, remembered), with ``unknown_range`` > 0 a virtual obstacle
        that far along every unknown beam (what a direction planner must steer away from; the safety
        rule keeps the robot out of unknown space anyway; not with ``unknown_free``: unknown is free then); inf where
        there is none."""
        if unknown_range > 0 and not self.unknown_free:
            return np.where(self.state == UNKNOWN, np.minimum(self.obstacle, unknown_range), self.obstacle)
        return self.obstacle

    def obstacle_points(self, *, unknown_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) mm of the beams' ``obstacle_ranges``."""
        d = self.obstacle_ranges(unknown_range=unknown_range)
        keep = np.isfinite(d)
        a = self.angle[keep]
        return d[keep] * np.sin(a), d[keep] * np.cos(a)
