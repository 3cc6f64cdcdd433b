"""Deployments as data: one YAML file names the components of a robot, their ``.conf`` files and
the settings they share -- read by ``rc-deploy up`` and ``rc-launch`` (processes), by the lockstep runner
(one process, simulated clock) and by a component given ``--deployment FILE``. Loading checks it
(``load_deployment``; errors are ``DeploymentError`` naming the file and the key). The format, key by
key: deploy/README.md, "Deployments as data".
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rclaser.interfaces import keys

from .api import Worker
from .component_conf import config_of
from .conf import ConfFile, ConfigError, Entry, load_conf, read_utf8


class DeploymentError(ValueError):
    """A deployment file that cannot be used (names the file and key)."""


@dataclass(frozen=True)
class ComponentEntry:
    """One component of a deployment: its console script, its .conf, its own overrides (or, for a tool,
    its name and arguments, ``conf`` None)."""

    command: str
    conf: Path | None
    overrides: tuple[Entry, ...] = ()
    lockstep: bool = True
    host: str = ""
    requires: tuple[str, ...] = ()
    restart: str = "on-failure"
    name: str = ""
    args: tuple[str, ...] = ()
    optional: bool = False

    @property
    def is_tool(self) -> bool:
        """A tool (rc-calibrate, ...) rather than a component."""
        return self.conf is None


@dataclass(frozen=True)
class Host:
    """A host of a deployment: the router its components connect to, the hosts its router links to."""

    name: str
    router: str
    links: tuple[str, ...] = ()


@dataclass(frozen=True)
class Deployment:
    """A checked deployment file."""

    path: Path
    components: tuple[ComponentEntry, ...]
    router: str = ""
    status_every_s: float = 10.0
    settings: tuple[Entry, ...] = field(default_factory=tuple)
    robot: str = ""
    hosts: tuple[Host, ...] = ()
    secure: Path | None = None

    def host(self, name: str) -> Host:
        """The host ``name`` (DeploymentError naming the hosts if there is none)."""
        for h in self.hosts:
            if h.name == name:
                return h
        raise DeploymentError(f"{self.path}: no host {name!r} (hosts: {', '.join(h.name for h in self.hosts)})")

    def router_of(self, entry: ComponentEntry) -> str:
        """The router endpoint the component connects to ('' for none)."""
        return self.host(entry.host).router if self.hosts else self.router

    def shared_entries(self, entry: ComponentEntry | None = None) -> list[Entry]:
        """The shared settings, the robot's namespace, and with a router the endpoint the component (any
        component, without hosts) connects by; with hosts its session is a client of its host's router."""
        where = f"{self.path} (router)"
        extra = []
        if self.robot:
            extra.append(Entry("Zenoh.Namespace", self.robot, None, origin=f"{self.path} (robot)", shared=True))
        router = self.router_of(entry) if entry is not None or not self.hosts else ""
        if router:  # (a component of a multi-host file started by hand gets its host's router by --set)
            extra.append(Entry("Zenoh.Connect", router, None, origin=where, shared=True))
        if router or self.hosts:
            extra.append(Entry("Zenoh.Scouting", "false", None, origin=where, shared=True))
        if self.hosts:  # every session a client of its host's router: no direct links between hosts
            extra.append(Entry("Zenoh.Mode", "client", None, origin=where, shared=True))
        return [*self.settings, *extra]

    def conf_of(self, entry: ComponentEntry, *, overrides: Iterable[Entry] = ()) -> ConfFile:
        """The .conf of a component with the shared settings, its own overrides, then ``overrides``."""
        conf = load_conf(entry.conf).merged(self.shared_entries(entry), override=False)
        return conf.merged([*entry.overrides, *overrides], override=True)

    def on_host(self, name: str | None) -> tuple[ComponentEntry, ...]:
        """The components of host ``name`` (all of them for a deployment without hosts)."""
        if not self.hosts:
            return self.components
        self.host(name or "")
        return tuple(e for e in self.components if e.host == name)


def conf_text(value: Any) -> str:
    """A YAML value as .conf text (true/false, numbers, comma-separated lists)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return ",".join(conf_text(v) for v in value)
    return str(value)


def _lines(text: str) -> dict[tuple[str, ...], int]:
    """Line (1-based) of each mapping key, by key path, from the YAML's node marks."""
    out: dict[tuple[str, ...], int] = {}

    def walk(node: yaml.Node, path: tuple[str, ...]) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = (*path, str(k.value))
                out[key] = k.start_mark.line + 1
                walk(v, key)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                walk(v, (*path, str(i)))

    root = yaml.compose(text)
    if root is not None:
        walk(root, ())
    return out


