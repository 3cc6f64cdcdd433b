"""The safety rule every navigator command passes through (pure; no clock, no bus): never command a
speed from which the footprint could not stop inside known free space (``govern``), never turn in
place through space not known free (``turn_clear``), never reverse; and the speed ramps (``ramp``).

Frames and units: base frame, mm, rad, s; positive rot turns towards +X (clockwise from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rclaser.components.lib.footprint import Footprint

from .geometry import FreeSpace


@dataclass(frozen=True, kw_only=True)
class SafetyLimits:
    """safety_distance mm; deceleration mm/s^2 (the weaker of the navigator's and the base's);
    rot_deceleration rad/s^2 (likewise);
    latency_s s (scan age + Period + transport); horizon mm: the longest arc checked (a speed needing
    more is capped to what the horizon allows); step mm between the swept poses checked."""

    safety_distance: float = 100.0
    deceleration: float = 600.0
    rot_deceleration: float = 2.0
    latency_s: float = 0.25
    horizon: float = 2500.0
    step: float = 25.0


def stopping_distance(adv: float, *, latency_s: float, deceleration: float) -> float:
    """mm travelled from a command of adv mm/s until stopped: the latency at adv, then braking."""
    adv = max(0.0, adv)
    return adv * latency_s + adv * adv / (2.0 * deceleration)


def speed_for_distance(length: float, *, latency_s: float, deceleration: float) -> float:
    """The largest adv mm/s whose stopping distance is at most ``length`` mm (0 for length <= 0)."""
    if length <= 0:
        return 0.0
    a, t = deceleration, latency_s
    return a * (-t + math.sqrt(t * t + 2.0 * length / a))


def arc_poses(curvature: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (x, z mm, heading rad) after arc lengths s (mm) from the origin at ``curvature``
    (1/mm, rot/adv; positive turns towards +X), in the base frame."""
    phi = curvature * s
    if abs(curvature) < 1e-9:
        return np.zeros_like(s), s.copy(), np.zeros_like(s)
    return (1.0 - np.cos(phi)) / curvature, np.sin(phi) / curvature, phi


def _swept_ok(view: FreeSpace, footprint: Footprint, x: np.ndarray, z: np.ndarray, phi: np.ndarray, *,
              margin: float) -> np.ndarray:
    """(S,) bool per pose (x, z mm, heading phi rad; base frame): its edge known free (inside the current
    footprint is free), and its edge grown by ``margin`` known free outside the current footprint grown
    the same."""
    c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
    ok = np.ones(x.shape, bool)
    for grow in (0.0, margin):
        outline = footprint.outline(margin=grow)
        px = c * outline[None, :, 0] + sn * outline[None, :, 1] + x[:, None]
        pz = -sn * outline[None, :, 0] + c * outline[None, :, 1] + z[:, None]
        ok &= view.known_free(px.ravel(), pz.ravel(), footprint, margin=grow).reshape(px.shape).all(axis=1)
    return ok


def free_arc_length(view: FreeSpace, footprint: Footprint, *, curvature: float, limits: SafetyLimits,
                    needed: float | None = None) -> float:
    """The longest arc (mm) along ``curvature`` that the footprint can sweep by the rule (``_swept_ok``),
    checked up to ``needed`` mm (None: the horizon) and one step more."""
    reach = limits.horizon if needed is None else min(limits.horizon, needed + limits.step)
    s = np.arange(limits.step, reach + limits.step / 2, limits.step)
    if s.size == 0:
        return 0.0
    x, z, phi = arc_poses(curvature, s)
    bad = np.flatnonzero(~_swept_ok(view, footprint, x, z, phi, margin=limits.safety_distance))
    if bad.size == 0:
        return float(s[-1])
    return float(s[bad[0] - 1]) if bad[0] > 0 else 0.0


def stopping_angle(rot: float, *, latency_s: float, rot_deceleration: float) -> float:
    """rad turned from a command of rot rad/s until stopped (signed as rot)."""
    w = abs(rot)
    return math.copysign(w * latency_s + w * w / (2.0 * rot_deceleration), rot)


