"""The ``InnerModel`` kinematic tree: queries, frame transformations, updates, saving.

Frames follow RoboComp: mm and rad, Y up, Z forward, X right.  Each node's
local 4x4 matrix maps its coordinates to its parent's,
``p_parent = Rx(rx) @ Ry(ry) @ Rz(rz) @ p_child + t``:

* transform / differentialrobot / omnirobot: full pose tx..rz;
  translation: tx..tz only; rotation: rx..rz only;
* joint: pure rotation of ``angle`` about ``axis`` with zero translation.
  This follows ``InnerModelJoint::setAngle``, which calls
  ``set(angle on axis, 0, 0, 0, 0, 0)`` and thereby discards the joint's own
  tx..rz attributes (they are validated and kept in the file, not used).
  The angle starts at ``home`` clamped to [min, max];
* prismaticjoint: pure translation of ``position + offset`` mm along
  ``axis`` (``InnerModelPrismaticJoint::setPosition``), position clamped;
* every other node (sensors, mesh, plane, axes, ...) is an identity frame
  on its parent, as in RoboComp; a mesh's own tx..rz is its render pose,
  exposed as ``MeshNode.pose``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import geometry, reader, writer
from .errors import InnerModelError
from .nodes import SCHEMA, TRANSFORM_TYPES, Node, TransformNode

_POSE_NAMES = ("tx", "ty", "tz", "rx", "ry", "rz")
_ALLOWED_POSE = {
    "translation": ("tx", "ty", "tz"),
    "rotation": ("rx", "ry", "rz"),
}


class InnerModel:
    """A RoboComp InnerModel tree loaded from XML (see module docstring for conventions)."""

    def __init__(self, document: reader.Document) -> None:
        self._document = document
        self._nodes: dict[str, Node] = {n.id: n for n in document.nodes}
        self._local: dict[str, np.ndarray] = {}
        self._chains: dict[tuple[str, str], np.ndarray] = {}

    @classmethod
    def load(cls, path: str | Path) -> InnerModel:
        """Read an InnerModel XML file (and its includes); raise ``InnerModelError`` if invalid."""
        return cls(reader.read(path))

    @property
    def path(self) -> str:
        """Path of the main file, as given to ``load``."""
        return self._document.path

    # ------------------------------------------------------------------ queries
    def node(self, node_id: str) -> Node:
        """The node with id ``node_id``; ``InnerModelError`` if there is none."""
        try:
            return self._nodes[node_id]
        except KeyError:
            raise InnerModelError(f"unknown node id {node_id!r}") from None

    def __contains__(self, node_id: object) -> bool:
        return node_id in self._nodes

    def __len__(self) -> int:
        return len(self._nodes)

    def ids(self) -> list[str]:
        """All ids in document order, starting with ``"root"``."""
        return list(self._nodes)

    def nodes_of_type(self, node_type: str) -> list[Node]:
        """Nodes whose (lower-case) type is ``node_type``, in document order."""
        t = node_type.lower()
        return [n for n in self._nodes.values() if n.type == t]

    def parent_id(self, node_id: str) -> str | None:
        """Id of the parent of ``node_id`` (None for the root)."""
        return self.node(node_id).parent_id

    def children_ids(self, node_id: str) -> list[str]:
        """Ids of the children of ``node_id`` in document order."""
        return list(self.node(node_id).children_ids)

    # -------------------------------------------------------------- transforms
    def local_matrix(self, node_id: str) -> np.ndarray:
        """4x4 float64 matrix mapping ``node_id`` coordinates to its parent's (cached)."""
        self.node(node_id)
        return self._local_cached(node_id).copy()

    @staticmethod
    def _compute_local(node: Node) -> np.ndarray:
        v = node.values
        if node.type in TRANSFORM_TYPES:
            return geometry.pose_matrix(*(float(v.get(k, 0.0)) for k in _POSE_NAMES))
        if node.type == "joint":
            return geometry.homogeneous(geometry.axis_rotation(v["axis"], v["angle"]))
        if node.type == "prismaticjoint":
            t = np.zeros(3)
            t[geometry.AXES.index(v["axis"])] = v["position"] + v["offset"]
            return geometry.homogeneous(None, t)
        return np.eye(4)

    def _chain_to(self, ancestor: str, node_id: str) -> np.ndarray:
        """Matrix mapping ``node_id`` coordinates to those of its ancestor ``ancestor``."""
        m = np.eye(4)
        current: str | None = node_id
        while current != ancestor:
            assert current is not None
            m = self._local_cached(current) @ m
            current = self._nodes[current].parent_id
        return m

    def _local_cached(self, node_id: str) -> np.ndarray:
        m = self._local.get(node_id)
        if m is None:
            m = self._local[node_id] = self._compute_local(self._nodes[node_id])
        return m

    def _common_ancestor(self, a: str, b: str) -> str:
        seen: set[str] = set()
        current: str | None = a
        while current is not None:
            seen.add(current)
            current = self._nodes[current].parent_id
        current = b
        while current not in seen:
            assert current is not None
            current = self._nodes[current].parent_id
        return current

    def transformation_matrix(self, dest_id: str, orig_id: str) -> np.ndarray:
        """4x4 float64 matrix mapping ``orig_id`` coordinates to ``dest_id`` coordinates.

        Composed through the closest common ancestor; results are cached
        until the next update.
        """
        self.node(dest_id)
        self.node(orig_id)
        key = (dest_id, orig_id)
        m = self._chains.get(key)
        if m is None:
            lca = self._common_ancestor(dest_id, orig_id)
            up = self._chain_to(lca, orig_id)
            down = self._chain_to(lca, dest_id)
            m = geometry.invert_rigid(down) @ up
            self._chains[key] = m
        return m.copy()

    def rotation_matrix(self, dest_id: str, orig_id: str) -> np.ndarray:
        """(3, 3) rotation part of ``transformation_matrix(dest_id, orig_id)``."""
        return self.transformation_matrix(dest_id, orig_id)[:3, :3].copy()

    def translation(self, dest_id: str, orig_id: str) -> np.ndarray:
        """(3,) position in mm of ``orig_id``'s origin expressed in ``dest_id``."""
        return self.transformation_matrix(dest_id, orig_id)[:3, 3].copy()

    def transform(self, dest_id: str, points: np.ndarray, orig_id: str) -> np.ndarray:
        """Points (3,) or (N, 3) in mm from ``orig_id`` coordinates to ``dest_id``; same shape, float64."""
        return geometry.apply(self.transformation_matrix(dest_id, orig_id), points)

    # ----------------------------------------------------------------- updates
    def _invalidate(self, node_id: str) -> None:
        self._local.pop(node_id, None)
        self._chains.clear()

    def update_transform(self, node_id: str, *, tx: float | None = None, ty: float | None = None,
                         tz: float | None = None, rx: float | None = None, ry: float | None = None,
                         rz: float | None = None) -> None:
        """Set pose values (mm, rad) of a transform-like node; ``None`` keeps the current value.

        Allowed for transform, differentialrobot and omnirobot (all six),
        translation (tx..tz) and rotation (rx..rz).  Joints are moved with
        ``update_joint`` / ``update_prismatic``.
        """
        node = self.node(node_id)
        if node.type not in TRANSFORM_TYPES:
            raise InnerModelError(f"node {node_id!r} is a <{node.type}>; update_transform needs one of "
                                  f"{', '.join(sorted(TRANSFORM_TYPES))}")
        given = {k: v for k, v in zip(_POSE_NAMES, (tx, ty, tz, rx, ry, rz), strict=True) if v is not None}
        allowed = _ALLOWED_POSE.get(node.type, _POSE_NAMES)
        for name, value in given.items():
            if name not in allowed:
                raise InnerModelError(f"<{node.type}> node {node_id!r} has no {name}")
            if not math.isfinite(float(value)):
                raise InnerModelError(f"{name} must be finite, got {value!r}")
        for name, value in given.items():
            node.values[name] = float(value)
            node.modified[name] = None
        if given:
            self._invalidate(node_id)

    def update_joint(self, node_id: str, angle: float) -> float:
        """Set a revolute joint's angle (rad), clamped to [min, max]; returns the applied angle."""
        return self._move_joint(node_id, angle, kind="joint", attribute="angle", what="joint angle",
                                hints={"prismaticjoint": "; use update_prismatic"})

    def update_prismatic(self, node_id: str, position: float) -> float:
        """Set a prismatic joint's position (mm), clamped to [min, max]; returns the applied value."""
        return self._move_joint(node_id, position, kind="prismaticjoint", attribute="position",
                                what="prismatic joint position")

    def _move_joint(self, node_id: str, value: float, *, kind: str, attribute: str, what: str,
                    hints: dict[str, str] | None = None) -> float:
        """Set the ``attribute`` (angle rad, position mm) of the ``kind`` node ``node_id`` to ``value`` clamped to
        its [min, max]; the applied value. InnerModelError for a node of another type (``hints``: what to add to
        the message for a node of a given type) or a NaN ``value`` (``what`` names it)."""
        node = self.node(node_id)
        if node.type != kind:
            hint = (hints or {}).get(node.type, "")
            raise InnerModelError(f"node {node_id!r} is a <{node.type}>, not a <{kind}>{hint}")
        if math.isnan(float(value)):
            raise InnerModelError(f"{what} must be a number, got NaN")
        applied = min(max(float(value), node.values["min"]), node.values["max"])
        node.values[attribute] = applied
        node.modified[attribute] = None
        self._invalidate(node_id)
        return applied

    def update_sensor(self, node_id: str, **values: float) -> None:
        """Set numeric attributes of a sensor node -- an rgbd or camera's width, height, focal (px), a
        laser's measures, angle, min, max -- to finite numbers; ``save`` writes them."""
        node = self.node(node_id)
        if node.type in TRANSFORM_TYPES or node.type in ("joint", "prismaticjoint"):
            raise InnerModelError(f"node {node_id!r} is a <{node.type}>: move it with update_transform/update_joint")
        for name, value in values.items():
            if name not in node.values or name == "id" or not isinstance(node.values[name], int | float):
                raise InnerModelError(f"<{node.type}> node {node_id!r} has no numeric attribute {name!r}")
            if not math.isfinite(float(value)):
                raise InnerModelError(f"{name} must be finite, got {value!r}")
        for name, value in values.items():
            node.values[name] = type(node.values[name])(value)
            node.modified[name] = None

    def insert_transform(self, below_id: str, *, new_id: str) -> TransformNode:
        """Insert an identity ``<transform id=new_id>`` between ``below_id`` and its parent (so a pose
        can be given to ``below_id`` alone); ``save`` writes it, with the pose values updated since.

        Refused (``InnerModelError``) for the root, for a node from an included file and for an id
        already taken. Frames of every node stay as they were (the new transform is the identity).
        """
        from lxml import etree  # the tree is lxml's (reader.py)

        node = self.node(below_id)
        if node.parent_id is None:
            raise InnerModelError("cannot insert a transform above the root")
        if new_id in self._nodes:
            raise InnerModelError(f"id {new_id!r} is already taken", path=self._nodes[new_id].path,
                                  line=self._nodes[new_id].line)
        if node.path != self._document.path:
            raise InnerModelError(f"node {below_id!r} comes from an included file; a transform cannot be "
                                  "inserted above it in the main file", path=node.path, line=node.line)
        parent = self._nodes[node.parent_id]
        elem = node.element
        new_elem = etree.Element("transform", id=new_id)
        new_elem.tail, elem.tail = elem.tail, (elem.tail or "")
        elem.addprevious(new_elem)
        new_elem.append(elem)
        values = {name: default for name, (_kind, default) in SCHEMA["transform"].items()}
        values["id"] = new_id
        new = TransformNode(id=new_id, type="transform", line=node.line, path=node.path, attrs={"id": new_id},
                            values=values, parent_id=parent.id, children_ids=[below_id], element=new_elem)
        parent.children_ids[parent.children_ids.index(below_id)] = new_id
        node.parent_id = new_id
        order = list(self._nodes.values())
        order.insert(order.index(node), new)
        self._nodes = {n.id: n for n in order}
        self._document.nodes[:] = order
        self._document.inserted.append((new_id, below_id))
        self._invalidate(below_id)
        return new

    # ------------------------------------------------------------------ saving
    def save(self, path: str | Path) -> None:
        """Write the tree with current values to ``path`` (see ``innermodel.writer``)."""
        writer.save(self._document, self._nodes.values(), path)
