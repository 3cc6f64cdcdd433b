"""Lockstep: a robot's components in one process on a simulated clock, with no network; a run depends
only on its inputs (the world, the seeds, the components), not on CPU speed. ``Lockstep.from_deployment``
builds the robot from the same deployment YAML, ``.conf`` files and InnerModel that ``rc-launch`` starts
as processes. How to use it: components/runtime/README.md, "Lockstep".
"""

from __future__ import annotations

import fnmatch
import time
from collections.abc import Iterable, Mapping
from pathlib import Path

from innermodel import InnerModel, InnerModelError

from .api import Worker
from .component_conf import config_of
from .conf import ConfFile, ConfigError, Entry, parse_conf_text
from .deployment import Deployment, conf_text, load_deployment, worker_class
from .local import LocalBus, LocalRuntime, SimClock


class Lockstep:
    """Components stepped in a fixed order on one simulated clock.

    The same Worker classes as live, each on a ``LocalRuntime`` over one ``LocalBus``. Every tick
    (``tick_ms`` of simulated time) each component whose Period has come runs compute() in the order
    they were added; streams are delivered synchronously as they are published. Simulated time advances
    as fast as the machine allows.
    """

    def __init__(self, *, folder: str | Path, tick_ms: int = 10, use_codec: bool = False) -> None:
        self.folder = Path(folder)
        self.tick_ns = int(tick_ms) * 1_000_000
        self.clock = SimClock()
        self.bus = LocalBus(use_codec=use_codec)
        self.runtimes: list[LocalRuntime] = []
        #: wall seconds spent in each component's compute() (and what it published, delivered in it)
        self.spent_s: dict[str, float] = {}

    def add(self, worker_cls: type[Worker], values: Mapping[str, object], *, name: str | None = None,
            after: str | None = None) -> LocalRuntime:
        """A component configured by ``values`` (.conf keys; paths relative to ``folder``); ConfigError.
        ``after``: the component it runs right after in each tick (default: after all added so far)."""
        name = name or worker_cls.NAME
        text = "\n".join(f"{k} = {conf_text(v)}" for k, v in {"Name": name, **values}.items())
        return self.add_conf(worker_cls, parse_conf_text(text, path=str(self.folder / f"{name}.conf")), after=after)

    def add_conf(self, worker_cls: type[Worker], conf: ConfFile, *, after: str | None = None) -> LocalRuntime:
        """A component configured by a parsed .conf; ConfigError. ``after`` as for ``add`` (KeyError: no such
        component)."""
        cfg = config_of(worker_cls, conf)
        name = cfg["Name"] or worker_cls.NAME
        if any(other.name == name for other in self.runtimes):
            raise ValueError(f"two components named {name!r}")
        at = len(self.runtimes) if after is None else self.runtimes.index(self.runtime(after)) + 1
        rt = LocalRuntime(worker_cls, cfg, self.bus, clock=self.clock)
        self.runtimes.insert(at, rt)
        return rt

    @classmethod
    def from_deployment(cls, path: str | Path, *, folder: str | Path, settings: Mapping[str, object] | None = None,
                        components: Mapping[str, Mapping[str, object]] | None = None,
                        camera_size: tuple[int, int | None] | None = None, exclude: Iterable[str] = (),
                        use_codec: bool = False, tick_ms: int = 10) -> Lockstep:
        """The components of a deployment file that run in lockstep (``lockstep: false`` ones are left
        out), ready to ``start()``.

        settings: shared .conf keys for this run (``World``, ``Seed``: given to every component that
        declares them, over the file's). components: per-component keys, by component name or glob
        (``{"camera-*": {"Period": 100}}``), over everything else. camera_size: (width, height) px of
        every rgbd node (height None: each node's aspect ratio), the focal scaled to keep each field of view (a
        copy of the InnerModel is written to ``folder``). exclude: component names (or globs) left out of this run.
        ConfigError / DeploymentError name the file and the key.
        """
        dep = load_deployment(path)
        ls = cls(folder=folder, use_codec=use_codec, tick_ms=tick_ms)
        ls.folder.mkdir(parents=True, exist_ok=True)
        here = str(ls.folder.resolve())  # relative paths of a run's own settings resolve in its folder
        run_settings = [Entry(k, conf_text(v), None, origin="lockstep settings", shared=True, folder=here)
                        for k, v in (settings or {}).items()]
        for entry in dep.components:
            if not entry.lockstep or entry.is_tool:
                continue
            worker = worker_class(entry.command)
            conf = dep.conf_of(entry)
            conf = conf.merged(run_settings, override=True)
            name = conf.entries["Name"].value if "Name" in conf.entries else worker.NAME
            if any(fnmatch.fnmatchcase(name, pattern) for pattern in exclude):
                continue
            extra = [Entry(k, conf_text(v), None, origin=f"lockstep overrides of {pattern}", folder=here)
                     for pattern, values in (components or {}).items() if fnmatch.fnmatchcase(name, pattern)
                     for k, v in values.items()]
            if camera_size is not None and "InnerModelPath" in conf.entries:
                extra.append(Entry("InnerModelPath", ls._resized_innermodel(dep, conf, camera_size), None,
                                   origin="lockstep camera_size", shared=conf.entries["InnerModelPath"].shared))
            ls.add_conf(worker, conf.merged(extra, override=True))
        return ls

    def _resized_innermodel(self, dep: Deployment, conf: ConfFile, size: tuple[int, int | None]) -> str:
        """A copy of the .conf's InnerModel with every rgbd node at ``size`` (``resized_innermodel``); its path."""
        source = (conf.folder_of("InnerModelPath") / conf.entries["InnerModelPath"].value).resolve()
        try:
            return self.resized_innermodel(source, size)
        except InnerModelError as exc:
            raise ConfigError(str(exc), path=str(dep.path), key="InnerModelPath") from None

    def resized_innermodel(self, source: str | Path, size: tuple[int, int | None]) -> str:
        """A copy of InnerModel ``source`` in the run's folder with every rgbd node at ``size`` (focal scaled to keep
        each field of view; height None: the node's aspect ratio); its path. InnerModelError for a broken file."""
        source = Path(source).resolve()
        target = self.folder / f"{source.stem}-{size[0]}x{size[1] or 'aspect'}.xml"
        if not target.exists():
            im = InnerModel.load(source)
            for node in im.nodes_of_type("rgbd"):
                scale = size[0] / float(node.values["width"])
                height = size[1] or int(round(float(node.values["height"]) * scale))
                im.update_sensor(node.id, width=size[0], height=height, focal=float(node.values["focal"]) * scale)
            im.save(target)
        return str(target)

    def start(self) -> None:
        """Start every component, in order."""
        for rt in self.runtimes:
            rt.start()

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` of simulated time."""
        end = self.clock.t_ns + int(round(seconds * 1e9))
        spent = self.spent_s
        while self.clock.t_ns < end:
            now = self.clock.t_ns
            for rt in self.runtimes:
                t0 = time.perf_counter()
                if rt.compute_due(now):
                    spent[rt.name] = spent.get(rt.name, 0.0) + time.perf_counter() - t0
            self.clock.advance(self.tick_ns)

    def close(self) -> None:
        """Stop every component, in reverse order (commanders before the base)."""
        for rt in reversed(self.runtimes):
            rt.close()

    def runtime(self, name: str) -> LocalRuntime:
        """The component called ``name``."""
        for rt in self.runtimes:
            if rt.name == name:
                return rt
        raise KeyError(f"no component {name!r} (components: {', '.join(rt.name for rt in self.runtimes)})")

    def names(self) -> Iterable[str]:
        """The components' names, in step order."""
        return [rt.name for rt in self.runtimes]
