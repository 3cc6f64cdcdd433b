"""The simulated differential base: limits, acceleration, watchdog, kinematics, odometry."""

from __future__ import annotations

import math

import pytest

from rclaser.components.lib.pose import arc
from rclaser.components.simulator.base import BaseLimits, DifferentialBase

DT = 0.01


def run(base: DifferentialBase, seconds: float, *, t0: float = 0.0, command=None) -> float:
    t = t0
    for _ in range(round(seconds / DT)):
        t += DT
        if command:
            base.command(*command, now_s=t)
        base.step(DT, now_s=t)
    return t


def test_speed_above_the_limit_is_clamped_and_counted():
    base = DifferentialBase(limits=BaseLimits(max_adv=500, max_rot=1.0))
    assert base.command(900, -3, now_s=0) == (500, -1.0)
    assert base.clamped == 1
    assert base.command(100, 0.5, now_s=0) == (100, 0.5) and base.clamped == 1
    with pytest.raises(ValueError, match="finite"):
        base.command(float("nan"), 0, now_s=0)


def test_acceleration_is_bounded():
    base = DifferentialBase(limits=BaseLimits(max_adv=600, max_acc=400, max_rot=2, max_rot_acc=1.0))
    base.command(600, 2.0, now_s=0)
    base.step(0.5, now_s=0.1)
    assert base.adv == pytest.approx(200) and base.rot == pytest.approx(0.5)
    run(base, 2.0, t0=0.1, command=(600, 2.0))
    assert base.adv == pytest.approx(600) and base.rot == pytest.approx(2.0)


def test_watchdog_stops_a_base_without_fresh_commands():
    base = DifferentialBase(limits=BaseLimits(watchdog_s=0.5, max_acc=10000, max_rot_acc=100))
    base.command(300, 0.2, now_s=0.0)
    t = run(base, 0.4)  # within the watchdog: still moving
    assert base.adv == pytest.approx(300) and base.is_moving
    run(base, 0.3, t0=t)  # the last command is now older than 0.5 s
    assert base.adv == 0 and base.rot == 0 and not base.is_moving


def test_straight_line_and_heading_convention():
    base = DifferentialBase(limits=BaseLimits(max_acc=1e9), pose=(0, 0, math.pi / 2))
    run(base, 1.0, command=(500, 0))
    x, z, a = base.pose
    # alpha = pi/2 faces +X; the first step averages 0 and 500 mm/s (speed ramps within a step)
    assert x == pytest.approx(500 - 250 * DT, abs=1e-6) and z == pytest.approx(0, abs=1e-6)


def test_full_circle_returns_to_the_start():
    x, z, a = arc((100, 200, 0.3), 400, 0.5, 2 * math.pi / 0.5)
    assert (x, z) == pytest.approx((100, 200), abs=1e-6) and a == pytest.approx(0.3)  # wrapped to [-pi, pi)
    # positive rotation turns clockwise seen from above: moving forward (+z) it drifts to +x
    x, z, _ = arc((0, 0, 0), 400, 0.5, 0.5)
    assert x > 0 and z > 0


def test_odometry_is_exact_without_noise_and_seeded_with_noise():
    clean = DifferentialBase(limits=BaseLimits(max_acc=1e9, max_rot_acc=1e9))
    run(clean, 2.0, command=(400, 0.3))
    assert clean.odometry == pytest.approx(clean.pose)
    noisy = [DifferentialBase(limits=BaseLimits(odom_dist_noise=0.05, odom_rot_noise=0.05), seed=s) for s in (1, 1, 2)]
    for b in noisy:
        run(b, 2.0, command=(400, 0.3))
    assert noisy[0].odometry == noisy[1].odometry  # same seed, same drift
    assert noisy[0].odometry != noisy[2].odometry
    assert noisy[0].odometry != pytest.approx(noisy[0].pose, abs=1e-3)
    assert noisy[0].pose == noisy[2].pose  # noise is in the odometry only, never in the truth


def test_odometer_calls_and_base_state():
    base = DifferentialBase(limits=BaseLimits(max_acc=1e9, max_rot_acc=1e9))
    run(base, 0.5, command=(200, 0.0))
    base.set_odometer(1000, 2000, 0.5)
    st = base.base_state(stamp_ns=7, node_id="robot")
    assert (st.x, st.z, st.alpha) == pytest.approx((1000, 2000, 0.5))
    assert st.advVz == pytest.approx(200) and st.isMoving and st.header.nodeId == "robot"
    assert (st.correctedX, st.correctedZ) == pytest.approx((1000, 2000))
    base.correct_odometer(5, 6, 0.1)
    st = base.base_state(stamp_ns=8)
    assert (st.correctedX, st.correctedZ, st.correctedAlpha) == pytest.approx((5, 6, 0.1))
    base.reset_odometer()
    assert base.base_state(stamp_ns=9).x == 0


def test_a_correction_moves_with_the_odometry_and_bad_poses_are_refused():
    base = DifferentialBase(limits=BaseLimits(max_acc=1e9))
    base.correct_odometer(0.0, 0.0, 0.0)  # a correction to zero is a correction too
    run(base, 1.0, command=(500, 0))
    st = base.base_state(stamp_ns=1)
    assert st.correctedZ == pytest.approx(st.z) and st.correctedZ > 400
    base.correct_odometer(1000.0, 1000.0, math.pi / 2)  # facing +X from (1000, 1000)
    run(base, 1.0, command=(500, 0))
    st = base.base_state(stamp_ns=2)
    assert st.correctedX == pytest.approx(1500.0, abs=1.0) and st.correctedZ == pytest.approx(1000.0, abs=1e-6)
    for bad in ((math.nan, 0, 0), (0, math.inf, 0), (0, 0, math.nan)):
        with pytest.raises(ValueError):
            base.set_odometer(*bad)
        with pytest.raises(ValueError):
            base.correct_odometer(*bad)
    assert all(math.isfinite(v) for v in base.odometry)
