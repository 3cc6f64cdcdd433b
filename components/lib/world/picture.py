"""A top-down picture of a world (as the paper's Fig. 4): floor, obstacles, pits, people, the robot's
start and final pose, its path and its goals (reached green, failed red, pending grey rings), with a
legend of every mark. Image right = world +X, image up = world +Z (unmirrored).

The image is the arena at ``px_per_m`` pixels per metre plus a white ``MARGIN`` (px) on every side for
the axis labels, and the legend in a white column ``legend_width()`` px wide to the right of it (the
image is at least as tall as the legend): see ``picture_size`` and ``world_to_pixel``. Colours are BGR
constants below.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from .model import World
from .shapes import DEFAULT_FOOTPRINT, Circle, Polygon, rect_corners

#: White border around the arena (px).
MARGIN = 40
BACKGROUND = (255, 255, 255)
FLOOR_COLOUR = (235, 235, 235)
GRID_COLOUR = (215, 215, 215)
WALL_COLOUR = (40, 40, 40)
OBSTACLE_COLOUR = (80, 80, 80)
TABLE_COLOUR = (120, 160, 200)
PIT_COLOUR = (140, 60, 20)
PIT_HATCH_COLOUR = (230, 180, 120)
PERSON_COLOUR = (0, 140, 255)
PATH_COLOUR = (200, 80, 0)
ROBOT_COLOUR = (160, 0, 160)
#: The robot's final pose: its body filled, with a white heading arrow (the start is an outline).
ROBOT_END_COLOUR = (110, 0, 110)
ROBOT_END_ARROW_COLOUR = (255, 255, 255)
GOAL_COLOUR = (150, 150, 150)
GOAL_REACHED_COLOUR = (0, 170, 0)
GOAL_FAILED_COLOUR = (0, 0, 220)
TEXT_COLOUR = (30, 30, 30)
#: The legend: rows this tall (px), text this big (cv2.FONT_HERSHEY_SIMPLEX scale), a glyph this wide.
LEGEND_ROW = 20
LEGEND_FONT = 0.4
LEGEND_GLYPH = 26
LEGEND_ENTRIES = ("robot at start", "robot at end", "path", "goal reached", "goal failed", "goal pending",
                  "person at start", "person at end", "obstacle", "wall", "table", "pit")


def legend_width() -> int:
    """Width (px) of the legend column at the image's right."""
    text = max(cv2.getTextSize(t, cv2.FONT_HERSHEY_SIMPLEX, LEGEND_FONT, 1)[0][0] for t in LEGEND_ENTRIES)
    return LEGEND_GLYPH + 8 + text + MARGIN // 2


def legend_height() -> int:
    """Height (px) the legend needs: its title, a row per entry, the margins."""
    return MARGIN + LEGEND_ROW * (len(LEGEND_ENTRIES) + 1) + MARGIN // 2


def picture_size(world: World, px_per_m: float = 100) -> tuple[int, int]:
    """(height, width) in pixels of ``top_down_png``'s image of ``world``: the arena with its margins and
    the legend column beside it."""
    x0, z0, x1, z1 = world.arena.bounds
    return (max(int(math.ceil((z1 - z0) * px_per_m / 1000.0)) + 2 * MARGIN, legend_height()),
            int(math.ceil((x1 - x0) * px_per_m / 1000.0)) + 2 * MARGIN + legend_width())


def world_to_pixel(world: World, x: float | np.ndarray, z: float | np.ndarray,
                   px_per_m: float = 100) -> tuple[np.ndarray, np.ndarray]:
    """Pixel (column, row) as floats of world point(s) (x, z) mm in ``top_down_png``'s image."""
    x0, _, _, z1 = world.arena.bounds
    scale = px_per_m / 1000.0
    return (MARGIN + (np.asarray(x, dtype=float) - x0) * scale, MARGIN + (z1 - np.asarray(z, dtype=float)) * scale)


def _points(world: World, pts: np.ndarray, ppm: float) -> np.ndarray:
    u, v = world_to_pixel(world, pts[:, 0], pts[:, 1], ppm)
    return np.round(np.stack([u, v], axis=1)).astype(np.int32)


