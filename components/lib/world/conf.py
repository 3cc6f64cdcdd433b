"""The ``.conf`` keys naming a world and a robot, shared by the simulator, its simulated sensors and
the viewer: ``World`` (a YAML path, a shipped name, ``barn:N``), ``InnerModelPath``, ``RobotID``; the robot's
footprint comes from its InnerModel body."""

from __future__ import annotations

from innermodel import InnerModel, InnerModelError
from rclaser.components.lib.innermodel_conf import innermodel_of
from rclaser.components.lib.robot_body import robot_body
from rclaser.components.runtime import Config, Param

from .loader import load_world
from .model import World
from .shapes import WorldError

WORLD_PARAMS = (
    Param("World", "str", required=True,
          help="world: a YAML file (relative to the file that sets it), a shipped name (arena5x5, people, "
               "office), barn:N or barn:PATH#N"),
    Param("InnerModelPath", "path", required=True, help="the robot's InnerModel XML"),
    Param("RobotID", "str", "", "the differentialrobot node of the InnerModel (default: the first one)"),
)


def world_of(cfg: Config) -> World:
    """The world a configuration names (a path relative to where ``World`` is set, a shipped name,
    barn:N); ConfigError at the key."""
    spec = cfg["World"]
    local = cfg.conf.folder_of("World") / spec
    try:
        return load_world(local if local.suffix in (".yaml", ".yml") and local.exists() else spec)
    except WorldError as exc:
        raise cfg.error("World", str(exc)) from None


def robot_of(cfg: Config) -> tuple[InnerModel, str]:
    """The InnerModel and its differentialrobot node id; ConfigError if there is none."""
    im = innermodel_of(cfg)
    robots = [n.id for n in im.nodes_of_type("differentialrobot")]
    robot_id = cfg["RobotID"] or (robots[0] if robots else "")
    if robot_id not in robots:
        raise cfg.error("RobotID" if cfg["RobotID"] else "InnerModelPath",
                        f"no differentialrobot node {robot_id!r} in {cfg['InnerModelPath']} (has {robots})")
    return im, robot_id


def footprint_of(cfg: Config) -> tuple[float, float]:
    """The robot's footprint (width along X, depth along Z, mm): its InnerModel body's (``robot_body``: the collide
    planes under its node, the one description of the robot every component reads)."""
    im, robot_id = robot_of(cfg)
    try:
        fp = robot_body(im, robot_id).footprint
    except InnerModelError as exc:
        raise cfg.error("InnerModelPath", str(exc)) from None
    return fp.width, fp.depth
