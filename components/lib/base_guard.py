"""Who may move a base, for every base driver (the simulator, differentialrobot-serial): the software
emergency stop, latched on disk, and the arbitration of its commanders (``BaseGuard``). Pure but for the
latch file: time comes in as arguments. The rules as an operator sees them: deploy/README.md,
"Operating the robot".
"""

from __future__ import annotations

import fnmatch
import json
import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from rclaser.components.runtime import Param

#: the default ranking of commanders, highest first
DEFAULT_COMMANDERS = ["rc-teleop|teleop*", "navigator*|ros2-bridge*|wander*", "*"]

GUARD_PARAMS: tuple[Param, ...] = (
    Param("Commanders", "list", DEFAULT_COMMANDERS, "who may command the base, highest rank first; each rank a "
          "'|'-separated set of caller-name globs (a caller matching none is refused)"),
    Param("CommanderHoldMs", "int", 1000, "a commander silent this long releases the base, ms", min=100,
          max=60_000),
    Param("EmergencyStopFile", "path", "", "where an engaged emergency stop is latched (it survives restarts); "
          "default: $XDG_STATE_HOME/rclaser/estop/<robot>-<Name>.json"),
)


class CommandRefused(RuntimeError):
    """A command the base does not take (an emergency stop, another commander); the text says why."""


def default_estop_file(*, robot: str, name: str) -> Path:
    """The latch file of base ``name`` of ``robot`` ('' for none)."""
    base = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return base / "rclaser" / "estop" / f"{robot or '-'}-{name}.json"


def parse_ranks(items: Sequence[str]) -> list[list[str]]:
    """``Commanders`` as ranks of globs; ValueError for an empty rank."""
    ranks = [[g.strip() for g in str(item).split("|")] for item in items]
    if not ranks or any(not g for rank in ranks for g in rank):
        raise ValueError(f"Commanders: expected ranks of caller-name globs, e.g. {','.join(DEFAULT_COMMANDERS)}")
    return ranks


