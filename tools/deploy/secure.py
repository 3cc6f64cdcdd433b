"""The Zenoh configs of a deployment's routers, components and tools: plain, or the **secure profile** when
the deployment names a ``secure`` folder (made by ``rc-deploy certs``, see certs.py): links TLS only, each
router's certificate signed by the robot's own CA; every session logs in (a host's components as the
host, its router's links as ``<host>-link``, people as ``operator``); access control at every router
(``access_control``). Who may do what, and what is not covered: deploy/README.md, the secure profile.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import zenoh

from rclaser.components.runtime.deployment import Deployment, DeploymentError
from rclaser.components.runtime.session import build_config, client_config, router_config
from rclaser.interfaces import keys
from rclaser.interfaces.idsl import (
    COMMON_BEHAVIOR,
    DIFFERENTIAL_ROBOT,
    EMERGENCY_STOP,
    ESTOP_COMPONENT,
    INTERFACES,
    Interface,
    Method,
)

#: the commands whose component makes its host a commander of the base
COMMANDERS = ("navigator", "wander", "ros2-bridge")
_ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
                 "declare_liveliness_subscriber", "liveliness_query"]


def _prefix(dep: Deployment) -> str:
    return f"{dep.robot}/{keys.PREFIX}" if dep.robot else keys.PREFIX


def host_names(dep: Deployment) -> list[str]:
    """The hosts of a deployment ('local' for a one-host file)."""
    return [h.name for h in dep.hosts] or ["local"]


def commander_hosts(dep: Deployment) -> list[str]:
    """The hosts that run a commander of the base."""
    return sorted({e.host or "local" for e in dep.components if e.command in COMMANDERS})


def access_control(dep: Deployment) -> dict[str, Any]:
    """The routers' access_control section: default deny, then who may do what as deploy/README.md's table
    of the secure profile says, computed from the deployment and the interfaces. Queries are allowed by
    exact key (allow-lists, no deny rules: a wildcard query cannot slip past a deny), and enforced on the
    caller's ingress, before the queryable runs."""
    rc = _prefix(dep)
    every = [f"{rc}/**"]

    def methods(pred: Callable[[Interface, Method], bool]) -> list[str]:
        return sorted({f"{rc}/*/{i.name}/{mt.name}" for i in INTERFACES.values() for mt in i.methods if pred(i, mt)})

    reads = methods(lambda i, mt: mt.name.startswith("get") or i is EMERGENCY_STOP)
    base = methods(lambda i, mt: i is DIFFERENTIAL_ROBOT and not mt.name.startswith("get"))
    internal = methods(lambda i, mt: not mt.name.startswith("get") and i not in (DIFFERENTIAL_ROBOT, COMMON_BEHAVIOR,
                                                                                  EMERGENCY_STOP))
    streams = sorted({f"{rc}/*/{i.name}/{s}" for i in INTERFACES.values() for s, _ in i.streams})
    estop = [f"{rc}/{ESTOP_COMPONENT}/{EMERGENCY_STOP.name}/pushEmergencyStop"]
    hosts = host_names(dep)
    users = [*hosts, *(f"{h}-link" for h in hosts), "operator"]
    rules = [
        {"id": "common", "permission": "allow", "flows": ["ingress", "egress"], "key_exprs": every,
         "messages": ["declare_subscriber", "declare_queryable", "reply", "liveliness_token",
                      "declare_liveliness_subscriber", "liveliness_query"]},
        {"id": "deliver", "permission": "allow", "flows": ["egress"], "messages": ["put", "delete", "query"],
         "key_exprs": every},
        {"id": "read", "permission": "allow", "flows": ["ingress"], "messages": ["query"], "key_exprs": reads},
        {"id": "estop", "permission": "allow", "flows": ["ingress"], "messages": ["put"], "key_exprs": estop},
        {"id": "publish", "permission": "allow", "flows": ["ingress"], "messages": ["put", "delete"],
         "key_exprs": streams},
        {"id": "internal", "permission": "allow", "flows": ["ingress"], "messages": ["query"], "key_exprs": internal},
        {"id": "base", "permission": "allow", "flows": ["ingress"], "messages": ["query"], "key_exprs": base},
        {"id": "all", "permission": "allow", "flows": ["ingress", "egress"], "messages": _ALL_MESSAGES,
         "key_exprs": every},
    ]
    # CommonBehavior's commands (setParameterList, killYourSelf, reloadConfig, setPeriod) are in no allow-list
    # but the operator's "all"
    subjects = [
        {"id": "everyone", "usernames": users},
        {"id": "hosts", "usernames": hosts},
        {"id": "commanders", "usernames": [*commander_hosts(dep), "operator"]},
        {"id": "trusted", "usernames": ["operator", *(f"{h}-link" for h in hosts)]},
    ]
    domains = ros_domains(dep)
    if domains:  # ROS 2 nodes (user ros) and the bridge's hosts on the ROS keys (rmw_zenoh's, outside rc/)
        bridges = sorted({e.host or "local" for e in dep.components if e.command == "ros2-bridge"})
        rules.append({"id": "ros", "permission": "allow", "flows": ["ingress", "egress"], "messages": _ALL_MESSAGES,
                      "key_exprs": [*(f"{d}/**" for d in domains), "@ros2_lv/**"]})
        subjects.append({"id": "ros", "usernames": sorted({*bridges, "ros", "operator",
                                                           *(f"{h}-link" for h in hosts)})})
        subjects[0]["usernames"].append("ros")
    ids = router_ids(dep)
    if ids:  # the far side of a link this router opened carries no user name: its router id names it
        subjects.append({"id": "routers", "zids": sorted(ids.values())})
    policies = [
        {"id": "everyone", "rules": ["common", "deliver", "read", "estop"], "subjects": ["everyone"]},
        {"id": "hosts", "rules": ["publish", "internal"], "subjects": ["hosts"]},
        {"id": "commanders", "rules": ["base"], "subjects": ["commanders"]},
        {"id": "trusted", "rules": ["all"], "subjects": ["trusted", *(["routers"] if ids else [])]},
        *([{"id": "ros", "rules": ["ros"], "subjects": ["ros", *(["routers"] if ids else [])]}] if domains else []),
    ]
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def ros_domains(dep: Deployment) -> list[int]:
    """The ROS domain ids of the deployment's ros2-bridge components (their DomainId)."""
    from rclaser.components.runtime.component_conf import config_of
    from rclaser.components.runtime.deployment import worker_class

    return sorted({config_of(worker_class(e.command), dep.conf_of(e))["DomainId"] for e in dep.components
                   if e.command == "ros2-bridge"})


