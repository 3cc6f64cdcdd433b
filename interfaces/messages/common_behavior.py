"""RoboCompCommonBehavior: what every component answers (period, parameters, state and counters)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..fields import (
    BoolArray,
    Float32,
    Float64Array,
    Int32,
    Int64,
    String,
    StringList,
    UInt64Array,
)
from .registry import message


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TPeriod:
    """getPeriod / setPeriod: compute period, ms."""

    period: Int32 = 0


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TTimeAwake:
    """timeAwake: seconds since the component started."""

    seconds: Int32 = 0


@message("RoboCompCommonBehavior")
@dataclass(kw_only=True)
class TParameterList:
    """RoboComp's ParameterList (dictionary<string, Parameter{editable, value, type}>) as
    parallel columns: names[i] has values[i], types[i], editable[i]."""

    names: StringList = field(default_factory=list)
    values: StringList = field(default_factory=list)
    types: StringList = field(default_factory=list)
    editable: BoolArray = field(default_factory=lambda: np.zeros(0, bool))

    def validate(self) -> None:
        """Raise ValueError unless the four columns have one length."""
        n = {len(self.names), len(self.values), len(self.types), len(self.editable)}
        if len(n) != 1:
            raise ValueError("names/values/types/editable lengths differ")

    def as_dict(self) -> dict[str, str]:
        """name -> value."""
        return dict(zip(self.names, self.values, strict=True))


@message("RoboCompCommonBehavior", version=2)
@dataclass(kw_only=True)
class TComponentState:
    """getState: RoboComp's State (Starting, Running, Stopping) plus the component's counters.

    host: the host it runs on (its ``HostName`` key, else the hostname); pid: its process id; wallNs: its
    host's wall clock when it answered, ns since the Unix epoch (rc-deploy status measures each host's
    clock offset from it and the call's round trip).

    counters[i] named names[i] (e.g. 'received/rgbd1/CameraRGBDSimple/pushDepth',
    'dropped/decode', 'published/Laser/pushLaserData'), counts[i] events since start,
    rates[i] events/s over the last few seconds; gauges[i] is a current value
    gaugeValues[i] (e.g. 'camera/rgbd1/age_ms', 'scan/latency_ms_p99').
    """

    component: String = ""
    state: String = "Starting"
    host: String = ""
    pid: Int32 = 0
    wallNs: Int64 = 0
    uptimeS: Float32 = 0.0
    period: Int32 = 0
    names: StringList = field(default_factory=list)
    counts: UInt64Array = field(default_factory=lambda: np.zeros(0, np.uint64))
    rates: Float64Array = field(default_factory=lambda: np.zeros(0, np.float64))
    gauges: StringList = field(default_factory=list)
    gaugeValues: Float64Array = field(default_factory=lambda: np.zeros(0, np.float64))

    def validate(self) -> None:
        """Raise ValueError unless the counter and gauge columns have one length each."""
        if not (len(self.names) == len(self.counts) == len(self.rates)):
            raise ValueError("names/counts/rates lengths differ")
        if len(self.gauges) != len(self.gaugeValues):
            raise ValueError("gauges/gaugeValues lengths differ")

    def gauge_values(self) -> dict[str, float]:
        """gauge name -> value."""
        return {n: float(v) for n, v in zip(self.gauges, self.gaugeValues, strict=True)}

    def counters(self) -> dict[str, tuple[int, float]]:
        """name -> (count, rate per second)."""
        return {n: (int(c), float(r)) for n, c, r in zip(self.names, self.counts, self.rates, strict=True)}
