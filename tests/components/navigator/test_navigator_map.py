"""The navigator on the local map, on hand-built maps and scans where the right answer is known: free space by the
map (freeFor, unknown space, the scan's obstacles over it, the map's own pose), the collision monitor, yielding by
prediction, UnknownSpace, and the recovery (look, back up, BLOCKED)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.robot import LocalMapSnapshot, RobotState, Scan
from rclaser.components.lib.scan import bin_centre_angles
from rclaser.components.navigator.core import BLOCKED, Navigator, NavParams
from rclaser.components.navigator.geometry import ScanView
from rclaser.components.navigator.mapfree import MapView, PoseHistory, pose_in_map
from rclaser.components.navigator.monitor import MonitorParams, monitor
from rclaser.components.navigator.moving import predict_yield
from rclaser.components.navigator.recovery import RecoveryParams, in_sectors
from rclaser.components.navigator.rorm import Rorm
from rclaser.components.navigator.vfhstar import VfhStar
from rclaser.interfaces import messages as m
from rclaser.interfaces.messages.localmap import FREE as FREE_COL
from rclaser.interfaces.messages.localmap import OCCUPIED
from rclaser.interfaces.messages.localmap import UNKNOWN as UNKNOWN_COL

HIT, FREE, UNKNOWN, REMEMBERED = (int(s) for s in m.BeamState)
N = 360
ANGLES = bin_centre_angles(N, 2 * math.pi).astype(np.float64)
FP = Footprint()
RES = 50.0
SIDE = 160  # 8 m


def snapshot(state: np.ndarray | None = None, *, free_for: np.ndarray | int = 65535, t_s: float = 0.0,
             pose: tuple[float, float, float] = (0.0, 0.0, 0.0), movers: np.ndarray | None = None
             ) -> LocalMapSnapshot:
    """An 8 x 8 m map centred on the odometry origin, all free unless ``state`` says otherwise."""
    st = np.full((SIDE, SIDE), FREE_COL, np.uint8) if state is None else state
    ff = np.broadcast_to(np.asarray(free_for, np.uint16), st.shape).copy()
    return LocalMapSnapshot(t_s=t_s, pose=pose, origin=(-SIDE * RES / 2, -SIDE * RES / 2), resolution=RES,
                            state=st, free_for_ms=np.where(st == FREE_COL, ff, 0).astype(np.uint16),
                            movers=np.zeros((0, 5)) if movers is None else movers)


def cell(x: float, z: float) -> tuple[int, int]:
    """The (jz, ix) of odometry-frame point (x, z) mm in ``snapshot``'s grid."""
    return int(math.floor((z + SIDE * RES / 2) / RES)), int(math.floor((x + SIDE * RES / 2) / RES))


def fill(state: np.ndarray, x0: float, x1: float, z0: float, z1: float, value: int) -> None:
    """Columns of the odometry-frame box [x0, x1] x [z0, z1] mm set to ``value``."""
    j0, i0 = cell(x0, z0)
    j1, i1 = cell(x1, z1)
    state[j0:j1 + 1, i0:i1 + 1] = value


def free_scan(dist: np.ndarray | float = 4000.0, state: np.ndarray | int = FREE) -> Scan:
    d = np.broadcast_to(np.asarray(dist, np.float32), (N,)).copy()
    s = np.broadcast_to(np.asarray(state), (N,)).astype(np.uint8)
    return Scan(t_s=0.0, angle=ANGLES.astype(np.float32), dist=d, state=s, near=np.zeros(N, np.float32))


@dataclass
class MapRobot:
    """A robot standing still at ``pose`` with a fixed scan and map; it records the commands."""

    scan_: Scan
    map_: LocalMapSnapshot | None
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    t: float = 0.1
    commands: list = field(default_factory=list)

    def now_s(self) -> float:
        return self.t

    def state(self) -> RobotState:
        return RobotState(t_s=self.t, pose=self.pose)

    def scan(self) -> Scan:
        return Scan(t_s=self.t, angle=self.scan_.angle, dist=self.scan_.dist, state=self.scan_.state,
                    near=self.scan_.near)

    def local_map(self) -> LocalMapSnapshot | None:
        return self.map_ if self.map_ is None else LocalMapSnapshot(
            t_s=self.t - 0.05, pose=self.map_.pose, origin=self.map_.origin, resolution=self.map_.resolution,
            state=self.map_.state, free_for_ms=self.map_.free_for_ms, movers=self.map_.movers)

    def change_speeds(self, adv: float, rot: float) -> bool:
        self.commands.append((adv, rot))
        return True

    def stop(self) -> bool:
        self.commands.append((0.0, 0.0))
        return True


