"""laserrgbd's reconfiguration, as one transaction: what a new scan geometry or a re-read InnerModel does to every
source (``plan_switch``, computed before anything changes, so the worker's commit cannot fail half way), the
account of what changed (per sensor node, its pose in the LaserBaseID frame, mm and rad), and the joints it
follows held on whatever InnerModel is current. No I/O here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from innermodel import InnerModel, Node

from .fusion import ScanSpec
from .sources import CameraSource, Rebin, Source

#: pose attributes of a transform-like node (mm, rad)
POSE_ATTRIBUTES = ("tx", "ty", "tz", "rx", "ry", "rz")
#: a sensor moved less than this (mm) and turned less than this (rad) did not move
MOVED_MM = 1e-6
TURNED_RAD = 1e-9


class CurrentModel:
    """The worker's current InnerModel as the joint follower (``runtime.joints.follow_joints``) sees it: it
    is given this once at start, and every motor state moves the joints of whatever model is current
    then, so a model re-read by reloadConfig keeps following the motors. Remembers each joint's latest
    motor position (``moved``: revolute rad, prismatic mm), so a re-read model starts from where the
    motors are, not from its XML's home values."""

    def __init__(self, current: Callable[[], InnerModel]) -> None:
        self._current = current
        self.moved: dict[str, float] = {}

    def nodes_of_type(self, node_type: str) -> list[Node]:
        """The current model's nodes of a type."""
        return self._current().nodes_of_type(node_type)

    def update_joint(self, node_id: str, angle: float) -> float:
        """Turn a revolute joint of the current model (rad, clamped to its limits); the angle applied."""
        value = self._current().update_joint(node_id, angle)
        self.moved[node_id] = float(angle)
        return value

    def update_prismatic(self, node_id: str, position: float) -> float:
        """Move a prismatic joint of the current model (mm, clamped to its limits); the position applied."""
        value = self._current().update_prismatic(node_id, position)
        self.moved[node_id] = float(position)
        return value


def joint_kinds(im: InnerModel) -> dict[str, str]:
    """Every joint of a model: id -> 'joint' (revolute) or 'prismaticjoint'."""
    return {n.id: n.type for n in (*im.nodes_of_type("joint"), *im.nodes_of_type("prismaticjoint"))}


def carry_joints(im: InnerModel, moved: dict[str, float]) -> None:
    """Set the joints of a freshly read model to the motors' latest positions (revolute rad, prismatic mm)."""
    kinds = joint_kinds(im)
    for name, value in moved.items():
        if kinds.get(name) == "joint":
            im.update_joint(name, value)
        elif kinds.get(name) == "prismaticjoint":
            im.update_prismatic(name, value)


def euler_xyz(rotation: np.ndarray) -> tuple[float, float, float]:
    """(rx, ry, rz) rad of a rotation R = Rx(rx) @ Ry(ry) @ Rz(rz) (InnerModel's convention)."""
    r = np.asarray(rotation, np.float64)
    ry = math.asin(max(-1.0, min(1.0, float(r[0, 2]))))
    return math.atan2(-float(r[1, 2]), float(r[2, 2])), ry, math.atan2(-float(r[0, 1]), float(r[0, 0]))


@dataclass(frozen=True)
class PoseChange:
    """How a sensor node's pose in the LaserBaseID frame changed: ``moved`` (3,) mm, ``turned`` rad (the angle
    of the relative rotation), and its pose now, ``position`` (3,) mm and ``euler`` (rx, ry, rz) rad."""

    node_id: str
    moved: tuple[float, float, float]
    turned: float
    position: tuple[float, float, float]
    euler: tuple[float, float, float]

    def describe(self) -> str:
        """One line for the log, mm and rad."""
        x, y, z = self.position
        rx, ry, rz = self.euler
        dx, dy, dz = self.moved
        return (f"{self.node_id} now at ({x:.1f}, {y:.1f}, {z:.1f}) mm, (rx, ry, rz) = ({rx:.4f}, {ry:.4f}, "
                f"{rz:.4f}) rad: moved by ({dx:+.1f}, {dy:+.1f}, {dz:+.1f}) mm, turned by {self.turned:.4f} rad")


def pose_changes(old: InnerModel, new: InnerModel, *, base_id: str, node_ids: Iterable[str]) -> list[PoseChange]:
    """The nodes of ``node_ids`` (in both models) whose pose in ``base_id``'s frame differs between the models by
    more than MOVED_MM mm or TURNED_RAD rad, in the order given."""
    out = []
    for node_id in dict.fromkeys(node_ids):
        if node_id not in old or node_id not in new:
            continue
        a, b = old.transformation_matrix(base_id, node_id), new.transformation_matrix(base_id, node_id)
        moved = b[:3, 3] - a[:3, 3]
        cos = (float(np.trace(a[:3, :3].T @ b[:3, :3])) - 1.0) / 2.0
        turned = math.acos(max(-1.0, min(1.0, cos)))
        if float(np.abs(moved).max()) > MOVED_MM or turned > TURNED_RAD:
            out.append(PoseChange(node_id, tuple(float(v) for v in moved), turned,
                                  tuple(float(v) for v in b[:3, 3]), euler_xyz(b[:3, :3])))
    return out


