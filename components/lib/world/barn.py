"""The BARN navigation benchmark's 300 static worlds as simulator worlds (``load_barn``; the file:
``barn_file``). Frames and units: BARN's metres, Z up, yaw counter-clockwise, mapped into the InnerModel
ground plane (mm; X right, Z forward; angles clockwise seen from above).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from .model import Arena, Pose, World
from .shapes import Cylinder, WorldError

#: Environment variable naming the BARN worlds file (``barn_worlds.json``) for ``barn:N``.
BARN_ENV = "RCLASER_BARN"

#: The arena put around every BARN map: (x0, z0, x1, z1) mm.
BARN_BOUNDS = (-5000.0, -500.0, 500.0, 14500.0)
#: BARN's success radius (mm) and timeout (s).
BARN_SUCCESS_RADIUS = 1000.0
BARN_TIMEOUT = 100.0

_CACHE: dict[tuple[str, float], dict[str, Any]] = {}


def _read(path: Path) -> dict[str, Any]:
    where = str(path)
    try:
        key = (str(path.resolve()), path.stat().st_mtime)
        if key in _CACHE:
            return _CACHE[key]
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise WorldError(f"cannot read the BARN worlds file: {exc.strerror or exc}", path=where) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WorldError(f"malformed JSON: {exc}", path=where) from None
    if not isinstance(data, dict) or not isinstance(data.get("worlds"), dict):
        raise WorldError("expected an object with a 'worlds' mapping", path=where, key="worlds")
    for k in ("start", "goal"):
        if k not in data:
            raise WorldError("missing required key", path=where, key=k)
    _CACHE.clear()
    _CACHE[key] = data
    return data


def barn_file() -> Path:
    """The BARN worlds file ``barn:N`` reads: $RCLASER_BARN, else ``shared/data/barn/barn_worlds.json``
    beside this checkout (the project's shared data folder); WorldError naming both when neither exists."""
    env = os.environ.get(BARN_ENV)
    if env:
        return Path(env)
    beside = Path(__file__).resolve().parents[4] / "shared" / "data" / "barn" / "barn_worlds.json"
    if beside.is_file():
        return beside
    raise WorldError(f"no BARN worlds file: set {BARN_ENV} to the path of barn_worlds.json, or use "
                     f"barn:PATH#N (looked for {beside})", path="barn:")


def load_barn(index: int, *, path: str | Path) -> World:
    """BARN world ``index`` (0..299) as a World; WorldError naming the file and the index.

    BARN is metres with Z up and yaw counter-clockwise; into the InnerModel ground plane (mm; X right,
    Z forward, Y up; angles clockwise seen from above): x → X, y → Z (× 1000) and yaw → alpha = π/2 − yaw,
    which keeps the picture unmirrored. Obstacles are cylinders (radius 75 mm, height 1000 mm); the shared
    start is the robot's pose, the shared goal the single goal. ``World.meta`` keeps the index, the reference
    path length (mm), the rules and the success radius / timeout.

    The arena is the map's bounding box without walls: the obstacle grid (x in [-4.5, 0] m, y from 0 m)
    and the goal (y = 13 m) with a margin: X in [-5000, 500] mm, Z in [-500, 14500] mm.
    """
    path = Path(path)
    data = _read(path)
    worlds = data["worlds"]
    name = path.name
    if isinstance(index, bool) or not isinstance(index, int) or str(index) not in worlds:
        raise WorldError(f"index out of range: expected 0..{len(worlds) - 1}, got {index!r}", path=name,
                         key=f"worlds[{index}]")
    obstacle = data.get("obstacle", {})
    radius = 1000.0 * float(obstacle.get("radius", 0.075))
    height = 1000.0 * float(obstacle.get("height", 1.0))
    try:
        shapes = tuple(Cylinder(x=1000.0 * float(x), z=1000.0 * float(y), radius=radius, height=height)
                       for x, y in worlds[str(index)])
        sx, sy, yaw = (float(v) for v in data["start"])
        gx, gy = (float(v) for v in data["goal"])
    except (TypeError, ValueError) as exc:
        raise WorldError(f"malformed entry: {exc}", path=name, key=f"worlds[{index}]") from None
    x0, z0, x1, z1 = BARN_BOUNDS
    length = data.get("reference_path_length_m", {}).get(str(index))
    meta = {
        "barn_index": index,
        "barn_file": str(path),
        "reference_path_length_mm": None if length is None else 1000.0 * float(length),
        "rules": data.get("rules", ""),
        "success_radius_mm": BARN_SUCCESS_RADIUS,
        "timeout_s": BARN_TIMEOUT,
    }
    return World(name=f"barn_{index}",
                 arena=Arena(width=x1 - x0, depth=z1 - z0, walls=False, x=(x0 + x1) / 2, z=(z0 + z1) / 2),
                 robot=Pose(x=1000.0 * sx, z=1000.0 * sy, alpha=math.pi / 2 - yaw),
                 shapes=shapes, goals=((1000.0 * gx, 1000.0 * gy),), meta=meta, source=f"{path}#{index}")
