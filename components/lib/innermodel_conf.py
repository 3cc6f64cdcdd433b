"""The InnerModel a component's ``.conf`` names (``InnerModelPath``) and the sensor node of it a driver is
(``CameraID``, ``LaserID``), loaded and checked alike by every driver: each failure a ``ConfigError`` at the key
(``cfg.error``), with the reader's own message (file, line and what is wrong)."""

from __future__ import annotations

from innermodel import InnerModel, InnerModelError, Node
from rclaser.components.runtime import Config
from rclaser.interfaces import keys


def innermodel_of(cfg: Config) -> InnerModel:
    """The InnerModel at the ``.conf``'s ``InnerModelPath``; ConfigError at that key (the reader wraps every
    failure, an unreadable file included, in its InnerModelError)."""
    try:
        return InnerModel.load(cfg["InnerModelPath"])
    except InnerModelError as exc:
        raise cfg.error("InnerModelPath", str(exc)) from None


def node_id_of(cfg: Config, *, key: str) -> str:
    """``cfg[key]`` as a node id a liveliness token can carry (one key chunk: ``keys.check_name``); ConfigError at
    the key."""
    try:
        return keys.check_name(cfg[key], what=key)
    except ValueError as exc:
        raise cfg.error(key, str(exc)) from None


def sensor_node(cfg: Config, *, key: str, kind: str, im: InnerModel | None = None) -> Node:
    """The node of type ``kind`` (``rgbd``, ``laser``) that ``cfg[key]`` names in ``im`` (default: the
    ``.conf``'s InnerModel, ``innermodel_of``); ConfigError at ``key`` naming the nodes of that type there are."""
    node_id = node_id_of(cfg, key=key)
    im = innermodel_of(cfg) if im is None else im
    nodes = {n.id: n for n in im.nodes_of_type(kind)}
    if node_id not in nodes:
        raise cfg.error(key, f"no {kind} node {node_id!r} in {cfg['InnerModelPath']} "
                        f"({kind} nodes: {', '.join(nodes) or 'none'})")
    return nodes[node_id]