def _hatch(img: np.ndarray, poly: np.ndarray, colour: tuple[int, int, int], step: int) -> None:
    """Diagonal hatching inside ``poly`` (pixel coordinates)."""
    mask = np.zeros(img.shape[:2], np.uint8)
    cv2.fillPoly(mask, [poly], 255)
    lines = np.zeros_like(mask)
    h, w = mask.shape
    for k in range(-h, w, step):
        cv2.line(lines, (k, h), (k + h, 0), 255, 1)
    img[(mask > 0) & (lines > 0)] = colour


def _robot(img: np.ndarray, world: World, pose: tuple[float, float, float], footprint: tuple[float, float],
           ppm: float, *, end: bool) -> None:
    """The robot's body (width x depth mm) at pose (x, z, alpha) with an arrow along its heading: the start
    as an outline and a purple arrow, the end filled dark purple with a white arrow."""
    x, z, alpha = (float(v) for v in pose)
    body = _points(world, rect_corners(x, z, alpha, *footprint), ppm)
    reach = 0.8 * footprint[1]
    tip = _points(world, np.array([[x + reach * math.sin(alpha), z + reach * math.cos(alpha)], [x, z]]), ppm)
    tail, head = tuple(int(c) for c in tip[1]), tuple(int(c) for c in tip[0])
    if end:  # a white arrow outlined dark: seen on the body and on the floor
        cv2.fillPoly(img, [body], ROBOT_END_COLOUR)
        cv2.polylines(img, [body], True, ROBOT_COLOUR, 1, cv2.LINE_AA)
        cv2.arrowedLine(img, tail, head, ROBOT_END_COLOUR, 4, tipLength=0.4)
        cv2.arrowedLine(img, tail, head, ROBOT_END_ARROW_COLOUR, 2, tipLength=0.4)
    else:
        cv2.polylines(img, [body], True, ROBOT_COLOUR, 2)
        cv2.arrowedLine(img, tail, head, ROBOT_COLOUR, 2, tipLength=0.4)


