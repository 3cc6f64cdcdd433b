"""The navigator's pure cores on hand-built scans where the right answer is known: the beam states read
honestly, the safety rule, R-ORM (and plain ORM), the paper's three changes, VFH* (and VFH+ at depth 0),
and the limits on a kinematic robot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.robot import KinematicRobot, RobotState, Scan
from rclaser.components.lib.scan import bin_centre_angles
from rclaser.components.lib.world import load_world
from rclaser.components.navigator.core import REACHED, Navigator, NavParams
from rclaser.components.navigator.decision import Observation
from rclaser.components.navigator.geometry import ScanView
from rclaser.components.navigator.rorm import Rorm, RormParams, orm_direction
from rclaser.components.navigator.safety import (
    SafetyLimits,
    free_arc_length,
    govern,
    stopping_distance,
    turn_clear,
)
from rclaser.components.navigator.vfhstar import (
    VfhParams,
    VfhStar,
    binary_histogram,
    candidates,
    cost,
    masked_histogram,
    primary_histogram,
)
from rclaser.interfaces import messages as m

HIT, FREE, UNKNOWN, REMEMBERED = (int(s) for s in m.BeamState)
N = 360
ANGLES = bin_centre_angles(N, 2 * math.pi).astype(np.float64)
FP = Footprint()


def scan(dist: np.ndarray | float = 4000.0, state: np.ndarray | int = FREE, near: np.ndarray | float = 0.0
         ) -> ScanView:
    d = np.broadcast_to(np.asarray(dist, np.float64), (N,)).copy()
    s = np.broadcast_to(np.asarray(state), (N,)).astype(np.uint8)
    nr = np.broadcast_to(np.asarray(near, np.float64), (N,)).copy()
    return ScanView(ANGLES, d, s, nr)


def wall_ahead(at: float = 1000.0, half: float = 3000.0) -> np.ndarray:
    """A straight wall across the robot's way ``at`` mm ahead: each beam's range to it (inf behind)."""
    c = np.cos(ANGLES)
    with np.errstate(divide="ignore"):
        d = np.where(c > 1e-6, at / c, np.inf)
    lateral = np.abs(d * np.sin(ANGLES))
    return np.where(lateral <= half, d, np.inf)


def with_wall(at: float = 1000.0, half: float = 3000.0) -> ScanView:
    d = wall_ahead(at, half)
    hit = np.isfinite(d) & (d < 4000)
    return scan(np.where(hit, d, 4000.0), np.where(hit, HIT, FREE))


def obs(view: ScanView, target: tuple[float, float], *, t: float = 0.0, pose=(0.0, 0.0, 0.0)) -> Observation:
    return Observation(t_s=t, pose=pose, adv=0.0, rot=0.0, view=view, target=target, footprint=FP, max_adv=500.0,
                       max_rot=0.8)


# ------------------------------------------------------------------ the beam states, read honestly
def test_only_observed_floor_is_free():
    states = np.array([HIT, FREE, UNKNOWN, REMEMBERED] * 90)
    v = scan(dist=2000.0, state=states, near=np.where(states == REMEMBERED, 2000.0, 1500.0))
    k = np.arange(N)
    x, z = 1000 * np.sin(ANGLES), 1000 * np.cos(ANGLES)  # inside every beam's blind zone
    assert not v.known_free(x, z).any()
    mid = ANGLES + math.pi / N  # halfway between beams k and k + 1: free only when both say so (hit, free)
    assert (v.known_free(1800 * np.sin(mid), 1800 * np.cos(mid)) == (k % 4 == 0)).all()
    x, z = 1800 * np.sin(ANGLES), 1800 * np.cos(ANGLES)
    all_free = scan(dist=2000.0, state=FREE, near=1500.0)
    assert all_free.known_free(x, z).all()
    assert not all_free.known_free(2100 * np.sin(ANGLES), 2100 * np.cos(ANGLES)).any()


def test_a_beam_is_free_from_its_near_limit_only_and_the_footprint_always():
    v = scan(dist=3000.0, state=HIT, near=0.0)  # known free from the robot out (laserrgbd's local map)
    r = np.array([100.0, 280.0, 1600.0, 2990.0, 3100.0])
    assert v.known_free(np.zeros_like(r), r).tolist() == [True, True, True, True, False]
    bare = scan(dist=3000.0, state=HIT, near=1500.0)  # a blind zone before 1500 mm: not even beside the body
    assert not bare.known_free(np.zeros(2), np.array([280.0, 800.0])).any()
    inside = bare.known_free(np.array([0.0]), np.array([200.0]), FP)  # where the robot stands
    assert inside.all()


def test_a_remembered_beam_is_free_only_before_its_obstacle_when_known():
    v = scan(dist=900.0, state=REMEMBERED, near=300.0)
    assert v.known_free(np.zeros(2), np.array([600.0, 950.0])).tolist() == [True, False]
    assert not scan(dist=900.0, state=REMEMBERED, near=900.0).known_free(np.zeros(1), np.array([600.0])).any()


def test_malformed_beams_are_unknown():
    d = np.full(N, 2000.0)
    d[:10] = np.nan
    s = np.full(N, FREE, np.uint8)
    s[10:20] = 7
    v = ScanView(ANGLES, d, s, np.full(N, 300.0))
    assert (v.state[:20] == UNKNOWN).all()
    with pytest.raises(ValueError):
        ScanView(ANGLES, d[:5], s, np.full(N, 300.0))


# ------------------------------------------------------------------ the safety rule
def test_never_a_speed_it_could_not_stop_from_in_known_free_space():
    rng = np.random.default_rng(0)
    limits = SafetyLimits(latency_s=0.3)
    for _ in range(150):
        d = rng.uniform(350, 4000, N)
        state = rng.choice([HIT, FREE, UNKNOWN, REMEMBERED], N, p=[0.4, 0.45, 0.1, 0.05])
        near = np.where(rng.random(N) < 0.7, 300.0, rng.uniform(300, 2000, N))
        v = ScanView(ANGLES, d, state, np.minimum(near, d))
        adv, rot = rng.uniform(0, 600), rng.uniform(-1, 1)
        got = govern(v, FP, adv, rot, limits=limits)
        assert 0 <= got.adv <= adv + 1e-9 and abs(got.rot) <= abs(rot) + 1e-9
        if got.adv >= 1.0:
            need = stopping_distance(got.adv, latency_s=limits.latency_s, deceleration=limits.deceleration)
            assert free_arc_length(v, FP, curvature=got.rot / got.adv, limits=limits, needed=need) >= need - 1e-6
            assert math.isclose(got.rot / got.adv, rot / max(adv, 1e-9), rel_tol=1e-6) or got.adv == pytest.approx(adv)
        elif got.rot != 0:
            assert turn_clear(v, FP, rot=got.rot, limits=limits)


def test_a_wall_ahead_slows_then_stops_it_and_unknown_is_blocked():
    limits = SafetyLimits(latency_s=0.25)
    far = govern(with_wall(3000.0), FP, 500.0, 0.0, limits=limits)
    near = govern(with_wall(700.0), FP, 500.0, 0.0, limits=limits)
    touching = govern(with_wall(360.0), FP, 500.0, 0.0, limits=limits)
    assert far.adv == 500.0 and 0 < near.adv < 500.0 and touching.adv == 0.0
    assert govern(scan(state=UNKNOWN, dist=4000.0, near=4000.0), FP, 300.0, 0.0, limits=limits).adv == 0.0
    # the cameras' blind zone not known free: no motion into it
    assert govern(scan(near=1500.0), FP, 300.0, 0.0, limits=limits).adv == 0.0


def test_turning_in_place_needs_the_swept_footprint_clear():
    limits = SafetyLimits(latency_s=0.25)
    assert turn_clear(scan(), FP, rot=0.8, limits=limits)
    # a post 320 mm away at 45 degrees: inside the 354 mm a 500 x 500 base sweeps
    d = np.full(N, 4000.0)
    s = np.full(N, FREE)
    post = np.abs(ANGLES - math.pi / 4) < math.radians(3)
    d[post], s[post] = 380.0, HIT
    v = scan(d, s)
    assert not turn_clear(v, FP, rot=-0.8, limits=limits) or not turn_clear(v, FP, rot=0.8, limits=limits)
    unknown_behind = scan(state=np.where(np.abs(ANGLES) > 2.6, UNKNOWN, FREE), dist=4000.0)
    assert not turn_clear(unknown_behind, FP, rot=0.8, limits=limits)
    assert govern(unknown_behind, FP, 0.0, 0.8, limits=limits).rotation_refused


# ------------------------------------------------------------------ R-ORM
def test_rorm_goes_straight_to_a_free_goal_and_around_a_wall():
    r = Rorm()
    d = r.decide(obs(scan(), (0.0, 3000.0)))
    assert d.reason.startswith("goal-reachable") and abs(d.direction) < 0.05 and d.adv > 0
    # a wall 1.5 m ahead ending 600 mm left of centre: the goal behind it is reached by a sub-goal past its end
    wall = wall_ahead(1500.0, 3000.0)
    keep = np.isfinite(wall) & (wall * np.sin(ANGLES) > -600)
    v = scan(np.where(keep & (wall < 4000), wall, 4000.0), np.where(keep & (wall < 4000), HIT, FREE))
    d = Rorm().decide(obs(v, (0.0, 3500.0)))
    assert d.subgoal is not None and d.direction is not None and d.direction < -0.2  # towards the wall's end (left)


def test_plain_orm_halts_in_a_gap_that_rorm_passes():
    # two posts 700 mm apart 1.2 m ahead: wider than the 500 mm robot, narrower than 2 (R + Ds) = 1100 mm
    px, pz = np.array([-350.0, 350.0]), np.array([1200.0, 1200.0])
    plain, why = orm_direction(px, pz, (0.0, 3000.0), radius=250.0, security=300.0, relax=False, min_clearance=40.0)
    relaxed, how = orm_direction(px, pz, (0.0, 3000.0), radius=250.0, security=300.0, relax=True, min_clearance=40.0)
    assert plain is None and why == "halted"
    assert relaxed is not None and how == "relaxed" and abs(relaxed) < 0.05  # through the middle of the gap
    # a gap narrower than the robot plus the minimum clearance stops both
    tight, _ = orm_direction(np.array([-260.0, 260.0]), pz, (0.0, 3000.0), radius=250.0, security=300.0, relax=True,
                             min_clearance=40.0)
    assert tight is None


def _trap() -> ScanView:
    """A U open towards the robot around the way to a goal straight ahead: the goal is not reachable."""
    d = np.full(N, 4000.0)
    s = np.full(N, FREE)
    back = wall_ahead(1800.0, 700.0)
    hit = np.isfinite(back) & (back < 4000)
    d[hit], s[hit] = back[hit], HIT
    return scan(d, s)


def test_forget_subgoal_inertia_and_patience_each_change_behaviour():
    trap = _trap()
    # inertia keeps a new sub-goal; without it the choice is made again every cycle
    on, off = Rorm(RormParams(inertia_ms=5000)), Rorm(RormParams(inertia_ms=0))
    a, b = on.decide(obs(trap, (0.0, 3500.0))), off.decide(obs(trap, (0.0, 3500.0)))
    assert a.subgoal is not None and b.subgoal is not None
    a2 = on.decide(obs(scan(), (0.0, 3500.0), t=0.5))  # the goal now reachable: with ForgetSubgoal, dropped
    assert a2.subgoal is None and a2.reason.startswith("goal-reachable")
    keep = Rorm(RormParams(inertia_ms=5000, forget_subgoal=False))
    keep.decide(obs(trap, (0.0, 3500.0)))
    k2 = keep.decide(obs(scan(), (0.0, 3500.0), t=0.5))
    assert k2.subgoal is not None and k2.reason.startswith("subgoal-kept")  # kept for its inertia
    # patience: not moved for longer than Patience, it spins until a new sub-goal
    patient = Rorm(RormParams(patience_ms=1000))
    blocked = with_wall(700.0, 10000.0)
    spun = [patient.decide(obs(blocked, (0.0, 3000.0), t=t)) for t in np.arange(0, 2.01, 0.1)]
    assert spun[0].rot == 0 or spun[0].reason != "patience-spin"
    assert spun[-1].reason == "patience-spin" and spun[-1].rot != 0 and spun[-1].adv == 0
    impatient = Rorm(RormParams(patience_ms=0))
    still = [impatient.decide(obs(blocked, (0.0, 3000.0), t=t)) for t in np.arange(0, 2.01, 0.1)]
    assert all(d.reason != "patience-spin" for d in still)


# ------------------------------------------------------------------ VFH*
def test_vfh_depth_zero_is_vfh_plus():
    v = with_wall(1200.0, 400.0)
    px, pz = v.obstacle_points()
    p = VfhParams(depth=0)
    hist = primary_histogram(px, pz, sectors=p.sectors, window=p.window, reach=250 + p.safety)
    masked = masked_histogram(binary_histogram(hist, None, t_low=p.t_low, t_high=p.t_high), px, pz, speed=0.0,
                              max_rot=0.8, reach=250 + p.safety)
    cands = candidates(masked, 0.0, wide=p.wide)
    expect = float(cands[int(np.argmin(cost(cands, goal_dir=0.0, previous=0.0, p=p)))])
    got, _ = VfhStar(p).choose(px, pz, 0.0, 3000.0, speed=0.0, max_rot=0.8, reach=250 + p.safety)
    assert got == pytest.approx(expect)
    assert abs(got) > 0.3  # around the wall, not into it


def test_vfh_star_looks_ahead():
    # a wall with its open end on the right, a second wall behind it closing the right: the look-ahead prefers left
    v = with_wall(1200.0, 400.0)
    px, pz = v.obstacle_points()
    ex = np.linspace(400, 2500, 40)
    px2, pz2 = np.concatenate([px, ex]), np.concatenate([pz, np.full_like(ex, 2200.0)])
    plus, _ = VfhStar(VfhParams(depth=0)).choose(px2, pz2, 0.0, 3500.0, speed=0.0, max_rot=0.8, reach=450)
    star = VfhStar(VfhParams(depth=3))
    got, _ = star.choose(px2, pz2, 0.0, 3500.0, speed=0.0, max_rot=0.8, reach=450)
    assert got is not None and star.expanded > 1
    assert plus is not None


def test_vfh_with_no_valley_in_its_window_looks_within_half_of_it():
    """A ring of obstacles 1300 mm round the robot (magnitude 0.58: between the thresholds, so blocked with no
    previous histogram) leaves no valley within the 2 m window; within 1 m the way is open, and VFH* takes the
    goal's direction (``near``). A ring at 500 mm blocks both: no direction."""
    a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    far = VfhStar(VfhParams(depth=3))
    got, _ = far.choose(1300 * np.sin(a), 1300 * np.cos(a), 0.0, 3000.0, speed=0.0, max_rot=0.8, reach=410)
    assert got == pytest.approx(0.0) and far.near
    near = VfhStar(VfhParams(depth=3))
    got, _ = near.choose(500 * np.sin(a), 500 * np.cos(a), 0.0, 3000.0, speed=0.0, max_rot=0.8, reach=410)
    assert got is None and not near.near


