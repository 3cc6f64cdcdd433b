"""BLOCKED is never final: the navigator reports it with what blocks it (``blocked.what_blocks``), leaves it for a
new target at once and as soon as the way clears, and tries its recovery again while it lasts."""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.robot import RobotState, Scan
from rclaser.components.lib.scan import bin_centre_angles
from rclaser.components.navigator.blocked import side_of, what_blocks
from rclaser.components.navigator.core import BLOCKED, EXECUTING, Navigator, NavParams
from rclaser.components.navigator.geometry import ScanView
from rclaser.components.navigator.record import Inputs
from rclaser.components.navigator.rorm import Rorm
from rclaser.interfaces import messages as m

N = 360
ANGLES = bin_centre_angles(N, 2 * math.pi).astype(np.float32)
HIT, FREE, UNKNOWN = int(m.BeamState.HIT), int(m.BeamState.FREE), int(m.BeamState.UNKNOWN)


def scan_at(t: float, state: np.ndarray | int, dist: np.ndarray | float = 4000.0) -> Scan:
    return Scan(t_s=t, angle=ANGLES, dist=np.broadcast_to(np.float32(dist), (N,)).astype(np.float32).copy(),
                state=np.broadcast_to(np.uint8(state), (N,)).astype(np.uint8).copy(),
                near=np.full(N, 0.0, np.float32))


def run(nav: Navigator, *, t0: float, seconds: float, state: np.ndarray | int) -> list:
    records, t = [], t0
    while t < t0 + seconds - 1e-9:
        inputs = Inputs(now_s=t, state=RobotState(t_s=t, pose=(0.0, 0.0, 0.0)), scan=scan_at(t, state))
        command, record = nav.cycle(inputs)
        nav.applied(command, True)
        records.append(record)
        t = round(t + 0.1, 6)
    return records


def test_blocked_says_by_what_and_where_and_a_new_target_or_a_clear_way_ends_it():
    nav = Navigator(Rorm(), NavParams())
    nav.go(0.0, 3000.0, now_s=0.0)
    records = run(nav, t0=0.0, seconds=6.0, state=UNKNOWN)  # it sees nothing: it may neither drive nor turn
    assert all(r.adv == 0 and r.rot == 0 for r in records)
    blocked = [r for r in records if r.state == BLOCKED]
    assert blocked and blocked[0].elapsed_s >= NavParams().recovery.patience_s - 1e-6
    assert "unknown space" in blocked[-1].detail and "mm" in blocked[-1].detail, blocked[-1].detail
    nav.go(2000.0, 0.0, now_s=6.0)  # a new target: BLOCKED is left at once
    assert run(nav, t0=6.0, seconds=0.1, state=UNKNOWN)[0].state == EXECUTING
    run(nav, t0=6.1, seconds=5.0, state=UNKNOWN)
    assert nav.state == BLOCKED
    cleared = run(nav, t0=11.1, seconds=1.0, state=FREE)  # the way clears: it goes on by itself
    assert cleared[0].state == EXECUTING and any(r.adv > 0 or r.rot != 0 for r in cleared)


def test_blocked_tries_its_recovery_again():
    """A robot whose back is free only later: BLOCKED first (nothing to do), then, Patience later, it backs up."""
    nav = Navigator(Rorm(), NavParams())
    nav.go(0.0, 3000.0, now_s=0.0)
    ahead = np.abs(ANGLES) < math.pi / 2
    run(nav, t0=0.0, seconds=5.0, state=UNKNOWN)
    assert nav.state == BLOCKED
    back_free = np.where(ahead, UNKNOWN, FREE)  # behind it seen free now; ahead still unknown
    reasons = [r.reason for r in run(nav, t0=5.0, seconds=5.0, state=back_free)]
    assert "backing-up" in reasons, reasons


def test_what_blocks_names_the_nearest_thing_of_each_kind():
    view = ScanView(ANGLES, np.where(np.abs(ANGLES - math.pi / 2) < 0.2, 400.0, 4000.0),
                    np.where(np.abs(ANGLES - math.pi / 2) < 0.2, HIT, FREE), np.zeros(N))
    from rclaser.components.lib.footprint import Footprint

    text = what_blocks(view, Footprint(), margin=100.0, obstacles=view.obstacle_points())
    assert text.startswith("an obstacle") and "right" in text, text
    free = ScanView(ANGLES, np.full(N, 4000.0), np.full(N, FREE), np.zeros(N))
    assert what_blocks(free, Footprint(), margin=100.0, obstacles=free.obstacle_points()).startswith("nothing near")
    assert [side_of(b) for b in (0, 90, 180, -90, 45)] == ["ahead", "right", "behind", "left", "ahead-right"]
