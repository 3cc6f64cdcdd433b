"""rc-architecture: the picture of the system -- its processes and the messages between them -- drawn from the
deployment files, as a Mermaid flowchart (GitHub and most Markdown viewers draw it), so that it cannot go stale.

    rc-architecture [DEPLOYMENT ...] [--check README]

Each component of a deployment is a box (its name, and its command when that differs); each of its ``.conf``'s
proxy keys (``LaserProxy = laserrgbd``, ``RGBDProxies = camera-*``: every component the glob matches) is an arrow,
labelled by the key without "Proxy", in the direction the data flows: from the component that publishes (a
camera's frames, a laser's scans, a local map, ground truth, a base's odometry) to the one that reads it, and from
the commander to what it commands (a base, a navigator). A tool of the deployment (``tool:``) is linked to the
components its arguments name. A deployment with hosts draws each host as a box round its components. With
``--check``, exit 1 when the README's copy (between ``<!-- architecture:begin -->`` and ``<!-- architecture:end
-->``) differs; ``--write`` replaces it.
"""

from __future__ import annotations

import argparse
import fnmatch
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import Config
from rclaser.components.runtime.deployment import ComponentEntry, Deployment, load_deployment, worker_class

REPO = Path(__file__).resolve().parents[2]
#: the deployments the README draws: the main job, and the paper's robot on two laptops
DEFAULT = (REPO / "deploy" / "sim" / "robot.yaml", REPO / "deploy" / "gualzru" / "robot.yaml")
BEGIN, END = "<!-- architecture:begin -->", "<!-- architecture:end -->"
#: proxy keys through which a component commands the other (the arrow points at what is commanded)
COMMANDS = ("DifferentialRobot", "OmniRobot", "Navigator", "JointMotor")


def _node_id(prefix: str, name: str) -> str:
    return prefix + re.sub(r"[^A-Za-z0-9_]", "_", name)


def configs_of(dep: Deployment) -> list[tuple[ComponentEntry, str, Config | None]]:
    """Every entry of ``dep`` with its component's name and its configuration as the deployment resolves it (None
    for a tool), each read once."""
    out: list[tuple[ComponentEntry, str, Config | None]] = []
    for entry in dep.components:
        if entry.is_tool:
            out.append((entry, entry.name or entry.command, None))
            continue
        worker = worker_class(entry.command)
        cfg = config_of(worker, dep.conf_of(entry))
        out.append((entry, str(cfg["Name"] or worker.NAME), cfg))
    return out


def edges_of(dep: Deployment, configs: list[tuple[ComponentEntry, str, Config | None]] | None = None
             ) -> list[tuple[str, str, str]]:
    """(from, to, label) per proxy key of every component (from ``configs``, by default ``configs_of(dep)``), and
    per component a tool's arguments name; component names, data-flow direction."""
    configs = configs_of(dep) if configs is None else configs
    names = [name for _, name, _ in configs]
    edges: list[tuple[str, str, str]] = []
    for entry, name, cfg in configs:
        if cfg is None:
            edges += [(arg, name, "") for arg in entry.args if arg in names and arg != name]
            continue
        worker = worker_class(entry.command)
        for param in worker.PARAMS:
            if not (param.key.endswith("Proxy") or param.key.endswith("Proxies") or "Proxy{n}" in param.key):
                continue
            found = {param.key.replace("{n}", str(n)): v for n, v in cfg.family(param.key).items()} \
                if param.is_family else {param.key: cfg[param.key]}
            for key, value in found.items():
                targets = value if isinstance(value, list | tuple) else [value] if value else []
                label = re.sub(r"Prox(y|ies)\d*$", "", key)
                for target in targets:
                    for other in fnmatch.filter(names, str(target)):
                        if other == name:
                            continue
                        if label in COMMANDS and "for odometry" in param.help:  # it only reads the base's state
                            edge = (other, name, "odometry")
                        elif label in COMMANDS:
                            edge = (name, other, label)
                        else:
                            edge = (other, name, label)
                        if edge not in edges:
                            edges.append(edge)
    return edges


def mermaid(dep: Deployment, *, title: str) -> str:
    """The deployment as a Mermaid flowchart (left to right), hosts as subgraphs."""
    prefix = re.sub(r"[^A-Za-z0-9]", "", dep.robot or dep.path.stem) + "_"
    lines = ["```mermaid", "---", f"title: {title}", "---", "flowchart LR"]
    boxes: dict[str, list[str]] = {}
    configs = configs_of(dep)
    for entry, name, _ in configs:
        label = name if name == entry.command else f"{name}<br/><i>{entry.command}</i>"
        shape = f'{_node_id(prefix, name)}(["{label}"])' if entry.is_tool else f'{_node_id(prefix, name)}["{label}"]'
        boxes.setdefault(entry.host, []).append(shape + (":::optional" if entry.optional else ""))
    for host, shapes in boxes.items():
        if host:
            router = dep.host(host).router
            lines.append(f'  subgraph {_node_id(prefix, host)}["{host} (router {router})"]')
            lines += [f"    {s}" for s in shapes]
            lines.append("  end")
        else:
            lines += [f"  {s}" for s in shapes]
    for a, b, label in edges_of(dep, configs):
        arrow = f"-->|{label}|" if label else "-.->"
        lines.append(f"  {_node_id(prefix, a)} {arrow} {_node_id(prefix, b)}")
    lines += ["  classDef optional stroke-dasharray: 5 5", "```"]
    return "\n".join(lines)


def render(paths: Sequence[Path]) -> str:
    """The README's section: one flowchart per deployment file, each titled by its path."""
    parts = []
    for path in paths:
        dep = load_deployment(path)
        rel = path.resolve().relative_to(REPO) if path.resolve().is_relative_to(REPO) else path
        parts.append(mermaid(dep, title=f"{rel} (robot {dep.robot or '-'})"))
    return "\n\n".join(parts)


def section_of(text: str) -> str | None:
    """The README's copy between the markers (None: no markers)."""
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    parser = argparse.ArgumentParser(prog="rc-architecture", description=__doc__.split("\n\n")[0])
    parser.add_argument("deployments", nargs="*", type=Path, help="deployment files (default: the main job's "
                        "deploy/sim/robot.yaml and the paper's two-laptop deploy/gualzru/robot.yaml)")
    parser.add_argument("--check", type=Path, metavar="README", help="exit 1 when README's section differs")
    parser.add_argument("--write", type=Path, metavar="README", help="replace README's section with the picture")
    args = parser.parse_args(argv)
    out = render(args.deployments or DEFAULT)
    target = args.check or args.write
    if target is None:
        print(out)
        return 0
    text = target.read_text()
    if section_of(text) is None:
        print(f"rc-architecture: {target} has no {BEGIN} ... {END} section", file=sys.stderr)
        return 2
    if args.write:
        head, rest = text.split(BEGIN, 1)
        target.write_text(head + BEGIN + "\n" + out + "\n" + END + rest.split(END, 1)[1])
        return 0
    if section_of(text) != out:
        print(f"rc-architecture: {target}'s picture is stale: run rc-architecture --write {target}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