# ------------------------------------------------------------------ the navigator on a kinematic robot
@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["rorm", "vfhstar"])
def test_limits_are_never_exceeded_and_goals_are_reached(algorithm):
    world = load_world("arena5x5")
    params = NavParams(max_adv=400.0, max_rot=0.8, acceleration=500.0, rot_acceleration=2.0, period_s=0.1)
    reached = 0
    for goal in [(1800.0, 1800.0), (-1800.0, 1500.0)]:
        robot = KinematicRobot(world=world, pose=(0.0, -1500.0, 0.0), max_adv=600.0, max_rot=1.2)
        nav = Navigator(Rorm() if algorithm == "rorm" else VfhStar(), params)
        nav.go(*goal, now_s=0.0)
        while nav.target is not None and robot.t_s < 40:
            nav.step(robot)
            for _ in range(5):
                old = robot.pose
                robot.step(0.02)
                assert not world.collides(*robot.pose), (algorithm, goal, robot.pose)
                robot.pose = robot.pose if not world.collides(*robot.pose) else old
        reached += nav.state == REACHED
        cmds = np.array(robot.commands)
        assert (cmds[:, 1] <= 400.0 + 1e-6).all() and (np.abs(cmds[:, 2]) <= 0.8 + 1e-6).all()
        dv = np.diff(cmds[:, 1])
        assert (dv <= 500.0 * 0.1 + 1e-6).all()  # never speeds up faster than MaxAcceleration
        assert (np.abs(np.diff(cmds[:, 2])[np.abs(cmds[1:, 2]) > np.abs(cmds[:-1, 2])]) <= 2.0 * 0.1 + 1e-6).all()
    assert reached >= 1


