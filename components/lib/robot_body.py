"""The robot's body as its InnerModel states it, the one description every component reads: the boxes of the
``plane`` nodes with ``collide="1"`` under the robot's node (RoboComp's collision model), its footprint and its
height.

Frames and units: the robot node's frame (mm; X right, Y up, Z forward, the floor at y = 0).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from innermodel import InnerModel, InnerModelError

from .footprint import Footprint

log = logging.getLogger("rclaser.robot_body")

#: the body assumed for an InnerModel that states none (no collide plane under the robot), mm: the paper's base
DEFAULT_BODY = (500.0, 300.0, 500.0)


@dataclass(frozen=True, kw_only=True)
class BodyBox:
    """An axis-aligned box of the body in the robot's frame: x0..x1, y0..y1, z0..z1 mm; ``node`` names its plane."""

    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    z1: float
    node: str = ""

    def corners(self) -> np.ndarray:
        """(8, 3) corners, mm."""
        return np.array([(x, y, z) for x in (self.x0, self.x1) for y in (self.y0, self.y1) for z in (self.z0, self.z1)])


@dataclass(frozen=True, kw_only=True)
class RobotBody:
    """The robot's body: ``boxes`` (its collide planes), ``footprint`` (the rectangle centred on the base origin
    that holds every box's floor projection), ``height`` (the top of the highest box, mm) and ``stated``: False
    when the InnerModel stated no body and DEFAULT_BODY was assumed."""

    boxes: tuple[BodyBox, ...]
    footprint: Footprint
    height: float
    stated: bool = True

    @classmethod
    def of_boxes(cls, boxes: tuple[BodyBox, ...], *, stated: bool = True) -> RobotBody:
        """The body of ``boxes`` (at least one)."""
        half_w = max(max(abs(b.x0), abs(b.x1)) for b in boxes)
        half_d = max(max(abs(b.z0), abs(b.z1)) for b in boxes)
        return cls(boxes=boxes, footprint=Footprint(width=2 * half_w, depth=2 * half_d),
                   height=max(b.y1 for b in boxes), stated=stated)

    @classmethod
    def assumed(cls) -> RobotBody:
        """DEFAULT_BODY, a box standing on the floor centred on the base origin."""
        w, h, d = DEFAULT_BODY
        return cls.of_boxes((BodyBox(x0=-w / 2, x1=w / 2, y0=0.0, y1=h, z0=-d / 2, z1=d / 2, node="assumed"),),
                            stated=False)

    def describe(self) -> str:
        """One line for the log."""
        fp = self.footprint
        how = f"{len(self.boxes)} collide plane(s)" if self.stated else "assumed: the InnerModel states no body"
        return f"body {fp.width:.0f} x {fp.depth:.0f} mm, {self.height:.0f} mm tall ({how})"


def plane_box(im: InnerModel, node_id: str, robot_id: str) -> BodyBox:
    """The box of a ``plane`` node (size = width, height, depth mm; an axis-aligned normal turns it as RoboComp's
    viewer does: the box's local Z along the normal; centred at px, py, pz) in ``robot_id``'s frame (its
    axis-aligned bounds); InnerModelError naming the node otherwise."""
    node = im.node(node_id)
    size = tuple(float(v) for v in node.values["size"])
    if len(size) != 3 or min(size) <= 0:
        raise InnerModelError(f"{node.path}:{node.line}: plane {node_id}: a body's collide plane needs "
                              f"size=\"width,height,depth\" (mm, > 0), got {node.attrs.get('size', '')!r}")
    w, h, d = size
    normal = np.array([node.values[k] for k in ("nx", "ny", "nz")], float)
    axis = int(np.argmax(np.abs(normal)))
    if not np.any(normal) or np.count_nonzero(np.abs(normal) > 1e-9) != 1:
        raise InnerModelError(f"{node.path}:{node.line}: plane {node_id}: a body's collide plane needs an "
                              "axis-aligned normal (nx, ny, nz one of the axes)")
    extent = {2: (w, h, d), 1: (w, d, h), 0: (d, h, w)}[axis]  # (x, y, z) sizes
    centre = np.array([node.values[k] for k in ("px", "py", "pz")], float)
    half = np.array(extent) / 2
    local = np.array([centre + half * s for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3)])
    parent = node.parent_id or robot_id
    pts = im.transform(robot_id, local, parent)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return BodyBox(x0=float(lo[0]), x1=float(hi[0]), y0=float(lo[1]), y1=float(hi[1]), z0=float(lo[2]), z1=float(hi[2]),
                   node=node_id)


#: the (InnerModel file, robot) pairs whose assumed body was logged
_SAID: set[tuple[object, str]] = set()


def robot_body(im: InnerModel, robot_id: str) -> RobotBody:
    """The body of the robot node ``robot_id``: the collide planes in its subtree, or DEFAULT_BODY (logged once) if
    it has none; InnerModelError for an unknown node or a collide plane that cannot be a box."""
    if robot_id not in im:
        raise InnerModelError(f"no node {robot_id!r} in the InnerModel: it names the robot whose body is wanted")
    boxes: list[BodyBox] = []
    todo = [robot_id]
    while todo:
        nid = todo.pop()
        node = im.node(nid)
        if node.type == "plane" and int(node.values.get("collide", 0)):
            boxes.append(plane_box(im, nid, robot_id))
        todo.extend(im.children_ids(nid))
    if not boxes:
        body = RobotBody.assumed()
        said = (im.path, robot_id)
        if said not in _SAID:  # once per file and robot: a component loads its model more than once
            _SAID.add(said)
            log.warning("the InnerModel states no body under %s (no plane with collide=\"1\"): %s", robot_id,
                        body.describe())
        return body
    return RobotBody.of_boxes(tuple(boxes))
