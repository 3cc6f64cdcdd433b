"""sim-viewer: a live 3D scene of the simulated robot in the browser (viser).

Shows the world (floor, walls, boxes, tables, poles, pits), the robot at its true pose, the
people, each camera's depth projected into the world as points, and the fused scan with its
beam states (hit red, free green at its observed extent, unknown grey, remembered orange).
It only listens: ground truth from the simulator, depth from every CameraRGBDSimple on the
bus whose node is in the InnerModel (discovered), and the Laser stream of laserrgbd.

Frames: ours (mm; X right, Y up, Z forward) is drawn in viser's Z-up metres as
``(X, Y, Z)_viser = (z, -x, y) / 1000``, which keeps the picture unmirrored.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np
import viser

from rclaser.components.lib.pose import base_pose_matrix
from rclaser.components.lib.world import Circle, Polygon, World
from rclaser.components.lib.world.caster import Scene
from rclaser.components.lib.world.conf import robot_of, world_of
from rclaser.components.runtime import Config, Param, Worker, run_component
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import CAMERA_RGBD_SIMPLE, LASER, SIMULATOR

STATE_COLOURS = {m.BeamState.HIT: (230, 40, 40), m.BeamState.FREE: (40, 200, 60),
                 m.BeamState.UNKNOWN: (150, 150, 150), m.BeamState.REMEMBERED: (250, 150, 20)}
CAMERA_COLOURS = ((60, 120, 255), (255, 80, 200), (0, 200, 200), (200, 200, 0))


def to_viser(p: np.ndarray) -> np.ndarray:
    """(..., 3) mm in our frame -> metres in viser's Z-up frame."""
    p = np.asarray(p, dtype=np.float32)
    return np.stack([p[..., 2], -p[..., 0], p[..., 1]], axis=-1) / 1000.0


def yaw_quat(alpha: float) -> tuple[float, float, float, float]:
    """wxyz of our heading alpha (about Y, clockwise from above) in viser: -alpha about Z."""
    return (math.cos(-alpha / 2), 0.0, 0.0, math.sin(-alpha / 2))


