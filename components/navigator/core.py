"""The navigator's functional core: a target, one algorithm, the path over the local map, the safety rule, the
collision monitor and the speed ramps. ``Navigator.cycle(inputs) -> (command, record)`` in named stages (sense,
arrive, decide, yield, govern, ramp: ``record.Stage``); the shell sends the command and says whether the base took
it (``applied``), and publishes the record. ``step(robot)`` does all three against any ``Robot`` (the bus, lockstep,
a fake in a test). Pure: the time is the inputs'.

Frames and units: the target and poses in the odometry frame (the base's corrected pose: a
localiser's correction moves it), mm, rad, s; speeds mm/s and rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rclaser.components.lib.pose import Pose, to_base, to_parent, wrap
from rclaser.components.lib.robot import LocalMapSnapshot, Robot
from rclaser.interfaces.messages import NavStateName

from .blocked import what_blocks
from .decision import Algorithm, Decision, Observation
from .geometry import FreeSpace, ScanView
from .mapfree import MapView, PoseHistory, check_horizon_ms, pose_in_map
from .monitor import monitor
from .moving import GO, Yield, predict_yield
from .params import NavParams
from .planner import Plan, plan
from .record import NOTHING, STOP, Command, Inputs, NavRecord, Stage
from .recovery import Recovery
from .safety import Allowed, SafetyLimits, govern, ramp, turn_clear
from .steering import arc_fallback, other_way

__all__ = ["BLOCKED", "EXECUTING", "FAILED", "IDLE", "REACHED", "STOPPED", "Navigator", "NavParams", "NavRecord"]

IDLE, EXECUTING, BLOCKED, REACHED, FAILED, STOPPED = (NavStateName.IDLE, NavStateName.EXECUTING, NavStateName.BLOCKED,
                                                      NavStateName.REACHED, NavStateName.FAILED, NavStateName.STOPPED)
#: doRotation: aligned within this, rad
ALIGNED_RAD = 0.1
#: the safety rule's verdict on a turn in place at rot rad/s
TurnOk = Callable[[float], bool]


@dataclass(frozen=True)
class _Sensed:
    """The sense stage's result: the scan's view, the free space the rule reads, the rule's limits, the distance
    (mm) and elapsed time (s) of the target."""

    view: ScanView
    free: FreeSpace
    limits: SafetyLimits
    distance: float
    elapsed: float


def _arc_adv(allowed: Allowed) -> float:
    """The advance the rule allows on an arc, 0 when it refused the arc's rotation."""
    return 0.0 if allowed.rotation_refused else allowed.adv


