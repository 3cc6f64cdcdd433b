"""The navigator's parameter object (``NavParams``), built by the worker from the ``.conf`` keys it declares once
(``worker.PARAMS``: key, default, range, help), as nav2's declare_or_get_parameter."""

from __future__ import annotations

from dataclasses import dataclass, field

from rclaser.components.lib.footprint import Footprint

from .monitor import MonitorParams
from .moving import YieldParams
from .planner import PlanParams
from .recovery import RecoveryParams


@dataclass(frozen=True, kw_only=True)
class NavParams:
    """The navigator's limits. footprint; safety_distance mm; max_adv mm/s, max_rot rad/s;
    acceleration, deceleration mm/s^2 and rot_acceleration rad/s^2 (it never commands more);
    base_deceleration mm/s^2, base_rot_deceleration rad/s^2 (the base's own: the safety rule takes the
    weaker); goal_tolerance mm; timeout_s (0: none); period_s (the execution period); transport_s (bus
    latency counted by the safety rule); horizon mm (the longest arc it checks); yield_to_moving: slow or
    stop where a mover the local map saw is predicted to cross the robot's path (``moving.py``), with
    yield_params; use_map: the safety rule reads the robot's local map when it has a fresh one (else the
    scan's beams); unknown_free: unknown space beyond the body counts as free (``UnknownSpace = free``;
    obstacles still count); monitor_params: the collision monitor's zones (``monitor.py``: the last word
    on every command, by the current hits only); recovery: what it does when it stood still too long
    (``recovery.py``: look, back up, BLOCKED); planner: the path over the local map whose carrot the algorithm
    steers to (``planner.py``; None: the algorithm steers to the target itself)."""

    footprint: Footprint = field(default_factory=Footprint)
    safety_distance: float = 100.0
    max_adv: float = 500.0
    max_rot: float = 0.8
    acceleration: float = 500.0
    deceleration: float = 700.0
    rot_acceleration: float = 2.0
    base_deceleration: float = 800.0
    base_rot_deceleration: float = 3.0
    goal_tolerance: float = 300.0
    timeout_s: float = 120.0
    period_s: float = 0.1
    transport_s: float = 0.05
    horizon: float = 2500.0
    yield_to_moving: bool = True
    yield_params: YieldParams = field(default_factory=YieldParams)
    use_map: bool = True
    unknown_free: bool = False
    monitor_params: MonitorParams = field(default_factory=MonitorParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    planner: PlanParams | None = field(default_factory=PlanParams)