def node_edits(old: InnerModel, new: InnerModel) -> list[str]:
    """What changed between two models' nodes, for the log: nodes added or removed, and every pose attribute
    (tx..tz mm, rx..rz rad) or joint value that differs."""
    out = []
    added = [i for i in new.ids() if i not in old]
    removed = [i for i in old.ids() if i not in new]
    if added:
        out.append(f"added {', '.join(added)}")
    if removed:
        out.append(f"removed {', '.join(removed)}")
    for node_id in new.ids():
        if node_id not in old:
            continue
        va, vb = old.node(node_id).values, new.node(node_id).values
        for name in (*POSE_ATTRIBUTES, "angle", "position", "axis"):
            if name in vb and va.get(name) != vb[name]:
                out.append(f"{node_id}.{name} {va.get(name)} -> {vb[name]}")
    return out


@dataclass
class Switch:
    """What adopting a scan geometry and an InnerModel will do, computed before anything changes
    (``plan_switch``), so that the worker's commit cannot fail half way.

    rebins: each kept source with its contribution recomputed (``Rebin(None)`` for one whose last message no
    longer fits: its beams unknown until its next message); failed: those sources and why; lost: cameras whose
    node is no longer an rgbd node; changes / edits: what the new model changed (sensor poses; node attributes);
    geometry: the scan's geometry changed; band: its height band changed (what counts as obstacle or floor);
    reloaded: another model."""

    spec: ScanSpec
    im: InnerModel
    rebins: list[tuple[Source, Rebin]]
    failed: list[tuple[Source, Exception]]
    lost: list[str]
    changes: list[PoseChange]
    edits: list[str]
    geometry: bool
    band: bool
    reloaded: bool


def plan_switch(*, cameras: dict[str, CameraSource], others: list[Source], im_now: InnerModel, spec_now: ScanSpec,
                base_id: str, spec: ScanSpec, im: InnerModel, decimation: int) -> Switch:
    """What switching from (``spec_now``, ``im_now``) to (``spec``, ``im``) does to the sources (cameras by
    component, the other inputs), the scan being in ``base_id``'s frame; changes nothing. A source whose last
    message cannot be re-binned is listed in ``failed``, never raised."""
    reloaded, geometry = im is not im_now, spec != spec_now
    rgbd_ids = {n.id for n in im.nodes_of_type("rgbd")}
    lost = [name for name, src in cameras.items() if src.node_id not in rgbd_ids]
    sources = [*(src for name, src in cameras.items() if name not in lost), *others]
    rebins: list[tuple[Source, Rebin]] = []
    failed: list[tuple[Source, Exception]] = []
    if geometry or reloaded:
        for src in sources:
            try:
                rebins.append((src, src.rebin(spec=spec, im=im, base_id=base_id, decimation=decimation)))
            except Exception as exc:  # this source's last message only: never the switch
                rebins.append((src, Rebin(None)))
                failed.append((src, exc))
    nodes = [*(n.id for n in im.nodes_of_type("rgbd")), *(src.node_id for src in others)]
    band = (spec.min_height, spec.max_height, spec.min_height_neg) != \
        (spec_now.min_height, spec_now.max_height, spec_now.min_height_neg)
    return Switch(spec=spec, im=im, rebins=rebins, failed=failed, lost=lost,
                  changes=pose_changes(im_now, im, base_id=base_id, node_ids=nodes) if reloaded else [],
                  edits=node_edits(im_now, im) if reloaded else [], geometry=geometry, band=geometry and band,
                  reloaded=reloaded)


def reload_report(switch: Switch, *, path: str, users: dict[str, list[str]]) -> list[str]:
    """The INFO lines saying what a re-read InnerModel (``path``) changed: each sensor pose (LaserBaseID frame,
    mm, rad), with who fuses it (``users``: node -> ['camera cam-front', ...])."""
    if not switch.changes:
        return [f"InnerModel {path} reloaded: no sensor pose changed"
                + (f" ({'; '.join(switch.edits)})" if switch.edits else "")]
    lines = [f"InnerModel {path} reloaded: {len(switch.changes)} sensor pose(s) changed "
             f"({'; '.join(switch.edits) or 'no node attribute changed'})"]
    lines += [f"  {', '.join(users.get(c.node_id, ['not fused now']))}: {c.describe()}" for c in switch.changes]
    return lines


def joints_refusal(old: InnerModel, new: InnerModel, *, path: str, follower: str) -> str | None:
    """Why a re-read model cannot replace the running one while its joints follow ``follower`` (its joints
    differ), or None."""
    old_kinds, new_kinds = joint_kinds(old), joint_kinds(new)
    if old_kinds == new_kinds:
        return None
    gone = sorted(set(old_kinds.items()) - set(new_kinds.items()))
    new_ = sorted(set(new_kinds.items()) - set(old_kinds.items()))
    return (f"InnerModel {path} not reloaded (the running model is kept): its joints changed (running: "
            f"{', '.join(f'{i} ({k})' for i, k in gone) or '-'}; in the file: "
            f"{', '.join(f'{i} ({k})' for i, k in new_) or '-'}) while following {follower}: restart laserrgbd")