def run(nav: Navigator, robot: MapRobot, seconds: float) -> list[str]:
    reasons = []
    for _ in range(int(seconds * 10)):
        reasons.append(nav.step(robot).reason)
        robot.t += 0.1
    return reasons


# ---------------------------------------------------------------------------------------------- free space by the map
def test_a_column_is_free_only_while_its_free_for_lasts_past_the_check():
    ff = np.full((SIDE, SIDE), 65535, np.uint16)
    j, i = cell(0.0, 1000.0)
    ff[j, i] = 800
    snap = snapshot(free_for=ff)
    assert MapView(snap, pose=(0, 0, 0), until_ms=500).known_free(np.array([0.0 + 10]), np.array([1010.0]))[0]
    assert not MapView(snap, pose=(0, 0, 0), until_ms=900).known_free(np.array([10.0]), np.array([1010.0]))[0]


def test_unknown_counts_as_free_only_with_unknown_space_free_and_obstacles_never():
    st = np.full((SIDE, SIDE), UNKNOWN_COL, np.uint8)
    fill(st, -100, 100, 900, 1100, OCCUPIED)
    snap = snapshot(st)
    pts = (np.array([0.0, 0.0]), np.array([2000.0, 1000.0]))  # unknown, occupied
    assert MapView(snap, pose=(0, 0, 0), until_ms=0).known_free(*pts).tolist() == [False, False]
    assert MapView(snap, pose=(0, 0, 0), until_ms=0, unknown_free=True).known_free(*pts).tolist() == [True, False]
    # the footprint itself is free whatever the map says
    assert MapView(snap, pose=(0, 0, 0), until_ms=0).known_free(np.array([0.0]), np.array([0.0]), FP)[0]


def test_the_scans_obstacles_are_laid_over_the_map():
    pts = (np.array([0.0]), np.array([1200.0]))
    assert MapView(snapshot(), pose=(0, 0, 0), until_ms=0).known_free(*pts)[0]
    assert not MapView(snapshot(), pose=(0, 0, 0), until_ms=0, obstacles=pts).known_free(*pts)[0]


def test_the_robot_is_placed_by_the_maps_own_pose_whatever_pose_it_steers_by():
    # the map stood the robot at raw (1000, 0, 0); the steering (corrected) frame is shifted and turned: the robot
    # then moved 500 mm ahead in it
    snap = snapshot(pose=(1000.0, 0.0, 0.0))
    then, now = (5000.0, -3000.0, 1.0), None
    now = (then[0] + 500 * math.sin(1.0), then[1] + 500 * math.cos(1.0), 1.0)
    x, z, a = pose_in_map(snap, then=then, now=now)
    assert (x, z) == (1000.0, 500.0) or math.hypot(x - 1000.0, z - 500.0) < 1e-6
    assert abs(a) < 1e-9
    hist = PoseHistory()
    for k in range(10):
        hist.add(k * 0.1, (float(k), 0.0, 0.0))
    assert hist.at(0.45) == (4.0, 0.0, 0.0) and hist.at(-1.0) == (0.0, 0.0, 0.0)