def turn_clear(view: FreeSpace, footprint: Footprint, *, rot: float, limits: SafetyLimits) -> bool:
    """May the robot turn in place at ``rot`` rad/s: the footprint swept over the rotation it makes
    before it could stop (the latency at rot, then braking; a whole spin sweeps the disc of
    ``Footprint.sweep_radius``, 354 mm for 500 x 500) known free by the rule, unknown counted as
    blocked. Checked again every cycle."""
    if rot == 0.0:
        return True
    angle = stopping_angle(rot, latency_s=limits.latency_s, rot_deceleration=limits.rot_deceleration)
    n = max(2, int(math.ceil(abs(angle) / 0.05)))
    phi = np.linspace(0.0, angle, n + 1)[1:]
    zeros = np.zeros_like(phi)
    return bool(_swept_ok(view, footprint, zeros, zeros, phi, margin=limits.safety_distance).all())


@dataclass(frozen=True)
class Allowed:
    """What the rule allowed: adv mm/s, rot rad/s, the free arc it measured (mm; inf when not
    driving forward) and whether it cut the command (limited) or refused a turn in place."""

    adv: float
    rot: float
    free_arc: float
    limited: bool
    rotation_refused: bool = False


def govern(view: FreeSpace, footprint: Footprint, adv: float, rot: float, *, limits: SafetyLimits) -> Allowed:
    """The fastest command along the wanted arc (adv mm/s, rot rad/s) that the rule allows.

    The rule: never command a speed from which the footprint could not stop inside known free space
    less ``safety_distance``. At adv mm/s the robot goes on for the latency (the scan's age, the Period
    and the transport) and then brakes at the weaker of the navigator's and the base's deceleration, so
    it needs ``adv * latency + adv**2 / (2 * deceleration)`` mm of arc (``stopping_distance``). The
    footprint is swept along the commanded arc (braking both wheels keeps the curvature): at every pose
    its edge must be known free (``FreeSpace.known_free``: the local map's columns free for long enough, or a
    scan's beams observed beyond their near limit and before their obstacle; where the robot stands now is
    free), and its edge grown by the safety distance must be known free wherever it leaves the current
    footprint grown the same (the margin is asked of the space the robot moves into, not of what is beside it
    already). A limited speed keeps the arc: adv and rot are scaled together. A turn in place (adv < 1 mm/s) is
    allowed only by ``turn_clear``. A negative adv is taken as 0: the navigator never reverses.
    """
    if not (math.isfinite(adv) and math.isfinite(rot)):
        return Allowed(0.0, 0.0, 0.0, True)
    adv = max(0.0, adv)
    if adv < 1.0:  # a turn in place (or nothing)
        if rot == 0.0:
            return Allowed(0.0, 0.0, math.inf, False)
        ok = turn_clear(view, footprint, rot=rot, limits=limits)
        return Allowed(0.0, rot if ok else 0.0, math.inf, not ok, rotation_refused=not ok)
    curvature = rot / adv
    needed = stopping_distance(adv, latency_s=limits.latency_s, deceleration=limits.deceleration)
    length = free_arc_length(view, footprint, curvature=curvature, limits=limits, needed=needed)
    top = speed_for_distance(length, latency_s=limits.latency_s, deceleration=limits.deceleration)
    if top >= adv:
        return Allowed(adv, rot, length, False)
    scale = top / adv
    return Allowed(top, rot * scale, length, True)


def ramp(current: float, target: float, *, dt: float, accel: float, decel: float) -> float:
    """``current`` moved towards ``target`` by at most accel * dt when speeding up (|v| grows) and
    decel * dt when slowing down."""
    if abs(target) > abs(current) and (target >= 0) == (current >= 0):
        step = accel * dt
    else:
        step = decel * dt
    return current + max(-step, min(step, target - current))
