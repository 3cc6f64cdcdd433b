"""The mission's goal judging (components/mission/judge.py), a pure core: each verdict and their order."""

from __future__ import annotations

import pytest

from rclaser.components.mission.judge import Verdict, judge

RULES = dict(tolerance_mm=300.0, timeout_s=60.0)


def verdict(*, d: float = 1000.0, t: float = 10.0, collided: bool = False, nav: str = "EXECUTING") -> Verdict:
    return judge(distance_mm=d, elapsed_s=t, collided=collided, nav_state=nav, **RULES)


@pytest.mark.parametrize(("case", "expected"), [
    (dict(d=300.0), Verdict.REACHED),                     # within d_g, the boundary included
    (dict(d=300.1), Verdict.PENDING),
    (dict(d=100.0, t=60.0), Verdict.REACHED),             # at t_out exactly: still in time
    (dict(d=100.0, t=60.1), Verdict.TIMEOUT),             # there, but too late
    (dict(d=100.0, collided=True), Verdict.REACHED),      # reached in the tick of a collision: reached
    (dict(collided=True), Verdict.COLLISION),
    (dict(collided=True, t=61.0), Verdict.COLLISION),     # a collision before the timeout's word
    (dict(t=61.0, nav="FAILED"), Verdict.TIMEOUT),
    (dict(nav="FAILED"), Verdict.NAVIGATOR_FAILED),
    (dict(nav="REACHED"), Verdict.RESEND),                # its odometry says so, the truth not yet
    (dict(nav="BLOCKED"), Verdict.PENDING),
])
def test_each_verdict_in_its_order(case, expected):
    assert verdict(**case) is expected


def test_which_verdicts_finish_a_goal():
    assert {v for v in Verdict if v.finished} == {Verdict.REACHED, Verdict.COLLISION, Verdict.TIMEOUT,
                                                  Verdict.NAVIGATOR_FAILED}
    assert Verdict.NAVIGATOR_FAILED.value == "navigator-failed"  # the mission's counter mission/navigator-failed
