"""The live 3D scene of a (simulated) robot in a viser server: the world, the robot's body and heading,
the people, each camera's depth as a point cloud and the fused scan by beam state, with a legend of
every colour and a default camera that frames the arena from above. Shared by sim-viewer and any other
page that shows this scene; it only draws: the caller owns the server, its inputs and its timing.

Frames: ours is InnerModel's (mm; X right, Y up, Z forward; a heading alpha about Y, clockwise seen
from above, faces (sin alpha, cos alpha)). viser is Z-up metres: ``to_viser``.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.mapview import FADING_RGBA, FREE_RGBA, HOLE_RGBA, OCCUPIED_RGBA, local_map_rgba, map_centre
from rclaser.components.lib.pose import base_pose_matrix
from rclaser.components.lib.world import DEFAULT_FOOTPRINT, Circle, Polygon, World
from rclaser.components.lib.world.caster import Scene
from rclaser.interfaces import messages as m

if TYPE_CHECKING:  # it draws into the caller's server: viser (the viewer extra) is the caller's import
    import viser

RGB = tuple[int, int, int]

# Colours are RGB, chosen to stay distinct and saturated under headless Chromium's software WebGL: a dark
# floor, light obstacles, the robot white with a black nose, people orange.
#: One saturated colour per beam state.
STATE_COLOURS: dict[m.BeamState, RGB] = {
    m.BeamState.HIT: (235, 20, 20),  # red
    m.BeamState.FREE: (0, 200, 60),  # green
    m.BeamState.UNKNOWN: (150, 60, 255),  # violet
    m.BeamState.REMEMBERED: (255, 205, 0),  # yellow
}
#: What each beam state means, for the legend.
STATE_MEANING: dict[m.BeamState, str] = {
    m.BeamState.HIT: "obstacle at the beam's end",
    m.BeamState.FREE: "seen free up to the dot",
    m.BeamState.UNKNOWN: "no camera sees it (at max range)",
    m.BeamState.REMEMBERED: "obstacle from the laser's memory",
}
#: A camera's cloud colour, by the camera's index among the InnerModel's rgbd nodes (cycled).
CAMERA_COLOURS: tuple[RGB, ...] = ((30, 110, 255), (0, 215, 235), (255, 80, 200), (250, 250, 250))
ROBOT_COLOUR: RGB = (250, 250, 250)
NOSE_COLOUR: RGB = (15, 15, 15)
PERSON_COLOUR: RGB = (255, 120, 0)
FLOOR_COLOUR: RGB = (70, 76, 88)
GRID_COLOUR: RGB = (120, 128, 142)
ARENA_WALL_COLOUR: RGB = (200, 200, 210)
#: Obstacles by footprint kind (``World.obstacle_outlines``); anything else is OBSTACLE_COLOUR.
OBSTACLE_COLOUR: RGB = (215, 175, 110)
KIND_COLOURS: dict[str, RGB] = {"wall": ARENA_WALL_COLOUR, "table_top": (165, 110, 60), "table_leg": (165, 110, 60),
                                "pit": (5, 5, 5)}
TARGET_COLOUR: RGB = (40, 200, 60)
#: the target of a navigator that reports BLOCKED (a recovery found nothing to do)
BLOCKED_COLOUR: RGB = (230, 120, 20)
SUBGOAL_COLOUR: RGB = (250, 210, 40)
DIRECTION_COLOUR: RGB = (0, 200, 230)
#: Beam ends are drawn this high (mm) so they sit on the floor, above its grid.
SCAN_HEIGHT = 30.0
#: The local map is drawn this high (mm): above the floor's grid, under the beam ends.
MAP_HEIGHT = 12.0
#: Robot body height (mm) when the caller gives none.
ROBOT_HEIGHT = 300.0


def to_viser(p: np.ndarray) -> np.ndarray:
    """(..., 3) points, mm in our frame -> float32 metres in viser's Z-up frame:
    ``(X, Y, Z)_viser = (z, -x, y) / 1000``, which keeps the picture unmirrored: seen from above with our +Z
    up the screen, our +X is to the right (as in the top-down ``sim-run.png``)."""
    p = np.asarray(p, dtype=np.float32)
    return np.stack([p[..., 2], -p[..., 0], p[..., 1]], axis=-1) / np.float32(1000.0)


def yaw_quat(alpha: float) -> tuple[float, float, float, float]:
    """viser's wxyz of our heading alpha (rad about Y, clockwise from above): -alpha about viser's Z."""
    return (math.cos(-alpha / 2), 0.0, 0.0, math.sin(-alpha / 2))


def hex_colour(rgb: RGB) -> str:
    """``#rrggbb`` of an RGB colour."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)


