"""Beam angles and scan points (RoboComp's laser convention: angle 0 forward (+Z), positive
towards +X, i.e. clockwise seen from above; a beam's point is x = d sin a, z = d cos a)."""

from __future__ import annotations

import numpy as np


def bin_centre_angles(n: int, fov: float) -> np.ndarray:
    """(n,) float32 centre angle of each of n equal bins covering [-fov/2, fov/2), rad, ascending
    (a fused laser's beams)."""
    i = np.arange(n, dtype=np.float64)
    return (-fov / 2 + (i + 0.5) * fov / n).astype(np.float32)


def spread_angles(measures: int, fov: float) -> np.ndarray:
    """(measures,) float32 angles spread evenly over [-fov/2, fov/2] ends included, rad, ascending
    (a laser's beams, as an InnerModel laser node describes them); one beam points ahead."""
    if measures == 1:
        return np.zeros(1, np.float32)
    return np.linspace(-fov / 2, fov / 2, measures).astype(np.float32)


def beam_points(angle: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) mm of beams (angle rad, dist mm) in the scan's frame, float64."""
    a, d = np.asarray(angle, np.float64), np.asarray(dist, np.float64)
    return d * np.sin(a), d * np.cos(a)