class Navigator:
    """Targets, the algorithm, the path over the local map, the safety rule, the monitor and the ramps."""

    def __init__(self, algorithm: Algorithm, params: NavParams | None = None) -> None:
        params = params if params is not None else NavParams()
        self.algorithm, self.p = algorithm, params
        self.state = IDLE
        self.target: tuple[float, float] | None = None
        self.target_heading: float | None = None
        self.started_s = 0.0
        self.adv = self.rot = 0.0  #: what the base was last told (and took)
        self.last_s: float | None = None
        self.max_adv, self.max_rot = params.max_adv, params.max_rot
        self.counts: dict[str, int] = {}
        self.history = PoseHistory()
        self.recovery = Recovery(params.recovery)
        self._turn_sign = 0.0  #: the way a turn towards a direction behind was taken (0: none)
        self.plan: Plan | None = None  #: the last path over the local map (map frame)
        self._planned: tuple[float, tuple[float, float] | None] = (-math.inf, None)  # (when, for which target)
        self.free_source = "none"  #: what the safety rule read last cycle: "map", "scan" or "none"
        self._in_map: tuple[LocalMapSnapshot, Pose] | None = None  #: the last map and the robot's pose in it
        self.last = NavRecord(state=IDLE, adv=0.0, rot=0.0, decision=None, allowed_adv=0.0, distance=0.0,
                              elapsed_s=0.0, reason="idle")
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

    # ------------------------------------------------------------------ the shell's side
    def step(self, robot: Robot) -> NavRecord:
        """One cycle against ``robot``: its inputs, ``cycle``, the command sent, ``applied``; the record."""
        inputs = Inputs(now_s=robot.now_s(), state=robot.state(), scan=robot.scan(), local_map=robot.local_map())
        command, record = self.cycle(inputs)
        if command.kind == "speeds":
            self.applied(command, robot.change_speeds(command.adv, command.rot))
        elif command.kind == "stop":
            self.applied(command, robot.stop())
        return record

    def applied(self, command: Command, ok: bool) -> None:
        """The base took ``command`` (ok) or did not answer (counted; a stop is asked again next cycle)."""
        if not ok:
            self._count("base-unavailable")
            return
        self.adv, self.rot = (command.adv, command.rot) if command.kind == "speeds" else (0.0, 0.0)
        self._stopped = self.adv == 0 and self.rot == 0

    # ------------------------------------------------------------------ one cycle, by stages
    def cycle(self, inputs: Inputs) -> tuple[Command, NavRecord]:
        """One cycle: what to ask of the base and the record (also kept as ``last``).

        **sense**: with no target the base is kept stopped; with no scan newer than MaxScanAge or no odometry it is
        stopped; a target not reached within the timeout fails; free space is the local map's (else the beams').
        **arrive**: within GoalTolerance (the paper's d_g) the target is reached (with doRotation the robot first
        turns in place to its heading, when turning is allowed). **decide**: the path's carrot, the algorithm
        (``decision.Algorithm``), the way round a refused turn; standing still too long, a recovery. **yield**:
        the prediction among the movers stops or slows it. **govern**: the safety rule caps the command (a refused
        arc falls back to straighter ones). **ramp**: never faster than the accelerations (a cut deeper than the
        deceleration is an emergency brake, counted); the ramped arc is checked again; the collision monitor has
        the last word.
        """
        now = inputs.now_s
        dt = self.p.period_s if self.last_s is None else min(max(now - self.last_s, 0.0), 1.0)
        self.last_s = now
        sensed = self._sense(inputs)
        if isinstance(sensed, tuple):
            return sensed
        state = inputs.state
        assert state is not None and self.target is not None
        verdicts: dict[float, bool] = {}

        def turn_ok(rot: float) -> bool:  # the rule's verdict on a turn in place, computed once when asked
            if rot not in verdicts:
                verdicts[rot] = turn_clear(sensed.free, self.p.footprint, rot=rot, limits=sensed.limits)
            return verdicts[rot]

        if sensed.distance <= self.p.goal_tolerance:
            return self._arrive(state.pose[2], turn_ok, sensed, dt)
        return self._drive(inputs, sensed, turn_ok, dt)

    def _sense(self, inputs: Inputs) -> _Sensed | tuple[Command, NavRecord]:
        """The sense stage: the target's distance and age, the fresh inputs, the scan's view, the free space."""
        now, state, scan = inputs.now_s, inputs.state, inputs.scan
        distance = math.nan
        if self.target is not None and state is not None:
            distance = math.hypot(self.target[0] - state.pose[0], self.target[1] - state.pose[1])
        elapsed = now - self.started_s if self.target is not None else 0.0
        if self.target is None:
            return self._halt(self.state, "no-target", distance, elapsed)
        if self.p.timeout_s > 0 and elapsed > self.p.timeout_s:
            self.target, self.state = None, FAILED
            self._count("failed")
            return self._halt(FAILED, "timeout", distance, elapsed)
        if scan is None or state is None:
            self._count("no-scan" if scan is None else "no-odometry")
            return self._halt(EXECUTING, "no-scan" if scan is None else "no-odometry", distance, elapsed)
        try:
            view = ScanView.of(scan, unknown_free=self.p.unknown_free)
        except ValueError:
            self._count("bad-scan")
            return self._halt(EXECUTING, "bad-scan", distance, elapsed)
        limits = SafetyLimits(safety_distance=self.p.safety_distance,
                              deceleration=min(self.p.deceleration, self.p.base_deceleration),
                              rot_deceleration=min(self.p.rot_acceleration, self.p.base_rot_deceleration),
                              latency_s=max(0.0, now - scan.t_s) + self.p.period_s + self.p.transport_s,
                              horizon=self.p.horizon)
        self.history.add(state.t_s, state.pose)
        free = self._free_space(inputs.local_map, view, state.pose, now=now, limits=limits)
        return _Sensed(view=view, free=free, limits=limits, distance=distance, elapsed=elapsed)

    def _drive(self, inputs: Inputs, s: _Sensed, turn_ok: TurnOk, dt: float) -> tuple[Command, NavRecord]:
        """The decide, yield, govern and ramp stages."""
        now, state = inputs.now_s, inputs.state
        assert state is not None and self.target is not None
        fp = self.p.footprint
        # decide
        aim = self._carrot(state.pose, now=now)
        carrot = None if aim == self.target else aim
        obs = Observation(t_s=now, pose=state.pose, adv=self.adv, rot=self.rot, view=s.view, target=aim,
                          footprint=fp, max_adv=self.max_adv, max_rot=self.max_rot, turn_ok=turn_ok)
        decision, self._turn_sign = other_way(self.algorithm.decide(obs), obs, kept=self._turn_sign)
        need = math.atan2(*to_base(state.pose, *self.target))  # where the goal lies (what a look would bring into view)
        rec = self.recovery.act(pose=state.pose, t_s=now, view=s.view, free=s.free, footprint=fp, limits=s.limits,
                                need=need, turn_ok=turn_ok,
                                arc_ok=lambda a, r: _arc_adv(govern(s.free, fp, a, r, limits=s.limits)))
        if rec is not None:  # stood still too long: look or back up (recovery.py)
            r_adv, r_rot, why = rec
            self._count(why)
            guard = monitor(s.view, fp, r_adv, r_rot, params=self.p.monitor_params)
            return self._send(EXECUTING, guard.adv, guard.rot, decision, 0.0, s, Stage.DECIDE,
                              f"collision-monitor-{guard.zone}" if guard.zone else why, carrot)
        # yield
        want_adv, want_rot = min(decision.adv, self.max_adv), max(-self.max_rot, min(self.max_rot, decision.rot))
        yielded = self._yield(want_adv, want_rot, now=now)
        if yielded.scale == 0.0:  # a mover is predicted to cross the path soon: stop and let it pass
            self._count("yields")
            return self._send(EXECUTING, 0.0, 0.0, decision, 0.0, s, Stage.YIELD, "yield-to-moving", carrot)
        if yielded.scale < 1.0:
            self._count("slowed-for-moving")
            want_adv, want_rot = want_adv * yielded.scale, want_rot * yielded.scale
        # govern
        allowed, fell_back = arc_fallback(s.free, fp, want_adv, want_rot, limits=s.limits)
        if fell_back:
            self._count("arc-fallbacks")
        # ramp
        adv = ramp(self.adv, allowed.adv, dt=dt, accel=self.p.acceleration, decel=self.p.deceleration)
        rot = ramp(self.rot, allowed.rot, dt=dt, accel=self.p.rot_acceleration, decel=self.p.rot_acceleration)
        if allowed.adv < adv - 1e-6:  # the rule needs a harder brake than the ramp: brake (the base limits it)
            adv = allowed.adv
            self._count("emergency-brakes")
        if allowed.rotation_refused:
            rot = 0.0
        final = govern(s.free, fp, adv, rot, limits=s.limits)  # the ramped arc, checked again
        if final.limited:
            self._count("limited")
        guard = monitor(s.view, fp, final.adv, final.rot, params=self.p.monitor_params)
        reason, stage = decision.reason, Stage.RAMP
        if guard.zone:
            self._count(f"monitor-{guard.zone}s")
            reason, stage = f"collision-monitor-{guard.zone}", Stage.GOVERN
        st, detail = EXECUTING, ""
        if self.recovery.mode == "blocked" and guard.adv == 0.0 and guard.rot == 0.0:
            st, reason = BLOCKED, "blocked"  # a recovery found nothing to do, and the algorithm still cannot move
            self._count("blocked")
            detail = what_blocks(s.free, fp, margin=s.limits.safety_distance, obstacles=s.view.obstacle_points())
        return self._send(st, guard.adv, guard.rot, decision, allowed.adv, s, stage, reason, carrot, detail)

    # ------------------------------------------------------------------ the stages' helpers
    def _free_space(self, snap: LocalMapSnapshot | None, view: ScanView, pose: Pose, *, now: float,
                    limits: SafetyLimits) -> FreeSpace:
        """What the safety rule reads this cycle: the robot's local map (placed by its own raw pose, its columns
        free for as long as the check needs, the scan's obstacles over it) when it has a fresh one, else the
        scan's beams."""
        if snap is None or not self.p.use_map:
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

    def _arrive(self, heading: float, turn_ok: TurnOk, s: _Sensed, dt: float) -> tuple[Command, NavRecord]:
        """The arrive stage: align to the target's heading (when asked and turning is allowed), else reached."""
        if self.target_heading is not None:
            err = wrap(self.target_heading - heading)
            if abs(err) > ALIGNED_RAD and (turn_ok(self.max_rot) or turn_ok(-self.max_rot)):
                rot = ramp(self.rot, math.copysign(min(self.max_rot, 1.5 * abs(err)), err), dt=dt,
                           accel=self.p.rot_acceleration, decel=self.p.rot_acceleration)
                if not turn_clear(s.free, self.p.footprint, rot=rot, limits=s.limits):
                    rot = 0.0
                return self._send(EXECUTING, 0.0, rot, None, 0.0, s, Stage.ARRIVE, "aligning", None)
        self.target, self.state = None, REACHED
        self._count("reached")
        return self._halt(REACHED, "reached", s.distance, s.elapsed, stage=Stage.ARRIVE)

    def _send(self, state: NavStateName, adv: float, rot: float, decision: Decision | None, allowed: float,
              s: _Sensed, stage: Stage, reason: str, carrot: tuple[float, float] | None,
              detail: str = "") -> tuple[Command, NavRecord]:
        self.state = state
        self.last = NavRecord(state=state, adv=adv, rot=rot, decision=decision, allowed_adv=allowed,
                              distance=s.distance, elapsed_s=s.elapsed, reason=reason, stage=stage,
                              free_source=self.free_source, carrot=carrot, detail=detail)
        return Command("speeds", adv, rot), self.last

    def _halt(self, state: NavStateName, reason: str, distance: float, elapsed: float, *,
              stage: Stage = Stage.SENSE) -> tuple[Command, NavRecord]:
        """Stop the base (once; again each cycle while it does not answer)."""
        self.last = NavRecord(state=state, adv=0.0, rot=0.0, decision=None, allowed_adv=0.0, distance=distance,
                              elapsed_s=elapsed, reason=reason, stage=stage, free_source=self.free_source)
        return (NOTHING if self._stopped else STOP), self.last
