"""rc-deploy: run a robot's deployment on one or several hosts.

``up`` runs a host's router and supervises its components; ``status`` lists every live component of the
robot on the network, with each host's clock offset; ``down`` stops a host's ``up`` from another
terminal; ``run`` runs one component (or tool) of a deployment in this terminal as ``up`` runs it;
``certs`` makes the secure profile's credentials. Exit status: 0 clean, 1 a component failed (or, for
down, nothing was running), 2 a bad file or command line, a router that cannot listen. The manual and
the file format: deploy/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path

from rclaser.components.lib.extras import require_or_exit
from rclaser.components.runtime.deployment import Deployment, DeploymentError, check_deployment, load_deployment
from rclaser.components.runtime.session import SessionError, client_config, open_session

from .netstatus import clock_warnings, network_status, render
from .secure import tool_session_config
from .supervisor import STOP_TIMEOUT_S, Supervisor, command_path, component_argv, state_dir


def _host(dep: Deployment, name: str | None, prog: str) -> str:
    """The host to act for: --host, else the one named like this machine, else the only one."""
    if not dep.hosts:
        if name:
            raise DeploymentError(f"{dep.path}: --host {name}: the file names no hosts")
        return ""
    if name:
        dep.host(name)
        return name
    me = socket.gethostname()
    if any(h.name == me for h in dep.hosts):
        return me
    if len(dep.hosts) == 1:
        return dep.hosts[0].name
    raise DeploymentError(f"{dep.path}: several hosts ({', '.join(h.name for h in dep.hosts)}): "
                          f"say which with {prog} ... --host NAME")


def load(args: argparse.Namespace, path: str) -> Deployment:
    """The deployment file with the command line's --router and --secure overrides."""
    dep = with_routers(load_deployment(path), getattr(args, "router", []))
    if getattr(args, "secure", None):
        dep = replace(dep, secure=Path(args.secure).resolve())
    return dep


def with_routers(dep: Deployment, routers: Sequence[str]) -> Deployment:
    """``dep`` with other router endpoints: ``EP`` (a one-host file) or ``HOST=EP`` (repeatable)."""
    for item in routers:
        name, sep, endpoint = item.partition("=")
        if not sep:
            if dep.hosts:
                raise DeploymentError(f"--router {item}: the file names hosts: give HOST=ENDPOINT")
            dep = replace(dep, router=item)
            continue
        dep.host(name)
        dep = replace(dep, hosts=tuple(replace(h, router=endpoint) if h.name == name else h for h in dep.hosts))
    return dep


def cmd_up(args: argparse.Namespace, prog: str) -> int:
    try:
        dep = load(args, args.file)
        host = _host(dep, args.host, prog)
        for entry in dep.on_host(host or None):
            command_path(entry.command)
        names = check_deployment(dep)
        unknown = [n for n in args.with_ if n not in names or not dep.components[names.index(n)].optional]
        if unknown:
            optional = [n for n, e in zip(names, dep.components, strict=True) if e.optional]
            raise DeploymentError(f"--with {', '.join(unknown)}: not an optional component of {dep.path} "
                                  f"(its optional ones: {', '.join(optional) or 'none'})")
        sup = Supervisor(dep, names, host=host, console=args.console, log_dir=args.log_dir,
                         prefix="[launch]" if prog == "rc-launch" else "[deploy]", with_optional=tuple(args.with_))
    except DeploymentError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    if not sup.children:
        print(f"{prog}: host {host!r} runs no component of {dep.path}", file=sys.stderr)
        return 2
    return sup.run(seconds=args.seconds)


