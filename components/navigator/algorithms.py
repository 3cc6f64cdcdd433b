"""The navigation algorithms by name, the one list the navigator picks from (its ``Algorithm`` key): each with its
own ``.conf`` keys and how it is built from them. A new method is one module (its pure core, as ``rorm.py``) and
one line in ``REGISTRY``; its keys appear in ``navigator --help`` and are checked like every other.

Each algorithm's keys are declared here, beside its builder; the core modules stay free of the ``.conf``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rclaser.components.runtime.conf import Config, Param

from .decision import Algorithm
from .rorm import Rorm, RormParams
from .vfhstar import VfhParams, VfhStar


@dataclass(frozen=True)
class AlgorithmEntry:
    """One algorithm: its ``.conf`` keys (declared once, with kind, default, range and help) and its builder from
    the navigator's configuration (which holds every key: the shared ones such as SafetyDistance and MapSlack
    too)."""

    params: tuple[Param, ...]
    build: Callable[[Config], Algorithm]


RORM_PARAMS = (
    Param("SecurityDistance", "float", 300.0, "R-ORM: ORM's security distance Ds, mm", min=1),
    Param("Relax", "bool", True, "R-ORM: relax the security distance in narrow passages (false: plain ORM)"),
    Param("MinClearance", "float", 40.0, "R-ORM: the least security distance the relaxation goes down to, mm (never "
          "below SafetyDistance + MapSlack: a passage the safety rule refuses is never aimed at)",
          min=0),
    Param("ForgetSubgoal", "bool", True, "R-ORM: drop the sub-goal as soon as the goal is reachable"),
    Param("Inertia", "int", 1500, "R-ORM: a new sub-goal is kept this long, ms (0: off)", min=0),
)


def rorm_of(cfg: Config) -> Rorm:
    """R-ORM from the .conf: the relaxation never aims at a passage the safety rule would refuse (it keeps
    SafetyDistance + MapSlack each side); the paper's patience spin is the navigator's recovery's job
    (``recovery.py``)."""
    return Rorm(RormParams(
        security_distance=cfg["SecurityDistance"], relax=cfg["Relax"],
        min_clearance=max(cfg["MinClearance"], cfg["SafetyDistance"] + cfg["MapSlack"]),
        unknown_range=cfg["UnknownRange"], forget_subgoal=cfg["ForgetSubgoal"], inertia_ms=cfg["Inertia"],
        patience_ms=0.0))


VFH_PARAMS = (
    Param("VfhSectors", "int", 72, "VFH*: sectors of the polar histogram", min=8, max=720),
    Param("VfhWindow", "float", 2000.0, "VFH*: obstacles within this count, mm", min=100),
    Param("VfhSafety", "float", 0.0, "VFH*: enlargement beyond the half width, mm (at least SafetyDistance + "
          "MapSlack, as R-ORM's passages: more would refuse passages the goal sampler allows)", min=0),
    Param("VfhLow", "float", 0.4, "VFH*: binary histogram's low threshold", min=0, max=1),
    Param("VfhHigh", "float", 0.6, "VFH*: binary histogram's high threshold", min=0, max=1),
    Param("VfhWide", "int", 16, "VFH*: a valley of more sectors is wide", min=1),
    Param("VfhDepth", "int", 3, "VFH*: look-ahead depth n_g (0: plain VFH+)", min=0, max=6),
    Param("VfhStep", "float", 500.0, "VFH*: projection step, mm", min=50),
    Param("VfhDiscount", "float", 0.8, "VFH*: cost discount per level", min=0.01, max=1),
)


def vfhstar_of(cfg: Config) -> VfhStar:
    """VFH* from the .conf: its enlargement at least SafetyDistance + MapSlack, as R-ORM's passages."""
    return VfhStar(VfhParams(
        sectors=cfg["VfhSectors"], window=cfg["VfhWindow"], t_low=cfg["VfhLow"],
        safety=max(cfg["VfhSafety"], cfg["SafetyDistance"] + cfg["MapSlack"]),
        t_high=cfg["VfhHigh"], wide=cfg["VfhWide"], depth=cfg["VfhDepth"], step=cfg["VfhStep"],
        discount=cfg["VfhDiscount"], unknown_range=cfg["UnknownRange"]))


#: name (the ``Algorithm`` key's value) -> the algorithm; the first is the default
REGISTRY: dict[str, AlgorithmEntry] = {
    "rorm": AlgorithmEntry(RORM_PARAMS, rorm_of),
    "vfhstar": AlgorithmEntry(VFH_PARAMS, vfhstar_of),
}


def algorithm_params() -> tuple[Param, ...]:
    """Every algorithm's keys, in the registry's order."""
    return tuple(p for entry in REGISTRY.values() for p in entry.params)
