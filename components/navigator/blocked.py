"""What keeps the robot from moving, in words, for the log and ``pushNavState`` when it reports BLOCKED (pure).

The space a turn in place sweeps (the footprint grown by the safety distance, every heading of a full spin) and
the space just ahead and behind it are sampled against the free space the safety rule read; of the points not
known free, the nearest of each kind (a hit, an occupied column, unknown space, ...) is named, by its distance from
the robot's centre and its bearing.

Frames and units: the base frame (x right, z forward, mm); bearings in degrees as RoboComp's laser counts them
(0 ahead, positive towards +X: clockwise seen from above).
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.footprint import Footprint

from .geometry import FreeSpace

#: headings of the spin sampled, rad; how far ahead and behind the body is looked at, mm
SPIN_STEP_RAD, REACH_MM = 0.1, 300.0
#: a point not known free this near one of the scan's obstacle points is that obstacle, mm
OBSTACLE_NEAR_MM = 100.0

_SIDES = ("ahead", "ahead-right", "right", "behind-right", "behind", "behind-left", "left", "ahead-left")


def side_of(bearing_deg: float) -> str:
    """A bearing (deg, 0 ahead, positive to the right) in words: ahead, ahead-right, right, ..."""
    return _SIDES[int(((bearing_deg + 22.5) % 360) // 45)]


def sample_points(footprint: Footprint, *, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(K,) x, z mm: the outline grown by ``margin`` at every heading of a spin, and moved REACH_MM ahead and
    behind (what a turn in place, a step forward and a step back would need free)."""
    outline = footprint.outline(margin=margin)
    phi = np.arange(0.0, 2 * math.pi, SPIN_STEP_RAD)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    xs = [(c * outline[None, :, 0] + s * outline[None, :, 1]).ravel()]
    zs = [(-s * outline[None, :, 0] + c * outline[None, :, 1]).ravel()]
    for dz in (REACH_MM, -REACH_MM):
        xs.append(outline[:, 0])
        zs.append(outline[:, 1] + dz)
    return np.concatenate(xs), np.concatenate(zs)


def what_blocks(free: FreeSpace, footprint: Footprint, *, margin: float,
                obstacles: tuple[np.ndarray, np.ndarray]) -> str:
    """The nearest of each kind of thing not known free among the points a move would need (``sample_points``),
    nearest first, e.g. "a hit of the scan 330 mm right (95 deg); unknown space 380 mm behind (180 deg)". The kind
    is the free space's own word where it has one (``MapView.what_at``: an occupied column, unknown space, space a
    mover may reach, ...), else "an obstacle" near one of the scan's ``obstacles`` (x, z mm, base frame) and
    "unknown space" elsewhere. "nothing near ..." when every point is known free."""
    x, z = sample_points(footprint, margin=margin)
    blocked = ~free.known_free(x, z, footprint, margin=0.0)
    if not blocked.any():
        return "nothing near: every turn and a step each way are known free"
    bx, bz = x[blocked], z[blocked]
    what_at = getattr(free, "what_at", None)
    if what_at is not None:
        kinds = np.asarray(what_at(bx, bz))
    else:
        ox, oz = (np.asarray(o, np.float64) for o in obstacles)
        near = np.zeros(bx.shape, bool)
        if ox.size:
            near = np.hypot(bx[:, None] - ox[None, :], bz[:, None] - oz[None, :]).min(axis=1) <= OBSTACLE_NEAR_MM
        kinds = np.where(near, "an obstacle", "unknown space")
    r = np.hypot(bx, bz)
    found = []
    for kind in dict.fromkeys(kinds.tolist()):
        mask = kinds == kind
        i = int(np.flatnonzero(mask)[np.argmin(r[mask])])
        found.append((r[i], kind, math.degrees(math.atan2(bx[i], bz[i]))))
    return "; ".join(f"{kind} {dist:.0f} mm {side_of(b)} ({b:.0f} deg)" for dist, kind, b in sorted(found))