def cmd_status(args: argparse.Namespace, prog: str) -> int:
    robot = args.robot or ""
    try:
        if args.file:
            dep = load(args, args.file)
            robot = robot or dep.robot
            connect = args.connect or [h.router for h in dep.hosts] or ([dep.router] if dep.router else [])
            zc = tool_session_config(replace(dep, robot=robot), connect=connect, user=args.user) if connect else \
                client_config(namespace=robot)
        else:
            zc = client_config(connect=args.connect, scouting=not args.connect, namespace=robot,
                               mode="client" if args.connect else "peer")
        session = open_session(zc)
    except (DeploymentError, SessionError, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    with session:
        time.sleep(args.wait)
        comps, clocks = network_status(session)
    if args.json:
        print(json.dumps({"robot": robot, "components": [asdict(c) for c in comps],
                          "clocks": [asdict(h) for h in clocks], "warnings": clock_warnings(clocks)}, indent=1))
    else:
        print(render(comps, clocks, robot=robot))
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _terminate(pid: int, *, timeout_s: float) -> bool:
    """SIGTERM ``pid`` and wait for it to go; True if it went within ``timeout_s``."""
    os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    return not _alive(pid)


def cmd_down(args: argparse.Namespace, prog: str) -> int:
    try:
        dep = load(args, args.file)
        host = _host(dep, args.host, prog)
    except DeploymentError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    path = state_dir(dep) / f"{host or 'local'}.json"
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        print(f"{prog}: {dep.path} is not running on host {host or 'local'} (no {path})", file=sys.stderr)
        return 1
    pid, comps = int(doc["pid"]), {k: int(v) for k, v in doc.get("components", {}).items()}
    n = max(1, len(comps))
    if _alive(pid):
        print(f"{prog}: stopping the supervisor of {host or 'local'} (pid {pid}) and its {len(comps)} component(s)")
        if _terminate(pid, timeout_s=n * STOP_TIMEOUT_S + 5):
            return 0
        print(f"{prog}: the supervisor did not stop in time: stopping its components directly", file=sys.stderr)
        os.kill(pid, signal.SIGKILL)
    for name, cpid in reversed(list(comps.items())):   # a dead supervisor's components, in reverse order
        if not _alive(cpid):
            continue
        print(f"{prog}: stopping {name} (pid {cpid})")
        if not _terminate(cpid, timeout_s=STOP_TIMEOUT_S):
            os.kill(cpid, signal.SIGKILL)
    path.unlink(missing_ok=True)
    return 0


def cmd_certs(args: argparse.Namespace, prog: str) -> int:
    require_or_exit("rc-deploy certs")  # cryptography, the secure extra
    from .certs import make_credentials, users_of

    try:
        dep = load(args, args.file)
        folder = make_credentials(dep, force=args.force, extra_names=tuple(args.name))
    except DeploymentError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    print(f"{prog}: the secure profile of {dep.robot or dep.path.stem} in {folder}: a CA, a router certificate "
          f"per host, passwords for {', '.join(users_of(dep))}. Copy the folder to every host of the robot (not "
          f"ca.key); people log in as operator (--secure {folder} --user operator).")
    return 0


#: the deployment ``run`` uses unless --deployment or $RC_DEPLOYMENT says otherwise
DEFAULT_DEPLOYMENT = Path(__file__).resolve().parents[2] / "deploy" / "sim" / "robot.yaml"


def cmd_run(args: argparse.Namespace, prog: str) -> int:
    try:
        dep = load(args, args.deployment)
        host = args.host or ""
        names = check_deployment(dep)
    except DeploymentError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    listing = "\n".join(f"  {n:<16} {e.command} {' '.join(e.args) if e.is_tool else e.conf}"
                        + (f"  (host {e.host})" if e.host else "") for n, e in zip(names, dep.components, strict=True))
    if not args.name:
        print(f"components of {dep.path} (deploy/run NAME [CONF] runs one):\n{listing}")
        return 0
    if args.name not in names:
        print(f"{prog}: no component {args.name!r} in {dep.path}; its components:\n{listing}", file=sys.stderr)
        return 2
    entry = dep.components[names.index(args.name)]
    if args.conf:
        if entry.is_tool:
            print(f"{prog}: {args.name} is a tool: it takes no .conf", file=sys.stderr)
            return 2
        entry = replace(entry, conf=Path(args.conf).resolve())
    if entry.host and not host:
        host = entry.host
    argv = component_argv(dep, entry, host=host)
    if args.help:
        print(f"deploy/run {args.name}: runs, from {sys.prefix},\n  {' '.join(argv)}\n"
              f"with the .conf {entry.conf or '(a tool: none)'} of the deployment {dep.path}\n"
              f"(another .conf: deploy/run {args.name} CONF; another deployment: --deployment FILE or "
              f"$RC_DEPLOYMENT).\nThe component's own help follows.\n", flush=True)
        argv = [argv[0], "--help"]
    if entry.is_tool:  # a tool's arguments are relative to the deployment file, as the supervisor runs it
        os.chdir(dep.path.parent)
    os.execv(argv[0], argv)
    return 0  # not reached


def main(argv: Sequence[str] | None = None, *, prog: str = "rc-deploy") -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    up = sub.add_parser("up", help="run and supervise a host's components (Ctrl-C stops them)")
    up.add_argument("file", help="the deployment YAML file")
    up.add_argument("--host", help="which host of the file this is (default: the one named like this machine)")
    up.add_argument("--seconds", type=float, default=None, help="stop after this many seconds")
    up.add_argument("--console", action="store_true", help="the components' output to this terminal, not log files")
    up.add_argument("--log-dir", type=os.path.abspath, default=None,
                    help="where the log files go (default ~/.local/state/rclaser/<robot>/<host>/)")
    up.add_argument("--router", action="append", default=[], help="another router endpoint: EP for a one-host "
                    "file (e.g. tcp/127.0.0.1:7448 when another robot holds 7447), HOST=EP for a host (repeatable)")
    secure_help = "the secure profile's folder instead of the file's secure: (e.g. one made for a test)"
    up.add_argument("--secure", metavar="DIR", help=secure_help)
    up.add_argument("--with", dest="with_", action="append", default=[], metavar="NAME",
                    help="also start this optional component (e.g. --with ros2-bridge; repeatable)")
    st = sub.add_parser("status", help="every live component of the robot on the network, and the hosts' clocks")
    st.add_argument("file", nargs="?", help="a deployment file: its robot name and routers")
    st.add_argument("--robot", help="the robot's name (its Zenoh namespace)")
    st.add_argument("--connect", action="append", default=[], help="a router to connect to (repeatable)")
    st.add_argument("--router", action="append", default=[], help="with FILE: HOST=EP, another host's router")
    st.add_argument("--secure", metavar="DIR", help=secure_help)
    st.add_argument("--user", default="operator", help="the secure profile's login (default operator)")
    st.add_argument("--json", action="store_true", help="print JSON")
    st.add_argument("--wait", type=float, default=0.5, help="seconds to let discovery settle")
    down = sub.add_parser("down", help="stop a host's components (the supervisor started by up)")
    down.add_argument("file", help="the deployment YAML file")
    down.add_argument("--host", help="which host of the file")
    down.add_argument("--secure", metavar="DIR", help=secure_help)
    certs = sub.add_parser("certs", help="make the secure profile's credentials for a new robot")
    certs.add_argument("file", help="the deployment YAML file (its secure: folder)")
    certs.add_argument("--force", action="store_true", help="replace existing credentials")
    certs.add_argument("--secure", metavar="DIR", help="write them here instead of the file's secure: folder")
    certs.add_argument("--router", action="append", default=[], help="HOST=EP: another host's router address "
                       "(its certificate names it)")
    certs.add_argument("--name", action="append", default=[], help="another name or address the routers' "
                       "certificates hold (repeatable)")
    run = sub.add_parser("run", add_help=False,
                         help="run one component of a deployment here, as up runs it (deploy/run)")
    run.add_argument("name", nargs="?", help="its name on the bus (none: list the deployment's components)")
    run.add_argument("conf", nargs="?", help="another .conf instead of the shipped one")
    run.add_argument("--deployment", default=os.environ.get("RC_DEPLOYMENT") or str(DEFAULT_DEPLOYMENT),
                     help="the deployment file (default $RC_DEPLOYMENT, else deploy/sim/robot.yaml)")
    run.add_argument("--host", help="the host it runs as (default: the host the file gives it)")
    run.add_argument("--secure", metavar="DIR", help=secure_help)
    run.add_argument("-h", "--help", action="store_true", help="say what it runs, then the component's help")
    args = parser.parse_args(argv)

    if getattr(args, "log_dir", None):
        args.log_dir = Path(args.log_dir)
    if args.cmd == "run" and args.help and not args.name:
        run.print_help()
        args.help = False
    return {"up": cmd_up, "status": cmd_status, "down": cmd_down, "run": cmd_run,
            "certs": cmd_certs}[args.cmd](args, prog)


if __name__ == "__main__":
    sys.exit(main())