# --------------------------------------------------------------------------- the view


def default_view(bounds: tuple[float, float, float, float], *, fov: float = math.radians(75.0),
                 elevation: float = math.radians(65.0), aspect: float = 1.4,
                 margin: float = 1.2) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) in viser metres of a camera that frames the floor ``bounds`` (x0, z0, x1, z1 mm)
    from above and behind (our -Z side), tilted ``elevation`` rad above the horizon: our +Z is up the
    screen and +X to its right. ``fov`` is the camera's vertical field of view, rad; ``aspect`` the width
    over height of the part of the window the scene is expected to show (the GUI panel covers the rest)."""
    x0, z0, x1, z1 = bounds
    centre = to_viser(np.array([(x0 + x1) / 2, 0.0, (z0 + z1) / 2]))
    half = margin * max(z1 - z0, (x1 - x0) / aspect) / 2000.0
    distance = half / math.tan(fov / 2) + half * math.cos(elevation)
    offset = np.array([-math.cos(elevation), 0.0, math.sin(elevation)]) * distance
    return centre.astype(np.float64) + offset, centre.astype(np.float64)


def configure_scene(server: viser.ViserServer, bounds: tuple[float, float, float, float]) -> None:
    """Lights (no environment map, no shadows, an ambient fill) and the initial camera (``default_view``
    of ``bounds``; also what "Reset View" returns to). With viser's default map and lights every surface
    came out near white under headless Chromium's software WebGL, and shadows are the slowest part of a
    software frame."""
    scene = server.scene
    scene.configure_environment_map(hdri=None)
    scene.configure_default_lights(enabled=True, cast_shadow=False)
    scene.add_light_ambient("/lights/ambient", intensity=1.2)
    position, look_at = default_view(bounds, fov=server.initial_camera.fov)
    server.initial_camera.position = tuple(position)
    server.initial_camera.look_at = tuple(look_at)


# --------------------------------------------------------------------------- the world


def world_bounds(world: World | None, *, default: float = 10000.0) -> tuple[float, float, float, float]:
    """The floor (x0, z0, x1, z1) mm of ``world``, or a ``default`` mm square about the origin without one."""
    if world is None:
        return (-default / 2, -default / 2, default / 2, default / 2)
    return world.arena.bounds


def draw_floor(scene: viser.SceneApi, bounds: tuple[float, float, float, float], *, name: str = "/world") -> None:
    """A dark floor over ``bounds`` (mm) with a 1 m grid on it."""
    x0, z0, x1, z1 = bounds
    centre = to_viser(np.array([(x0 + x1) / 2, -5.0, (z0 + z1) / 2]))
    size_x, size_y = (z1 - z0) / 1000.0, (x1 - x0) / 1000.0
    scene.add_box(f"{name}/floor", color=FLOOR_COLOUR, dimensions=(size_x, size_y, 0.01), position=tuple(centre),
                  cast_shadow=False, receive_shadow=False)
    scene.add_grid(f"{name}/grid", width=size_x, height=size_y, cell_size=1.0, section_size=1.0,
                   cell_color=GRID_COLOUR, section_color=GRID_COLOUR, shadow_opacity=0.0,
                   position=(float(centre[0]), float(centre[1]), 0.002))


def draw_world(scene: viser.SceneApi, world: World, *, name: str = "/world") -> None:
    """The floor with its grid, every static obstacle (boxes, tables, cylinders, walls, pits) and the
    arena walls exactly as the simulated cameras see them (``caster.Scene``)."""
    draw_floor(scene, world.arena.bounds, name=name)
    for k, fp in enumerate(world.obstacle_outlines()):
        colour = KIND_COLOURS.get(fp.kind, OBSTACLE_COLOUR)
        y0, y1 = (fp.y0, fp.y1) if fp.kind != "pit" else (-10.0, 1.0)  # a pit: a black patch on the floor
        height = (y1 - y0) / 1000.0
        if isinstance(fp, Circle):
            pos = to_viser(np.array([fp.x, (y0 + y1) / 2, fp.z]))
            scene.add_cylinder(f"{name}/shape{k}", radius=fp.radius / 1000.0, height=height, color=colour,
                               position=tuple(pos), cast_shadow=False, receive_shadow=False)
        elif isinstance(fp, Polygon):
            p = fp.points
            width, depth = float(np.hypot(*(p[1] - p[0]))), float(np.hypot(*(p[3] - p[0])))
            alpha = math.atan2(*(p[3] - p[0]))  # the local Z edge's heading
            c = p.mean(axis=0)
            pos = to_viser(np.array([c[0], (y0 + y1) / 2, c[1]]))
            scene.add_box(f"{name}/shape{k}", color=colour, dimensions=(depth / 1000.0, width / 1000.0, height),
                          wxyz=yaw_quat(alpha), position=tuple(pos), cast_shadow=False, receive_shadow=False)
    for k, wall in enumerate(Scene(world).walls):
        pos = to_viser(np.array([wall.x, (wall.y0 + wall.y1) / 2, wall.z]))
        scene.add_box(f"{name}/wall{k}", color=ARENA_WALL_COLOUR, position=tuple(pos), cast_shadow=False,
                      receive_shadow=False,
                      dimensions=(2 * wall.hd / 1000.0, 2 * wall.hw / 1000.0, (wall.y1 - wall.y0) / 1000.0))


# --------------------------------------------------------------------------- robot and people


class RobotMarker:
    """The robot: a white body (its footprint, width x depth mm) with a black arrowhead on top pointing
    along its heading, under one frame that ``move`` places (two small updates per call)."""

    def __init__(self, scene: viser.SceneApi, *, name: str = "/robot",
                 footprint: tuple[float, float] = DEFAULT_FOOTPRINT, height: float = ROBOT_HEIGHT) -> None:
        width, depth = (float(v) / 1000.0 for v in footprint)
        h = height / 1000.0
        self.frame = scene.add_frame(name, show_axes=False)
        scene.add_box(f"{name}/body", color=ROBOT_COLOUR, dimensions=(depth, width, h), position=(0.0, 0.0, h / 2),
                      cast_shadow=False, receive_shadow=False)
        # the nose: a flat arrowhead (a triangular prism) from behind the centre to past the front edge
        tip, back, half = 0.6 * depth, -0.2 * depth, 0.38 * width
        top, bottom = h + 0.03, h + 0.005
        tri = [(tip, 0.0), (back, half), (back, -half)]
        vertices = np.array([(x, y, z) for z in (bottom, top) for x, y in tri], dtype=np.float32)
        faces = np.array([[3, 4, 5], [0, 2, 1], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]],
                         dtype=np.uint32)
        scene.add_mesh_simple(f"{name}/nose", vertices=vertices, faces=faces, color=NOSE_COLOUR, flat_shading=True,
                              side="double", cast_shadow=False, receive_shadow=False)

    def move(self, x: float, z: float, alpha: float) -> None:
        """Place the robot at (x, z) mm facing alpha rad."""
        self.frame.position = tuple(float(v) for v in to_viser(np.array([x, 0.0, z])))
        self.frame.wxyz = yaw_quat(alpha)


class PeopleMarkers:
    """People as orange upright cylinders (created as they appear, then only moved)."""

    def __init__(self, scene: viser.SceneApi, *, name: str = "/people") -> None:
        self.scene, self.name = scene, name
        self.handles: list = []

    def move(self, xs: Sequence[float], zs: Sequence[float], *, radius: float, height: float) -> None:
        """Place person i at (xs[i], zs[i]) mm; radius and height mm."""
        n = min(len(xs), len(zs))
        while len(self.handles) < n:
            self.handles.append(self.scene.add_cylinder(f"{self.name}/{len(self.handles)}", radius=radius / 1000.0,
                                                        height=height / 1000.0, color=PERSON_COLOUR,
                                                        cast_shadow=False, receive_shadow=False))
        for k, handle in enumerate(self.handles):
            handle.visible = k < n
            if k < n:
                handle.position = tuple(float(v) for v in to_viser(np.array([xs[k], height / 2, zs[k]])))


# --------------------------------------------------------------------------- clouds and scans


def add_floor_image(scene: viser.SceneApi, name: str, rgba: np.ndarray, *, centre: np.ndarray, frame: np.ndarray,
                    cell: float, height: float = MAP_HEIGHT) -> None:
    """An RGBA grid (rows along our Z, columns along X: (nz, nx, 4) uint8) flat on the floor, ``height`` mm up:
    its centre at ``centre`` (3,) mm of a frame placed by the 4x4 ``frame`` (e.g. world_from_odometry), each cell
    ``cell`` mm."""
    # viser's image plane: its columns along its local +X (our +Z), its rows from its local -Y (our +X: the
    # image's first row is the grid's last column), as the browser shows it
    # (tests/components/sim_viewer/test_sim_viewer.py)
    image = np.ascontiguousarray(rgba.transpose(1, 0, 2)[::-1])
    at = frame[:3, :3] @ np.asarray(centre, np.float64) + frame[:3, 3]
    at[1] = height
    yaw = math.atan2(frame[0, 2], frame[0, 0])
    scene.add_image(name, image, render_width=rgba.shape[0] * cell / 1000.0,
                    render_height=rgba.shape[1] * cell / 1000.0, format="png", cast_shadow=False,
                    receive_shadow=False, wxyz=yaw_quat(yaw), position=tuple(float(v) for v in to_viser(at)))



def camera_cloud(depth: m.TDepth, world_from_camera: np.ndarray, *, stride: int = 1) -> np.ndarray:
    """The valid pixels of a depth frame (every ``stride``-th row and column), mm, in the frame of the 4x4
    ``world_from_camera`` (N, 3) float32."""
    camera = PinholeCamera(width=depth.width, height=depth.height, fx=depth.focalx, fy=depth.focaly, cx=depth.cx,
                           cy=depth.cy)
    cam = camera.back_project(depth.array(), depth_factor=depth.depthFactor, step=stride)
    rot, shift = world_from_camera[:3, :3].astype(np.float32), world_from_camera[:3, 3].astype(np.float32)
    return cam @ rot.T + shift


def scan_ends(scan: m.TLaserData, world_from_laser: np.ndarray, *,
              height: float = SCAN_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Each beam's end (angle, dist in the laser's frame; ``height`` mm above it) in the frame of the 4x4
    ``world_from_laser`` as (N, 3) mm, and its (N, 3) uint8 colour by beam state (black: not a state)."""
    angle, dist = np.asarray(scan.angle, np.float64), np.asarray(scan.dist, np.float64)
    ends = np.stack([dist * np.sin(angle), np.full_like(dist, height), dist * np.cos(angle)], axis=1)
    ends = ends @ world_from_laser[:3, :3].T + world_from_laser[:3, 3]
    table = np.zeros((256, 3), np.uint8)
    for state, colour in STATE_COLOURS.items():
        table[int(state)] = colour
    return ends, table[np.asarray(scan.state, np.uint8)]


