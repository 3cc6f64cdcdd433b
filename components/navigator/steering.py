"""How a decision is turned into a command the safety rule can let through (pure): a turn in place the rule
forbids one way made the other way round, or as a tight forward arc (``other_way``); a refused arc replaced by a
straighter one towards the same side (``arc_fallback``).

Frames and units: the base frame, rad; speeds mm/s and rad/s (positive rot turns towards +X).
"""

from __future__ import annotations

import math

from rclaser.components.lib.footprint import Footprint

from .decision import Decision, Observation
from .geometry import FreeSpace
from .safety import Allowed, SafetyLimits, govern

#: a turn in place refused both ways is tried as an arc at this advance, mm/s (the safety rule still decides)
CREEP_ADV = 120.0
#: a refused arc: the fractions of its rotation tried instead, in order (straighter towards the same side)
ARC_FALLBACK = (0.6, 0.3, 0.0)


def other_way(d: Decision, obs: Observation, *, kept: float) -> tuple[Decision, float]:
    """The decision to command and the way (+1, -1; 0: none) a turn towards a direction behind is now kept.

    A turn in place the safety rule forbids on its side but allows on the other, towards a direction behind the
    robot (or a spin with none): made the other way round; refused both ways: made as a tight forward arc
    (CREEP_ADV). Once a way is taken (``kept``) it is kept while the direction stays behind and that way stays
    allowed (else the robot would swing back and forth as the direction passes behind it)."""
    if d.adv >= 1.0 or d.rot == 0.0:
        return d, 0.0
    right, left = obs.can_turn_right, obs.can_turn_left
    if not (right or left):  # no turn in place either way: turn while creeping forward, if the rule allows it
        return Decision(adv=min(CREEP_ADV, obs.max_adv), rot=math.copysign(obs.max_rot, d.rot), direction=d.direction,
                        subgoal=d.subgoal, reason=f"{d.reason}/arc"), kept
    if d.direction is not None and abs(d.direction) < math.pi / 2:
        return d, 0.0
    allowed = {1.0: right, -1.0: left}
    sign = math.copysign(1.0, d.rot)
    flipped = Decision(adv=d.adv, rot=-d.rot, direction=d.direction, subgoal=d.subgoal, reason=f"{d.reason}/other-way")
    if kept and kept != sign and allowed[kept]:
        return flipped, kept
    if not allowed[sign] and allowed[-sign]:
        return flipped, -sign
    return d, sign


def arc_fallback(free: FreeSpace, footprint: Footprint, adv: float, rot: float, *,
                 limits: SafetyLimits) -> tuple[Allowed, bool]:
    """The rule's verdict on the wanted arc (adv mm/s, rot rad/s) and whether a fallback replaced it: a refused arc
    (its corner would sweep into something) is tried at the straighter ARC_FALLBACK fractions of its rotation --
    the first the rule lets through at half the wanted speed, else the one it lets go fastest."""
    allowed = govern(free, footprint, adv, rot, limits=limits)
    if adv < 1.0 or rot == 0.0 or allowed.adv >= 0.5 * adv:
        return allowed, False
    fell_back = False
    for f in ARC_FALLBACK:
        other = govern(free, footprint, adv, rot * f, limits=limits)
        if other.adv > allowed.adv:
            allowed, fell_back = other, True
        if allowed.adv >= 0.5 * adv:
            break
    return allowed, fell_back