def _legend(img: np.ndarray, left: int) -> None:
    """The legend column from x = ``left``: each entry's mark as drawn in the picture, and its name."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, "legend", (left, MARGIN - 4), font, LEGEND_FONT + 0.05, TEXT_COLOUR, 1, cv2.LINE_AA)
    g = LEGEND_GLYPH
    for k, name in enumerate(LEGEND_ENTRIES):
        top = MARGIN + 4 + k * LEGEND_ROW
        cy, cx = top + LEGEND_ROW // 2 - 2, left + g // 2
        box = np.array([[left + 5, top + 1], [left + g - 5, top + 1], [left + g - 5, top + LEGEND_ROW - 5],
                        [left + 5, top + LEGEND_ROW - 5]], np.int32)
        if name in ("robot at start", "robot at end"):  # a body facing up the image, its arrow past its front
            body = np.array([[cx - 7, cy - 3], [cx + 7, cy - 3], [cx + 7, cy + 8], [cx - 7, cy + 8]], np.int32)
            if name == "robot at start":
                cv2.polylines(img, [body], True, ROBOT_COLOUR, 1)
                cv2.arrowedLine(img, (cx, cy + 4), (cx, cy - 9), ROBOT_COLOUR, 2, tipLength=0.4)
            else:
                cv2.fillPoly(img, [body], ROBOT_END_COLOUR)
                cv2.arrowedLine(img, (cx, cy + 4), (cx, cy - 9), ROBOT_END_COLOUR, 4, tipLength=0.4)
                cv2.arrowedLine(img, (cx, cy + 4), (cx, cy - 9), ROBOT_END_ARROW_COLOUR, 2, tipLength=0.4)
        elif name == "path":
            cv2.line(img, (left + 2, cy), (left + g - 2, cy), PATH_COLOUR, 2, cv2.LINE_AA)
        elif name.startswith("goal"):
            colour = {"goal reached": GOAL_REACHED_COLOUR, "goal failed": GOAL_FAILED_COLOUR}.get(name, GOAL_COLOUR)
            cv2.circle(img, (cx, cy), 6, colour, 2 if name == "goal pending" else -1)
        elif name == "person at start":
            cv2.circle(img, (cx, cy), 6, PERSON_COLOUR, 2)
            cv2.circle(img, (cx, cy), 2, PERSON_COLOUR, -1)
        elif name == "person at end":
            cv2.circle(img, (cx, cy), 6, PERSON_COLOUR, -1)
        elif name == "pit":
            cv2.fillPoly(img, [box], PIT_COLOUR)
            _hatch(img, box, PIT_HATCH_COLOUR, 6)
        else:
            colour = {"obstacle": OBSTACLE_COLOUR, "wall": WALL_COLOUR, "table": TABLE_COLOUR}[name]
            cv2.fillPoly(img, [box], colour)
        cv2.putText(img, name, (left + g + 8, top + LEGEND_ROW - 6), font, LEGEND_FONT, TEXT_COLOUR, 1, cv2.LINE_AA)


def top_down_png(world: World, path: str | Path, *, trajectory: np.ndarray | None = None,
                 goals_reached: Iterable[tuple[float, float]] = (), goals_failed: Iterable[tuple[float, float]] = (),
                 final_pose: tuple[float, float, float] | None = None,
                 people_end: np.ndarray | Iterable[tuple[float, float]] = (),
                 footprint: tuple[float, float] = DEFAULT_FOOTPRINT, px_per_m: float = 100) -> None:
    """Write a top-down PNG of ``world`` to ``path``, with a legend of its marks at the right.

    trajectory: (N, 2) or (N, 3) array of x, z[, alpha] mm, drawn as the path; goals_reached / goals_failed:
    (x, z) mm points, drawn as filled green / red discs; the world's goals (``goal_points``) are grey rings
    (pending). People are drawn at their start positions (rings), and at ``people_end`` (x, z) mm if given
    (filled discs). The robot (a ``footprint`` width x depth mm body with an arrow along its heading) is drawn
    at its start (an outline) and at ``final_pose`` (x, z, alpha) (filled, white arrow), which defaults to the
    trajectory's last pose when that has a heading column.
    """
    ppm = float(px_per_m)
    scale = ppm / 1000.0
    h, w = picture_size(world, ppm)
    img = np.full((h, w, 3), BACKGROUND, np.uint8)
    x0, z0, x1, z1 = world.arena.bounds
    floor = _points(world, np.array([[x0, z0], [x1, z1]]), ppm)
    cv2.rectangle(img, (int(floor[0][0]), int(floor[0][1])), (int(floor[1][0]), int(floor[1][1])), FLOOR_COLOUR, -1)
    # a 1 m grid
    for gx in np.arange(math.ceil(x0 / 1000) * 1000, x1 + 1e-6, 1000.0):
        u = int(round(float(world_to_pixel(world, gx, 0, ppm)[0])))
        cv2.line(img, (u, int(floor[1][1])), (u, int(floor[0][1])), GRID_COLOUR, 1)
    for gz in np.arange(math.ceil(z0 / 1000) * 1000, z1 + 1e-6, 1000.0):
        v = int(round(float(world_to_pixel(world, 0, gz, ppm)[1])))
        cv2.line(img, (int(floor[0][0]), v), (int(floor[1][0]), v), GRID_COLOUR, 1)
    if world.arena.walls:
        cv2.rectangle(img, (int(floor[0][0]), int(floor[1][1])), (int(floor[1][0]), int(floor[0][1])), WALL_COLOUR,
                      max(2, int(round(100 * scale))))
    footprints = world.obstacle_outlines()
    order = {"pit": 0, "table_leg": 1, "table_top": 2}
    for fp in sorted(footprints, key=lambda f: order.get(f.kind, 3)):
        if isinstance(fp, Polygon):
            poly = _points(world, fp.points, ppm)
            if fp.kind == "pit":
                cv2.fillPoly(img, [poly], PIT_COLOUR)
                _hatch(img, poly, PIT_HATCH_COLOUR, max(6, int(round(150 * scale))))
                cv2.polylines(img, [poly], True, PIT_HATCH_COLOUR, 1)
            elif fp.kind == "table_top":
                cv2.fillPoly(img, [poly], TABLE_COLOUR)
                cv2.polylines(img, [poly], True, OBSTACLE_COLOUR, 1)
            elif fp.kind != "table_leg":  # legs are under the top, seen from above
                cv2.fillPoly(img, [poly], WALL_COLOUR if fp.kind == "wall" else OBSTACLE_COLOUR)
        elif isinstance(fp, Circle):
            u, v = world_to_pixel(world, fp.x, fp.z, ppm)
            cv2.circle(img, (int(round(float(u))), int(round(float(v)))), max(1, int(round(fp.radius * scale))),
                       WALL_COLOUR if fp.kind == "wall" else OBSTACLE_COLOUR, -1)
    if world.people is not None:
        try:
            starts = world.people_starts()
        except ValueError:
            starts = []
        for px, pz in starts:
            u, v = world_to_pixel(world, px, pz, ppm)
            centre = (int(round(float(u))), int(round(float(v))))
            cv2.circle(img, centre, max(2, int(round(world.people.radius * scale))), PERSON_COLOUR, 2)
            cv2.circle(img, centre, 2, PERSON_COLOUR, -1)
    ring = max(3, int(round(150 * scale)))
    try:
        planned = world.goal_points()
    except ValueError:
        planned = []
    for gx, gz in planned:
        u, v = world_to_pixel(world, gx, gz, ppm)
        cv2.circle(img, (int(round(float(u))), int(round(float(v)))), ring, GOAL_COLOUR, 2)
    if trajectory is not None:
        traj = np.asarray(trajectory, dtype=float)
        if traj.ndim == 2 and traj.shape[0] >= 2 and traj.shape[1] >= 2:
            cv2.polylines(img, [_points(world, traj[:, :2], ppm)], False, PATH_COLOUR, 2, cv2.LINE_AA)
    for points, colour in ((goals_reached, GOAL_REACHED_COLOUR), (goals_failed, GOAL_FAILED_COLOUR)):
        for gx, gz in points:
            u, v = world_to_pixel(world, gx, gz, ppm)
            cv2.circle(img, (int(round(float(u))), int(round(float(v)))), ring, colour, -1)
    radius = max(2, int(round((world.people.radius if world.people else 250.0) * scale)))
    for px, pz in np.asarray(list(people_end), dtype=float).reshape(-1, 2):
        u, v = world_to_pixel(world, px, pz, ppm)
        cv2.circle(img, (int(round(float(u))), int(round(float(v)))), radius, PERSON_COLOUR, -1)
    if final_pose is None and trajectory is not None:
        traj = np.asarray(trajectory, dtype=float)
        if traj.ndim == 2 and len(traj) and traj.shape[1] >= 3:
            final_pose = tuple(traj[-1, :3])
    if final_pose is not None:  # the end under the start, so the start's outline shows when it did not move
        _robot(img, world, final_pose, footprint, ppm, end=True)
    r = world.robot
    _robot(img, world, (r.x, r.z, r.alpha), footprint, ppm, end=False)
    _legend(img, int(round(float(world_to_pixel(world, x1, 0, ppm)[0]))) + MARGIN)
    # axes: +X to the right along the bottom margin, +Z up along the left margin
    font = cv2.FONT_HERSHEY_SIMPLEX
    b = int(floor[0][1]) + MARGIN  # the bottom of the arena's margin (the legend may make the image taller)
    cv2.arrowedLine(img, (8, b - 8), (34, b - 8), TEXT_COLOUR, 1, tipLength=0.3)
    cv2.putText(img, "X", (36, b - 4), font, 0.4, TEXT_COLOUR, 1, cv2.LINE_AA)
    cv2.arrowedLine(img, (8, b - 8), (8, b - 34), TEXT_COLOUR, 1, tipLength=0.3)
    cv2.putText(img, "Z", (3, b - 38), font, 0.4, TEXT_COLOUR, 1, cv2.LINE_AA)
    cv2.putText(img, f"{world.name}  ({(x1 - x0) / 1000:g} x {(z1 - z0) / 1000:g} m, 1 m grid)", (MARGIN, 25), font,
                0.45, TEXT_COLOUR, 1, cv2.LINE_AA)
    target = Path(path)
    if not cv2.imwrite(str(target), img):
        raise OSError(f"{target}: cannot write the PNG")
