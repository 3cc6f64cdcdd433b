"""Deployments as data: one YAML file names the components of a robot, their ``.conf`` files and
the settings they share -- read by ``rc-launch`` (processes), by the lockstep runner (one
process, simulated clock) and by a component given ``--deployment FILE``.

    router: tcp/127.0.0.1:7447     # optional: rc-launch runs a Zenoh router here; every component
                                   # of the deployment connects to it (scouting off)
    status_every_s: 10             # optional: rc-launch prints each component's counters this often
    settings:                      # optional: .conf keys stated once, for every component that
      World: arena5x5              # declares them (paths relative to this file)
    components:                    # in start order (stopped in reverse order)
      - command: simulator         # a console script of this project
        conf: conf/sim-simulator.conf
        set: {Seed: 1}             # optional: keys for this component only (override its .conf)
        lockstep: false            # optional (default true): leave it out of lockstep runs

A ``.conf`` that sets a shared key to another value is an error naming both places. Errors
are ``DeploymentError`` naming the file and the key.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .api import Worker
from .component_conf import config_of
from .conf import ConfFile, ConfigError, Entry, load_conf, read_utf8


class DeploymentError(ValueError):
    """A deployment file that cannot be used (names the file and key)."""


@dataclass(frozen=True)
class ComponentEntry:
    """One component of a deployment: its console script, its .conf, its own overrides."""

    command: str
    conf: Path
    overrides: tuple[Entry, ...] = ()
    lockstep: bool = True


@dataclass(frozen=True)
class Deployment:
    """A checked deployment file."""

    path: Path
    components: tuple[ComponentEntry, ...]
    router: str = ""
    status_every_s: float = 10.0
    settings: tuple[Entry, ...] = field(default_factory=tuple)

    def shared_entries(self) -> list[Entry]:
        """The shared settings, and with a router the endpoints every component connects by."""
        extra = []
        if self.router:
            extra = [Entry("Zenoh.Connect", self.router, None, origin=f"{self.path} (router)", shared=True),
                     Entry("Zenoh.Scouting", "false", None, origin=f"{self.path} (router)", shared=True)]
        return [*self.settings, *extra]

    def conf_of(self, entry: ComponentEntry, *, overrides: Iterable[Entry] = ()) -> ConfFile:
        """The .conf of a component with the shared settings, its own overrides, then ``overrides``."""
        conf = load_conf(entry.conf).merged(self.shared_entries(), override=False)
        return conf.merged([*entry.overrides, *overrides], override=True)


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
    if not isinstance(doc, dict):
        raise DeploymentError(f"{path}: expected a mapping at the top")
    unknown = set(doc) - {"router", "status_every_s", "settings", "components"}
    if unknown:
        raise DeploymentError(f"{path}: unknown key(s) {', '.join(sorted(map(str, unknown)))} "
                              "(known: router, status_every_s, settings, components)")
    comps = doc.get("components")
    if not isinstance(comps, list) or not comps:
        raise DeploymentError(f"{path}: components: expected a non-empty list")
    out = []
    for i, item in enumerate(comps):
        where = f"{path}: components[{i}]"
        if not isinstance(item, dict) or "command" not in item or "conf" not in item \
                or set(item) - {"command", "conf", "set", "lockstep"}:
            raise DeploymentError(f"{where}: expected {{command: NAME, conf: FILE[, set: {{KEY: VALUE}}]"
                                  "[, lockstep: false]}")
        conf = (path.parent / str(item["conf"])).resolve()
        if not conf.is_file():
            raise DeploymentError(f"{where}.conf: no such file {conf}")
        lockstep = item.get("lockstep", True)
        if not isinstance(lockstep, bool):
            raise DeploymentError(f"{where}.lockstep: expected true or false")
        overrides = _entries(item.get("set"), where=f"{where}.set", path=path, lines=lines,
                             prefix=("components", str(i), "set"), shared=False)
        out.append(ComponentEntry(str(item["command"]), conf, overrides, lockstep))
    every = doc.get("status_every_s", 10)
    if isinstance(every, bool) or not isinstance(every, int | float) or every < 0:
        raise DeploymentError(f"{path}: status_every_s: expected a number >= 0")
    router = doc.get("router") or ""
    if not isinstance(router, str):
        raise DeploymentError(f"{path}: router: expected an endpoint such as tcp/127.0.0.1:7447")
    settings = _entries(doc.get("settings"), where=f"{path}: settings", path=path, lines=lines,
                        prefix=("settings",), shared=True)
    return Deployment(path, tuple(out), router, float(every), settings)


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


def check_deployment(dep: Deployment, *, overrides: Iterable[Entry] = ()) -> None:
    """Check every component of ``dep`` before anything starts: a known command, and its .conf with the
    shared settings and ``overrides`` resolved and cross-checked; DeploymentError naming file and key."""
    for entry in dep.components:
        worker = worker_class(entry.command)
        try:
            config_of(worker, dep.conf_of(entry, overrides=overrides))
        except ConfigError as exc:
            raise DeploymentError(f"{entry.command}: {exc}") from None
