"""Where a camera's pose is edited in the InnerModel (its *mount*: ``find_mount``, ``prepare_mounts``), and
the pose math between the laser base and that node (``pose_for``; attitudes: ``yaw_pitch_roll``).

Frames: InnerModel's (mm, rad; X right, Y up, Z forward). A node's pose maps its coordinates to its
parent's, ``p_parent = Rx(rx) @ Ry(ry) @ Rz(rz) @ p_child + t`` (RoboComp's order). The laser base
frame (laserrgbd's LaserBaseID) has the floor at y = 0: laserrgbd measures heights from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from innermodel import InnerModel
from innermodel.geometry import invert_rigid, pose_matrix, rot_x, rot_y, rot_z

#: node types that are sensors: a mount holds only its own camera among them
SENSOR_TYPES = frozenset({"rgbd", "camera", "laser", "imu", "touchsensor", "pointcloud"})
POSE_KEYS = ("tx", "ty", "tz", "rx", "ry", "rz")


@dataclass(frozen=True, kw_only=True)
class NodePose:
    """A transform node's pose: tx, ty, tz mm; rx, ry, rz rad (RoboComp's Rx Ry Rz)."""

    tx: float = 0.0
    ty: float = 0.0
    tz: float = 0.0
    rx: float = 0.0
    ry: float = 0.0
    rz: float = 0.0

    def matrix(self) -> np.ndarray:
        """4x4 child-to-parent matrix."""
        return pose_matrix(self.tx, self.ty, self.tz, self.rx, self.ry, self.rz)

    def as_dict(self) -> dict[str, float]:
        """{tx, ty, tz (mm), rx, ry, rz (rad)}."""
        return {k: float(getattr(self, k)) for k in POSE_KEYS}

    @classmethod
    def of_matrix(cls, m: np.ndarray) -> NodePose:
        """The pose whose matrix is the rigid 4x4 ``m`` (Rx Ry Rz angles; ry in [-pi/2, pi/2])."""
        rx, ry, rz = euler_xyz(m[:3, :3])
        return cls(tx=float(m[0, 3]), ty=float(m[1, 3]), tz=float(m[2, 3]), rx=rx, ry=ry, rz=rz)


def euler_xyz(r: np.ndarray) -> tuple[float, float, float]:
    """(rx, ry, rz) rad with r = Rx(rx) Ry(ry) Rz(rz) for a 3x3 rotation (ry in [-pi/2, pi/2])."""
    ry = math.asin(max(-1.0, min(1.0, float(r[0, 2]))))
    if abs(r[0, 2]) < 1 - 1e-12:
        return math.atan2(-r[1, 2], r[2, 2]), ry, math.atan2(-r[0, 1], r[0, 0])
    return math.atan2(r[2, 1], r[1, 1]), ry, 0.0  # gimbal lock: rz folded into rx


def yaw_pitch_roll(r: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) rad of a camera's base-frame rotation r = Ry(yaw) Rx(pitch) Rz(roll).

    Yaw is the heading of its optical axis (about Y, towards +X positive), pitch its tilt (positive DOWN,
    as a node's rx), roll about its optical axis. The floor fixes pitch, roll and height; yaw and the
    horizontal position need something else (``icp``). These are not the node's rx, ry, rz: a camera
    yawed by 120 degrees and tilted down has its tilt spread over the node's angles."""
    pitch = math.asin(max(-1.0, min(1.0, float(-r[1, 2]))))
    return math.atan2(r[0, 2], r[2, 2]), pitch, math.atan2(r[1, 0], r[1, 1])


def from_yaw_pitch_roll(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """3x3 Ry(yaw) Rx(pitch) Rz(roll)."""
    return rot_y(yaw) @ rot_x(pitch) @ rot_z(roll)


@dataclass(frozen=True)
class Mount:
    """Camera ``camera`` is edited on transform ``node`` (``inserted``: the panel added it above the camera)."""

    camera: str
    node: str
    inserted: bool = False


def _sensors_below(im: InnerModel, node_id: str) -> list[str]:
    out, todo = [], [node_id]
    while todo:
        n = todo.pop()
        if im.node(n).type in SENSOR_TYPES:
            out.append(n)
        todo.extend(im.children_ids(n))
    return out


def _ancestors(im: InnerModel, node_id: str) -> list[str]:
    out, p = [], im.parent_id(node_id)
    while p is not None:
        out.append(p)
        p = im.parent_id(p)
    return out


def find_mount(im: InnerModel, camera: str, *, base_id: str) -> str | None:
    """The nearest ``<transform>`` ancestor of ``camera`` that holds no other sensor and is not the base
    nor above it; None when there is none."""
    above_base = set(_ancestors(im, base_id)) | {base_id}
    for node_id in _ancestors(im, camera):
        if node_id in above_base:
            return None
        if im.node(node_id).type == "transform" and _sensors_below(im, node_id) == [camera]:
            return node_id
    return None


def prepare_mounts(im: InnerModel, *, base_id: str, cameras: list[str]) -> dict[str, Mount]:
    """Each camera's mount (``find_mount``: moving it moves that camera only); where there is none, an
    identity transform ``<camera>_mount`` is inserted above the camera (``InnerModel.insert_transform``)."""
    out: dict[str, Mount] = {}
    for cam in cameras:
        node = find_mount(im, cam, base_id=base_id)
        if node is not None:
            out[cam] = Mount(cam, node)
            continue
        new_id, k = f"{cam}_mount", 2
        while new_id in im:
            new_id, k = f"{cam}_mount{k}", k + 1
        im.insert_transform(cam, new_id=new_id)
        out[cam] = Mount(cam, new_id, inserted=True)
    return out


def node_pose(im: InnerModel, node_id: str) -> NodePose:
    """The transform node's pose as held by ``im``."""
    n = im.node(node_id)
    return NodePose(**{k: float(n.values.get(k, 0.0)) for k in POSE_KEYS})


def set_node_pose(im: InnerModel, node_id: str, pose: NodePose) -> None:
    """Give the transform node ``pose`` (only the values that differ are updated, so a save rewrites
    nothing else)."""
    now = node_pose(im, node_id).as_dict()
    im.update_transform(node_id, **{k: v for k, v in pose.as_dict().items() if abs(v - now[k]) > 1e-9})


def pose_for(im: InnerModel, mount: Mount, base_from_camera: np.ndarray, *, base_id: str) -> NodePose:
    """The pose of ``mount.node`` that puts its camera at the 4x4 ``base_from_camera`` (everything else
    in the tree as it is): L = (base <- parent)^-1 @ base_from_camera @ (node <- camera)^-1."""
    parent = im.parent_id(mount.node)
    assert parent is not None
    base_from_parent = im.transformation_matrix(base_id, parent)
    node_from_camera = im.transformation_matrix(mount.node, mount.camera)
    local = invert_rigid(base_from_parent) @ np.asarray(base_from_camera, float) @ invert_rigid(node_from_camera)
    return NodePose.of_matrix(local)
