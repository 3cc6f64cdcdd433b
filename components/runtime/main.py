"""The command line of every component: ``<component> path/to/file.conf``.

Exit status: 0 after a clean stop (SIGINT, SIGTERM, killYourSelf), 2 for a bad
command line or configuration (before the bus is touched), 1 if Zenoh cannot start.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from collections.abc import Sequence

import zenoh

from ...interfaces import keys
from .component import Runtime, Worker
from .conf import ConfFile, ConfigError, load_conf, resolve
from .session import zenoh_config


def keys_help(worker_cls: type[Worker]) -> str:
    """The ``--help`` listing of every ``.conf`` key of a component."""
    lines = [f"{worker_cls.NAME} .conf keys ('Key = value', '#' comments):"]
    lines += [p.describe() for p in worker_cls.PARAMS]
    for interface, adapter in worker_cls.IMPLEMENTS:
        lines.append(f"  {adapter + '.Endpoints':<28} serves {interface.name} (RoboComp endpoint accepted; "
                     "port ignored over Zenoh)")
    lines.append("runtime keys (every component):")
    lines += [p.describe() for p in worker_cls.all_params()[len(worker_cls.PARAMS):]]
    return "\n".join(lines)


def load_config(worker_cls: type[Worker], path: str):  # noqa: ANN201 - Config
    """Load, check and cross-check a component's ``.conf``; raises ConfigError."""
    return config_of(worker_cls, load_conf(path))


def config_of(worker_cls: type[Worker], conf: ConfFile):  # noqa: ANN201 - Config
    """Resolve, check and cross-check parsed ``.conf`` entries for a component; raises ConfigError."""
    cfg = resolve(conf, worker_cls.all_params(),
                  endpoints=["CommonBehavior.Endpoints", *(f"{a}.Endpoints" for _, a in worker_cls.IMPLEMENTS)])
    if cfg["Name"]:
        try:
            keys.check_name(cfg["Name"])
        except ValueError as exc:
            raise cfg.error("Name", str(exc)) from None
    worker_cls.check(cfg)
    return cfg


def run_component(worker_cls: type[Worker], argv: Sequence[str] | None = None) -> int:
    """Parse the command line, check the ``.conf``, run the component until stopped."""
    parser = argparse.ArgumentParser(
        prog=worker_cls.NAME,
        description=worker_cls.HELP or worker_cls.__doc__,
        epilog=keys_help(worker_cls),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("conf", help="the component's .conf file")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        cfg = load_config(worker_cls, args.conf)
        zc = zenoh_config(cfg)
    except ConfigError as exc:
        print(f"{worker_cls.NAME}: configuration error: {exc}", file=sys.stderr)
        return 2
    try:
        session = zenoh.open(zc)
    except Exception as exc:
        print(f"{worker_cls.NAME}: cannot open the Zenoh session: {exc}", file=sys.stderr)
        return 1
    with session:
        rt = Runtime(worker_cls, cfg, session)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, _frame: (rt.log.info("signal %d: stopping", signum),
                                                       rt.request_stop()))
        rt.run()
    return 0
