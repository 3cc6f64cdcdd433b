"""Simulated people who behave like people (components/simulator/people.py) and the at-fault rule of contacts
(components/simulator/sim.py): crafted scenes on the pure simulation core, no bus."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rclaser.components.lib.world import parse_world
from rclaser.components.simulator.base import BaseLimits
from rclaser.components.simulator.people import rect_gap
from rclaser.components.simulator.sim import Simulation, at_rest, moving_away

FOOTPRINT = (500.0, 500.0)
RADIUS = 250.0


def world(shapes: list[dict] | None = None, **people: object):
    spec = {"count": 1, "region": [-2800, -2800, 2800, 2800], "speed": [800, 800], "pause": [0, 0], "seed": 3}
    spec.update(people)
    return parse_world({"arena": {"width": 6000, "depth": 6000}, "robot": {"x": 0, "z": 0}, "shapes": shapes or [],
                        "people": spec})


def place(sim: Simulation, i: int, pos: tuple[float, float], target: tuple[float, float] | None = None) -> None:
    """Person i at ``pos``, walking to ``target`` (standing there for good when None)."""
    sim.people.pos[i] = pos
    sim.people.vel[i] = 0.0
    sim.people.target[i] = target if target is not None else pos
    sim.people.walking[i] = target is not None
    sim.people.resume_s[i] = 1e9  # no new waypoint of their own
    sim.people.best[i], sim.people.best_s[i] = math.inf, sim.time_s


def gap_to_robot(sim: Simulation, i: int) -> float:
    return float(rect_gap(sim.people.pos[i:i + 1], *sim.base.pose, *FOOTPRINT)[0][0]) - RADIUS


def run(sim: Simulation, seconds: float, *, adv: float = 0.0, rot: float = 0.0, every=None) -> list:
    events = []
    for k in range(int(round(seconds / 0.01))):
        if k % 10 == 0:
            sim.command(adv, rot)
        events += sim.step(0.01)
        if every is not None:
            every(sim)
    return events


def test_a_careful_person_pinned_between_a_standing_robot_and_a_table_slides_out():
    """A person 320 mm from the robot's edge (inside their personal distance) with a table at their back: the
    robot's push drives them into the table. They slide along it and get on their way, their own way round
    (before, they stood there for good, and the robot beside them with them)."""
    table = {"type": "table", "x": -900, "z": -1400, "alpha": 0.0, "width": 1200, "depth": 700}
    sim = Simulation(world([table]), footprint=FOOTPRINT)
    sim.base.pose = sim.base.odometer.pose = (-200.0, 0.0, 0.8)
    place(sim, 0, (-500.0, -795.0), target=(1500.0, -700.0))
    assert sim.world.circle_collides(-500.0, -805.0, RADIUS)  # one step back is the table
    gaps = []
    run(sim, 8.0, every=lambda s: gaps.append(gap_to_robot(s, 0)))
    assert math.dist(sim.people.pos[0], (-500.0, -795.0)) > 1000.0, sim.people.pos[0]  # out, and on their way
    assert min(gaps) > 0.0


# ------------------------------------------------------------------ people keep their distance
@pytest.mark.parametrize("side", [0.0, 60.0, -60.0])
def test_a_careful_person_walks_around_a_standing_robot_keeping_their_distance(side):
    """Heading for a point straight behind the robot, from 2.5 m ahead of it (slightly off its axis or not): they
    get there, never nearer than their personal distance (400 mm) less one stride, never touching it."""
    sim = Simulation(world())
    place(sim, 0, (side, 2500.0), (side, -2500.0))
    gaps, left = [], []

    def watch(s: Simulation) -> None:
        gaps.append(gap_to_robot(s, 0))
        left.append(float(np.hypot(*(s.people.pos[0] - (side, -2500.0)))))

    events = run(sim, 15.0, every=watch)
    assert events == [] and sim.counters.collisions == 0 and sim.counters.person_contacts == 0
    assert min(gaps) >= 400.0 - 30.0, min(gaps)
    assert min(left) < 50.0  # they arrived: walked around it, not stopped before it


@pytest.mark.slow
def test_careful_people_keep_their_distance_from_a_standing_robot_among_random_waypoints():
    """Four people walking to random waypoints (a quarter of them just ahead of the robot: the paper's Fig. 9)
    for a simulated minute: none touches the standing robot and none comes within 300 mm of it."""
    sim = Simulation(world(count=4, speed=[500, 1200], pause=[0, 2]))
    gaps = []
    events = run(sim, 60.0, every=lambda s: gaps.append(min(gap_to_robot(s, i) for i in range(4))))
    assert events == [] and sim.counters.person_contacts == 0
    assert min(gaps) >= 300.0, min(gaps)


def test_a_careful_person_backs_away_from_a_robot_driving_at_them():
    """A person standing 600 mm ahead of the robot's front; the robot drives at them at 300 mm/s for 3 s: they
    back away, no contact."""
    sim = Simulation(world())
    place(sim, 0, (0.0, 250.0 + RADIUS + 600.0))
    events = run(sim, 3.0, adv=300.0)
    assert events == [] and sim.base.pose[1] > 600.0  # the robot went on; the person kept ahead of it
    assert gap_to_robot(sim, 0) > 200.0


def test_a_careless_person_walks_into_the_standing_robot_and_it_is_a_bump():
    sim = Simulation(world(careless=1))
    place(sim, 0, (0.0, 1500.0), (0.0, 0.0))
    events = run(sim, 3.0)
    assert [e.kind for e in events] == ["person-bump"] and not events[0].moving
    assert sim.counters.collisions == 0 and sim.counters.person_contacts == 1


# ------------------------------------------------------------------ the at-fault rule on crafted contacts
@pytest.mark.parametrize(("rot", "kind"), [(0.3, "person-bump"), (-0.3, "person")])
def test_a_careless_person_walking_into_a_turning_robot_is_its_fault_only_when_it_turns_into_them(rot, kind):
    """A careless person walks into the robot's right side, behind its middle, while it turns in place: turning
    clockwise (rot > 0) its rear swings left, away from them (a bump); the other way, into them (at fault)."""
    sim = Simulation(world(careless=1), limits=BaseLimits(max_acc=1e9))
    place(sim, 0, (250.0 + RADIUS + 60.0, -200.0), (0.0, -200.0))
    events = run(sim, 1.0, rot=rot)
    assert [e.kind for e in events][:1] == [kind] and events[0].moving, events


def test_a_robot_creeping_at_20_mm_s_into_a_person_is_at_fault():
    sim = Simulation(world(careless=1), limits=BaseLimits(max_acc=1e9))
    place(sim, 0, (0.0, 250.0 + RADIUS + 30.0))  # standing 30 mm ahead of the front
    events = run(sim, 4.0, adv=20.0)
    assert [e.kind for e in events] == ["person"] and events[0].moving
    assert sim.counters.collisions == 1 and sim.counters.person_contacts == 0


def test_a_corner_grazing_a_wall_while_turning_is_at_fault():
    """The robot's right flank 20 mm from a wall; turning in place swings its front-right corner into it."""
    wall = {"type": "box", "x": 250.0 + 20.0 + 100.0, "z": 0.0, "width": 200, "depth": 3000, "height": 800}
    sim = Simulation(world([wall], count=0), limits=BaseLimits(max_acc=1e9))
    events = run(sim, 2.0, rot=0.5)
    assert [e.kind for e in events] == ["obstacle"] and sim.counters.collisions == 1


def test_at_rest_and_moving_away_by_hand():
    assert at_rest(9.0, 0.04) and not at_rest(11.0, 0.0) and not at_rest(0.0, 0.06)
    pose = (0.0, 0.0, 0.0)
    # advancing: the front moves toward a person ahead, the rear away from one behind
    assert not moving_away(pose, 100.0, 0.0, (0.0, 600.0), footprint=FOOTPRINT)
    assert moving_away(pose, 100.0, 0.0, (0.0, -600.0), footprint=FOOTPRINT)
    # turning clockwise in place (rot > 0): the right side's front half moves right (toward a person there),
    # its rear half left (away)
    assert not moving_away(pose, 0.0, 0.3, (520.0, 200.0), footprint=FOOTPRINT)
    assert moving_away(pose, 0.0, 0.3, (520.0, -200.0), footprint=FOOTPRINT)
    # the same, the robot facing +X (alpha = pi/2): its right side faces -Z
    turned = (0.0, 0.0, math.pi / 2)
    assert not moving_away(turned, 100.0, 0.0, (600.0, 0.0), footprint=FOOTPRINT)
    assert moving_away(turned, 100.0, 0.0, (-600.0, 0.0), footprint=FOOTPRINT)


def test_bad_people_settings_are_refused_naming_the_key():
    with pytest.raises(ValueError, match="people.careless"):
        world(count=2, careless=3)
    with pytest.raises(ValueError, match="people.personal_distance"):
        world(personal_distance=-1)
