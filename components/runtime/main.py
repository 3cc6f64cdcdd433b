"""The command line of every component: ``<component> CONF [--deployment FILE] [--set KEY=VALUE ...]``.

``--deployment FILE`` applies a deployment's shared settings (and its router's endpoint) as
``rc-launch`` does; ``--set`` overrides one key of the ``.conf`` (repeatable). Exit status: 0
after a clean stop (SIGINT, SIGTERM, killYourSelf), 2 for a bad command line or
configuration (before the bus is touched) or a Zenoh session that cannot open.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from collections.abc import Sequence

from .api import Worker
from .component_conf import config_of, keys_help
from .conf import ConfFile, ConfigError, Entry, load_conf
from .deployment import DeploymentError, load_deployment
from .session import SessionError, open_session, zenoh_config
from .zenoh_runtime import ZenohRuntime


def parse_set(items: Sequence[str]) -> list[Entry]:
    """``KEY=VALUE`` arguments as override entries; ConfigError for one without '='."""
    out = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE", path="command line")
        out.append(Entry(key.strip(), value.strip(), None, origin="command line"))
    return out


def component_conf(conf_path: str, *, deployment: str | None = None, overrides: Sequence[str] = ()) -> ConfFile:
    """The .conf, with a deployment's shared settings and the ``--set`` overrides; ConfigError."""
    conf = load_conf(conf_path)
    if deployment:
        try:
            dep = load_deployment(deployment)
        except DeploymentError as exc:
            raise ConfigError(str(exc), path=deployment) from None
        conf = conf.merged(dep.shared_entries(), override=False)
    return conf.merged(parse_set(overrides), override=True)


def run_component(worker_cls: type[Worker], argv: Sequence[str] | None = None) -> int:
    """Parse the command line, check the ``.conf``, run the component until stopped."""
    parser = argparse.ArgumentParser(
        prog=worker_cls.NAME,
        description=worker_cls.HELP or worker_cls.__doc__,
        epilog=keys_help(worker_cls),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("conf", help="the component's .conf file")
    parser.add_argument("--deployment", metavar="FILE", help="a deployment YAML whose shared settings apply")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one .conf key (repeatable)")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        cfg = config_of(worker_cls, component_conf(args.conf, deployment=args.deployment, overrides=args.overrides))
        zc = zenoh_config(cfg)
    except ConfigError as exc:
        print(f"{worker_cls.NAME}: configuration error: {exc}", file=sys.stderr)
        return 2
    if cfg["Zenoh.Mode"] == "client" and cfg["Zenoh.Connect"]:
        logging.getLogger(cfg["Name"] or worker_cls.NAME).info(
            "connecting to the router at %s (waiting for it if it is not up yet)", ", ".join(cfg["Zenoh.Connect"]))
    try:
        session = open_session(zc)
    except SessionError as exc:
        print(f"{worker_cls.NAME}: {exc}", file=sys.stderr)
        return 2
    with session:
        rt = ZenohRuntime(worker_cls, cfg, session)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, _frame: (rt.log.info("signal %d: stopping", signum),
                                                       rt.request_stop()))
        rt.run()
    return rt.exit_status
