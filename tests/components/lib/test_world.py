"""Simulator worlds: the YAML schema, the BARN mapping, collision geometry, checks and the picture."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from helpers import shared
from rclaser.components.lib.world import (
    Arena,
    Box,
    Circle,
    Cylinder,
    GoalRules,
    People,
    Pit,
    Polygon,
    Pose,
    Table,
    Wall,
    World,
    WorldError,
    check_world,
    load_world,
    parse_world,
    shipped_worlds,
)
from rclaser.components.lib.world import barn as barn_mod
from rclaser.components.lib.world import loader as world_mod
from rclaser.components.lib.world.barn import load_barn
from rclaser.components.lib.world.picture import (
    FLOOR_COLOUR,
    GOAL_FAILED_COLOUR,
    GOAL_REACHED_COLOUR,
    LEGEND_ENTRIES,
    MARGIN,
    OBSTACLE_COLOUR,
    PERSON_COLOUR,
    PIT_COLOUR,
    PIT_HATCH_COLOUR,
    ROBOT_COLOUR,
    ROBOT_END_ARROW_COLOUR,
    ROBOT_END_COLOUR,
    legend_height,
    legend_width,
    picture_size,
    top_down_png,
    world_to_pixel,
)


def barn_file():
    return shared("data", "barn", "barn_worlds.json")


def world_with(*shapes, walls=True, robot=(0.0, -3000.0, 0.0)):
    return World(name="t", arena=Arena(width=8000, depth=8000, walls=walls),
                 robot=Pose(x=robot[0], z=robot[1], alpha=robot[2]), shapes=tuple(shapes))


# ----------------------------------------------------------------------------- shipped worlds


def test_the_barn_file_is_the_shared_folders_unless_the_environment_names_one(monkeypatch, tmp_path):
    monkeypatch.delenv(barn_mod.BARN_ENV, raising=False)
    shared("data", "barn", "barn_worlds.json")
    assert barn_mod.barn_file().parts[-4:] == ("shared", "data", "barn", "barn_worlds.json")
    monkeypatch.setenv(barn_mod.BARN_ENV, str(tmp_path / "mine.json"))
    assert barn_mod.barn_file() == tmp_path / "mine.json"
    with pytest.raises(WorldError, match="cannot read the BARN worlds file"):
        world_mod.load_world("barn:3")


@pytest.mark.parametrize("name", ["arena5x5", "people", "office"])
def test_shipped_world_loads_and_is_valid(name):
    assert name in shipped_worlds()
    world = load_world(name)
    assert world.name == name
    assert check_world(world) == []
    assert check_world(world, footprint=(500, 500)) == []
    assert world.goal_points() == world.goal_points()  # deterministic
    assert world.people is not None and len(world.people_starts()) == world.people.count


def test_shipped_world_contents():
    arena = load_world("arena5x5")
    assert (arena.arena.width, arena.arena.depth) == (5000, 5000)
    assert sum(isinstance(s, Box) for s in arena.shapes) == 3
    assert any(isinstance(s, Cylinder) for s in arena.shapes) and any(isinstance(s, Table) for s in arena.shapes)
    assert arena.people.count == 2
    # the U-shaped trap: a robot driven forward from the start ends stalled inside the U
    r = arena.robot
    z = r.z
    while not arena.collides(r.x, z + 10, r.alpha):
        z += 10
    assert 1000 < z < 1400 and arena.collides(r.x, z + 10, r.alpha)
    assert arena.collides(r.x + 300, z, r.alpha) and arena.collides(r.x - 300, z, r.alpha)  # no way sideways
    people = load_world("people")
    assert 5 <= people.people.count <= 6 and (people.arena.width, people.arena.depth) == (8000, 8000)
    office = load_world("office")
    kinds = {type(s) for s in office.shapes}
    assert {Table, Pit, Wall, Box, Cylinder} <= kinds


def test_load_world_by_path(tmp_path):
    path = world_mod.WORLDS_DIR / "arena5x5.yaml"
    assert load_world(str(path)) == load_world("arena5x5")
    assert load_world(path).source == str(path)


# ----------------------------------------------------------------------------- BARN


def test_barn_first_and_last_load():
    path = barn_file()
    first, last = load_world("barn:0"), load_world(f"barn:{path}#299")
    assert first.name == "barn_0" and last.name == "barn_299"
    assert all(isinstance(s, Cylinder) and s.radius == 75 and s.height == 1000 for s in first.shapes)
    assert first.arena.walls is False
    assert first.goals == ((-2250.0, 13000.0),)
    assert check_world(first) == [] and check_world(last) == []


@pytest.mark.parametrize("index", [300, -1])
def test_barn_index_out_of_range_names_the_index(index):
    barn_file()
    with pytest.raises(WorldError) as err:
        load_world(f"barn:{index}")
    assert f"worlds[{index}]" in str(err.value) and "barn_worlds.json" in str(err.value)
    with pytest.raises(WorldError, match=rf"worlds\[{index}\]"):
        load_barn(index, path=barn_file())


def test_barn_bad_spec_and_missing_file(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(WorldError, match="nope.json"):
        load_world(f"barn:{missing}#3")
    barn_file()  # barn:N finds the BARN file before it reads N: skips, naming the file, without ../shared
    with pytest.raises(WorldError, match="barn:abc"):
        load_world("barn:abc")


def test_barn_mapping_by_hand():
    import json

    path = barn_file()
    data = json.loads(path.read_text())
    x, y = data["worlds"]["17"][5]
    world = load_barn(17, path=path)
    cyl = world.shapes[5]
    assert (cyl.x, cyl.z) == pytest.approx((x * 1000.0, y * 1000.0))
    assert world.shapes[0].x == pytest.approx(data["worlds"]["17"][0][0] * 1000)
    # start (-2.25, 3.0, yaw 1.57): facing +Y in BARN = +Z here, alpha = pi/2 - 1.57 ~ 0
    assert (world.robot.x, world.robot.z) == pytest.approx((-2250.0, 3000.0))
    assert world.robot.alpha == pytest.approx(0.0, abs=1e-3)
    assert (math.sin(world.robot.alpha), math.cos(world.robot.alpha)) == pytest.approx((0.0, 1.0), abs=1e-3)
    assert world.meta["reference_path_length_mm"] == pytest.approx(data["reference_path_length_m"]["17"] * 1000)
    assert "success within 1 m" in world.meta["rules"]
    assert world.meta["barn_index"] == 17
    # the whole map (obstacles, start, goal with its 1 m success radius) is inside the arena
    x0, z0, x1, z1 = world.arena.bounds
    for s in world.shapes:
        assert x0 < s.x - s.radius and s.x + s.radius < x1 and z0 < s.z - s.radius and s.z + s.radius < z1
    assert z1 > 13000 + 1000


# ----------------------------------------------------------------------------- schema errors


GOOD = """\
name: t
arena: {width: 4000, depth: 4000}
robot: {x: 0, z: -1500, alpha: 0}
shapes:
  - {type: box, x: 0, z: 1000, width: 500, depth: 500, height: 500}
  - {type: cylinder, x: 1000, z: 0, radius: 100, height: 1000}
  - {type: box, x: -1000, z: 1000, width: 300, depth: 300, height: 300}
