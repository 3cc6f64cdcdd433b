"""The navigator's core: a target, one algorithm, the safety rule and the speed ramps, against any
``Robot`` (the bus, lockstep, or a fake in a test). Pure: the time is the robot's clock.

Frames and units: the target and poses in the odometry frame (the base's corrected pose: a
localiser's correction moves it), mm, rad, s; speeds mm/s and rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rclaser.components.lib.footprint import Footprint
from rclaser.components.lib.pose import Pose, to_base, to_parent, wrap
from rclaser.components.lib.robot import LocalMapSnapshot, Robot

from .decision import Algorithm, Decision, Observation
from .geometry import FreeSpace, ScanView
from .mapfree import MapView, PoseHistory, check_horizon_ms, pose_in_map
from .monitor import MonitorParams, monitor
from .moving import GO, Yield, YieldParams, predict_yield
from .planner import Plan, PlanParams, plan
from .recovery import Recovery, RecoveryParams
from .safety import SafetyLimits, govern, ramp, turn_clear

#: NavState.state values
IDLE, EXECUTING, BLOCKED, REACHED, FAILED, STOPPED = "IDLE", "EXECUTING", "BLOCKED", "REACHED", "FAILED", "STOPPED"
#: doRotation: aligned within this, rad
ALIGNED_RAD = 0.1
#: a turn in place refused both ways is tried as an arc at this advance, mm/s (the safety rule still decides)
CREEP_ADV = 120.0
#: a refused arc: the fractions of its rotation tried instead, in order (straighter towards the same side)
ARC_FALLBACK = (0.6, 0.3, 0.0)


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


@dataclass(frozen=True, kw_only=True)
class Status:
    """What a step did: state, the commanded speeds, the decision (None when it did not decide), the
    speed the safety rule allowed, the distance to the target, the elapsed time, why."""

    state: str
    adv: float
    rot: float
    decision: Decision | None
    allowed_adv: float
    distance: float
    elapsed_s: float
    reason: str


class Navigator:
    """Targets, the algorithm, the safety rule and the ramps."""

    def __init__(self, algorithm: Algorithm, params: NavParams = NavParams()) -> None:
        self.algorithm, self.p = algorithm, params
        self.state = IDLE
        self.target: tuple[float, float] | None = None
        self.target_heading: float | None = None
        self.started_s = 0.0
        self.adv = self.rot = 0.0
        self.last_s: float | None = None
        self.max_adv, self.max_rot = params.max_adv, params.max_rot
        self.counts: dict[str, int] = {}
        self.history = PoseHistory()
        self.recovery = Recovery(params.recovery)
        self._turn_sign = 0.0  #: the way a turn towards a direction behind was taken (0: none)
        self.plan: Plan | None = None  #: the last path over the local map (map frame)
        self._planned = (-math.inf, None)  # (when, for which target)
        self.free_source = "none"  #: what the safety rule read last cycle: "map", "scan" or "none"
        self._in_map: tuple[LocalMapSnapshot, Pose] | None = None  #: the last map and the robot's pose in it
        self.last = Status(state=IDLE, adv=0.0, rot=0.0, decision=None, allowed_adv=0.0, distance=0.0, elapsed_s=0.0,
                           reason="idle")
        self._stopped = True

    # ------------------------------------------------------------------ the interface's verbs
    def go(self, x: float, z: float, *, now_s: float, heading: float | None = None, keep_state: bool = False) -> None:
        """A new target (x, z mm, odometry frame; heading rad to turn to when reached, or None).
        ValueError for non-finite numbers. keep_state: changeTarget (the algorithm keeps its memory)."""
        if not all(math.isfinite(v) for v in (x, z, 0.0 if heading is None else heading)):
            raise ValueError(f"target ({x}, {z}, {heading}) is not finite")
        self.target, self.target_heading = (float(x), float(z)), heading
        self.started_s, self.state = now_s, EXECUTING
        if not keep_state:
            self.algorithm.reset()
        self.recovery.reset()

    def abandon(self) -> None:
        """stop(): no target; the next step stops the base."""
        self.target, self.state = None, STOPPED
        self._stopped = False

    def set_max_speed(self, adv: float, rot: float) -> None:
        """Speed limits from now on (mm/s, rad/s); 0 restores the .conf's; never above the .conf's."""
        if not (math.isfinite(adv) and math.isfinite(rot)) or adv < 0 or rot < 0:
            raise ValueError(f"max speed ({adv}, {rot}) must be finite and >= 0")
        self.max_adv = min(adv, self.p.max_adv) if adv > 0 else self.p.max_adv
        self.max_rot = min(rot, self.p.max_rot) if rot > 0 else self.p.max_rot

    def _count(self, what: str) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1

    # ------------------------------------------------------------------ one cycle
    def step(self, robot: Robot) -> Status:
        """One cycle against ``robot``; the status (also kept as ``last``).

        With no target it keeps the base stopped; with no scan newer than MaxScanAge (the ``Robot``
        gives none) or no odometry it stops the base; a target not reached within the timeout fails;
        within GoalTolerance (the paper's d_g) it is reached (and with doRotation the robot then turns in
        place to the target's heading, when turning is allowed). Otherwise the algorithm decides
        (``decision.Algorithm``), the safety rule (``safety.govern``) caps the command, the command is
        ramped (it never speeds up faster than the accelerations), and the capped, ramped command is
        checked again and sent. A cut deeper than the deceleration allows is an emergency brake
        (counted).
        """
        now = robot.now_s()
        dt = self.p.period_s if self.last_s is None else min(max(now - self.last_s, 0.0), 1.0)
        self.last_s = now
        state, scan = robot.state(), robot.scan()
        distance = math.nan
        if self.target is not None and state is not None:
            distance = math.hypot(self.target[0] - state.pose[0], self.target[1] - state.pose[1])
        elapsed = now - self.started_s if self.target is not None else 0.0
        if self.target is None:
            return self._halt(robot, self.state, "no-target", distance, elapsed)
        if self.p.timeout_s > 0 and elapsed > self.p.timeout_s:
            self.target, self.state = None, FAILED
            self._count("failed")
            return self._halt(robot, FAILED, "timeout", distance, elapsed)
        if scan is None or state is None:
            self._count("no-scan" if scan is None else "no-odometry")
            return self._halt(robot, EXECUTING, "no-scan" if scan is None else "no-odometry", distance, elapsed)
        try:
            view = ScanView.of(scan, unknown_free=self.p.unknown_free)
        except ValueError:
            self._count("bad-scan")
            return self._halt(robot, EXECUTING, "bad-scan", distance, elapsed)
        fp = self.p.footprint
        limits = SafetyLimits(safety_distance=self.p.safety_distance,
                              deceleration=min(self.p.deceleration, self.p.base_deceleration),
                              rot_deceleration=min(self.p.rot_acceleration, self.p.base_rot_deceleration),
                              latency_s=max(0.0, now - scan.t_s) + self.p.period_s + self.p.transport_s,
                              horizon=self.p.horizon)
        self.history.add(state.t_s, state.pose)
        free = self._free_space(robot, view, state.pose, now=now, limits=limits)
        verdicts: dict[float, bool] = {}

        def turn_ok(rot: float) -> bool:  # the rule's verdict on a turn in place, computed once when asked
            if rot not in verdicts:
                verdicts[rot] = turn_clear(free, fp, rot=rot, limits=limits)
            return verdicts[rot]

        if distance <= self.p.goal_tolerance:
            can_rotate = turn_ok(self.max_rot) or turn_ok(-self.max_rot)
            return self._arrive(robot, state.pose[2], can_rotate, distance, elapsed, dt, free, limits)
        aim = self._carrot(state.pose, now=now)
        obs = Observation(t_s=now, pose=state.pose, adv=self.adv, rot=self.rot, view=view, target=aim,
                          footprint=fp, max_adv=self.max_adv, max_rot=self.max_rot, turn_ok=turn_ok)
        decision = self._other_way(self.algorithm.decide(obs), obs)
        need = math.atan2(*to_base(state.pose, *self.target))  # where the goal lies (what a look would bring into view)
        rec = self.recovery.act(pose=state.pose, t_s=now, view=view, free=free, footprint=fp, limits=limits, need=need,
                                turn_ok=turn_ok)
        if rec is not None:  # stood still too long: look, back up, or BLOCKED (recovery.py)
            r_adv, r_rot, why = rec
            self._count(why)
            guard = monitor(view, fp, r_adv, r_rot, params=self.p.monitor_params)
            self.state = EXECUTING
            return self._send(robot, EXECUTING, guard.adv, guard.rot, decision, 0.0, distance, elapsed,
                              f"collision-monitor-{guard.zone}" if guard.zone else why)
        want_adv, want_rot = min(decision.adv, self.max_adv), max(-self.max_rot, min(self.max_rot, decision.rot))
        yielded = self._yield(want_adv, want_rot, now=now)
        if yielded.scale == 0.0:  # a mover is predicted to cross the path soon: stop and let it pass
            self._count("yields")
            self.state = EXECUTING
            return self._send(robot, EXECUTING, 0.0, 0.0, decision, 0.0, distance, elapsed, "yield-to-moving")
        if yielded.scale < 1.0:
            self._count("slowed-for-moving")
            want_adv, want_rot = want_adv * yielded.scale, want_rot * yielded.scale
        allowed = govern(free, fp, want_adv, want_rot, limits=limits)
        if want_adv >= 1.0 and want_rot != 0.0 and allowed.adv < 0.5 * want_adv:
            # the wanted arc is refused (its corner would sweep into something): the straighter arcs towards the same
            # side, the first the rule lets through at half the wanted speed, else the one it lets go fastest
            fell_back = False
            for f in ARC_FALLBACK:
                other = govern(free, fp, want_adv, want_rot * f, limits=limits)
                if other.adv > allowed.adv:
                    allowed, fell_back = other, True
                if allowed.adv >= 0.5 * want_adv:
                    break
            if fell_back:
                self._count("arc-fallbacks")
        adv = ramp(self.adv, allowed.adv, dt=dt, accel=self.p.acceleration, decel=self.p.deceleration)
        rot = ramp(self.rot, allowed.rot, dt=dt, accel=self.p.rot_acceleration, decel=self.p.rot_acceleration)
        if allowed.adv < adv - 1e-6:  # the rule needs a harder brake than the ramp: brake (the base limits it)
            adv = allowed.adv
            self._count("emergency-brakes")
        if allowed.rotation_refused:
            rot = 0.0
        final = govern(free, fp, adv, rot, limits=limits)  # the ramped arc, checked again
        if final.limited:
            self._count("limited")
        guard = monitor(view, fp, final.adv, final.rot, params=self.p.monitor_params)
        reason = decision.reason
        if guard.zone:
            self._count(f"monitor-{guard.zone}s")
            reason = f"collision-monitor-{guard.zone}"
        st = EXECUTING
        if self.recovery.mode == "blocked" and guard.adv == 0.0 and guard.rot == 0.0:
            st, reason = BLOCKED, "blocked"  # a recovery found nothing to do, and the algorithm still cannot move
            self._count("blocked")
        self.state = st
        return self._send(robot, st, guard.adv, guard.rot, decision, allowed.adv, distance, elapsed, reason)

    def _free_space(self, robot: Robot, view: ScanView, pose: tuple[float, float, float], *, now: float,
                    limits: SafetyLimits) -> FreeSpace:
        """What the safety rule reads this cycle: the robot's local map (placed by its own raw pose, its columns
        free for as long as the check needs, the scan's obstacles over it) when it has a fresh one, else the
        scan's beams."""
        snap = robot.local_map() if self.p.use_map else None
        if snap is None:
            self.free_source, self._in_map = "scan", None
            return view
        then = self.history.at(snap.t_s) or pose
        reachable = min(self.max_adv, abs(self.adv) + self.p.acceleration * self.p.period_s)  # by the next cycle
        until = check_horizon_ms(snap, now_s=now, latency_s=limits.latency_s, max_adv=reachable,
                                 deceleration=limits.deceleration)
        self.free_source = "map"
        self._in_map = (snap, pose_in_map(snap, then=then, now=pose))
        return MapView(snap, pose=self._in_map[1], until_ms=until, unknown_free=self.p.unknown_free,
                       obstacles=view.obstacle_points())

    def _carrot(self, pose: Pose, *, now: float) -> tuple[float, float]:
        """What the algorithm steers to (steering frame): the carrot of a path over the local map to the target
        (replanned every ``every_s`` and for a new target), else the target itself."""
        assert self.target is not None
        pp = self.p.planner
        if pp is None or self._in_map is None:
            self.plan = None
            return self.target
        snap, in_map = self._in_map
        if now - self._planned[0] >= pp.every_s or self._planned[1] != self.target or self.plan is None:
            tx, tz = to_base(pose, self.target[0], self.target[1])  # the target in the base frame, then the map's
            mx, mz = to_parent(in_map, float(tx), float(tz))
            self.plan = plan(snap, start=(in_map[0], in_map[1]), target=(float(mx), float(mz)), params=pp)
            self._planned = (now, self.target)
            self._count("plans")
        if self.plan is None:
            return self.target
        if self.plan.to_target and self.plan.carrot == tuple(self.plan.path[-1]):
            return self.target  # the carrot is the target itself
        bx, bz = to_base(in_map, *self.plan.carrot)
        ox, oz = to_parent(pose, float(bx), float(bz))
        return float(ox), float(oz)

    def _yield(self, adv: float, rot: float, *, now: float) -> Yield:
        """The prediction's verdict on the wanted command among the local map's movers (none without a map)."""
        if not self.p.yield_to_moving or self._in_map is None:
            return GO
        snap, pose = self._in_map
        return predict_yield(snap.movers, pose=pose, adv=adv, rot=rot, footprint=self.p.footprint,
                             age_s=max(0.0, now - snap.t_s), params=self.p.yield_params)

    def _other_way(self, d: Decision, obs: Observation) -> Decision:
        """A turn in place the safety rule forbids on its side but allows on the other, towards a direction
        behind the robot (or a spin with none): made the other way round; refused both ways, made as a tight
        forward arc (CREEP_ADV). Once a way is taken it is kept while the
        direction stays behind and that way stays allowed (else the robot would swing back and forth as the
        direction passes behind it)."""
        if d.adv >= 1.0 or d.rot == 0.0:
            self._turn_sign = 0.0
            return d
        right, left = obs.can_turn_right, obs.can_turn_left
        if not (right or left):  # no turn in place either way: turn while creeping forward, if the rule allows it
            return Decision(adv=min(CREEP_ADV, obs.max_adv), rot=math.copysign(obs.max_rot, d.rot),
                            direction=d.direction, subgoal=d.subgoal, reason=f"{d.reason}/arc")
        if d.direction is not None and abs(d.direction) < math.pi / 2:
            self._turn_sign = 0.0
            return d
        allowed = {1.0: right, -1.0: left}
        sign = math.copysign(1.0, d.rot)
        if self._turn_sign and self._turn_sign != sign and allowed[self._turn_sign]:
            return Decision(adv=d.adv, rot=-d.rot, direction=d.direction, subgoal=d.subgoal,
                            reason=f"{d.reason}/other-way")
        if not allowed[sign] and allowed[-sign]:
            self._turn_sign = -sign
            return Decision(adv=d.adv, rot=-d.rot, direction=d.direction, subgoal=d.subgoal,
                            reason=f"{d.reason}/other-way")
        self._turn_sign = sign
        return d

    def _arrive(self, robot: Robot, heading: float, can_rotate: bool, distance: float, elapsed: float,
                dt: float, view: FreeSpace, limits: SafetyLimits) -> Status:
        if self.target_heading is not None:
            err = wrap(self.target_heading - heading)
            if abs(err) > ALIGNED_RAD and can_rotate:
                rot = ramp(self.rot, math.copysign(min(self.max_rot, 1.5 * abs(err)), err), dt=dt,
                           accel=self.p.rot_acceleration, decel=self.p.rot_acceleration)
                if not turn_clear(view, self.p.footprint, rot=rot, limits=limits):
                    rot = 0.0
                return self._send(robot, EXECUTING, 0.0, rot, None, 0.0, distance, elapsed, "aligning")
        self.target, self.state = None, REACHED
        self._count("reached")
        return self._halt(robot, REACHED, "reached", distance, elapsed)

    def _send(self, robot: Robot, state: str, adv: float, rot: float, decision: Decision | None, allowed: float,
              distance: float, elapsed: float, reason: str) -> Status:
        if robot.change_speeds(adv, rot):
            self.adv, self.rot = adv, rot
            self._stopped = adv == 0 and rot == 0
        else:
            self._count("base-unavailable")
        self.last = Status(state=state, adv=self.adv, rot=self.rot, decision=decision, allowed_adv=allowed,
                           distance=distance, elapsed_s=elapsed, reason=reason)
        return self.last

    def _halt(self, robot: Robot, state: str, reason: str, distance: float, elapsed: float) -> Status:
        """Stop the base (once; again each cycle while it does not answer)."""
        if not self._stopped:
            self._stopped = robot.stop()
            if self._stopped:
                self.adv = self.rot = 0.0
        self.last = Status(state=state, adv=self.adv, rot=self.rot, decision=None, allowed_adv=0.0, distance=distance,
                           elapsed_s=elapsed, reason=reason)
        return self.last
