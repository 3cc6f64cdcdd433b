"""Depth frames for the panel and the automatic steps, from files (as ``laserrgbd-fuse`` takes them) or
rendered from a simulator world (synthetic checks); the live bus is ``live.py``.

A ``CameraFrame`` is one depth image of one rgbd node: raw uint16 (H, W), mm per unit, intrinsics.
"""

from __future__ import annotations

import numpy as np

from innermodel import InnerModel
from rclaser.components.lib.camera import PinholeCamera
from rclaser.components.lib.pose import base_pose_matrix
from rclaser.components.lib.world import World
from rclaser.components.lib.world.caster import DepthCaster, DepthNoise, Scene, to_depth16
from rclaser.tools.offline.laserrgbd_fuse import Frame as CameraFrame
from rclaser.tools.offline.laserrgbd_fuse import FrameError, load_frame

__all__ = ["CameraFrame", "FrameError", "load_frame", "median_frame", "organised_points", "render_frames"]


def organised_points(frame: CameraFrame, *, step: int = 1) -> np.ndarray:
    """(H', W', 3) float64 camera-frame points (mm) of every ``step``-th row and column; NaN without depth."""
    cam = frame.camera
    xu, yv = cam.ray_terms(step)
    d = frame.depth[::step, ::step].astype(np.float64) * frame.depth_factor
    d[d <= 0] = np.nan
    return np.stack([xu[None, :] * d, yv[:, None] * d, d], axis=-1)


def render_frames(im: InnerModel, world: World, *, robot_id: str, pose: tuple[float, float, float],
                  cameras: list[str] | None = None, noise: DepthNoise | None = DepthNoise(),  # noqa: B008 - frozen
                  seed: int = 0) -> dict[str, CameraFrame]:
    """Each rgbd node's depth as the simulator renders it with the robot node ``robot_id`` at ``pose``
    (x, z mm, alpha rad in the world): the frames a camera at the poses of ``im`` would send."""
    scene = Scene(world)
    rng = np.random.default_rng(seed)
    world_from_robot = base_pose_matrix(*pose)
    out: dict[str, CameraFrame] = {}
    for node in im.nodes_of_type("rgbd"):
        if cameras is not None and node.id not in cameras:
            continue
        cam = PinholeCamera.from_focal(width=int(node.width), height=int(node.height), focal=node.focal)
        depth, _ = DepthCaster(cam).cast(scene, world_from_robot @ im.transformation_matrix(robot_id, node.id),
                                          with_ids=False)
        if noise is not None:
            depth = noise.apply(depth, rng)
        out[node.id] = CameraFrame(node.id, to_depth16(depth), 1.0, cam)
    return out


def median_frame(frames: list[CameraFrame]) -> CameraFrame:
    """One frame from several of the same camera: per pixel the median of the frames that have depth
    there (depth noise down by ~sqrt(n)); a pixel without depth in most frames has none."""
    if len(frames) == 1:
        return frames[0]
    first = frames[0]
    for f in frames[1:]:
        if f.depth.shape != first.depth.shape or f.depth_factor != first.depth_factor or f.camera != first.camera:
            raise FrameError(f"frames of {first.node_id} differ in size, depth units or intrinsics")
    stack = np.stack([f.depth for f in frames]).astype(np.float32)
    stack[stack == 0] = np.nan
    valid = np.isfinite(stack).sum(axis=0) * 2 > len(frames)
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            med = np.nanmedian(stack, axis=0)
    depth = np.where(valid, np.rint(np.nan_to_num(med)), 0).astype(np.uint16)
    return CameraFrame(first.node_id, depth, first.depth_factor, first.camera)
