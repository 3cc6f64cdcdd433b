"""sim-viewer: a live 3D scene of the simulated robot in the browser (viser).

It listens (ground truth, every discovered camera's depth, laserrgbd's scan and local map, the navigator's state) and
redraws at most once a period; a click on the floor sends the navigator a goal. The drawing is
``rclaser.components.lib.scene3d``; what is shown, in which colours, and the keys: README.md.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from rclaser.components.lib.extras import require_or_exit
from rclaser.components.lib.mapview import world_from_odometry
from rclaser.components.lib.scene3d import NavMarkers, RobotScene, floor_point
from rclaser.components.lib.world.conf import footprint_of, robot_of, world_of
from rclaser.components.runtime import (
    Arrival,
    Config,
    Param,
    ProxyUnavailable,
    RemoteError,
    TrajectoryRobot2DPrx,
    Worker,
    run_component,
)
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import (
    CAMERA_RGBD_SIMPLE,
    GENERIC_BASE,
    LASER,
    LOCAL_MAP,
    NAVIGATION_CONTROL,
    SIMULATOR,
)


class SimViewer(Worker):
    """Serves the live scene on http://Host:Port."""

    NAME = "sim-viewer"
    HELP = "Live browser view (viser) of the simulated world, robot, camera points and fused scan."
    DEFAULT_PERIOD_MS = 100
    PARAMS = (
        Param("World", "str", "", "the world to draw (as the simulator's World key); empty: none"),
        Param("InnerModelPath", "path", required=True, help="the robot's InnerModel XML"),
        Param("RobotID", "str", "", "the differentialrobot node (default: the first one)"),
        Param("SimulatorProxy", "proxy", "simulator", "whose ground truth places the robot and people"),
        Param("LaserProxy", "proxy", "laserrgbd", "whose scan is drawn"),
        Param("DrawLocalMap", "bool", True, "draw LaserProxy's local map on the floor (its pushLocalMap)"),
        Param("NavigatorProxy", "proxy", "navigator", "whose target, sub-goal and direction are drawn, and to whom a "
              "click on the floor sends a goal (empty: none)"),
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
        """Serve the page, draw the world and the legend, follow the streams."""
        import viser  # the viewer extra (main checked it is there)

        cfg = self.cfg
        self.im, self.robot_id = robot_of(cfg)
        cameras = [n.id for n in self.im.nodes_of_type("rgbd")]
        self.server = viser.ViserServer(host=cfg["Host"], port=cfg["Port"], verbose=False)
        self.url = f"http://{cfg['Host']}:{cfg['Port']}"
        self.view = RobotScene(self.server, world=world_of(cfg) if cfg["World"] else None, cameras=cameras,
                               footprint=footprint_of(cfg))
        self.view.add_legend()
        self.truth: m.TGroundTruth | None = None
        self.scan: m.TLaserData | None = None
        self.depth: dict[str, m.TDepth] = {}
        self.drawn: dict[str, object] = {}  # what each part was last drawn from (redraw only what changed)
        self.subscribed: set[str] = set()
        self.rt.subscribe(cfg["SimulatorProxy"], SIMULATOR, "pushGroundTruth", self._on_truth)
        self.rt.subscribe(cfg["LaserProxy"], LASER, "pushLaserData", self._on_scan)
        self.local_map: m.TLocalMap | None = None
        if cfg["DrawLocalMap"]:
            self.rt.subscribe(cfg["LaserProxy"], LOCAL_MAP, "pushLocalMap", self._on_local_map)
        # the base's emergency stop, shown in the panel (its flags in pushBaseState)
        self.base_flags: tuple[str, ...] | None = None
        self.estop_text = self.server.gui.add_markdown("base: waiting for its state")
        self.rt.subscribe(cfg["SimulatorProxy"], GENERIC_BASE, "pushBaseState", self._on_base)
        self.nav_status: m.TNavStatus | None = None
        self.clicked: tuple[float, float] | None = None
        self.nav_markers = NavMarkers(self.server.scene)
        if cfg["NavigatorProxy"]:
            self.navigator = self.rt.proxy(TrajectoryRobot2DPrx, cfg["NavigatorProxy"])
            self.rt.subscribe(cfg["NavigatorProxy"], NAVIGATION_CONTROL, "pushNavState", self._on_nav)

            @self.server.scene.on_click()
            def _clicked(event) -> None:  # noqa: ANN001 - viser's SceneClickEvent; sent from compute()
                self.clicked = floor_point(event.ray_origin, event.ray_direction)
        self.rt.watch(CAMERA_RGBD_SIMPLE, on_join=self._on_camera, on_leave=lambda peer: None)
        self.log.info("scene at %s", self.url)
        print(f"sim-viewer: open {self.url}", flush=True)

    def stop(self) -> None:
        """Close the web server."""
        self.server.stop()

    # ----------------------------------------------------------------- inputs
    def _on_truth(self, msg: m.TGroundTruth, _arrival: Arrival) -> None:
        self.truth = msg

    def _on_scan(self, msg: m.TLaserData, _arrival: Arrival) -> None:
        self.scan = msg

    def _on_local_map(self, msg: m.TLocalMap, _arrival: Arrival) -> None:
        self.local_map = msg

    def _on_base(self, msg: m.TBaseState, _arrival: Arrival) -> None:
        self.base_flags = tuple(msg.flags)

    def _on_nav(self, msg: m.TNavStatus, _arrival: Arrival) -> None:
        self.nav_status = msg

    def _on_camera(self, peer: keys.Peer) -> None:
        if peer.node_id not in self.view.cameras or peer.component in self.subscribed:
            return
        self.subscribed.add(peer.component)
        node = self.im.node(peer.node_id)  # frames of its node's size at most, checked before decoding
        self.rt.subscribe(peer.component, CAMERA_RGBD_SIMPLE, "pushDepth",
                          lambda msg, _arrival, node=peer.node_id: self.depth.__setitem__(node, msg),
                          max_bytes=m.TDepth.max_message_bytes(int(node.width), int(node.height)))

    # ----------------------------------------------------------------- drawing
    def compute(self) -> None:
        """Redraw what changed since the last period (nothing before the first ground truth): the robot and
        people at the latest truth; a new depth frame or scan placed at the robot's pose as it arrives
        (in the world, where it stays until the next one)."""
        truth = self.truth
        if truth is None:
            return
        if self.drawn.get("truth") is not truth:
            self.drawn["truth"] = truth
            self.world_from_robot = self.view.show_truth(truth)
        for node, depth in list(self.depth.items()):
            if self.drawn.get(node) is not depth:
                self.drawn[node] = depth
                world_from_camera = self.world_from_robot @ self.im.transformation_matrix(self.robot_id, node)
                self.view.show_camera(node, depth, world_from_camera, stride=self.cfg["PointStride"])
        scan = self.scan
        if scan is not None and self.drawn.get("scan") is not scan:
            self.drawn["scan"] = scan
            self.view.show_scan(scan, self.world_from_robot)
        local_map = self.local_map
        if local_map is not None and self.drawn.get("map") is not local_map:  # placed by the truth: the world's
            self.drawn["map"] = local_map
            self.view.show_local_map(local_map, world_from_odometry(local_map, (truth.robotX, truth.robotZ,
                                                                                truth.robotAlpha)))
        status = self.nav_status
        if status is not None and self.drawn.get("nav") is not status:
            self.drawn["nav"] = status
            self.nav_markers.show(status, (truth.robotX, truth.robotZ, truth.robotAlpha))
        flags = self.base_flags
        if flags is not None and self.drawn.get("flags") != flags:
            self.drawn["flags"] = flags
            self.estop_text.content = ("**EMERGENCY STOP engaged**: no command moves the base "
                                       "(`rc-estop --release` releases it)" if "emergency-stop" in flags
                                       else "base: running (emergency stop released)")
        clicked, self.clicked = self.clicked, None
        if clicked is not None:
            try:
                self.navigator.go(m.TargetPose(x=clicked[0], z=clicked[1]))
                self.log.info("goal (%.0f, %.0f) sent to %s", *clicked, self.cfg["NavigatorProxy"])
            except (ProxyUnavailable, RemoteError) as exc:
                self.rt.drop("navigator-unavailable", exc)


WORKER = SimViewer


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the viewer extra is missing)."""
    require_or_exit("sim-viewer")
    return run_component(SimViewer, argv)


if __name__ == "__main__":
    sys.exit(main())