"""


def write(tmp_path, text, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_good_small_world(tmp_path):
    world = load_world(str(write(tmp_path, GOOD, "good.yaml")))
    assert len(world.shapes) == 3 and world.people is None and world.goals == ()
    assert check_world(world) == []
    assert world.shapes[0] == Box(x=0, z=1000, width=500, depth=500, height=500)


@pytest.mark.parametrize("text, key, words", [
    (GOOD.replace("width: 300", "width: -3"), "shapes[2].width", "must be > 0, got -3"),
    (GOOD.replace("radius: 100", "radius: big"), "shapes[1].radius", "expected a number"),
    (GOOD.replace("type: cylinder", "type: cone"), "shapes[1].type", "unknown shape type"),
    (GOOD.replace("height: 1000}", "height: 1000, colour: 3}"), "shapes[1].colour", "unknown key"),
    (GOOD + "lights: 3\n", "lights", "unknown key"),
    (GOOD.replace("arena: {width: 4000, depth: 4000}\n", ""), "arena", "missing required key"),
    (GOOD.replace("{x: 0, z: -1500, alpha: 0}", "{x: 0, alpha: 0}"), "robot.z", "missing required key"),
    (GOOD.replace("depth: 4000", "depth: 0"), "arena.depth", "must be > 0"),
    (GOOD.replace("{type: box, x: 0, z: 1000, ", "{x: 0, z: 1000, "), "shapes[0].type", "missing required key"),
    (GOOD + "people: {count: 2, speed: [900, 500]}\n", "people.speed", "min must be <= max"),
    (GOOD + "people: {count: 2.5}\n", "people.count", "whole number"),
    (GOOD + "goals: [[0, 0], [1, x]]\n", "goals[1][1]", "expected a number"),
    (GOOD + "goals: {count: 2, spread: 3}\n", "goals.spread", "unknown key"),
    (GOOD + "  - {type: wall, points: [[0, 0]]}\n", "shapes[3].points", "at least 2"),
    (GOOD + "  - {type: table, x: 0, z: 0, width: 800, depth: 600, top_height: 30}\n", "shapes[3].top_thickness",
     "must be < top_height"),
    (GOOD + "  - {type: pit, x: 0, z: 0, width: 800, depth: 600, pit_depth: -1}\n", "shapes[3].pit_depth",
     "must be > 0"),
])
def test_bad_world_names_file_and_key(tmp_path, text, key, words):
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as err:
        load_world(str(path))
    message = str(err.value)
    line = err.value.line  # of the key, or of the mapping missing it (none for the top level's)
    assert message.startswith(f"{path}:{line}: {key}: " if line else f"{path}: {key}: "), message
    assert (line is None) == (key == "arena"), message
    assert words in message
    assert isinstance(err.value, ValueError) and err.value.key == key


def test_malformed_yaml_names_the_line(tmp_path):
    path = write(tmp_path, GOOD + "  - {type: box, x: [1, 2\n")
    with pytest.raises(WorldError) as err:
        load_world(str(path))
    assert str(err.value).startswith(f"{path}:") and "malformed YAML" in str(err.value)
    assert err.value.line is not None and err.value.line >= 7


def test_missing_file_and_unknown_shipped_name(tmp_path):
    with pytest.raises(WorldError, match="missing.yaml"):
        load_world(str(tmp_path / "missing.yaml"))
    with pytest.raises(WorldError, match="no_such_world.*shipped: .*arena5x5"):
        load_world("no_such_world")


def test_top_level_not_a_mapping(tmp_path):
    with pytest.raises(WorldError, match="expected a mapping"):
        load_world(str(write(tmp_path, "- 1\n- 2\n")))
    with pytest.raises(WorldError, match="bool_key: arena.walls: expected true or false"):
        parse_world({"arena": {"width": 1, "depth": 1, "walls": "no"}, "robot": {"x": 0, "z": 0}},
                    path="bool_key")


# ----------------------------------------------------------------------------- geometry


def test_collides_box_touching_vs_clear():
    # a 500 x 500 box centred at z = 1000: its near face at z = 750; the robot's front at z + 250
    world = world_with(Box(x=0, z=1000, width=500, depth=500, height=500))
    assert world.collides(0, 500, 0)          # exactly touching
    assert not world.collides(0, 499, 0)      # 1 mm clear
    assert world.collides(0, 600, 0)          # overlapping
    assert world.collides(500, 1000, 0)       # side faces touching
    assert not world.collides(501, 1000, 0)
    assert not world.collides(0, 499, 0, footprint=(500, 500))
    assert world.collides(0, 499, 0, footprint=(500, 502))


def test_collides_rotated_footprint_near_box_corner():
    # box corner at (250, 750); a 45-degree footprint's corner reaches 250*sqrt(2) = 353.55 along the diagonal
    world = world_with(Box(x=0, z=1000, width=500, depth=500, height=500))
    half_diag = 250 * math.sqrt(2)
    # footprint centred below-left of the corner, rotated so a corner points straight at +Z
    assert world.collides(250, 750 - half_diag, math.pi / 4)          # its top corner touches the box's corner
    assert not world.collides(250, 750 - half_diag - 1, math.pi / 4)
    # unrotated it would be clear with a much smaller gap: 750 - 250 = 500 > 353.55
    assert not world.collides(250, 750 - half_diag, 0)
    # diagonal approach: the footprint's edge faces the box's corner; its bounding box would overlap the box
    d = 251 / math.sqrt(2)
    assert not world.collides(250 + d, 750 - d, math.pi / 4)
    d = 250 / math.sqrt(2)
    assert world.collides(250 + d, 750 - d, math.pi / 4)
    # a box itself rotated 45 degrees: its corner at (0, 1000 - 353.55); a straight footprint's front edge
    rotated = world_with(Box(x=0, z=1000, alpha=math.pi / 4, width=500, depth=500, height=500))
    front = 1000 - half_diag
    assert rotated.collides(0, front - 250, 0)
    assert not rotated.collides(0, front - 251, 0)
    # 300 mm sideways the footprint's left edge (x = 50) meets the box's 45-degree edge at z = front + 50
    assert rotated.collides(300, front + 50 - 250, 0)
    assert not rotated.collides(300, front + 50 - 251, 0)


def test_collides_cylinder_tangent():
    world = world_with(Cylinder(x=0, z=1000, radius=100, height=1000))
    assert world.collides(0, 650, 0)          # front face tangent to the cylinder
    assert not world.collides(0, 649, 0)
    # the footprint's corner (250, 250) against a cylinder on the diagonal
    c = 250 + 100 / math.sqrt(2)
    assert world.collides(-c, 1000 - c, 0)
    assert not world.collides(-c - 1, 1000 - c - 1, 0)
    # rotated footprint: the cylinder's distance from the centre vs the half width
    assert not world.collides(0, 1000 - 100 - 250 * math.sqrt(2) - 1, math.pi / 4)
    assert world.collides(0, 1000 - 100 - 250 * math.sqrt(2), math.pi / 4)


def test_collides_arena_walls_pits_tables_and_walls():
    world = world_with()
    assert not world.collides(0, 0, 0)
    assert world.collides(3750, 0, 0) and not world.collides(3749, 0, 0)  # touching the arena wall at x = 4000
    assert world.collides(0, -3751, 0.3) and not world.outside_arena(3750, 0, 0)
    open_world = world_with(walls=False)
    assert not open_world.collides(3900, 0, 0)
    pit = world_with(Pit(x=0, z=1000, width=1000, depth=1000))
    assert pit.collides(0, 250, 0) and not pit.collides(0, 249, 0)
    # a table: collision with the top's footprint even between the legs
    table = world_with(Table(x=0, z=1000, width=1200, depth=800))
    assert table.collides(0, 1000, 0) and table.collides(0, 350, 0) and not table.collides(0, 349, 0)
    kinds = [f.kind for f in table.obstacle_outlines()]
    assert kinds.count("table_leg") == 4 and kinds.count("table_top") == 1
    legs = [f for f in table.obstacle_outlines() if f.kind == "table_leg"]
    assert {tuple(np.round(f.points.mean(axis=0))) for f in legs} == {(-580, 620), (580, 620), (580, 1380),
                                                                       (-580, 1380)}
    wall = world_with(Wall(points=((-1000, 1000), (1000, 1000), (1000, 2000)), thickness=100))
    assert wall.collides(0, 700, 0) and not wall.collides(0, 699, 0)
    assert wall.collides(700, 1500, 0) and not wall.collides(699, 1500, 0)
    footprints = wall.obstacle_outlines()
    assert sum(isinstance(f, Polygon) for f in footprints) == 2 and sum(isinstance(f, Circle) for f in footprints) == 1


def test_footprints_heights_and_rotation():
    box = Box(x=100, z=200, alpha=math.pi / 2, width=400, depth=100, height=300, y=50)
    (fp,) = world_with(box).obstacle_outlines()
    assert (fp.y0, fp.y1) == (50, 350)
    # alpha = pi/2: the box's width (local X) lies along world -Z
    xs, zs = fp.points[:, 0], fp.points[:, 1]
    assert xs.max() - xs.min() == pytest.approx(100) and zs.max() - zs.min() == pytest.approx(400)
    (pit,) = world_with(Pit(x=0, z=0, width=100, depth=100, pit_depth=300)).obstacle_outlines()
    assert (pit.kind, pit.y0, pit.y1) == ("pit", -300, 0)


def test_check_world_flags_problems():
    inside = world_with(Box(x=0, z=0, width=1000, depth=1000, height=500), robot=(0, 0, 0))
    problems = check_world(inside)
    assert len(problems) == 1 and "inside an obstacle" in problems[0]
    outside = world_with(robot=(3900, 0, 0))
    assert any("outside the arena" in p for p in check_world(outside))
    bad_goal = World(name="g", arena=Arena(width=8000, depth=8000), robot=Pose(x=0, z=-3000),
                     shapes=(Box(x=0, z=1000, width=1000, depth=1000, height=500),), goals=((0.0, 1000.0),))
    assert any("goal 0" in p for p in check_world(bad_goal))
    from rclaser.components.lib.world import People

    crowd = World(name="p", arena=Arena(width=4000, depth=4000), robot=Pose(x=0, z=0),
                  people=People(count=2, region=(-3000, -1000, 1000, 1000)))
    assert any("people region" in p for p in check_world(crowd))
    packed = World(name="p", arena=Arena(width=2000, depth=2000), robot=Pose(x=0, z=0),
                   people=People(count=30))
    assert any("cannot place 30 people" in p for p in check_world(packed))
    impossible = World(name="r", arena=Arena(width=2000, depth=2000), robot=Pose(x=0, z=0),
                       goals=GoalRules(count=3, min_distance=5000))
    assert any("cannot draw 3 goals" in p for p in check_world(impossible))


def test_goal_rules_respect_distance_and_fit():
    world = load_world("arena5x5")
    goals = world.goal_points()
    assert len(goals) == world.goals.count
    previous = (world.robot.x, world.robot.z)
    for g in goals:
        assert math.dist(previous, g) >= world.goals.min_distance
        assert world.goal_fits(*g)
        previous = g


@pytest.mark.parametrize(("gap", "clearance", "through"), [(850, 0, True), (850, 100, False), (1050, 100, True)])
def test_goals_lie_only_where_the_robot_gets_with_its_safety_distance_to_spare(gap, clearance, through):
    """A wall across the arena with one door ``gap`` mm wide: a 500 x 500 mm robot turning anywhere needs 708 mm,
    908 mm with 100 mm to spare on each side (the navigator's SafetyDistance); on the sampler's 100 mm grid 808 and
    1008. So goals beyond an 850 mm door are drawn only with no clearance asked, beyond a 1050 mm one with 100."""
    from rclaser.components.lib.world import parse_world
    from rclaser.components.lib.world.goals import GoalSampler

    half = 2500
    side = (2 * half - gap) / 2  # each wall segment's length
    walls = [{"type": "box", "x": -half + side / 2, "z": 0, "width": side, "depth": 200, "height": 800},
             {"type": "box", "x": half - side / 2, "z": 0, "width": side, "depth": 200, "height": 800}]
    world = parse_world({"arena": {"width": 2 * half, "depth": 2 * half}, "robot": {"x": 0, "z": -1500},
                         "shapes": walls})
    sampler = GoalSampler(world, clearance=clearance, seed=2)
    beyond = sampler.reachable(0.0, -1500.0)[:, sampler.nz // 2 + 3:].any()
    assert bool(beyond) is through
    goals = [sampler.draw(0.0, -1500.0, min_distance=1000.0) for _ in range(30)]
    assert all(world.goal_fits(*g, footprint=(500 + 2 * clearance, 500 + 2 * clearance)) for g in goals if g)
    assert any(g and g[1] > 200 for g in goals) is through


# ----------------------------------------------------------------------------- picture


def test_picture_colours_and_size(tmp_path):
    world = World(name="pic", arena=Arena(width=4000, depth=3000), robot=Pose(x=-1500, z=-1000),
                  shapes=(Box(x=1000, z=1000, width=600, depth=400, height=500),
                          Pit(x=-1000, z=800, width=800, depth=800)))
    out = tmp_path / "world.png"
    reached, failed = (1000.0, -1000.0), (0.0, 0.0)
    trajectory = np.array([[-1500, -1000], [-500, -800], [800, -1000]], dtype=float)
    top_down_png(world, out, trajectory=trajectory, goals_reached=[reached], goals_failed=[failed], px_per_m=50)
    img = cv2.imread(str(out))
    assert img is not None and img.shape[:2] == picture_size(world, 50)
    # the arena and its margins, the legend column to the right (and as tall as the legend needs)
    assert img.shape[:2] == (max(150 + 80, legend_height()), 200 + 80 + legend_width())

    def px(x, z):
        u, v = world_to_pixel(world, x, z, 50)
        return tuple(int(c) for c in img[int(round(float(v))), int(round(float(u)))])

    assert px(1000, 1000) == OBSTACLE_COLOUR
    assert px(1250, 1150) == OBSTACLE_COLOUR  # the box's top-right area: image up = +Z, right = +X
    assert px(1000, -1000) == GOAL_REACHED_COLOUR
    assert px(0, 0) == GOAL_FAILED_COLOUR
    assert px(-1000, 800) in (PIT_COLOUR, PIT_HATCH_COLOUR)
    # unmirrored: +X to the right, +Z up
    u0, v0 = world_to_pixel(world, 0, 0, 50)
    u1, v1 = world_to_pixel(world, 1000, 1000, 50)
    assert u1 > u0 and v1 < v0


def test_picture_draws_the_final_pose_apart_from_the_start_and_a_legend(tmp_path):
    world = World(name="end", arena=Arena(width=4000, depth=4000), robot=Pose(x=-1000, z=-1000),
                  people=People(count=1, region=(-1500, 500, -500, 1500)))
    out = tmp_path / "end.png"
    trajectory = np.array([[-1000, -1000, 0.0], [0, -500, 0.8], [1000, 0, math.pi / 2]])
    top_down_png(world, out, trajectory=trajectory, final_pose=(1000.0, 0.0, math.pi / 2),
                 people_end=np.array([[1000.0, 1500.0]]), px_per_m=100)
    img = cv2.imread(str(out))

    def px(x, z):
        u, v = world_to_pixel(world, x, z, 100)
        return tuple(int(c) for c in img[int(round(float(v))), int(round(float(u)))])

    # the end: a filled body (off its arrow), its white heading arrow along +X past the body's front
    assert px(1000, 150) == ROBOT_END_COLOUR and px(950, -150) == ROBOT_END_COLOUR
    assert px(1300, 0) == ROBOT_END_ARROW_COLOUR
    assert px(1000, -300) != ROBOT_END_ARROW_COLOUR  # nothing behind it
    # the start: an outline (its inside is floor), its arrow along +Z
    assert px(-1250, -1000) == ROBOT_COLOUR and px(-1100, -1150) == FLOOR_COLOUR
    assert px(-1000, -650) == ROBOT_COLOUR
    assert px(1000, 1500) == PERSON_COLOUR  # a person at the end: a filled disc
    # the legend column, right of the arena's margin, shows every mark: the end's colours, the goals', the pit's
    u_legend = int(round(float(world_to_pixel(world, 2000, 0, 100)[0]))) + MARGIN
    legend = img[:, u_legend:]
    for colour in (ROBOT_COLOUR, ROBOT_END_COLOUR, GOAL_REACHED_COLOUR, GOAL_FAILED_COLOUR, PERSON_COLOUR,
                   PIT_COLOUR, OBSTACLE_COLOUR):
        assert (legend == colour).all(axis=-1).sum() >= 10, colour
    assert {"robot at start", "robot at end", "path", "goal reached", "goal failed", "goal pending",
            "person at start", "obstacle", "pit"} <= set(LEGEND_ENTRIES)
    # without final_pose, the trajectory's last pose (with a heading) is the end
    again = tmp_path / "again.png"
    top_down_png(world, again, trajectory=trajectory, px_per_m=100)
    assert (cv2.imread(str(again))[:, :u_legend] == img[:, :u_legend]).all(axis=-1).mean() > 0.99


def test_picture_of_shipped_and_barn_worlds(tmp_path):
    for spec in ("arena5x5", "office"):
        out = tmp_path / f"{spec}.png"
        top_down_png(load_world(spec), out)
        assert cv2.imread(str(out)).shape[:2] == picture_size(load_world(spec))
    barn_file()
    out = tmp_path / "barn.png"
    world = load_world("barn:0")
    top_down_png(world, out, px_per_m=40)
    img = cv2.imread(str(out))
    s = world.shapes[0]
    u, v = world_to_pixel(world, s.x, s.z, 40)
    assert tuple(int(c) for c in img[int(round(float(v))), int(round(float(u)))]) == OBSTACLE_COLOUR