class RobotScene:
    """The whole scene of one robot: world (optional), robot, people, camera clouds and scan.

    ``cameras`` names the rgbd nodes whose clouds may be drawn (their order fixes their colours, see
    ``camera_colour``); ``footprint`` is the robot's width x depth, mm. Each ``show_*`` call replaces
    what it draws; callers skip a call when its input has not changed.
    """

    def __init__(self, server: viser.ViserServer, *, world: World | None, cameras: Sequence[str] = (),
                 footprint: tuple[float, float] = DEFAULT_FOOTPRINT, point_size: float = 0.03,
                 scan_point_size: float = 0.08) -> None:
        self.server, self.scene = server, server.scene
        self.cameras = list(cameras)
        self.point_size, self.scan_point_size = point_size, scan_point_size
        bounds = world_bounds(world)
        configure_scene(server, bounds)
        if world is not None:
            draw_world(self.scene, world)
        else:
            draw_floor(self.scene, bounds)
        self.robot = RobotMarker(self.scene, footprint=footprint)
        self.people = PeopleMarkers(self.scene)

    def camera_colour(self, node: str) -> RGB:
        """The cloud colour of camera ``node`` (by its index in ``cameras``; unknown nodes after them)."""
        if node not in self.cameras:
            self.cameras.append(node)
        return CAMERA_COLOURS[self.cameras.index(node) % len(CAMERA_COLOURS)]

    def show_truth(self, truth: m.TGroundTruth) -> np.ndarray:
        """Move the robot and the people to ``truth``; return its world_from_robot 4x4 matrix."""
        self.robot.move(truth.robotX, truth.robotZ, truth.robotAlpha)
        self.people.move(truth.peopleX, truth.peopleZ, radius=truth.peopleRadius, height=truth.peopleHeight)
        return base_pose_matrix(truth.robotX, truth.robotZ, truth.robotAlpha)

    def show_camera(self, node: str, depth: m.TDepth, world_from_camera: np.ndarray, *, stride: int = 1) -> None:
        """Camera ``node``'s depth frame as points in its colour (``camera_cloud``)."""
        pts = camera_cloud(depth, world_from_camera, stride=stride)
        self.scene.add_point_cloud(f"/cameras/{node}", points=to_viser(pts), colors=self.camera_colour(node),
                                   point_size=self.point_size, point_shading="flat")

    def show_scan(self, scan: m.TLaserData, world_from_laser: np.ndarray) -> None:
        """The scan's beam ends on the floor, coloured by beam state (``scan_ends``)."""
        ends, colours = scan_ends(scan, world_from_laser)
        self.scene.add_point_cloud("/scan", points=to_viser(ends), colors=colours, point_size=self.scan_point_size,
                                   point_shading="flat", precision="float32")

    def show_local_map(self, msg: m.TLocalMap, world_from_odom: np.ndarray) -> None:
        """laserrgbd's local map as an image on the floor (``mapview.local_map_rgba``), placed by the 4x4
        ``world_from_odom`` (``mapview.world_from_odometry``)."""
        if msg.width and msg.height:
            add_floor_image(self.scene, "/local_map", local_map_rgba(msg), centre=map_centre(msg),
                            frame=world_from_odom, cell=float(msg.resolution))

    def add_legend(self, *, title: str = "Legend") -> viser.GuiHtmlHandle:
        """The legend of every colour in the GUI panel (``legend_html``)."""
        with self.server.gui.add_folder(title):
            return self.server.gui.add_html(legend_html(self.cameras))


