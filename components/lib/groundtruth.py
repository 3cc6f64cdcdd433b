"""Simulated sensors follow the simulator's ground truth: the newest TGroundTruth, judged stale
by its arrival on this host's clock (the simulator gone: nothing is rendered from an old world)."""

from __future__ import annotations

import numpy as np

from rclaser.components.runtime import Arrival, Param, Worker
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import SIMULATOR

from .pose import base_pose_matrix

TRUTH_PARAMS = (
    Param("SimulatorProxy", "proxy", "simulator", "the simulator component whose ground truth it follows"),
    Param("MaxTruthAge", "int", 500, "publish nothing when the newest ground truth is older, ms", min=1),
)


class GroundTruthFollower:
    """The newest ground truth of ``worker``'s SimulatorProxy (keys TRUTH_PARAMS)."""

    def __init__(self, worker: Worker) -> None:
        self.worker = worker
        self.truth: m.TGroundTruth | None = None
        self.arrival_s = -np.inf
        worker.rt.subscribe(worker.cfg["SimulatorProxy"], SIMULATOR, "pushGroundTruth", self._on_truth)

    def _on_truth(self, msg: m.TGroundTruth, arrival: Arrival) -> None:
        self.truth, self.arrival_s = msg, arrival.monotonic_s

    def fresh(self) -> m.TGroundTruth | None:
        """The newest ground truth, or None (counted: none yet; dropped: older than MaxTruthAge)."""
        rt, cfg = self.worker.rt, self.worker.cfg
        if self.truth is None:
            rt.stats.count("waiting/ground-truth")
            return None
        if (rt.clock.monotonic() - self.arrival_s) * 1000 > cfg["MaxTruthAge"]:
            rt.drop("stale-ground-truth", f"no ground truth from {cfg['SimulatorProxy']} for "
                    f"{cfg['MaxTruthAge']} ms: not publishing")
            return None
        return self.truth


def world_from_sensor(truth: m.TGroundTruth, robot_from_sensor: np.ndarray) -> np.ndarray:
    """4x4 world <- sensor at the robot's true pose (mm)."""
    return base_pose_matrix(truth.robotX, truth.robotZ, truth.robotAlpha) @ robot_from_sensor


def people_of(truth: m.TGroundTruth) -> dict:
    """The people as the caster's keyword arguments: (P, 2) centres mm (None: nobody), radius, height."""
    people = np.stack([truth.peopleX, truth.peopleZ], axis=1) if len(truth.peopleX) else None
    return dict(people=people, person_radius=truth.peopleRadius or 250.0, person_height=truth.peopleHeight or 1700.0)
