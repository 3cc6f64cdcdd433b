"""A local map fed by rendered frames, without the bus: a world, a robot (an InnerModel's cameras and body) at a pose,
people where a script puts them; every camera renders at its rate (the simulator's caster, the robot's own body
included) and the frames go to ``localmap.LocalMap`` as laserrgbd would feed them, with a tick as often as laserrgbd
ticks (``policy.TICK_EVERY_S``).

Frames and units: the world frame is the odometry frame (mm, rad, s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from innermodel import InnerModel
from rclaser.components.laserrgbd import TICK_EVERY_S, LocalMap, MapSpec
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.pose import base_pose_matrix
from rclaser.components.lib.robot_body import robot_body
from rclaser.components.lib.world import World, parse_world
from rclaser.components.lib.world.caster import DepthCaster, Scene, body_rows, to_depth16
from rclaser.interfaces.messages.localmap import FREE as FREE_COL
from rclaser.interfaces.messages.localmap import OCCUPIED as OCCUPIED_COL
from rclaser.interfaces.messages.localmap import UNKNOWN as UNKNOWN_COL

REPO = Path(__file__).resolve().parents[2]
SIM_ROBOT = REPO / "deploy" / "innermodel" / "sim_robot.xml"


def open_world(*, size: float = 8000.0, shapes: list | None = None, people: int = 0) -> World:
    """A walled square room of ``size`` mm with ``shapes`` (world-file dicts) and no people of its own (the rig's
    script moves its people)."""
    spec = {"name": "rig", "arena": {"width": size, "depth": size}, "robot": {"x": 0, "z": 0, "alpha": 0},
            "shapes": shapes or []}
    return parse_world(spec, path="rig.yaml")


class MapRig:
    """The robot of ``innermodel`` standing (or driven) in ``world``; its cameras render at ``rate`` Hz each (their
    frames 160 px wide by default, the experiments' size) into a LocalMap of ``spec`` overrides."""

    def __init__(self, world: World, *, innermodel: Path = SIM_ROBOT, width: int = 160, rate: float = 10.0,
                 person_radius: float = 250.0, person_height: float = 1700.0, cameras: list[str] | None = None,
                 start_free: float = 600.0, **spec: object) -> None:
        im = InnerModel.load(innermodel)
        self.body = robot_body(im, "robot")
        defaults = dict(min_height=100.0, max_height=1000.0, min_height_neg=-100.0, max_range=4000.0,
                        robot_height=self.body.height, footprint=self.body.footprint)
        self.map = LocalMap(MapSpec(**{**defaults, **spec}))
        self.scene = Scene(world)
        self.world = world
        self.rate = rate
        self.person_radius, self.person_height = person_radius, person_height
        self.boxes = [(b.x0, b.x1, b.y0, b.y1, b.z0, b.z1) for b in self.body.boxes]
        self.cams: dict[str, tuple[DepthCaster, np.ndarray]] = {}
        for node in im.nodes_of_type("rgbd"):
            if cameras is not None and node.id not in cameras:
                continue
            scale = width / float(node.width)
            cam = PinholeCamera.from_focal(width=width, height=int(round(float(node.height) * scale)),
                                           focal=float(node.focal) * scale)
            T = im.transformation_matrix("robot", node.id)
            self.map.add_camera(node.id, camera=cam, robot_from_camera=T)
            self.cams[node.id] = (DepthCaster(cam, min_depth=250.0, max_depth=5000.0), T)
        self.t = 0.0
        self.pose = (0.0, 0.0, 0.0)
        self.people = np.zeros((0, 2))
        self.start_free = start_free
        self.started = False
        self._ring_key: tuple | None = None
        self._ring = np.zeros((self.map.n, self.map.n), bool)

    def render(self, node: str) -> np.ndarray:
        """Camera ``node``'s depth frame now (uint16 mm)."""
        caster, T = self.cams[node]
        depth, _ = caster.cast(self.scene, base_pose_matrix(*self.pose) @ T, people=self.people if len(self.people)
                               else None, person_radius=self.person_radius, person_height=self.person_height,
                               with_ids=False, body=body_rows(self.boxes, self.pose))
        return to_depth16(depth)

    def run(self, seconds: float, *, pose: Callable[[float], tuple[float, float, float]] | None = None,
            people: Callable[[float], np.ndarray] | None = None,
            every: Callable[[MapRig], None] | None = None, max_age_s: float = 0.4,
            tick_every: float = TICK_EVERY_S) -> None:
        """Advance ``seconds``: every 1/rate s each camera's frame goes into the map, a tick every ``tick_every`` s;
        ``pose(t)`` and ``people(t)`` (P, 2) move the robot and the people; ``every(rig)`` after each tick."""
        if not self.started:
            self.map.recentre(self.pose)
            if self.start_free:
                self.map.assume_free(self.pose, self.start_free, t_s=self.t, grace_s=max_age_s)
            self.started = True
        end = self.t + seconds
        frame_every = 1.0 / self.rate
        next_frame, next_tick = self.t, self.t
        step = 0.01
        while self.t < end - 1e-9:
            if pose is not None:
                self.pose = pose(self.t)
            if people is not None:
                self.people = np.asarray(people(self.t), float).reshape(-1, 2)
            if self.t >= next_frame - 1e-9:
                for node in self.cams:
                    self.map.camera_frame(node, self.render(node), depth_factor=1.0, pose=self.pose, t_s=self.t)
                next_frame += frame_every
            if self.t >= next_tick - 1e-9:
                self.map.tick(now_s=self.t, pose=self.pose, max_age_s=max_age_s)
                next_tick += tick_every
                if every is not None:
                    every(self)
            self.t = round(self.t + step, 6)

    # ------------------------------------------------------------------ what the map says
    def column(self, x: float, z: float) -> int:
        """The state of the column at (x, z) mm."""
        jz, ix = self.map.cell_of(np.array([x]), np.array([z]))
        return int(self.map.state[jz[0], ix[0]])

    def ring(self, *, inner: float = 0.0, outer: float = 150.0) -> np.ndarray:
        """(n, n) bool: the columns whose centre lies between ``inner`` and ``outer`` mm beyond the footprint's
        edge (around the robot's pose)."""
        key = (self.pose, self.map.x0, self.map.z0, inner, outer)
        if key != self._ring_key:  # a robot standing still asks for the same ring at every tick
            self._ring_key, self._ring = key, self._ring_mask(inner=inner, outer=outer)
        return self._ring

    def _ring_mask(self, *, inner: float, outer: float) -> np.ndarray:
        lm = self.map
        jz, ix = np.mgrid[0: lm.n, 0: lm.n]
        x, z, a = self.pose
        dx, dz = lm.x0 + (ix + 0.5) * lm.res - x, lm.z0 + (jz + 0.5) * lm.res - z
        c, s = math.cos(a), math.sin(a)
        bx, bz = c * dx - s * dz, s * dx + c * dz  # into the base frame
        fp = self.body.footprint
        out = np.maximum(np.abs(bx) - fp.width / 2, np.abs(bz) - fp.depth / 2)  # Chebyshev distance to the box
        return (out > inner) & (out <= outer)

    def known_free(self, *, for_ms: float = 500.0) -> np.ndarray:
        """(n, n) bool: the columns free now and for ``for_ms`` more at least (what a navigator may use)."""
        return (self.map.state == FREE_COL) & (self.map.free_for_ms(self.t) >= for_ms)

    def ring_free(self, *, for_ms: float = 500.0, **kw: float) -> float:
        """The fraction of the ring's columns known free (``known_free``)."""
        ring = self.ring(**kw)
        return float(self.known_free(for_ms=for_ms)[ring].mean())

    def counts(self) -> dict[str, int]:
        """Columns by state."""
        st = self.map.state
        return {"free": int((st == FREE_COL).sum()), "occupied": int((st == OCCUPIED_COL).sum()),
                "unknown": int((st == UNKNOWN_COL).sum())}