class NavMarkers:
    """A navigator's target (green disc; orange while it reports BLOCKED), sub-goal (yellow disc) and chosen
    direction (a cyan line from the robot, 1 m), from its ``TNavStatus``; targets are drawn in the world frame (the
    navigator's corrected odometry frame is the world's once a localiser corrects it, as the mission does)."""

    def __init__(self, scene: viser.SceneApi, *, name: str = "/nav") -> None:
        self.scene, self.name = scene, name

    def _disc(self, part: str, x: float, z: float, colour: RGB, radius: float) -> None:
        self.scene.add_icosphere(f"{self.name}/{part}", radius=radius / 1000, color=colour,
                                 position=tuple(float(v) for v in to_viser(np.array([x, 60.0, z]))))

    def show(self, status: m.TNavStatus, robot_pose: tuple[float, float, float]) -> None:
        """Draw (or remove) each marker of ``status``, the direction from the robot's true pose (mm, rad)."""
        blocked = status.nav.state == m.NavStateName.BLOCKED
        for part, has, x, z, colour, r in (("target", status.hasTarget, status.targetX, status.targetZ,
                                            BLOCKED_COLOUR if blocked else TARGET_COLOUR, 150.0),
                                           ("subgoal", status.hasSubgoal, status.subgoalX, status.subgoalZ,
                                            SUBGOAL_COLOUR, 100.0)):
            if has:
                self._disc(part, x, z, colour, r)
            else:
                self.scene.remove_by_name(f"{self.name}/{part}")
        if math.isfinite(status.direction):
            x, z, a = robot_pose
            h = a + float(status.direction)
            line = np.array([[x, 80.0, z], [x + 1000 * math.sin(h), 80.0, z + 1000 * math.cos(h)]])
            self.scene.add_line_segments(f"{self.name}/direction", points=to_viser(line)[None], colors=DIRECTION_COLOUR,
                                         line_width=4.0)
        else:
            self.scene.remove_by_name(f"{self.name}/direction")


