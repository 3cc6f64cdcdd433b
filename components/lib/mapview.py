"""The local map drawn for people: its columns as an RGBA image (free teal, occupied magenta, holes violet, unknown
clear; what is free but will be invaded within a second olive), and where that image lies in a world. Pure; the
viewers (sim-viewer's 3D scene, rc-calibrate's panel) place it.

Frames and units: ``TLocalMap``'s (the raw odometry frame, mm, rows along Z); a world frame with the same axes.
"""

from __future__ import annotations

import numpy as np

from rclaser.components.lib.pose import base_pose_matrix
from rclaser.interfaces import messages as m
from rclaser.interfaces.messages.localmap import FREE, HOLE, OCCUPIED

RGBA = tuple[int, int, int, int]
#: column colours (RGBA): free, free but invaded within FADING_MS, occupied, hole; unknown is transparent
FREE_RGBA: RGBA = (40, 150, 150, 110)  # teal, translucent
FADING_RGBA: RGBA = (150, 150, 60, 100)  # olive, translucent
OCCUPIED_RGBA: RGBA = (200, 40, 120, 230)  # magenta: not the scan's red hits
HOLE_RGBA: RGBA = (60, 20, 90, 230)  # dark violet
#: a free column invaded sooner than this (ms) is drawn as fading
FADING_MS = 1000


def local_map_rgba(msg: m.TLocalMap) -> np.ndarray:
    """(height, width, 4) uint8 RGBA, row jz = the map's row along Z, column ix along X (as the message)."""
    state = np.asarray(msg.state, np.uint8).reshape(msg.height, msg.width)
    free_for = np.asarray(msg.freeFor, np.uint16).reshape(msg.height, msg.width)
    out = np.zeros((msg.height, msg.width, 4), np.uint8)
    out[state == FREE] = FREE_RGBA
    out[(state == FREE) & (free_for < FADING_MS)] = FADING_RGBA
    out[state == OCCUPIED] = OCCUPIED_RGBA
    out[state == HOLE] = HOLE_RGBA
    return out


def world_from_odometry(msg: m.TLocalMap, robot_in_world: tuple[float, float, float]) -> np.ndarray:
    """4x4: the map's odometry frame in a world where the robot stands at ``robot_in_world`` (x, z mm, alpha rad) --
    the ground truth, or a localiser's corrected pose -- at the map's stamp."""
    world_from_robot = base_pose_matrix(*robot_in_world)
    odom_from_robot = base_pose_matrix(float(msg.robotX), float(msg.robotZ), float(msg.robotAlpha))
    return world_from_robot @ np.linalg.inv(odom_from_robot)


def map_centre(msg: m.TLocalMap) -> np.ndarray:
    """(3,) the map's centre on the floor, odometry frame, mm."""
    res = float(msg.resolution)
    return np.array([msg.originX + msg.width * res / 2, 0.0, msg.originZ + msg.height * res / 2])
