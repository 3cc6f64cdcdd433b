"""Node types, their accepted attributes (RoboComp's InnerModelReader table) and node classes.

Every attribute has a *kind* used to validate and convert its text, and the
default RoboComp uses when it is absent.  Units: mm and rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

# Attribute kinds.
ID = "id"          # node identifier (required)
FLOAT = "float"
INT = "int"
STR = "str"
AXIS = "axis"      # "x", "y" or "z"
RENDER = "render"  # "normal" or "wireframe" (case-insensitive, as RoboComp)
ENGINE = "engine"  # "static" or "bullet"
FLOATS = "floats"  # 1 to 3 comma-separated numbers (mesh scale, plane size)

INF = math.inf

_POSE: dict[str, tuple[str, Any]] = {k: (FLOAT, 0.0) for k in ("tx", "ty", "tz", "rx", "ry", "rz")}
_PHYSICS: dict[str, tuple[str, Any]] = {"engine": (ENGINE, "static"), "mass": (FLOAT, 0.0)}
_PLANE: dict[str, tuple[str, Any]] = {
    "id": (ID, None), "texture": (STR, ""), "repeat": (INT, 1000), "size": (FLOATS, (2500.0,)),
    **{k: (FLOAT, 0.0) for k in ("nx", "ny", "nz", "px", "py", "pz")}, "collide": (INT, 0),
}

_ROBOT: dict[str, tuple[str, Any]] = {
    "id": (ID, None), **_POSE, "port": (INT, 0), "noise": (FLOAT, 0.0), "collide": (INT, 0),
}

#: tag (lower case) -> attribute name -> (kind, default).  Mirrors
#: InnerModelReader::getValidNodeAttributes(); attribute names are case-sensitive.
SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "innermodel": {},
    "transform": {"id": (ID, None), **_POSE, **_PHYSICS},
    "translation": {"id": (ID, None), **{k: _POSE[k] for k in ("tx", "ty", "tz")}, **_PHYSICS},
    "rotation": {"id": (ID, None), **{k: _POSE[k] for k in ("rx", "ry", "rz")}, **_PHYSICS},
    "joint": {
        "id": (ID, None), **{k: (FLOAT, 0.0) for k in ("lx", "ly", "lz", "hx", "hy", "hz")}, **_POSE,
        "min": (FLOAT, -INF), "max": (FLOAT, INF), "port": (INT, 0), "axis": (AXIS, "z"),
        "home": (FLOAT, 0.0),
    },
    "prismaticjoint": {
        "id": (ID, None), "min": (FLOAT, -INF), "max": (FLOAT, INF), "position": (FLOAT, 0.0),
        "offset": (FLOAT, 0.0), "port": (INT, 0), "axis": (AXIS, "z"), "home": (FLOAT, 0.0),
    },
    "differentialrobot": dict(_ROBOT),
    "omnirobot": dict(_ROBOT),
    "touchsensor": {
        "id": (ID, None), "type": (STR, "0"), **{k: (FLOAT, 0.0) for k in ("nx", "ny", "nz")},
        "min": (FLOAT, -INF), "max": (FLOAT, INF), "port": (INT, 0),
    },
    "rgbd": {
        "id": (ID, None), "width": (FLOAT, 0.0), "height": (FLOAT, 0.0), "focal": (FLOAT, 0.0),
        "noise": (FLOAT, 0.0), "port": (INT, 0), "ifconfig": (STR, ""),
    },
    "camera": {"id": (ID, None), "width": (FLOAT, 0.0), "height": (FLOAT, 0.0), "focal": (FLOAT, 0.0)},
    "laser": {
        "id": (ID, None), "port": (INT, 0), "min": (FLOAT, 0.0), "max": (FLOAT, 0.0), "angle": (FLOAT, 0.0),
        "measures": (INT, 0), "ifconfig": (STR, ""),
    },
    "imu": {"id": (ID, None), "port": (INT, 0)},
    "mesh": {
        "id": (ID, None), "file": (STR, ""), "scale": (FLOATS, (1.0,)), "render": (RENDER, "normal"),
        **_POSE, "collide": (INT, 0),
    },
    "pointcloud": {"id": (ID, None)},
    "plane": dict(_PLANE),
    "display": {**_PLANE, "port": (INT, 0)},
    "include": {"path": (STR, None)},
    "axes": {"id": (ID, None), **{k: (FLOAT, -1.0) for k in (
        "length", "width", "lengthx", "widthx", "lengthy", "widthy", "lengthz", "widthz")}},
}

#: Tags whose elements may contain child elements (RoboComp's reader rule).
CONTAINER_TYPES = frozenset({
    "innermodel", "transform", "rotation", "translation", "joint", "touchsensor",
    "prismaticjoint", "differentialrobot", "omnirobot",
})

#: Node types whose pose can be changed with ``InnerModel.update_transform``
#: (RoboComp's updateTransformValues targets InnerModelTransform nodes; joints
#: are driven by their angle/position instead).
TRANSFORM_TYPES = frozenset({"transform", "translation", "rotation", "differentialrobot", "omnirobot"})


@dataclass(eq=False)
class Node:
    """One element of the kinematic tree.

    ``attrs`` holds the raw attribute text in file order, ``values`` the
    converted values (defaults filled in), ``modified`` the value names
    updated since loading (in update order).  ``line``/``path`` locate the
    element (an included node has its own file's path).
    """

    id: str
    type: str
    line: int
    path: str
    attrs: dict[str, str]
    values: dict[str, Any]
    parent_id: str | None = None
    children_ids: list[str] = field(default_factory=list)
    element: Any = field(default=None, repr=False)
    modified: dict[str, None] = field(default_factory=dict, repr=False)

    def __getitem__(self, name: str) -> Any:
        """Converted value of attribute ``name`` (default when absent)."""
        return self.values[name]


class TransformNode(Node):
    """transform / translation / rotation / differentialrobot / omnirobot: pose in mm and rad."""

    tx = property(lambda self: float(self.values.get("tx", 0.0)))
    ty = property(lambda self: float(self.values.get("ty", 0.0)))
    tz = property(lambda self: float(self.values.get("tz", 0.0)))
    rx = property(lambda self: float(self.values.get("rx", 0.0)))
    ry = property(lambda self: float(self.values.get("ry", 0.0)))
    rz = property(lambda self: float(self.values.get("rz", 0.0)))


class JointNode(Node):
    """Revolute joint: rotates ``angle`` rad about ``axis``, limits ``min``/``max`` rad."""

    axis = property(lambda self: str(self.values["axis"]))
    min = property(lambda self: float(self.values["min"]))
    max = property(lambda self: float(self.values["max"]))
    home = property(lambda self: float(self.values["home"]))
    port = property(lambda self: int(self.values["port"]))
    angle = property(lambda self: float(self.values["angle"]))


class PrismaticJointNode(Node):
    """Prismatic joint: translates ``position + offset`` mm along ``axis``."""

    axis = property(lambda self: str(self.values["axis"]))
    min = property(lambda self: float(self.values["min"]))
    max = property(lambda self: float(self.values["max"]))
    offset = property(lambda self: float(self.values["offset"]))
    port = property(lambda self: int(self.values["port"]))
    position = property(lambda self: float(self.values["position"]))


class CameraNode(Node):
    """rgbd / camera: image ``width``x``height`` px, ``focal`` length in px."""

    width = property(lambda self: float(self.values["width"]))
    height = property(lambda self: float(self.values["height"]))
    focal = property(lambda self: float(self.values["focal"]))
    noise = property(lambda self: float(self.values.get("noise", 0.0)))
    port = property(lambda self: int(self.values.get("port", 0)))
    ifconfig = property(lambda self: str(self.values.get("ifconfig", "")))


class LaserNode(Node):
    """Laser: range ``min``..``max`` mm, ``measures`` beams over ``angle`` rad."""

    min = property(lambda self: float(self.values["min"]))
    max = property(lambda self: float(self.values["max"]))
    measures = property(lambda self: int(self.values["measures"]))
    angle = property(lambda self: float(self.values["angle"]))
    port = property(lambda self: int(self.values["port"]))
    ifconfig = property(lambda self: str(self.values["ifconfig"]))


class MeshNode(Node):
    """Mesh leaf: ``file``, ``scale`` (3,) and its own render pose ``pose`` (4x4, mesh -> parent)."""

    file = property(lambda self: str(self.values["file"]))
    collide = property(lambda self: int(self.values["collide"]) > 0)

    @property
    def scale(self) -> tuple[float, float, float]:
        """(sx, sy, sz); RoboComp expands "s" to (s,s,s) and "x,y" to (x,y,x)."""
        v = self.values["scale"]
        if len(v) == 1:
            return (v[0], v[0], v[0])
        if len(v) == 2:
            return (v[0], v[1], v[0])
        return (v[0], v[1], v[2])

    @property
    def pose(self) -> Any:
        """4x4 float64 matrix of the mesh geometry in its parent's frame."""
        from .geometry import pose_matrix

        return pose_matrix(*(float(self.values[k]) for k in ("tx", "ty", "tz", "rx", "ry", "rz")))


class PlaneNode(Node):
    """plane / display leaf: ``size`` (w,h,d) mm, ``normal`` and centre ``point`` in the parent frame."""

    texture = property(lambda self: str(self.values["texture"]))
    repeat = property(lambda self: int(self.values["repeat"]))
    collide = property(lambda self: int(self.values["collide"]) > 0)
    normal = property(lambda self: tuple(float(self.values[k]) for k in ("nx", "ny", "nz")))
    point = property(lambda self: tuple(float(self.values[k]) for k in ("px", "py", "pz")))

    @property
    def size(self) -> tuple[float, float, float]:
        """(width, height, depth); RoboComp fills a missing depth with min(w,h)/100."""
        v = self.values["size"]
        if len(v) == 1:
            return (v[0], v[0], v[0] / 100.0)
        if len(v) == 2:
            return (v[0], v[1], min(v[0], v[1]) / 100.0)
        return (v[0], v[1], v[2])


class IMUNode(Node):
    """IMU sensor leaf."""

    port = property(lambda self: int(self.values["port"]))


NODE_CLASSES: dict[str, type[Node]] = {
    **{t: TransformNode for t in TRANSFORM_TYPES},
    "joint": JointNode,
    "prismaticjoint": PrismaticJointNode,
    "rgbd": CameraNode,
    "camera": CameraNode,
    "laser": LaserNode,
    "mesh": MeshNode,
    "plane": PlaneNode,
    "display": PlaneNode,
    "imu": IMUNode,
}


def node_class(node_type: str) -> type[Node]:
    """Class used for nodes of ``node_type`` (plain ``Node`` for the rest)."""
    return NODE_CLASSES.get(node_type, Node)
