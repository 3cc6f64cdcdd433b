"""Simulator worlds (mm, rad; ground plane X right / Z forward, Y up): the model (``model``,
``shapes``, ``geometry``), loading (``loader``: YAML, shipped worlds, ``barn``), the depth
caster (``caster``, ``cast_kernel``) and the top-down picture (``picture``)."""

from .loader import load_world, parse_world, read_world_file, shipped_worlds
from .model import Arena, GoalRules, People, Pose, World, check_world
from .shapes import (
    DEFAULT_FOOTPRINT,
    Box,
    Circle,
    Cylinder,
    Outline,
    Pit,
    Polygon,
    Shape,
    Table,
    Wall,
    WorldError,
    rect_corners,
)

__all__ = ["DEFAULT_FOOTPRINT", "Arena", "Box", "Circle", "Cylinder", "GoalRules", "Outline", "People", "Pit",
           "Polygon", "Pose", "Shape", "Table", "Wall", "World", "WorldError", "check_world", "load_world",
           "parse_world", "read_world_file", "rect_corners", "shipped_worlds"]