def test_the_safety_rule_reads_the_map_not_a_beams_blind_stretch():
    """A hit straight ahead whose beam is known free only from one cell before it (one unknown cell in front of a
    wall): by the beams no arc is free; by the map the robot drives."""
    dist = np.full(N, 2900.0, np.float32)
    near = np.zeros(N, np.float32)
    near[N // 2 - 1] = 2850.0  # the beam straight ahead (bins -0.5 deg and +0.5 deg straddle 0)
    sc = Scan(t_s=0.0, angle=ANGLES.astype(np.float32), dist=dist, state=np.full(N, HIT, np.uint8), near=near)
    st = np.full((SIDE, SIDE), FREE_COL, np.uint8)
    j, i = cell(0.0, 2860.0)
    st[j, i] = UNKNOWN_COL
    by_scan = Navigator(Rorm(), NavParams(use_map=False))
    by_map = Navigator(Rorm(), NavParams())
    r1, r2 = MapRobot(sc, None), MapRobot(sc, snapshot(st))
    for nav, robot in ((by_scan, r1), (by_map, r2)):
        nav.go(0.0, 2000.0, now_s=0.0)
        run(nav, robot, 1.0)
    assert max(a for a, _ in r1.commands) == 0.0
    assert max(a for a, _ in r2.commands) > 100.0 and by_map.free_source == "map"


# ---------------------------------------------------------------------------------------------- the collision monitor
def test_the_monitor_stops_on_a_current_hit_the_map_does_not_hold(monkeypatch):
    dist = np.full(N, 4000.0, np.float32)
    state = np.full(N, FREE, np.uint8)
    ahead = np.abs(ANGLES) < 0.05
    dist[ahead], state[ahead] = 290.0, HIT  # 40 mm beyond the front edge
    sc = free_scan(dist, state)
    v = ScanView.of(sc)
    assert monitor(v, FP, 300.0, 0.0).zone == "stop"
    assert monitor(v, FP, -100.0, 0.0).zone == ""  # behind is clear: backing away is allowed
    # remembered (not seen now) is not the monitor's business
    assert monitor(ScanView.of(free_scan(dist, np.where(ahead, REMEMBERED, FREE))), FP, 300.0, 0.0).zone == ""
    # in the navigator: the map says all free (the fault), the camera sees the box: it does not drive into it
    nav = Navigator(Rorm(), NavParams(monitor_params=MonitorParams(stop_mm=60.0)))

    class FaultyMapView(MapView):
        def __init__(self, *a, **k):
            super().__init__(*a, **{**k, "obstacles": None})

    import rclaser.components.navigator.core as core

    monkeypatch.setattr(core, "MapView", FaultyMapView)  # the map's fault: the scan's obstacles not laid over it
    robot = MapRobot(sc, snapshot())
    nav.go(0.0, 3000.0, now_s=0.0)
    reasons = run(nav, robot, 1.0)
    assert all(a == 0.0 for a, _ in robot.commands)
    assert "collision-monitor-stop" in reasons


def test_the_monitor_slows_in_the_slow_zone_and_refuses_a_turn_into_a_hit():
    dist = np.full(N, 4000.0, np.float32)
    state = np.full(N, FREE, np.uint8)
    ahead = np.abs(ANGLES) < 0.05
    dist[ahead], state[ahead] = 450.0, HIT
    v = ScanView.of(free_scan(dist, state))
    slow = monitor(v, FP, 400.0, 0.2, params=MonitorParams(slow_mm=300.0, slow_adv=150.0))
    assert slow.zone == "slow" and slow.adv == 150.0 and abs(slow.rot - 0.2 * 150 / 400) < 1e-9
    # a post 80 mm off the right edge beside the front corner (outside the 60 mm stop zone at rest): turning
    # towards +X sweeps the zone's front-right corner into it, turning the other way swings it away
    side = np.abs(ANGLES - math.atan2(330.0, 230.0)) < 0.01
    dist2, state2 = np.full(N, 4000.0, np.float32), np.full(N, FREE, np.uint8)
    dist2[side], state2[side] = math.hypot(330.0, 230.0), HIT
    v2 = ScanView.of(free_scan(dist2, state2))
    assert monitor(v2, FP, 0.0, 0.5).zone == "stop"
    assert monitor(v2, FP, 0.0, -0.5).zone == ""


# ---------------------------------------------------------------------------------------------- yielding by prediction
def test_a_person_crossing_the_path_stops_the_robot_one_walking_by_does_not():
    crossing = np.array([[-1200.0, 700.0, 1200.0, 0.0, 250.0]])  # from the left towards the robot's path, 0.7 m ahead
    assert predict_yield(crossing, pose=(0, 0, 0), adv=400.0, rot=0.0, footprint=FP).scale == 0.0
    by = np.array([[-650.0, 0.0, 0.0, 1200.0, 250.0]])  # walking alongside, 400 mm off the left edge
    assert predict_yield(by, pose=(0, 0, 0), adv=400.0, rot=0.0, footprint=FP).scale == 1.0
    standing = np.array([[0.0, 2000.0, 0.0, 0.0, 250.0]])  # standing 2 m ahead: met after ~3 s, beyond the horizon
    assert predict_yield(standing, pose=(0, 0, 0), adv=400.0, rot=0.0, footprint=FP).scale == 1.0
    later = np.array([[-2000.0, 1100.0, 1200.0, 0.0, 250.0]])  # a crossing 1.4 s ahead: slow, not stop
    y = predict_yield(later, pose=(0, 0, 0), adv=400.0, rot=0.0, footprint=FP)
    assert 0.0 < y.scale < 1.0
    # one walking into a robot that stands still is not the robot's to avoid: standing still is never a conflict
    assert predict_yield(crossing, pose=(0, 0, 0), adv=0.0, rot=0.0, footprint=FP).scale == 1.0


# ---------------------------------------------------------------------------------------------- UnknownSpace
def test_unknown_space_changes_behaviour_in_a_blind_sector():
    """A blind sector straight ahead (unknown beams, unknown columns) with the goal in it: blocked never drives
    there, free does."""
    blind = np.abs(ANGLES) < 0.6
    sc = free_scan(np.full(N, 4000.0, np.float32), np.where(blind, UNKNOWN, FREE))
    st = np.full((SIDE, SIDE), FREE_COL, np.uint8)
    fill(st, -1500, 1500, 300, 3000, UNKNOWN_COL)
    for alg in (Rorm, VfhStar):
        blocked, free = Navigator(alg(), NavParams()), Navigator(alg(), NavParams(unknown_free=True))
        r1, r2 = MapRobot(sc, snapshot(st)), MapRobot(sc, snapshot(st))
        for nav, robot in ((blocked, r1), (free, r2)):
            nav.go(0.0, 2500.0, now_s=0.0)
            run(nav, robot, 1.0)
        assert max(a for a, _ in r1.commands) == 0.0, alg
        assert max(a for a, _ in r2.commands) > 50.0, alg


# ---------------------------------------------------------------------------------------------- recovery
def _boxed(*, open_behind: bool) -> tuple[Scan, LocalMapSnapshot]:
    """A wall 150 mm beyond the front edge across the whole front, walls 250 mm off the sides; behind open or
    closed 150 mm beyond the rear edge."""
    st = np.full((SIDE, SIDE), FREE_COL, np.uint8)
    fill(st, -600, 600, 400, 450, OCCUPIED)  # across the front
    fill(st, -550, -500, -1200, 450, OCCUPIED)  # left side
    fill(st, 500, 550, -1200, 450, OCCUPIED)  # right side
    if not open_behind:
        fill(st, -600, 600, -450, -400, OCCUPIED)
    x = np.where(np.abs(np.sin(ANGLES)) > 1e-9, 500.0 / np.abs(np.sin(ANGLES)), np.inf)
    zf = np.where(np.cos(ANGLES) > 1e-9, 400.0 / np.cos(ANGLES), np.inf)
    zb = np.where(np.cos(ANGLES) < -1e-9, 400.0 / -np.cos(ANGLES), np.inf) if not open_behind else np.inf
    d = np.minimum(np.minimum(x, zf), zb)
    hit = np.isfinite(d)
    sc = free_scan(np.where(hit, d, 4000.0).astype(np.float32), np.where(hit, HIT, FREE))
    return sc, snapshot(st)


def test_stuck_with_space_behind_it_backs_up_a_bounded_distance():
    sc, snap = _boxed(open_behind=True)
    nav = Navigator(Rorm(), NavParams(recovery=RecoveryParams(patience_s=1.0, backup_mm=300.0, backups=1)))
    robot = MapRobot(sc, snap)
    nav.go(0.0, 3000.0, now_s=0.0)
    reasons = run(nav, robot, 2.0)
    assert "backing-up" in reasons
    assert min(a for a, _ in robot.commands) < 0  # it reversed
    assert all(r != "patience-spin" for r in reasons)


def test_stuck_with_nowhere_to_go_reports_blocked_and_never_spins():
    sc, snap = _boxed(open_behind=False)
    nav = Navigator(Rorm(), NavParams(recovery=RecoveryParams(patience_s=1.0)))
    robot = MapRobot(sc, snap)
    nav.go(0.0, 3000.0, now_s=0.0)
    reasons = run(nav, robot, 3.0)
    assert nav.state == BLOCKED and reasons[-1] == "blocked"
    assert all(a == 0.0 for a, _ in robot.commands) and all(r == 0.0 for _, r in robot.commands)


def test_stuck_before_a_blind_sector_it_turns_to_look_only_where_a_camera_would_see():
    """Walls all round 560 mm from the centre (a turn in place, with SafetyDistance, just fits), but a wedge
    (0.4..1.2 rad) unknown from the same range, with the goal in it: with the coverage model saying that wedge is a
    blind sector, the robot turns to bring the goal's direction into a camera's view; with no blind sector (unknown
    because nothing there can be seen), turning would not help: it does not look (and with no room to back up, it
    reports BLOCKED)."""
    wedge = (ANGLES > 0.4) & (ANGLES < 1.2)
    sc = free_scan(np.full(N, 560.0, np.float32), np.where(wedge, UNKNOWN, HIT))
    st = np.full((SIDE, SIDE), FREE_COL, np.uint8)
    for a in np.linspace(-math.pi, math.pi, 720):
        for r in np.arange(560.0, 3000.0, 25.0):
            j, i = cell(r * math.sin(a), r * math.cos(a))
            st[j, i] = UNKNOWN_COL if 0.4 < a < 1.2 else (OCCUPIED if r < 640 else UNKNOWN_COL)
    goal = (2000.0 * math.sin(0.8), 2000.0 * math.cos(0.8))
    looked = Navigator(Rorm(), NavParams(recovery=RecoveryParams(patience_s=0.5, blind=((0.4, 1.2),), backup_mm=0)))
    blindless = Navigator(Rorm(), NavParams(recovery=RecoveryParams(patience_s=0.5, backup_mm=0)))
    r1, r2 = MapRobot(sc, snapshot(st)), MapRobot(sc, snapshot(st))
    looked.go(*goal, now_s=0.0)
    blindless.go(*goal, now_s=0.0)
    assert "looking" in run(looked, r1, 2.0)
    assert any(rot != 0 for _, rot in r1.commands) and all(a == 0 for a, _ in r1.commands)
    reasons = run(blindless, r2, 2.0)
    assert "looking" not in reasons and reasons[-1] == "blocked"
    assert in_sectors(math.radians(170), ((math.radians(150), math.radians(-148)),))
    assert not in_sectors(0.0, ((math.radians(150), math.radians(-148)),))


def test_swinging_between_two_refused_turns_is_no_progress_but_a_long_turn_is():
    """The patience clock: a robot swinging on the spot between -0.7 and -2.0 rad (each turn refused at its end:
    what kept a robot in a table's corner for five goals) is stuck after patience_s; one turning steadily on the
    spot (a half turn takes longer than patience_s) is making progress until it has spun a whole turn."""
    from rclaser.components.navigator.recovery import Recovery

    swing = Recovery(RecoveryParams(patience_s=4.0))
    stuck_at = None
    for k in range(100):  # 10 s at 10 Hz, a triangle wave of period 3.2 s
        t = k * 0.1
        phase = (t % 3.2) / 1.6
        heading = -0.7 - 1.3 * (phase if phase <= 1 else 2 - phase)
        if swing.moved((-1544.0, -384.0, heading), t) and stuck_at is None:
            stuck_at = t
    assert stuck_at is not None and 4.0 <= stuck_at <= 6.0, stuck_at
    steady = Recovery(RecoveryParams(patience_s=4.0))
    spins = [steady.moved((0.0, 0.0, 0.4 * k * 0.1), k * 0.1) for k in range(250)]  # 0.4 rad/s for 25 s
    first = spins.index(True) * 0.1
    assert 2 * math.pi / 0.4 <= first <= 2 * math.pi / 0.4 + 4.5, first  # a whole turn, then patience_s


def test_stuck_where_no_turn_in_place_is_allowed_and_behind_is_closed_it_arcs_out_a_bounded_distance():
    """No turn in place either way, no room to back up (a wall 150 mm behind), but the rule allows a forward arc to
    the right (the goal's side): the recovery arcs out, slowly, towards the goal's side, and stops arcing after
    arc_mm. With no arc allowed either it reports BLOCKED (mode "blocked")."""
    from rclaser.components.navigator.recovery import ARC_ADV, Recovery
    from rclaser.components.navigator.safety import SafetyLimits

    sc, _ = _boxed(open_behind=False)
    view = ScanView.of(sc)
    kw = dict(view=view, free=view, footprint=Footprint(width=500.0, depth=500.0), limits=SafetyLimits(),
              need=2.5, turn_ok=lambda rot: False)
    rec = Recovery(RecoveryParams(patience_s=1.0, arc_mm=300.0, arc_rot=0.4))
    out = [rec.act(pose=(0.0, 0.0, 0.0), t_s=k * 0.1, arc_ok=lambda adv, rot: 120.0 if rot > 0 else 0.0, **kw)
           for k in range(12)]
    assert out[:10] == [None] * 10 and out[-1] == (ARC_ADV, 0.4, "arcing-out")
    assert rec.act(pose=(50.0, 150.0, 0.3), t_s=1.3, arc_ok=lambda adv, rot: 120.0, **kw)[2] == "arcing-out"
    assert rec.act(pose=(120.0, 320.0, 0.9), t_s=1.4, arc_ok=lambda adv, rot: 120.0, **kw) is None  # 300 mm: done
    closed = Recovery(RecoveryParams(patience_s=1.0))
    for k in range(12):
        assert closed.act(pose=(0.0, 0.0, 0.0), t_s=k * 0.1, arc_ok=lambda adv, rot: 0.0, **kw) is None
    assert closed.mode == "blocked"
