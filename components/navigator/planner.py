"""A path over the local map, so the reactive core is not caught in the local minima a reactive method alone falls
into (a U of boxes, a cul-de-sac between cylinders): as nav2's planner on its costmap hands its controller a path,
this hands R-ORM or VFH* a carrot -- the point ``lookahead`` mm along the cheapest path to the target -- instead of
the target itself (pure; the search compiled).

The costmap: each column's clearance (its distance to the nearest occupied or hole column, ``cv2.distanceTransform``)
against the footprint's half width plus SafetyDistance -- nearer is lethal (the safety rule would not let the robot
through; near the start only the half width is, at ``inflated_cost``, so a robot in a tight spot plans its way out),
and a preference for the middle out to ``prefer_mm`` more; unknown columns
cost ``unknown_cost`` per cell (a plan may cross what is not seen yet: the safety rule still never drives into it,
and it is seen by the time the robot gets there). A target outside the map is approached through the reached column
nearest it.

Frames and units: the map's (the raw odometry frame), mm; the carrot in the same frame.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import cv2
import numpy as np

from rclaser.components.lib.jit import jit_cached
from rclaser.components.lib.robot import LocalMapSnapshot
from rclaser.interfaces.messages.localmap import FREE, UNKNOWN

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True, kw_only=True)
class PlanParams:
    """half_width mm (the footprint's), sweep_radius mm (the disc it sweeps turning in place); safety_mm:
    SafetyDistance; prefer_mm: the middle is preferred out to this beyond both; lookahead mm: the carrot's distance
    along the path; unknown_cost: per unknown cell (1: as free); inflated_cost: per cell within the safety distance
    near the start (``escape_mm``: elsewhere such cells are lethal); every_s: replanned this often at least."""

    half_width: float = 250.0
    sweep_radius: float = 354.0
    safety_mm: float = 100.0
    prefer_mm: float = 300.0
    lookahead: float = 1200.0
    unknown_cost: float = 2.0
    inflated_cost: float = 20.0
    escape_mm: float = 400.0
    every_s: float = 0.5


@dataclass(frozen=True)
class Plan:
    """A path (P, 2) map-frame mm from the robot, the carrot (map frame mm) and whether the target itself was
    reached by the search (False: the path ends where the map comes nearest it)."""

    path: np.ndarray
    carrot: tuple[float, float]
    to_target: bool


def costmap(snap: LocalMapSnapshot, params: PlanParams, *, start: tuple[int, int] | None = None) -> np.ndarray:
    """(H, W) float64 cost per cell entered (inf: lethal), from the map's columns. A cell nearer an obstacle than the
    half width plus the safety distance is lethal -- the safety rule would not let the robot through -- except
    within ``escape_mm`` of the ``start`` cell (jz, ix), where only the half width is (a robot standing in a tight
    spot can still plan its way out, at ``inflated_cost``)."""
    res = float(snap.resolution)
    st = snap.state
    clear_src = np.where((st == FREE) | (st == UNKNOWN), 255, 0).astype(np.uint8)
    # mm from the cell's centre to the nearest obstacle (a map with none: "far", not FLT_MAX)
    d = np.minimum(cv2.distanceTransform(clear_src, cv2.DIST_L2, 5), 1e5).astype(np.float64) * res
    body = d < params.half_width + res / 2
    inflated = d < params.half_width + params.safety_mm + res / 2
    prefer = np.clip((params.half_width + params.safety_mm + params.prefer_mm - d) / max(params.prefer_mm, 1.0), 0, 1)
    cost = 1.0 + 3.0 * prefer
    # where it could not turn in place (its sweep, with the safety distance): dear, as nav2's circumscribed cost
    cost = np.where(d < params.sweep_radius + params.safety_mm + res / 2, cost * 3.0, cost)
    cost = np.where(st == UNKNOWN, cost * params.unknown_cost, cost)
    lethal = inflated
    if start is not None:
        jj, ii = np.ogrid[:st.shape[0], :st.shape[1]]
        near = np.hypot(jj - start[0], ii - start[1]) * res <= params.escape_mm
        cost = np.where(inflated & near, cost * params.inflated_cost, cost)
        lethal = np.where(near, body, inflated)
    return np.where(lethal, np.inf, cost)


@jit_cached
def _dijkstra(cost: np.ndarray, sj: int, si: int) -> tuple[np.ndarray, np.ndarray]:
    """Cheapest cost to every cell from (sj, si) over 8 neighbours (a step costs its length in cells times the
    mean of the two cells' costs; the start cell is free to leave whatever its cost); and each cell's parent
    (flat index, -1: none)."""
    h, w = cost.shape
    g = np.full(h * w, np.inf)
    parent = np.full(h * w, -1, np.int64)
    start = sj * w + si
    g[start] = 0.0
    heap = [(0.0, start)]
    dj = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    di = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    dl = np.array([SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2])
    while heap:
        gc, c = heapq.heappop(heap)
        if gc > g[c]:
            continue
        cj, ci = c // w, c % w
        here = cost[cj, ci] if c != start else 1.0
        if not np.isfinite(here):
            here = 1.0
        for k in range(8):
            nj, ni = cj + dj[k], ci + di[k]
            if nj < 0 or nj >= h or ni < 0 or ni >= w:
                continue
            cn = cost[nj, ni]
            if not np.isfinite(cn):
                continue
            ng = gc + dl[k] * 0.5 * (here + cn)
            n = nj * w + ni
            if ng < g[n]:
                g[n] = ng
                parent[n] = c
                heapq.heappush(heap, (ng, n))
    return g, parent


def plan(snap: LocalMapSnapshot, *, start: tuple[float, float], target: tuple[float, float],
         params: PlanParams = PlanParams()) -> Plan | None:
    """The cheapest path from ``start`` to ``target`` (map frame, mm) over the map; None when the start is outside
    the map. A target that cannot be reached (outside the map, or walled off) is approached through the reached
    cell that minimises the path's cost plus the straight distance left (cells, weighted as free)."""
    res = float(snap.resolution)
    h, w = snap.state.shape
    ox, oz = snap.origin
    si, sj = int((start[0] - ox) // res), int((start[1] - oz) // res)
    if not (0 <= si < w and 0 <= sj < h):
        return None
    cost = costmap(snap, params, start=(sj, si))
    g, parent = _dijkstra(cost, sj, si)
    ti, tj = int((target[0] - ox) // res), int((target[1] - oz) // res)
    to_target = 0 <= ti < w and 0 <= tj < h and math.isfinite(g[tj * w + ti])
    if to_target:
        end = tj * w + ti
    else:
        jj, ii = np.divmod(np.arange(h * w), w)
        left = np.hypot((ii + 0.5) * res + ox - target[0], (jj + 0.5) * res + oz - target[1]) / res
        score = np.where(np.isfinite(g), g + 4.0 * left, np.inf)  # the straight rest costs as a cell near obstacles
        end = int(np.argmin(score))
    cells = [end]
    while parent[cells[-1]] >= 0:
        cells.append(int(parent[cells[-1]]))
    cells.reverse()
    idx = np.array(cells)
    path = np.stack([(idx % w + 0.5) * res + ox, (idx // w + 0.5) * res + oz], axis=1)
    path[0] = start
    if to_target:
        path[-1] = target
    steps = np.hypot(*np.diff(path, axis=0).T) if len(path) > 1 else np.zeros(0)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    k = int(np.searchsorted(along, params.lookahead))
    carrot = path[min(k, len(path) - 1)]
    return Plan(path=path, carrot=(float(carrot[0]), float(carrot[1])), to_target=to_target)


def warm_up() -> None:
    """Compile the search (a worker calls it at start, so the first cycle is not the compiler's)."""
    _dijkstra(np.ones((4, 4)), 0, 0)