class SimViewer(Worker):
    """Serves the live scene on http://Host:Port."""

    NAME = "sim-viewer"
    HELP = "Live browser view (viser) of the simulated world, robot, camera points and fused scan."
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("World", "str", "", "the world to draw (as the simulator's World key); empty: none"),
        Param("InnerModelPath", "path", required=True, help="the robot's InnerModel XML"),
        Param("RobotID", "str", "", "the differentialrobot node (default: the first one)"),
        Param("SimulatorProxy", "str", "simulator", "whose ground truth places the robot and people"),
        Param("LaserProxy", "str", "laserrgbd", "whose scan is drawn"),
        Param("Host", "str", "127.0.0.1", "address the web page is served on"),
        Param("Port", "int", 8080, "port the web page is served on", min=1, max=65535),
        Param("PointStride", "int", 3, "draw every N-th pixel row and column of each camera", min=1),
    )

    @classmethod
    def check(cls, cfg: Config) -> None:
        """World (if any) and InnerModel load."""
        robot_of(cfg)
        if cfg["World"]:
            world_of(cfg)

    def start(self) -> None:
        """Serve the page, draw the world, follow the streams."""
        cfg = self.cfg
        self.im, self.robot_id = robot_of(cfg)
        self.rgbd = {n.id: n for n in self.im.nodes_of_type("rgbd")}
        self.server = viser.ViserServer(host=cfg["Host"], port=cfg["Port"], verbose=False)
        self.url = f"http://{cfg['Host']}:{cfg['Port']}"
        self.scene = self.server.scene
        self.scene.add_grid("/grid", width=20.0, height=20.0, cell_size=1.0)
        if cfg["World"]:
            self._draw_world(world_of(cfg))
        self.truth: m.TGroundTruth | None = None
        self.scan: m.TLaserData | None = None
        self.depth: dict[str, m.TDepth] = {}
        self.subscribed: set[str] = set()
        self.robot = self.scene.add_box("/robot", color=(40, 40, 40), dimensions=(0.5, 0.5, 0.3),
                                        position=(0.0, 0.0, 0.15))
        self.people: list = []
        self.rt.subscribe(cfg["SimulatorProxy"], SIMULATOR, "pushGroundTruth", self._on_truth)
        self.rt.subscribe(cfg["LaserProxy"], LASER, "pushLaserData", self._on_scan)
        self.rt.watch(CAMERA_RGBD_SIMPLE, on_join=self._on_camera, on_leave=lambda peer: None)
        self.log.info("scene at %s", self.url)
        print(f"sim-viewer: open {self.url}", flush=True)

    def stop(self) -> None:
        """Close the web server."""
        self.server.stop()

    # ----------------------------------------------------------------- inputs
    def _on_truth(self, msg: m.TGroundTruth) -> None:
        self.truth = msg

    def _on_scan(self, msg: m.TLaserData) -> None:
        self.scan = msg

    def _on_camera(self, peer: keys.Peer) -> None:
        if peer.node_id not in self.rgbd or peer.component in self.subscribed:
            return
        self.subscribed.add(peer.component)
        self.rt.subscribe(peer.component, CAMERA_RGBD_SIMPLE, "pushDepth",
                          lambda msg, node=peer.node_id: self.depth.__setitem__(node, msg))

    # ----------------------------------------------------------------- drawing
    def _draw_world(self, world: World) -> None:
        x0, z0, x1, z1 = world.arena.bounds
        centre = to_viser(np.array([(x0 + x1) / 2, -5.0, (z0 + z1) / 2]))
        self.scene.add_box("/world/floor", color=(225, 225, 215), dimensions=((z1 - z0) / 1000, (x1 - x0) / 1000, 0.01),
                           position=tuple(centre))
        for k, fp in enumerate(world.obstacle_footprints()):
            colour = {"pit": (30, 30, 30), "wall": (190, 190, 200), "table_top": (150, 110, 70)}.get(fp.kind,
                                                                                                  (120, 90, 60))
            height = (fp.y1 - fp.y0) / 1000
            if isinstance(fp, Circle):
                pos = to_viser(np.array([fp.x, (fp.y0 + fp.y1) / 2, fp.z]))
                self.scene.add_cylinder(f"/world/shape{k}", radius=fp.radius / 1000, height=height, color=colour,
                                        position=tuple(pos))
            elif isinstance(fp, Polygon):
                p = fp.points
                width, depth = float(np.hypot(*(p[1] - p[0]))), float(np.hypot(*(p[3] - p[0])))
                alpha = math.atan2(*(p[3] - p[0]))  # the local Z edge's heading
                c = p.mean(axis=0)
                pos = to_viser(np.array([c[0], (fp.y0 + fp.y1) / 2, c[1]]))
                self.scene.add_box(f"/world/shape{k}", color=colour, dimensions=(depth / 1000, width / 1000, height),
                                   wxyz=yaw_quat(alpha), position=tuple(pos))
        for k, wall in enumerate(Scene(world).walls):  # the arena walls exactly as the cameras see them
            pos = to_viser(np.array([wall.x, (wall.y0 + wall.y1) / 2, wall.z]))
            self.scene.add_box(f"/world/wall{k}", color=(190, 190, 200), opacity=0.5, position=tuple(pos),
                               dimensions=(2 * wall.hd / 1000, 2 * wall.hw / 1000, (wall.y1 - wall.y0) / 1000))

    def compute(self) -> None:
        """Redraw what moved."""
        truth = self.truth
        if truth is None:
            return
        world_from_robot = base_pose_matrix(truth.robotX, truth.robotZ, truth.robotAlpha)
        self.robot.position = tuple(to_viser(np.array([truth.robotX, 150.0, truth.robotZ])))
        self.robot.wxyz = yaw_quat(truth.robotAlpha)
        self._draw_people(truth)
        for k, (node, depth) in enumerate(sorted(self.depth.items())):
            pts = self._camera_points(depth, world_from_robot @ self.im.transformation_matrix(self.robot_id, node))
            if len(pts):
                self.scene.add_point_cloud(f"/cameras/{node}", points=to_viser(pts),
                                           colors=CAMERA_COLOURS[k % len(CAMERA_COLOURS)], point_size=0.02)
        if self.scan is not None:
            self._draw_scan(self.scan, world_from_robot)

    def _draw_people(self, truth: m.TGroundTruth) -> None:
        n = len(truth.peopleX)
        while len(self.people) < n:
            self.people.append(self.scene.add_cylinder(f"/people/{len(self.people)}", radius=truth.peopleRadius / 1000,
                                                       height=truth.peopleHeight / 1000, color=(60, 60, 200)))
        for handle, x, z in zip(self.people, truth.peopleX, truth.peopleZ, strict=False):
            handle.position = tuple(to_viser(np.array([x, truth.peopleHeight / 2, z])))

    def _camera_points(self, depth: m.TDepth, world_from_camera: np.ndarray) -> np.ndarray:
        s = self.cfg["PointStride"]
        img = depth.array()[::s, ::s].astype(np.float32) * depth.depthFactor
        v, u = np.nonzero(img)
        d = img[v, u]
        cam = np.stack([(u * s - depth.cx) * d / depth.focalx, -(v * s - depth.cy) * d / depth.focaly, d], axis=1)
        return cam @ world_from_camera[:3, :3].T.astype(np.float32) + world_from_camera[:3, 3].astype(np.float32)

    def _draw_scan(self, scan: m.TLaserData, world_from_robot: np.ndarray) -> None:
        angle, dist, state = np.asarray(scan.angle), np.asarray(scan.dist), np.asarray(scan.state)
        ends = np.stack([dist * np.sin(angle), np.full_like(dist, 50.0), dist * np.cos(angle)], axis=1)
        ends = ends @ world_from_robot[:3, :3].T + world_from_robot[:3, 3]
        colours = np.array([STATE_COLOURS.get(int(s), (0, 0, 0)) for s in state], dtype=np.uint8)
        self.scene.add_point_cloud("/scan", points=to_viser(ends), colors=colours, point_size=0.05)


WORKER = SimViewer


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_component(SimViewer, argv)


if __name__ == "__main__":
    sys.exit(main())
