"""The local map (components/laserrgbd/localmap.py): what the robot knows around itself, by what its cameras' latest
frames decide, and how long what is known free stays so. Frames are rendered by the simulator's caster, the robot's
body included (tests/localmap_rig.py); the shipped simulated robot sees all around, a one-camera variant of it has a
blind sector."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmap_rig import MapRig, open_world
from rclaser.components.laserrgbd import localmap_kernel as kn
from rclaser.components.laserrgbd.localmap import FREE_COL, OCCUPIED_COL, UNKNOWN_COL, LocalMap, MapSpec
from rclaser.components.laserrgbd.policy import TICK_EVERY_S

RING = 210.0  # mm beyond the footprint's edge: what a turn in place sweeps (354 mm from the centre) and 100 mm more


def circle(radius: float, speed: float, *, phase: float = 0.0, x0: float = 0.0, z0: float = 0.0):
    """A walker on a circle around (x0, z0) at ``speed`` mm/s."""
    w = speed / radius
    return lambda t: (x0 + radius * math.sin(w * t + phase), z0 + radius * math.cos(w * t + phase))


# ------------------------------------------------------------------ the ring stays known, people or not
@pytest.mark.slow
def test_a_robot_standing_ten_minutes_among_people_walking_a_metre_away_keeps_its_ring_free():
    """Two people walk round the robot 1 m beyond its footprint's edge, for 10 simulated minutes: the ring it sweeps
    turning in place (and the safety distance) stays known free at every tick, and nothing of theirs stays."""
    rig = MapRig(open_world())
    walkers = [circle(1250 + 250, 1000.0), circle(1250 + 250, 800.0, phase=math.pi)]
    worst = []

    def check(r: MapRig) -> None:
        if r.t > 1.0:
            worst.append(r.ring_free(outer=RING))

    rig.run(600.0, people=lambda t: [w(t) for w in walkers], every=check)
    assert min(worst) == 1.0, f"the ring was not all free at {sum(f < 1 for f in worst)} of {len(worst)} ticks"
    lm = rig.map
    jz, ix = np.mgrid[0: lm.n, 0: lm.n]
    inside = np.hypot(lm.x0 + (ix + 0.5) * lm.res, lm.z0 + (jz + 0.5) * lm.res) < 1500 - 250 - 100  # their inner edge
    assert not (lm.state[inside] == OCCUPIED_COL).any(), "a walker's mark stayed inside their circle"


@pytest.mark.slow
def test_a_careless_walker_who_touches_the_robot_leaves_no_lasting_mark():
    """A person walks into the robot, stands touching it 3 s, walks away: while they stand the columns they cover
    are occupied; within 2 s of their leaving the ring is free again."""
    rig = MapRig(open_world())
    touch = 250 + 250  # the footprint's half width and the person's radius: in contact

    def person(t: float) -> tuple[float, float]:
        if t < 2.0:
            return (0.0, 2500.0 - 1000.0 * t)  # in from 2.5 m ahead at 1 m/s (reaches 0.5 m at t = 2)
        if t < 5.0:
            return (0.0, float(touch))
        return (0.0, touch + 1000.0 * (t - 5.0))  # away at 1 m/s

    seen_while_touching = []
    free_after = []

    def check(r: MapRig) -> None:
        if 3.0 <= r.t <= 5.0:
            seen_while_touching.append(r.column(0.0, touch - 150.0) == OCCUPIED_COL)
        if r.t >= 7.0:
            free_after.append(r.ring_free(outer=RING))

    rig.run(9.0, people=lambda t: [person(t)], every=check)
    assert all(seen_while_touching)
    assert free_after and min(free_after) == 1.0, f"ring free fraction 2-4 s after they left: {min(free_after)}"


@pytest.mark.slow
def test_a_low_box_beside_a_stopped_robot_is_kept_and_does_not_make_its_ring_unknown():
    """A box MinHeight + 20 mm tall stands 100 mm from the robot's front edge (in the band its body hides): the
    robot drove up to it and stopped. A minute later the box is still occupied and the rest of the ring free."""
    box = {"type": "box", "x": 0, "z": 250 + 100 + 60, "width": 300, "depth": 120, "height": 120}
    rig = MapRig(open_world(shapes=[box]))
    rig.pose = (0.0, -1500.0, 0.0)
    rig.run(4.0, pose=lambda t: (0.0, -1500.0 + min(t, 3.0) * 500.0, 0.0))  # drives 1.5 m, stops at 0
    assert rig.pose == (0.0, 0.0, 0.0)
    rig.run(60.0)
    assert rig.column(0.0, 250 + 100 + 60) == OCCUPIED_COL, "the box was forgotten"
    ring = rig.ring(outer=RING)
    jz, ix = rig.map.cell_of(np.array([-150.0, 150.0]), np.array([410.0, 410.0]))
    ring[min(jz):max(jz) + 1, min(ix):max(ix) + 1] = False  # the box's own columns
    states = rig.map.state[ring]
    assert (states != UNKNOWN_COL).all() and (states == FREE_COL).mean() > 0.9


@pytest.mark.slow
@pytest.mark.parametrize("side", [0.0, math.pi / 2, math.pi, -math.pi / 2])
def test_a_person_who_walks_into_the_ring_from_any_side_is_occupied_there_while_they_stand(side):
    """A person walks up from any side and stands 30 mm from the robot: the column of their near surface, in the
    band beside the body, is occupied every tick they stand, and none of the columns they cover is ever free."""
    rig = MapRig(open_world())
    stand = 250 + 250 + 30  # their centre: the footprint's half width, their radius, 30 mm between
    u = np.array([math.sin(side), math.cos(side)])

    def person(t: float) -> tuple[float, float]:
        return tuple(max(stand, 2500.0 - 1000.0 * t) * u)

    surface, covered_free = [], []
    jz, ix = np.mgrid[0: rig.map.n, 0: rig.map.n]

    def check(r: MapRig) -> None:
        if r.t <= 2.5:
            return
        surface.append(r.column(*((stand - 250 + 20) * u)) == OCCUPIED_COL)
        cx, cz = stand * u
        body = np.hypot(r.map.x0 + (ix + 0.5) * r.map.res - cx, r.map.z0 + (jz + 0.5) * r.map.res - cz) < 230
        covered_free.append(bool(r.known_free(for_ms=50.0)[body].any()))

    rig.run(8.0, people=lambda t: [person(t)], every=check)
    assert surface and all(surface), f"their surface column not occupied at {surface.count(False)} ticks"
    assert not any(covered_free), "a column they stand on was free"


# ------------------------------------------------------------------ where something could come unseen
def one_camera_rig(**kw: object) -> MapRig:
    """The shipped robot with its front camera only: a blind sector of 240 degrees behind it."""
    return MapRig(open_world(), cameras=["rgbd_front"], **kw)


def test_next_to_a_blind_sector_the_ring_is_invaded_at_max_obstacle_speed():
    """The one-camera robot: the ring beside its blind sector is invaded from the unknown at 2 m/s (cells at
    distance d from the assumed disc's edge no longer free after the grace + d / (2 m/s), within a tick), and a
    2 m/s walker coming out of the blind sector never stands on a column the map says is free."""
    rig = one_camera_rig(start_free=600.0)
    lost: dict[tuple[int, int], float] = {}
    jz, ix = np.mgrid[0: rig.map.n, 0: rig.map.n]

    def record(r: MapRig) -> None:
        for cell in zip(*np.nonzero(r.map.state != FREE_COL), strict=True):
            lost.setdefault(cell, r.t)

    rig.run(1.5, every=record)
    x = rig.map.x0 + (ix + 0.5) * rig.map.res
    z = rig.map.z0 + (jz + 0.5) * rig.map.res
    behind = (z < -300) & (np.hypot(x, z) < 550)  # inside the assumed disc, in the blind sector
    depth_in = 600.0 - np.hypot(x, z)  # how far inside the disc's edge
    late = []
    for cell in zip(*np.nonzero(behind), strict=True):
        expected = 0.4 + depth_in[cell] / 2000.0  # the grace (MaxFrameAge) then the front at 2 m/s
        got = lost.get(cell, math.inf)
        late.append(got - expected)
    assert max(late) <= TICK_EVERY_S + 1e-6, f"invaded up to {max(late):.3f} s late"
    assert min(late) >= -0.06, f"invaded {min(late):.3f} s early (faster than MaxObstacleSpeed)"

    walker = MapRig(open_world(), cameras=["rgbd_front"])
    on_free = []

    def walk(t: float) -> tuple[float, float]:
        return (0.0, -3000.0 + 2000.0 * max(t - 2.0, 0.0)) if t < 3.2 else (0.0, -600.0)

    def check(r: MapRig) -> None:
        px, pz = walk(r.t)
        near = np.hypot(r.map.x0 + (ix + 0.5) * r.map.res - px, r.map.z0 + (jz + 0.5) * r.map.res - pz) <= 250
        on_free.append(bool(r.known_free(for_ms=50.0)[near].any()))

    walker.run(4.0, people=lambda t: [walk(t)], every=check)
    assert not any(on_free), "the walker stood on a column the map called free"


def test_fronts_advance_by_sub_cell_arrival_times_whatever_the_update_period():
    """A front at 2 m/s advances 50 mm in 25 ms though each update is 11 ms: arrival times along a corridor of
    unobserved free cells out of unknown space are 25 mm / v then one cell per 50 mm / v (v raised by the octile
    factor), and a tick every 11 ms invades each cell at the first tick after its arrival."""
    n, res, v = 20, 50.0, 2000.0 * 1.0824
    passable = np.zeros((n, n), bool)
    passable[10, 1:] = True  # a corridor along X; column 0 of the row is the unknown source
    source = np.zeros((n, n), bool)
    source[10, 0] = True
    arrival = np.empty((n, n))
    kn.front_times(arrival, passable, source, np.zeros((n, n)), res, v)
    row = arrival[10, 1:6]
    assert row[0] == pytest.approx(25.0 / v)
    assert np.diff(row) == pytest.approx(np.full(4, 50.0 / v))
    assert np.diff(row).max() <= 0.025  # 50 mm in at most 25 ms
    ticks = np.arange(0.0, 0.2, 0.011)
    invaded_at = [ticks[np.argmax(ticks >= a)] for a in row]
    assert all(0 <= t - a < 0.011 for t, a in zip(invaded_at, row, strict=True))
    observed_now = np.zeros((n, n))
    observed_now[10, 3] = 1.0  # a cell observed at t = 1 s: nothing enters it before
    kn.front_times(arrival, passable, source, observed_now, res, v)
    assert arrival[10, 3] == pytest.approx(1.0 + 50.0 / v) and arrival[10, 2] < 0.1


def test_marks_of_people_seen_moving_where_no_camera_sees_become_unknown_after_memory_time():
    """With the front camera only: a person walks across in front, then on into the blind sector at the side and
    stops there. Their last marks stay occupied for MemoryTime (3 s), then become unknown, never free."""
    rig = one_camera_rig(memory_s=3.0)

    def person(t: float) -> tuple[float, float]:
        return (-1500.0 + 1000.0 * min(t, 3.0), 1500.0 - 1000.0 * max(0.0, min(t - 3.0, 1.2)))

    states = {}

    def check(r: MapRig) -> None:
        states[round(r.t, 2)] = r.map.state.copy()

    rig.run(11.0, people=lambda t: [person(t)], every=check)
    x, z = 1500.0, 1500.0  # where they were last seen moving out of view, walking down to (1500, 300)
    jz, ix = rig.map.cell_of(np.array([x]), np.array([z]))
    assert rig.map.state[jz[0], ix[0]] == FREE_COL  # they moved on from there, in view
    stopped = rig.map.cell_of(np.array([1500.0]), np.array([300.0]))
    final = rig.map.state[stopped[0][0], stopped[1][0]]
    assert final == UNKNOWN_COL, f"their marks in the blind sector are {final}, not unknown"
    marked = [t for t, s in states.items() if s[stopped[0][0], stopped[1][0]] == OCCUPIED_COL]
    assert not marked or max(marked) <= 4.2 + 3.0 + 0.2  # kept at most MemoryTime after they were last seen


# ------------------------------------------------------------------ clear, then mark
def rig_facing(shapes: list, *, seconds: float = 2.0, width: int = 320) -> MapRig:
    """The shipped robot standing before ``shapes``, its cameras at their own 320 px."""
    rig = MapRig(open_world(shapes=shapes), width=width)
    rig.run(seconds)
    return rig


def test_a_table_top_over_a_box_both_stay_and_rays_under_the_top_clear_neither():
    table = {"type": "table", "x": 0, "z": 1600, "width": 1200, "depth": 700, "top_height": 740}
    box = {"type": "box", "x": 0, "z": 1620, "width": 300, "depth": 300, "height": 200}  # faces off the cells' edges
    rig = rig_facing([table, box], seconds=3.0)
    for z in range(1480, 1770, 50):  # the box's columns: never free (seen occupied, or not seen at all)
        assert rig.column(0.0, float(z)) != FREE_COL, z
    assert rig.column(0.0, 1475.0) == OCCUPIED_COL  # its face
    jz, ix = rig.map.cell_of(np.arange(-400.0, 401.0, 100.0), np.full(9, 1275.0))  # the top's front edge
    assert (rig.map.state[jz, ix] == OCCUPIED_COL).all() and (rig.map.top[jz, ix] >= 740).all()
    jz, ix = rig.map.cell_of(np.array([0.0]), np.array([1475.0]))
    assert rig.map.vox[jz[0], ix[0], 1] == kn.OCCUPIED  # the box's lowest slice, under the top


def test_floor_beside_a_chair_leg_in_the_same_cell_does_not_free_the_leg():
    table = {"type": "table", "x": 0, "z": 2000, "width": 800, "depth": 600, "top_height": 740, "leg": 40}
    rig = rig_facing([table], seconds=3.0)
    for lx, lz in ((-380.0, 1720.0), (380.0, 1720.0)):  # the front legs' centres
        assert rig.column(lx, lz) == OCCUPIED_COL


def test_a_ray_just_above_a_low_box_does_not_clear_it():
    """A box MinHeight + 20 mm tall 2.5 m ahead: rays pass just above it to the floor behind; its thin first slice
    (100-120 mm) keeps it occupied."""
    box = {"type": "box", "x": 0, "z": 2510, "width": 400, "depth": 100, "height": 120}  # faces off the cells' edges
    rig = rig_facing([box], seconds=3.0)
    assert rig.column(0.0, 2475.0) == OCCUPIED_COL  # its face
    assert rig.column(0.0, 2525.0) != FREE_COL  # its far half, under rays that pass just above it
    assert rig.column(0.0, 3000.0) == FREE_COL  # the floor behind it, seen over it


@pytest.mark.slow
def test_a_step_whose_face_is_just_short_of_a_columns_centre_never_frees_it():
    """Driving at a 150 mm step whose face lies on a cell boundary: the ray toward the floor at the centre of the
    first column behind the face ends on the face 25 mm short of it (within the margin) -- that ray alone must not
    free the column, at the experiments' 160 px or at 320."""
    step = {"type": "box", "x": 0, "z": 3200, "width": 800, "depth": 400, "height": 150}
    def check(r: MapRig, freed: list[float]) -> None:
        jz, ix = r.map.cell_of(np.arange(-375.0, 376.0, 50.0), np.full(16, 3025.0))
        if (r.map.state[jz, ix] == FREE_COL).any():
            freed.append(r.t)

    for width in (160, 320):
        rig = MapRig(open_world(size=10000.0, shapes=[step]), width=width)
        freed: list[float] = []
        rig.run(3.0, pose=lambda t: (0.0, 300.0 * t, 0.0), every=lambda r, f=freed: check(r, f))
        assert not freed, f"{width} px: the step's first columns free at {freed[:5]} s"


def test_a_laser_decides_only_the_slice_at_its_height():
    lm = LocalMap(MapSpec(robot_height=220.0))
    lm.recentre((0.0, 0.0, 0.0))
    angle = np.linspace(-1.0, 1.0, 41)
    lm.laser_scan(origin=(0.0, 300.0, 200.0), heading=0.0, angle=angle, near=np.full(41, 100.0),
                  dist=np.full(41, 2000.0), hit=np.ones(41, bool), pose=(0.0, 0.0, 0.0))
    k = int(lm.slice_lut[(300 - 100) // 10])
    decided = np.argwhere(lm.vox != kn.UNKNOWN)
    assert len(decided) and set(decided[:, 2].tolist()) == {k}  # one slice, the laser's
    jz, ix = lm.cell_of(np.array([0.0]), np.array([2200.0]))
    assert lm.vox[jz[0], ix[0], k] == kn.OCCUPIED and lm.vox[jz[0] - 10, ix[0], k] == kn.FREE


def test_another_laserrgbds_scan_decides_whole_columns_and_is_observed():
    """Hierarchical fusion: a sub-fuser's scan comes in as a laser whose node is the base (floor level); its FREE
    promises the floor seen and no obstacle in the band, so it frees whole columns (and they count as observed,
    not invaded while it is fresh); a HIT occupies the column."""
    lm = LocalMap(MapSpec(robot_height=220.0))
    lm.recentre((0.0, 0.0, 0.0))
    angle = np.linspace(-0.5, 0.5, 21)
    lm.laser_scan(origin=(0.0, 0.0, 0.0), heading=0.0, angle=angle, near=np.full(21, 300.0),
                  dist=np.full(21, 2000.0), hit=np.ones(21, bool), pose=(0.0, 0.0, 0.0), node_id="sub", t_s=0.0)
    lm.tick(now_s=0.1, pose=(0.0, 0.0, 0.0), max_age_s=0.4)
    jz, ix = lm.cell_of(np.array([25.0, 25.0]), np.array([1025.0, 2025.0]))
    assert lm.state[jz[0], ix[0]] == FREE_COL and lm.state[jz[1], ix[1]] == OCCUPIED_COL
    assert lm.free_for_ms(0.1)[jz[0], ix[0]] == 65535  # observed now: not invaded


def test_the_robots_own_body_neither_marks_nor_blocks():
    """The simulated cameras render the robot's body: none of it is an obstacle, and the footprint is free."""
    rig = MapRig(open_world())
    rig.run(1.0)
    near = rig.ring(inner=-1000.0, outer=300.0)  # the footprint and 300 mm around it
    assert not (rig.map.state[near] == OCCUPIED_COL).any()
    assert (rig.map.state[rig.map.footprint_cells] == FREE_COL).all()


# ------------------------------------------------------------------ what is seen to move
@pytest.mark.slow
def test_a_wall_at_a_grazing_angle_and_noisy_depth_are_never_taken_as_moving():
    from rclaser.components.lib.world.caster import DepthNoise

    wall = {"type": "wall", "points": [[-2000, 700], [3000, 700]], "thickness": 100, "height": 1500}
    rig = MapRig(open_world(shapes=[wall]))
    noise = DepthNoise(sigma_per_m2=1.4, edge_dropout=0.5, dropout=0.01)
    rng = np.random.default_rng(3)
    render = rig.render
    rig.render = lambda node: np.clip(np.rint(noise.apply(render(node).astype(np.float32), rng)), 0, 65535).astype(
        np.uint16)
    moving = []
    rig.pose = (0.0, 0.0, math.pi / 2)  # driving along the wall, 450 mm beside it
    rig.run(12.0, pose=lambda t: (-1500.0 + 250.0 * t, 0.0, math.pi / 2),
            every=lambda r: moving.append(len(r.map.moving.moving())))
    assert max(moving) == 0, f"{max(moving)} obstacles taken as moving"


def test_the_band_beside_the_body_comes_back_when_the_cameras_come_back_after_a_starved_spell():
    """laserrgbd starved (no frame for longer than MemoryTime, as under a loaded CPU) while the robot stands: the band
    beside its body, which no camera sees (the body hides its floor), becomes unknown, since anything could have
    walked into it through the unobserved ring; once the frames come back and the ring beside it is seen with nobody
    about, it is free again (it was left unknown for good, so the robot could never turn in place again: the main
    job's robot BLOCKED at its start)."""
    rig = MapRig(open_world(), memory_s=3.0)
    beside = [(277.0, 0.0), (-277.0, 0.0), (0.0, 277.0), (0.0, -277.0)]  # 27 mm beyond the body's edge
    rig.run(2.0)
    assert [rig.column(x, z) for x, z in beside] == [FREE_COL] * 4
    rig.rate = 1 / 20.0  # one frame now, then none for 20 s
    rig.run(6.0)
    assert all(rig.column(x, z) != FREE_COL for x, z in beside), "free though nothing was seen for 6 s"
    rig.rate = 10.0
    rig.run(1.0)
    assert [rig.column(x, z) for x, z in beside] == [FREE_COL] * 4, "the band stayed unknown with the ring in view"