class BaseGuard:
    """The emergency stop and the commander arbitration of one base.

    - **Emergency stop** (``EmergencyStop.setEmergencyStop``, or the stream every base obeys,
      ``rc/estop/EmergencyStop/pushEmergencyStop``; ``rc-estop``): while engaged no command moves the base,
      whoever sends it. It is written to a file (``EmergencyStopFile``) when engaged and removed on release,
      so a driver restarted by a supervisor (or after a crash, or a reboot) comes back engaged. A release
      resumes nothing: the targets were zeroed when it engaged, and the base waits for a fresh command.
    - **One commander owns the base** (the caller each request names, ``current_caller()``): the
      ``Commanders`` key ranks them, highest first, each rank a ``|``-separated set of name globs (default
      ``rc-teleop|teleop*``, then ``navigator*|ros2-bridge*|wander*``, then ``*``). The first command takes a
      free base; a commander of a higher rank takes it over (logged, counted); one of the same or a lower
      rank is refused while the owner commands (``CommandRefused``: the caller's proxy gets the reason; it
      never fights the owner). The owner releases it by ``stopBase`` or by falling silent for
      ``CommanderHoldMs`` (the base's watchdog has stopped it by then); each handover is logged.
    """

    def __init__(self, *, commanders: Sequence[str] = DEFAULT_COMMANDERS, hold_s: float = 1.0,
                 estop_file: Path | None = None, log: logging.Logger | None = None,
                 count: Callable[[str], None] = lambda _key: None) -> None:
        self.ranks = parse_ranks(commanders)
        self.hold_s = float(hold_s)
        self.estop_file = estop_file
        self.log = log or logging.getLogger("base-guard")
        self.count = count
        self.owner = ""
        self.owner_rank = math.inf
        self.last_s = -math.inf
        self.estop, self.estop_reason = False, ""
        if estop_file is not None and estop_file.exists():
            try:
                doc = json.loads(estop_file.read_text())
                self.estop_reason = str(doc.get("reason", ""))
            except (OSError, ValueError):
                self.estop_reason = "(unreadable latch file)"
            self.estop = True
            self.log.warning("EMERGENCY STOP still engaged (latched in %s: %s): no command moves the base until "
                             "released (rc-estop --release)", estop_file, self.estop_reason or "no reason given")

    def rank(self, caller: str) -> float:
        """The rank of ``caller`` (0 highest); inf if no rank admits it."""
        for i, rank in enumerate(self.ranks):
            if any(fnmatch.fnmatchcase(caller or "", g) for g in rank):
                return i
        return math.inf

    # ------------------------------------------------------------------ emergency stop
    def set_estop(self, engaged: bool, *, reason: str = "", caller: str = "") -> bool:
        """Engage or release; True if that changed it (logged, counted, latched or unlatched)."""
        if bool(engaged) == self.estop:
            return False
        self.estop, self.estop_reason = bool(engaged), reason
        who = f" by {caller}" if caller else ""
        if engaged:
            self.count("estop/engaged")
            self.log.warning("EMERGENCY STOP engaged%s (%s): the base stops; no command moves it until released",
                             who, reason or "no reason given")
            self._latch(reason, caller)
        else:
            self.count("estop/released")
            self.log.warning("emergency stop released%s (%s): the base waits for a fresh command", who,
                             reason or "no reason given")
            if self.estop_file is not None:
                self.estop_file.unlink(missing_ok=True)
        self.owner, self.owner_rank = "", math.inf  # a release resumes nothing: a commander must take it anew
        return True

    def _latch(self, reason: str, caller: str) -> None:
        if self.estop_file is None:
            return
        try:
            self.estop_file.parent.mkdir(parents=True, exist_ok=True)
            self.estop_file.write_text(json.dumps({"reason": reason, "by": caller, "since": time.time()}))
        except OSError as exc:  # the stop itself holds; only its surviving a restart is lost
            self.log.error("cannot latch the emergency stop in %s: %s", self.estop_file, exc)

    # ------------------------------------------------------------------ commanders
    def admit(self, caller: str, *, now_s: float) -> None:
        """A setSpeedBase from ``caller`` at ``now_s``: returns if the base takes it, else raises
        CommandRefused saying why (counted)."""
        if self.estop:
            self.count("base/refused_estop")
            raise CommandRefused("emergency stop engaged: rc-estop --release (setEmergencyStop false) releases it")
        rank = self.rank(caller)
        if rank == math.inf:
            self.count("base/refused_commander")
            raise CommandRefused(f"{caller or 'an unnamed caller'} is not one of this base's Commanders "
                                 f"({', '.join('|'.join(r) for r in self.ranks)})")
        held = self.owner and now_s - self.last_s <= self.hold_s
        if held and caller != self.owner and rank >= self.owner_rank:
            self.count("base/refused_owner")
            raise CommandRefused(f"the base is commanded by {self.owner} (rank {self.owner_rank:g}; {caller} has "
                                 f"rank {rank:g}): it releases it by stopBase or {self.hold_s:g} s of silence")
        if caller != self.owner:
            self.count("base/handover")
            if held:
                self.log.warning("%s takes the base over from %s (higher rank)", caller, self.owner)
            elif self.owner:
                self.log.info("%s takes the base (%s silent %.1f s)", caller, self.owner, now_s - self.last_s)
            else:
                self.log.info("%s takes the base", caller)
        self.owner, self.owner_rank, self.last_s = caller, rank, now_s

    def stop_from(self, caller: str, *, now_s: float) -> bool:
        """stopBase from ``caller``: True if the base is to stop (the caller owns it, or nobody holds it;
        then it is released); False for a caller that does not own a held base (its stop would fight the
        owner: ignored, counted -- it stops commanding, which is what it asked)."""
        held = self.owner and now_s - self.last_s <= self.hold_s
        if held and caller != self.owner:
            self.count("base/ignored_stop")
            return False
        if self.owner:
            self.log.info("%s stops the base and releases it", caller or "an unnamed caller")
        self.owner, self.owner_rank = "", math.inf
        return True

    def update_gauges(self, gauge: Callable[[str, float], None]) -> None:
        """base/emergency_stop (1 engaged) and base/commanded (1 while a commander holds it)."""
        gauge("base/emergency_stop", float(self.estop))
        gauge("base/commanded", float(bool(self.owner)))


def guard_of(cfg: object, *, name: str, log: logging.Logger, count: Callable[[str], None]) -> BaseGuard:
    """The BaseGuard of a base driver's checked ``.conf`` (GUARD_PARAMS; its latch file by default named after
    the robot, ``Zenoh.Namespace``, and the component)."""
    path = cfg["EmergencyStopFile"]
    estop_file = Path(path) if path else default_estop_file(robot=cfg["Zenoh.Namespace"], name=name)
    return BaseGuard(commanders=cfg["Commanders"], hold_s=cfg["CommanderHoldMs"] / 1000, estop_file=estop_file,
                     log=log, count=count)
