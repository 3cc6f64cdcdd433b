"""RoboComp InnerModel kinematic tree reader/writer (pure Python + numpy + lxml).

Units mm and rad; frames Y up, Z forward, X right.  See ``innermodel.model``
for how each node type contributes to the kinematic chain.
"""

from .errors import InnerModelError
from .model import InnerModel
from .nodes import (
    CameraNode,
    IMUNode,
    JointNode,
    LaserNode,
    MeshNode,
    Node,
    PlaneNode,
    PrismaticJointNode,
    TransformNode,
)

__all__ = [
    "CameraNode",
    "IMUNode",
    "InnerModel",
    "InnerModelError",
    "JointNode",
    "LaserNode",
    "MeshNode",
    "Node",
    "PlaneNode",
    "PrismaticJointNode",
    "TransformNode",
]