def floor_point(ray_origin: Sequence[float], ray_direction: Sequence[float]) -> tuple[float, float] | None:
    """Where a viewer click's ray (viser frame, metres) meets the floor: (x, z) mm in our frame, or None."""
    ox, oy, oz = (float(v) for v in ray_origin)
    dx, dy, dz = (float(v) for v in ray_direction)
    if dz >= -1e-9:
        return None  # towards the sky
    t = -oz / dz
    vx, vy = ox + t * dx, oy + t * dy
    return -vy * 1000.0, vx * 1000.0


# --------------------------------------------------------------------------- the legend


def legend_entries(cameras: Sequence[str] = ()) -> list[tuple[RGB, str, str]]:
    """(colour, name, meaning) of everything the scene colours: beam states, camera clouds, robot, people,
    obstacles, walls, pits, floor."""
    out: list[tuple[RGB, str, str]] = [(STATE_COLOURS[s], f"scan {s.name.lower()}", STATE_MEANING[s])
                                       for s in m.BeamState]
    out += [(CAMERA_COLOURS[k % len(CAMERA_COLOURS)], f"camera {node}", "its depth points")
            for k, node in enumerate(cameras)]
    out += [(ROBOT_COLOUR, "robot", "body; the black arrowhead is its heading"),
            (PERSON_COLOUR, "people", "walking people"),
            (OBSTACLE_COLOUR, "obstacles", "boxes, poles"),
            (KIND_COLOURS["table_top"], "tables", ""),
            (ARENA_WALL_COLOUR, "walls", "arena and inner walls"),
            (KIND_COLOURS["pit"], "pits", "drops in the floor"),
            (FLOOR_COLOUR, "floor", "1 m grid; a click on it sends the navigator a goal"),
            (FREE_RGBA[:3], "map: free", "laserrgbd's local map: known free"),
            (FADING_RGBA[:3], "map: free, not for long", "free, but reachable from the unknown within 1 s"),
            (OCCUPIED_RGBA[:3], "map: occupied", "something at some height (clear: unknown)"),
            (HOLE_RGBA[:3], "map: hole", "the floor drops"),
            (TARGET_COLOUR, "target", "the navigator's goal"),
            (BLOCKED_COLOUR, "target, blocked", "the navigator reports BLOCKED: nothing it may do gets it closer"),
            (SUBGOAL_COLOUR, "sub-goal", "where it steers meanwhile: R-ORM's sub-goal or the path's carrot"),
            (DIRECTION_COLOUR, "direction", "the direction chosen, 1 m")]
    return out


def legend_html(cameras: Sequence[str] = ()) -> str:
    """The legend as HTML for ``gui.add_html``: one coloured swatch and label a line (``legend_entries``)."""
    rows = []
    for colour, name, meaning in legend_entries(cameras):
        note = f' <span style="color:#666">{html.escape(meaning)}</span>' if meaning else ""
        rows.append(f'<div style="display:flex;align-items:center;gap:6px;margin:2px 0">'
                    f'<span style="display:inline-block;width:14px;height:14px;flex:none;border:1px solid #333;'
                    f'background:{hex_colour(colour)}"></span>'
                    f'<span><b>{html.escape(name)}</b>{note}</span></div>')
    return f'<div class="rc-legend" style="font-size:12px;line-height:1.3;padding:0 4px">{"".join(rows)}</div>'
