"""CommonBehavior, served by every component: period, uptime, parameters, state, shutdown. Each transport
(``local.py``, ``zenoh_runtime.py``) gives ``CommonBehaviorServant`` to the ``Runtime`` it builds; the contract
(``api.py``) serves it without importing it."""

from __future__ import annotations

import os
import socket
import threading
import time
from typing import Any

import numpy as np

from rclaser.interfaces import messages as m

from .api import Runtime
from .component_conf import conf_params, config_of
from .conf import ConfigError, convert, load_conf


class CommonBehaviorServant:
    """RoboComp's CommonBehavior for one Runtime."""

    def __init__(self, rt: Runtime) -> None:
        self.rt = rt

    def getPeriod(self) -> m.TPeriod:
        """The compute period, ms."""
        return m.TPeriod(period=int(self.rt.cfg["Period"]))

    def setPeriod(self, request: m.TPeriod) -> None:
        """Change the compute period, ms (>= 0)."""
        if request.period < 0:
            raise ValueError(f"period must be >= 0 ms, got {request.period}")
        self._apply({"Period": int(request.period)})

    def timeAwake(self) -> m.TTimeAwake:
        """Seconds since start."""
        return m.TTimeAwake(seconds=int(self.rt.clock.monotonic() - self.rt.started_at))

    def getParameterList(self) -> m.TParameterList:
        """Every declared key with its current value, kind and editability."""
        params = conf_params(type(self.rt.worker))
        values = self.rt.cfg.values
        out = m.TParameterList()
        for p in params:
            if p.is_family:
                for n, v in self.rt.cfg.family(p.key).items():
                    out.names.append(p.key.replace("{n}", str(n)))
                    out.values.append(_text(v))
                    out.types.append(p.kind)
            else:
                out.names.append(p.key)
                out.values.append(_text(values.get(p.key)))
                out.types.append(p.kind)
        editable = {p.key for p in params if p.editable}
        out.editable = np.array([n in editable for n in out.names], bool)
        return out

    def setParameterList(self, request: m.TParameterList) -> None:
        """Set editable parameters (values as text, checked like the .conf)."""
        cfg = self.rt.cfg
        changed = {}
        for name, raw in zip(request.names, request.values, strict=True):
            try:
                param = cfg.param(name)
            except KeyError:
                raise ValueError(f"unknown parameter {name}") from None
            if not param.editable:
                raise ValueError(f"parameter {name} is not editable at run time; restart the component")
            changed[name] = convert(param, raw, conf=cfg.conf, line=None, key=name)
        self._apply(changed)

    def reloadConfig(self) -> None:
        """Re-read the .conf; editable keys that changed are applied, others need a restart. The worker's
        ``on_reload(changed)`` is called even when no key changed, to re-read what else it loaded from files
        (laserrgbd: its InnerModel). Refused (ValueError) with nothing changed when the .conf or what the
        worker re-reads is broken."""
        cfg = self.rt.cfg
        try:  # the file again, with what came from elsewhere as at start: shared settings, --set overrides
            kept = list(cfg.conf.entries.values())
            conf = load_conf(cfg.conf.path).merged([e for e in kept if e.shared], override=False)
            conf = conf.merged([e for e in kept if e.origin and not e.shared], override=True)
            fresh = config_of(type(self.rt.worker), conf)
        except ConfigError as exc:
            raise ValueError(f"reloadConfig refused, nothing changed: {exc}") from None
        changed = {k: v for k, v in fresh.values.items() if cfg.values.get(k) != v}
        fixed = [k for k in changed if not cfg.param(k).editable]
        if fixed or fresh.families != cfg.families:
            raise ValueError(f"changed keys need a restart: {', '.join(fixed) or 'numbered families'}")
        self._apply(changed, reload=True)

    def getState(self) -> m.TComponentState:
        """State and every counter with its rate."""
        snap = self.rt.stats.snapshot()
        self.rt.worker.update_gauges()
        gauges = self.rt.stats.gauges()
        return m.TComponentState(
            gauges=list(gauges), gaugeValues=np.array(list(gauges.values()), np.float64),
            component=self.rt.name,
            state=self.rt.state,
            host=self.rt.cfg["HostName"] or socket.gethostname(),
            pid=os.getpid(),
            wallNs=time.time_ns(),
            uptimeS=self.rt.clock.monotonic() - self.rt.started_at,
            period=int(self.rt.cfg["Period"]),
            names=[s[0] for s in snap],
            counts=np.array([s[1] for s in snap], np.uint64),
            rates=np.array([s[2] for s in snap], np.float64),
        )

    def killYourSelf(self) -> None:
        """Stop the component cleanly (after this reply)."""
        self.rt.log.info("killYourSelf received: stopping")
        threading.Timer(0.2, self.rt.request_stop).start()  # let the reply leave first

    def _apply(self, changed: dict[str, Any], *, reload: bool = False) -> None:
        """Validate-then-apply: the new values are set, then the worker is told (``on_parameters``; on a
        reload ``on_reload``); a worker that raises refuses them (having changed nothing itself), the old
        values are put back and the error goes to the caller."""
        worker = self.rt.worker
        if not changed and not reload:
            return
        values = self.rt.cfg.values
        missing = object()
        before = {k: values.get(k, missing) for k in changed}
        values.update(changed)
        try:
            (worker.on_reload if reload else worker.on_parameters)(changed)
        except Exception:  # refused: the error goes to the caller (and the transport logs it)
            for k, v in before.items():
                if v is missing:
                    values.pop(k, None)
                else:
                    values[k] = v
            raise
        if changed:
            self.rt.log.info("parameters changed: %s", ", ".join(f"{k}={v}" for k, v in changed.items()))


def _text(value: Any) -> str:
    if isinstance(value, list):
        return ",".join(map(str, value))
    return "" if value is None else str(value)