def _entries(values: Any, *, where: str, path: Path, lines: dict, prefix: tuple[str, ...],
             shared: bool) -> tuple[Entry, ...]:
    if values is None:
        return ()
    if not isinstance(values, Mapping):
        raise DeploymentError(f"{where}: expected a mapping of .conf keys to values")
    out = []
    for key, value in values.items():
        if not isinstance(key, str) or not key or any(c.isspace() for c in key):
            raise DeploymentError(f"{where}: {key!r} is not a .conf key")
        if isinstance(value, Mapping) or value is None:
            raise DeploymentError(f"{where}.{key}: expected a value (text, number, true/false or a list)")
        out.append(Entry(key, conf_text(value), lines.get((*prefix, key)), origin=str(path), shared=shared))
    return tuple(out)


def load_deployment(path: str | Path) -> Deployment:
    """Read and check a deployment file; DeploymentError naming file and key."""
    path = Path(path).resolve()
    try:
        text, line, problem = read_utf8(path)
        if problem:
            raise DeploymentError(f"{path}:{line}: {problem}")
        doc = yaml.safe_load(text)
        lines = _lines(text)
    except OSError as exc:
        raise DeploymentError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise DeploymentError(f"{path}{':' + str(mark.line + 1) if mark else ''}: malformed YAML: "
                              f"{getattr(exc, 'problem', None) or exc}") from None
    except RecursionError:  # PyYAML composes and constructs nested collections recursively
        raise DeploymentError(f"{path}: malformed YAML: nested too deeply") from None
    if not isinstance(doc, dict):
        raise DeploymentError(f"{path}: expected a mapping at the top")
    known = {"robot", "router", "hosts", "secure", "status_every_s", "settings", "components"}
    unknown = set(doc) - known
    if unknown:
        raise DeploymentError(f"{path}: unknown key(s) {', '.join(sorted(map(str, unknown)))} "
                              f"(known: {', '.join(sorted(known))})")
    hosts = _hosts(doc.get("hosts"), path=path)
    router = doc.get("router") or ""
    if not isinstance(router, str):
        raise DeploymentError(f"{path}: router: expected an endpoint such as tcp/127.0.0.1:7447")
    if router and hosts:
        raise DeploymentError(f"{path}: router: with hosts, each host names its router (hosts.NAME.router)")
    comps = doc.get("components")
    if not isinstance(comps, list) or not comps:
        raise DeploymentError(f"{path}: components: expected a non-empty list")
    out = [_component(item, where=f"{path}: components[{i}]", path=path, lines=lines, index=i,
                      hosts={h.name for h in hosts}) for i, item in enumerate(comps)]
    every = doc.get("status_every_s", 10)
    if isinstance(every, bool) or not isinstance(every, int | float) or every < 0:
        raise DeploymentError(f"{path}: status_every_s: expected a number >= 0")
    robot = doc.get("robot") or ""
    try:
        if robot:
            keys.check_name(str(robot), what="robot name")
    except ValueError as exc:
        raise DeploymentError(f"{path}: robot: {exc}") from None
    secure = None
    if doc.get("secure"):
        secure = (path.parent / str(doc["secure"])).resolve()
    settings = _entries(doc.get("settings"), where=f"{path}: settings", path=path, lines=lines,
                        prefix=("settings",), shared=True)
    return Deployment(path, tuple(out), router, float(every), settings, str(robot), hosts, secure)


RESTART = ("never", "on-failure", "always")


def _hosts(doc: Any, *, path: Path) -> tuple[Host, ...]:
    if doc is None:
        return ()
    if not isinstance(doc, Mapping) or not doc:
        raise DeploymentError(f"{path}: hosts: expected a mapping of host names to {{router: ENDPOINT}}")
    out = []
    for name, item in doc.items():
        where = f"{path}: hosts.{name}"
        if not isinstance(item, Mapping) or not isinstance(item.get("router"), str) or set(item) - {"router", "links"}:
            raise DeploymentError(f"{where}: expected {{router: ENDPOINT[, links: [HOST, ...]]}}")
        links = item.get("links") or []
        if not isinstance(links, list) or any(str(x) not in doc or str(x) == str(name) for x in links):
            raise DeploymentError(f"{where}.links: expected a list of the other hosts ({', '.join(map(str, doc))})")
        out.append(Host(str(name), item["router"], tuple(map(str, links))))
    return tuple(out)


