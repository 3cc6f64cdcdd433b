"""Yielding to people by prediction (pure; no clock): the safety rule assumes the world stands still while the robot
stops, and a person walking at 1.2 m/s covers a metre in the time a robot takes to notice and brake. So the robot
predicts: each obstacle the local map saw move (its centre, velocity and radius, ``TLocalMap``'s movers) goes on in
a straight line, the robot goes on along the arc it wants, and where the two come within ``pass_mm`` of each other
inside ``horizon_s`` the robot slows (the conflict is ``stop_s`` or more away) or stops (it is nearer).

Not a radius: a person walking by, or standing 400 mm off, never crosses the robot's path and never stops it; a
person stepping into its path stops it before contact, which then is the person's doing.

Frames and units: the movers in the map's frame (the raw odometry frame), the robot's pose in that frame; mm, mm/s,
rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose

from .safety import arc_poses


@dataclass(frozen=True, kw_only=True)
class YieldParams:
    """horizon_s: how far ahead paths are predicted; stop_s: a conflict sooner than this stops the robot (later ones
    slow it in proportion); pass_mm: the least gap kept between the footprint's edge and a mover's edge; step_s:
    the prediction's time step."""

    horizon_s: float = 2.0
    stop_s: float = 1.0
    pass_mm: float = 150.0
    step_s: float = 0.1


@dataclass(frozen=True)
class Yield:
    """What the prediction says: ``scale`` of the wanted speed (1: go on, 0: stop), the first conflict's time (s;
    inf: none) and the mover's index (-1: none)."""

    scale: float
    conflict_s: float
    mover: int


GO = Yield(1.0, math.inf, -1)


def predict_yield(movers: np.ndarray, *, pose: Pose, adv: float, rot: float, footprint: Footprint,
                  age_s: float = 0.0, params: YieldParams = YieldParams()) -> Yield:
    """The yield for the wanted command (adv mm/s, rot rad/s) from ``pose`` (the robot now, in the movers' frame)
    among ``movers`` (K, 5: x, z mm, vx, vz mm/s, radius mm, as they were ``age_s`` s ago). A mover already within
    ``pass_mm`` of a robot that stands still is not the robot's to avoid by stopping, but moving towards it is: it
    counts only where the robot's motion brings the two nearer."""
    if len(movers) == 0 or (adv <= 0.0 and rot == 0.0):
        return GO
    t = np.arange(0.0, params.horizon_s + params.step_s / 2, params.step_s)
    # the robot along its arc, in its frame now (constant speeds)
    s = max(adv, 0.0) * t
    if adv > 1.0:
        rx, rz, rphi = arc_poses(rot / adv, s)
    else:
        rx, rz, rphi = np.zeros_like(t), np.zeros_like(t), rot * t
    # the movers in the robot's frame now, then along their lines: (K, T)
    x0, z0, a0 = pose
    c, sn = math.cos(a0), math.sin(a0)
    dx, dz = movers[:, 0] - x0, movers[:, 1] - z0
    bx, bz = c * dx - sn * dz, sn * dx + c * dz
    bvx, bvz = c * movers[:, 2] - sn * movers[:, 3], sn * movers[:, 2] + c * movers[:, 3]
    tt = t[None, :] + age_s
    mx, mz = bx[:, None] + bvx[:, None] * tt, bz[:, None] + bvz[:, None] * tt
    # each mover in the robot's frame at each time: the gap from the footprint's edge to the mover's edge
    ex, ez = mx - rx[None, :], mz - rz[None, :]
    cp, sp = np.cos(rphi)[None, :], np.sin(rphi)[None, :]
    lx, lz = cp * ex - sp * ez, sp * ex + cp * ez
    gap = np.hypot(lx, lz) - footprint.edge_distance(np.arctan2(lx, lz)) - movers[:, 4:5]
    # what standing still would leave: the robot is answerable only for closing the gap itself
    still = np.hypot(mx, mz) - footprint.edge_distance(np.arctan2(mx, mz)) - movers[:, 4:5]
    conflict = (gap < params.pass_mm) & (gap < still - 1.0)
    if not conflict.any():
        return GO
    k, j = np.unravel_index(int(np.argmax(np.where(conflict, -t[None, :], -np.inf))), conflict.shape)
    tc = float(t[j])
    if tc < params.stop_s:
        return Yield(0.0, tc, int(k))
    return Yield(min(1.0, tc / params.horizon_s), tc, int(k))
