"""The simulator's depth caster against analytic distances and an independent float64 caster
(tests/synthetic_scenes.py, written for the fusion tests from the same geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.pose import base_pose_matrix
from rclaser.components.lib.world import parse_world
from rclaser.components.lib.world.caster import (
    FLOOR,
    OBSTACLE,
    PERSON,
    PIT,
    DepthCaster,
    DepthNoise,
    Scene,
    to_depth16,
)
from synthetic_scenes import Box, Cylinder, Pit, camera_pose, render_depth_float
from synthetic_scenes import Scene as RefScene

CAM = PinholeCamera(width=80, height=60, fx=65.0, fy=65.0, cx=40.0, cy=30.0)
RANGE = dict(min_depth=1.0, max_depth=20000.0)


def world(shapes: list[dict], *, walls: bool = False, size: float = 20000.0, people: dict | None = None):
    data = {"arena": {"width": size, "depth": size, "walls": walls}, "robot": {"x": 0, "z": -9000}, "shapes": shapes}
    if people:
        data["people"] = people
    return parse_world(data)


def test_a_box_face_gives_its_exact_depth_and_the_floor_its_analytic_depth():
    w = world([{"type": "box", "x": 0, "z": 3000, "width": 2000, "depth": 200, "height": 2000}])
    depth, ids = DepthCaster(CAM, **RANGE).cast(Scene(w), base_pose_matrix(0, 0, 0, y=500))
    assert depth[30, 40] == pytest.approx(2900.0, abs=1e-3)  # the near face at z = 2900
    assert ids[30, 40] == OBSTACLE
    # the bottom row looks down (59 - 30)/65 per unit of depth: it meets the floor at 500 / (29/65)
    assert depth[59, 40] == pytest.approx(500 / (29 / 65), abs=1e-2)
    assert ids[59, 40] == FLOOR
    # every pixel whose ray reaches z = 2900 within the face has exactly that depth
    u = (np.arange(80) - 40) / 65 * 2900
    v = 500 - (np.arange(60) - 30) / 65 * 2900
    face = (np.abs(u)[None, :] <= 1000) & (v[:, None] >= 0) & (v[:, None] <= 2000)
    assert np.allclose(depth[face], 2900.0, atol=1e-3)


def test_a_cylinder_front_is_at_centre_minus_radius():
    w = world([{"type": "cylinder", "x": 0, "z": 2000, "radius": 300, "height": 1500}])
    depth, _ = DepthCaster(CAM, **RANGE).cast(Scene(w), base_pose_matrix(0, 0, 0, y=500))
    assert depth[30, 40] == pytest.approx(1700.0, abs=1e-3)


def test_a_rotated_box_corner_points_at_the_camera():
    # a 1000 mm cube turned 45 degrees: its nearest edge is 1000/sqrt(2) in front of the centre
    w = world([{"type": "box", "x": 0, "z": 3000, "alpha": math.pi / 4, "width": 1000, "depth": 1000,
                "height": 2000}])
    depth, _ = DepthCaster(CAM, **RANGE).cast(Scene(w), base_pose_matrix(0, 0, 0, y=500))
    assert depth[30, 40] == pytest.approx(3000 - 1000 / math.sqrt(2), abs=1e-2)


def test_people_are_drawn_where_asked():
    w = world([])
    depth, ids = DepthCaster(CAM, **RANGE).cast(Scene(w), base_pose_matrix(0, 0, 0, y=900),
                                                people=np.array([[0.0, 2500.0]]), person_radius=250.0,
                                                person_height=1700.0)
    assert depth[30, 40] == pytest.approx(2250.0, abs=1e-3)
    assert ids[30, 40] == PERSON


@pytest.mark.parametrize("yaw,pitch,tx,tz", [(0.0, 0.15, 0.0, 0.0), (0.7, 0.3, 400.0, -200.0),
                                             (-2.2, 0.0, -300.0, 600.0), (math.pi, 0.5, 0.0, 0.0)])
def test_against_the_independent_caster(yaw, pitch, tx, tz):
    shapes = [
        {"type": "box", "x": 0, "z": 2500, "width": 1400, "depth": 200, "height": 800},
        {"type": "box", "x": -1500, "z": 500, "width": 300, "depth": 1000, "height": 1200, "y": 200},
        {"type": "table", "x": 1500, "z": 1500, "width": 1200, "depth": 700},
        {"type": "cylinder", "x": -800, "z": -1500, "radius": 100, "height": 1500},
        {"type": "pit", "x": 1200, "z": -1200, "width": 800, "depth": 600, "pit_depth": 300},
        {"type": "box", "x": 0, "z": -2500, "width": 3000, "depth": 100, "height": 2000},
    ]
    w = world(shapes)
    ref = RefScene(boxes=[Box(-700, 700, 0, 800, 2400, 2600), Box(-1650, -1350, 200, 1400, 0, 1000),
                          Box(-1000, 1000, 5, 10, 10000, 10001),  # far away: no effect, exercises the list
                          Box(-1500, 1500, 0, 2000, -2550, -2450)],
                   cylinders=[Cylinder(-800, -1500, 100, 0, 1500), Cylinder(300, 900, 250, 0, 1700)],
                   pits=[Pit(800, 1600, -1500, -900, 300)])
    # the table, as the reference's boxes: top 700-740, legs 40 mm at the corners
    x0, x1, z0, z1 = 900, 2100, 1150, 1850
    ref.boxes.append(Box(x0, x1, 700, 740, z0, z1))
    ref.boxes += [Box(ax, ax + 40, 0, 700, az, az + 40) for ax in (x0, x1 - 40) for az in (z0, z1 - 40)]
    T = camera_pose(tx=tx, ty=900.0, tz=tz, yaw=yaw, pitch=pitch)
    truth = render_depth_float(ref, T_base_cam=T, width=CAM.width, height=CAM.height, fx=CAM.fx, fy=CAM.fy,
                               cx=CAM.cx, cy=CAM.cy)
    truth = np.where(np.isfinite(truth) & (truth <= RANGE["max_depth"]), truth, 0.0)
    depth, _ = DepthCaster(CAM, **RANGE).cast(Scene(w), T, people=np.array([[300.0, 900.0]]))
    agree = np.abs(depth - truth) <= 0.05 + 2e-6 * truth
    # a ray grazing an edge may fall either side of it in float32 rounding: a handful of pixels at most
    assert (~agree).sum() <= 3, np.argwhere(~agree)[:10]


def test_a_pit_is_seen_below_the_floor():
    w = world([{"type": "pit", "x": 0, "z": 1500, "width": 1000, "depth": 1000, "pit_depth": 400}])
    down = np.eye(4)
    c, s = math.cos(0.6), math.sin(0.6)
    down[1:3, 1:3] = [[c, -s], [s, c]]
    depth, ids = DepthCaster(CAM, **RANGE).cast(Scene(w), base_pose_matrix(0, 0, 0, y=900) @ down)
    assert (ids == PIT).sum() > 50
    # a pixel in the pit: its point is below the floor
    v, u = np.argwhere(ids == PIT)[0]
    ray = np.array([(u - CAM.cx) / CAM.fx, -(v - CAM.cy) / CAM.fy, 1.0])
    point_y = 900 + depth[v, u] * (c * ray[1] - s * ray[2])  # Rx tilts the ray down
    assert -400 - 1e-3 <= point_y < -1e-3


def test_range_limits_and_the_uint16_image():
    cam = PinholeCamera(width=80, height=60, fx=65.0, fy=65.0, cx=40.0, cy=30.0)
    w = world([{"type": "box", "x": 0, "z": 3000, "width": 2000, "depth": 200, "height": 2000}])
    depth, ids = DepthCaster(cam, min_depth=300.0, max_depth=2500).cast(Scene(w), base_pose_matrix(0, 0, 0, y=500))
    assert depth[30, 40] == 0 and ids[30, 40] == 0  # beyond MaxDepth: no data
    assert np.all((depth == 0) | ((depth >= 300) & (depth <= 2500)))
    img = to_depth16(depth)
    assert img.dtype == np.uint16 and img[59, 40] == round(500 / (29 / 65))


def test_noise_grows_with_depth_squared_and_edges_drop_out():
    rng = np.random.default_rng(0)
    flat = np.full((200, 200), 1000.0)
    far = np.full((200, 200), 4000.0)
    noise = DepthNoise(sigma_per_m2=2.0, edge_dropout=0.0)
    assert np.std(noise.apply(flat, rng) - flat) == pytest.approx(2.0, rel=0.05)
    assert np.std(noise.apply(far, rng) - far) == pytest.approx(32.0, rel=0.05)
    step = np.where(np.arange(200)[None, :] < 100, 1000.0, 3000.0) * np.ones((200, 1))
    dropped = DepthNoise(sigma_per_m2=0.0, edge_dropout=1.0).apply(step, rng)
    assert np.all(dropped[:, 99:101] == 0) and np.all(dropped[:, :98] == 1000)


@pytest.mark.parametrize("height,pitch,yaw", [(900.0, 0.15, 0.3), (1500.0, 0.5, -2.0), (1200.0, 0.05, 2.5)])
def test_the_arena_walls_cast_as_a_room_equal_the_wall_boxes(height, pitch, yaw):
    w = world([{"type": "box", "x": 500, "z": 1000, "width": 400, "depth": 400, "height": 500}], walls=True,
              size=5000.0)
    T = camera_pose(tx=-1500.0, ty=height, tz=-1000.0, yaw=yaw, pitch=pitch)
    room = Scene(w)
    boxes = Scene(w)
    boxes.room = None  # the four wall prisms, cast one by one
    a, ids_a = DepthCaster(CAM, **RANGE).cast(room, T)
    b, ids_b = DepthCaster(CAM, **RANGE).cast(boxes, T)
    assert (ids_a == 5).sum() > 100  # walls seen
    agree = np.abs(a - b) <= 0.05 + 2e-6 * b
    assert (~agree).sum() <= 2, np.argwhere(~agree)[:10]


@pytest.mark.parametrize("world_name", ["arena5x5", "office", "people"])
def test_the_compiled_caster_equals_the_numpy_path(world_name):
    from rclaser.components.lib.world import load_world

    w = load_world(world_name)
    scene = Scene(w)
    caster = DepthCaster(PinholeCamera(width=120, height=90, fx=98.0, fy=98.0, cx=60.0, cy=45.0))
    people = np.array(w.people_starts()) if w.people else None
    for yaw, pitch, height in ((0.0, 0.15, 900.0), (2.1, 0.4, 1200.0), (-2.1, 0.0, 300.0)):
        T = base_pose_matrix(w.robot.x, w.robot.z, w.robot.alpha) @ camera_pose(ty=height, yaw=yaw, pitch=pitch)
        a, ids_a = caster.cast(scene, T, people=people)
        b, ids_b = caster.cast_numpy(scene, T, people=people)
        # the numpy path is float32: on faces the rays graze it is off by up to ~5e-5 of the depth
        close = np.abs(a - b) <= 0.05 + 1e-4 * b
        assert (~close).sum() <= 3, (world_name, yaw, np.argwhere(~close)[:5])
        assert (ids_a != ids_b).sum() <= 3


def test_a_horizontal_ray_at_a_shapes_top_or_base_height_still_hits_it():
    from rclaser.components.lib.world.caster import cast_rays

    w = world([{"type": "box", "x": 0, "z": 2000, "width": 1000, "depth": 200, "height": 300},
               {"type": "box", "x": 0, "z": 2000, "width": 1000, "depth": 200, "height": 700, "y": 300},
               {"type": "cylinder", "x": 1500, "z": 0, "radius": 100, "height": 300}])
    dirs = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    for y in (299.999, 300.0, 300.001):  # on the seam between the two boxes and at the pole's top
        t = cast_rays(Scene(w), np.array([0.0, y, 0.0]), dirs)
        assert t[0] == pytest.approx(1900.0, abs=1e-3), y
        if y <= 300.0:
            assert t[1] == pytest.approx(1400.0, abs=1e-3), y
