"""A component's configuration: its ``.conf`` (with a deployment's shared settings and the
command line's overrides) resolved against the component's declared keys and cross-checked."""

from __future__ import annotations

import copy
import dataclasses

from rclaser.interfaces import keys

from .api import Worker
from .conf import ConfFile, Config, ConfigError, Param, load_conf, resolve
from .zenoh_keys import ZENOH_PARAMS


def conf_params(worker_cls: type[Worker]) -> tuple[Param, ...]:
    """Every key a component's ``.conf`` may hold: the worker's, the runtime's (``Worker.all_params``) and the live
    transport's (``zenoh_keys``: every ``.conf`` is a live component's; in process its Zenoh keys go unused)."""
    return (*worker_cls.all_params(), *ZENOH_PARAMS)


def keys_help(worker_cls: type[Worker]) -> str:
    """The ``--help`` listing of every ``.conf`` key of a component."""
    lines = [f"{worker_cls.NAME} .conf keys ('Key = value', '#' comments):"]
    lines += [p.describe() for p in worker_cls.PARAMS]
    for interface, adapter in worker_cls.IMPLEMENTS:
        lines.append(f"  {adapter + '.Endpoints':<28} serves {interface.name} (RoboComp endpoint accepted; "
                     "port ignored over Zenoh)")
    lines.append("runtime keys (every component):")
    lines += [p.describe() for p in worker_cls.all_params()[len(worker_cls.PARAMS):]]
    lines.append("Zenoh keys (every component, live):")
    lines += [p.describe() for p in ZENOH_PARAMS]
    return "\n".join(lines)


def config_of(worker_cls: type[Worker], conf: ConfFile) -> Config:
    """Resolve, check and cross-check parsed ``.conf`` entries for a component; raises ConfigError. A key of
    the worker's ``ALIASES`` (alias -> key, e.g. RoboComp's ``DifferentialRobot.Device``) counts as its key;
    both given is an error."""
    aliases: dict[str, str] = getattr(worker_cls, "ALIASES", {})
    if aliases and any(a in conf.entries for a in aliases):
        entries = dict(conf.entries)
        for alias, key in aliases.items():
            if alias in entries:
                if key in entries:
                    raise ConfigError(f"{key} is given twice: as {key} and as {alias}", path=conf.path,
                                      line=entries[alias].line, key=alias)
                entries[key] = dataclasses.replace(entries.pop(alias), key=key)
        conf = copy.copy(conf)
        conf.entries = entries
    cfg = resolve(conf, conf_params(worker_cls),
                  endpoints=["CommonBehavior.Endpoints", *(f"{a}.Endpoints" for _, a in worker_cls.IMPLEMENTS)])
    if cfg["Name"]:
        try:
            keys.check_name(cfg["Name"])
        except ValueError as exc:
            raise cfg.error("Name", str(exc)) from None
    worker_cls.check(cfg)
    return cfg


def load_config(worker_cls: type[Worker], path: str) -> Config:
    """Load, check and cross-check a component's ``.conf`` file; raises ConfigError."""
    return config_of(worker_cls, load_conf(path))