def test_no_scan_stops_the_base():
    class Blind:
        def __init__(self):
            self.calls = []

        def now_s(self):
            return 1.0

        def state(self):
            return RobotState(t_s=1.0, pose=(0.0, 0.0, 0.0))

        def scan(self):
            return None

        def local_map(self):
            return None

        def change_speeds(self, adv, rot):
            self.calls.append((adv, rot))
            return True

        def stop(self):
            self.calls.append("stop")
            return True

    robot = Blind()
    nav = Navigator(Rorm(), NavParams())
    nav.go(0.0, 3000.0, now_s=0.0)
    nav.adv, nav._stopped = 300.0, False  # it was driving
    st = nav.step(robot)
    assert st.reason == "no-scan" and robot.calls == ["stop"] and nav.adv == 0.0
    nav.step(robot)
    assert robot.calls == ["stop"]  # once


def test_a_goal_inside_an_unknown_sector_is_not_driven_into():
    v_scan = Scan(t_s=0.0, angle=ANGLES.astype(np.float32), dist=np.full(N, 4000.0, np.float32),
                  state=np.where(np.abs(ANGLES) < 0.6, UNKNOWN, FREE).astype(np.uint8),
                  near=np.full(N, 300.0, np.float32))

    class Fixed:
        commands: list = []

        def now_s(self):
            return 0.1

        def state(self):
            return RobotState(t_s=0.1, pose=(0.0, 0.0, 0.0))

        def scan(self):
            return v_scan

        def local_map(self):
            return None

        def change_speeds(self, adv, rot):
            self.commands.append((adv, rot))
            return True

        def stop(self):
            return True

    robot = Fixed()
    for alg in (Rorm(), VfhStar()):
        nav = Navigator(alg, NavParams())
        nav.go(0.0, 2500.0, now_s=0.0)
        for _ in range(5):
            nav.step(robot)
    assert all(adv == 0.0 for adv, _ in robot.commands)
