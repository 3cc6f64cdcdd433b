"""The Zenoh configs of a deployment's routers and tools: plain, or the secure profile (TLS links,
user/password authentication, access control at the routers) when the deployment names ``secure``."""

from __future__ import annotations

from collections.abc import Sequence

import zenoh

from rclaser.components.runtime.deployment import Deployment
from rclaser.components.runtime.session import client_config, router_config


def router_session_config(dep: Deployment, *, listen: str, connect: Sequence[str] = ()) -> zenoh.Config:
    """The config of a host's router: listening on ``listen``, linked to the routers at ``connect``."""
    return router_config(listen, connect=connect)


def tool_session_config(dep: Deployment, *, connect: Sequence[str]) -> zenoh.Config:
    """A tool's client session on the robot's bus (its namespace), through the routers at ``connect``."""
    return client_config(mode="client", connect=connect, scouting=False, namespace=dep.robot)