def _folder(dep: Deployment) -> Path:
    folder = dep.secure
    if folder is None or not (folder / "credentials.txt").is_file():
        raise DeploymentError(f"{dep.path}: the secure profile's folder {folder} holds no credentials: make them "
                              f"with rc-deploy certs {dep.path} (and copy the folder to every host)")
    return folder


def router_ids(dep: Deployment) -> dict[str, str]:
    """Each host's router id (``ids.json`` of the secure folder; {} without one)."""
    if dep.secure is None or not (dep.secure / "ids.json").is_file():
        return {}
    return json.loads((dep.secure / "ids.json").read_text())


def password(folder: Path, user: str) -> str:
    """``user``'s password from the secure folder; DeploymentError if it has none."""
    path = folder / "passwords" / user
    try:
        return path.read_text().strip()
    except OSError:
        raise DeploymentError(f"no password for {user!r} in {folder}/passwords (rc-deploy certs makes them)") from None


def login_settings(folder: Path, user: str) -> dict[str, Any]:
    """A secure session's TLS trust and login, as Zenoh config settings."""
    return {"transport/link/tls/root_ca_certificate": str(folder / "ca.pem"),
            "transport/auth/usrpwd/user": user, "transport/auth/usrpwd/password": password(folder, user),
            "scouting/gossip/enabled": False}


def router_session_config(dep: Deployment, *, listen: str, connect: Sequence[str] = (),
                          host: str = "") -> zenoh.Config:
    """The config of a host's router: listening on ``listen``, linked to the routers at ``connect``; with
    the secure profile, TLS only, the logins and the access control."""
    zc = router_config(listen, connect=connect)
    if dep.secure is None:
        return zc
    folder, name = _folder(dep), host or "local"
    settings = {
        **login_settings(folder, f"{name}-link"),
        "transport/link/protocols": ["tls"],
        "transport/link/tls/listen_certificate": str(folder / f"router-{name}.pem"),
        "transport/link/tls/listen_private_key": str(folder / f"router-{name}.key"),
        "transport/auth/usrpwd/dictionary_file": str(folder / "credentials.txt"),
        "adminspace/enabled": False,
        "access_control": access_control(dep),
    }
    ids = router_ids(dep)
    if name in ids:
        settings["id"] = ids[name]
    return build_config(settings, base=zc, where=str(folder))


def tool_session_config(dep: Deployment, *, connect: Sequence[str], user: str = "operator") -> zenoh.Config:
    """A tool's client session on the robot's bus (its namespace), through the routers at ``connect``; with the
    secure profile, logged in as ``user``."""
    zc = client_config(mode="client", connect=connect, scouting=False, namespace=dep.robot)
    if dep.secure is None:
        return zc
    return build_config(login_settings(_folder(dep), user), base=zc, where=str(dep.secure))


def component_zenoh_file(dep: Deployment, *, host: str, folder: Path) -> Path | None:
    """With the secure profile, a JSON5 file (0600, in ``folder``) of the TLS trust and login of ``host``'s
    components (their ``Zenoh.Config``); None without it."""
    if dep.secure is None:
        return None
    name = host or "local"
    settings = login_settings(_folder(dep), name)
    doc: dict[str, Any] = {}
    for path, value in settings.items():
        node = doc
        *parents, last = path.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    target = folder / f"{name}-zenoh.json5"
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=1)
    return target