def _component(item: Any, *, where: str, path: Path, lines: dict, index: int, hosts: set[str]) -> ComponentEntry:
    common = {"host", "requires", "restart", "optional"}
    is_tool = isinstance(item, dict) and "tool" in item
    if is_tool:
        if set(item) - {"tool", "name", "args", *common} or not isinstance(item.get("name"), str) \
                or not isinstance(item.get("args", []), list):
            raise DeploymentError(f"{where}: expected {{tool: COMMAND, name: NAME[, args: [ARG, ...]][, host: HOST]"
                                  "[, requires: [NAME, ...]][, restart: never|on-failure|always]}")
        try:
            keys.check_name(item["name"])
        except ValueError as exc:
            raise DeploymentError(f"{where}.name: {exc}") from None
    elif not isinstance(item, dict) or "command" not in item or "conf" not in item \
            or set(item) - {"command", "conf", "set", "lockstep", *common}:
        raise DeploymentError(f"{where}: expected {{command: NAME, conf: FILE[, set: {{KEY: VALUE}}][, lockstep: "
                              "false][, host: HOST][, requires: [NAME, ...]][, restart: never|on-failure|always]} "
                              "or {tool: COMMAND, name: NAME, args: [...]}")
    conf = None
    if not is_tool:
        conf = (path.parent / str(item["conf"])).resolve()
        if not conf.is_file():
            raise DeploymentError(f"{where}.conf: no such file {conf}")
    lockstep = item.get("lockstep", not is_tool)
    if not isinstance(lockstep, bool):
        raise DeploymentError(f"{where}.lockstep: expected true or false")
    host = str(item.get("host") or "")
    if hosts and host not in hosts:
        raise DeploymentError(f"{where}.host: expected one of the hosts ({', '.join(sorted(hosts))})")
    if host and not hosts:
        raise DeploymentError(f"{where}.host: the file names no hosts")
    requires = item.get("requires") or []
    if not isinstance(requires, list) or not all(isinstance(r, str) and r for r in requires):
        raise DeploymentError(f"{where}.requires: expected a list of component names")
    restart = item.get("restart", "on-failure")
    if restart not in RESTART:
        raise DeploymentError(f"{where}.restart: expected one of {', '.join(RESTART)}")
    overrides = _entries(item.get("set"), where=f"{where}.set", path=path, lines=lines,
                         prefix=("components", str(index), "set"), shared=False)
    optional = item.get("optional", False)
    if not isinstance(optional, bool):
        raise DeploymentError(f"{where}.optional: expected true or false")
    if is_tool:
        return ComponentEntry(str(item["tool"]), None, (), False, host, tuple(requires), restart, item["name"],
                              tuple(map(str, item.get("args") or [])), optional)
    return ComponentEntry(str(item["command"]), conf, overrides, lockstep and not optional, host, tuple(requires),
                          restart, optional=optional)


def worker_class(command: str) -> type[Worker]:
    """The Worker class behind a component's console script (its module's ``WORKER``);
    DeploymentError if ``command`` is not a component of this project."""
    eps = [ep for ep in importlib.metadata.entry_points(group="console_scripts", name=command)
           if ep.value.startswith("rclaser.")]
    if not eps:
        raise DeploymentError(f"no such command {command!r} (is the project installed in this environment?)")
    module = importlib.import_module(eps[0].module)
    worker = getattr(module, "WORKER", None)
    if not (isinstance(worker, type) and issubclass(worker, Worker)):
        raise DeploymentError(f"{command!r} is a tool, not a component")
    return worker


def check_deployment(dep: Deployment, *, overrides: Iterable[Entry] = ()) -> list[str]:
    """Check every component of ``dep`` before anything starts: a known command, and its .conf with the
    shared settings and ``overrides`` resolved and cross-checked; DeploymentError naming file and key.
    Returns the components' names on the bus, in the file's order (two of one name are an error, and so is
    a ``requires`` naming no component of the file)."""
    names = []
    for entry in dep.components:
        if entry.is_tool:
            if entry.name in names:
                raise DeploymentError(f"{dep.path}: two components named {entry.name!r}")
            names.append(entry.name)
            continue
        worker = worker_class(entry.command)
        try:
            cfg = config_of(worker, dep.conf_of(entry, overrides=overrides))
        except ConfigError as exc:
            raise DeploymentError(f"{entry.command}: {exc}") from None
        name = cfg["Name"] or worker.NAME
        if name in names:
            raise DeploymentError(f"{dep.path}: two components named {name!r} ({entry.conf}): set Name")
        names.append(name)
    for entry, name in zip(dep.components, names, strict=True):
        for req in entry.requires:
            if req not in names:
                raise DeploymentError(f"{dep.path}: {name} requires {req!r}, no component of the file "
                                      f"({', '.join(names)})")
            if req == name:
                raise DeploymentError(f"{dep.path}: {name} requires itself")
    return names
