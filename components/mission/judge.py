"""A goal judged, pure: what one look at the ground truth says of the current goal (``judge``). The mission's
worker calls it on every compute; the rules are the paper's (d_g, t_out) and the simulator's at-fault count."""

from __future__ import annotations

from enum import StrEnum

from rclaser.interfaces.messages import NavStateName


class Verdict(StrEnum):
    """What becomes of the current goal: finished (``reached`` or one of the failures), sent again, or pending."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    NAVIGATOR_FAILED = "navigator-failed"
    RESEND = "resend"
    PENDING = "pending"

    @property
    def finished(self) -> bool:
        """True if the goal is over (reached or failed)."""
        return self not in (Verdict.RESEND, Verdict.PENDING)


def judge(*, distance_mm: float, elapsed_s: float, tolerance_mm: float, timeout_s: float, collided: bool,
          nav_state: str) -> Verdict:
    """The current goal's verdict, in this order: ``REACHED`` when the robot's true centre is within
    ``tolerance_mm`` (d_g) of it no later than ``timeout_s`` (t_out) after it was given (``elapsed_s``), even in
    the tick of a collision; ``COLLISION`` on an at-fault collision since the last look (``collided``);
    ``TIMEOUT`` past t_out; ``NAVIGATOR_FAILED`` when the navigator says FAILED; ``RESEND`` when it says REACHED
    by its odometry while the truth says not yet; else ``PENDING``."""
    if distance_mm <= tolerance_mm and elapsed_s <= timeout_s:
        return Verdict.REACHED
    if collided:
        return Verdict.COLLISION
    if elapsed_s > timeout_s:
        return Verdict.TIMEOUT
    if nav_state == NavStateName.FAILED:
        return Verdict.NAVIGATOR_FAILED
    if nav_state == NavStateName.REACHED:
        return Verdict.RESEND
    return Verdict.PENDING
