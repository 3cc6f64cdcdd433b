"""The local map seen along the virtual laser's beams, compiled: each beam walked over the map's columns, and a scan
merged with what the walk found -- one loop per beam, so a scan costs a few hundred microseconds, not a few dozen
numpy passes. ``localmap.LocalMap.merge_scan`` calls it.

Frames and units: the map's (the raw odometry frame, mm; cell (jz, ix) covers x in [x0 + ix res, ...) and z in
[z0 + jz res, ...)); beam angles rad from +Z towards +X in that frame; ranges mm from the robot's centre; the column
states are TLocalMap's (0 free, 100 occupied, 101 hole, 255 unknown); beam states BeamState's (0 HIT, 1 FREE,
2 UNKNOWN, 3 REMEMBERED).
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.jit import jit_cached

HIT, FREE, UNKNOWN, REMEMBERED = 0, 1, 2, 3


@jit_cached
def walk(state: np.ndarray, free_until: np.ndarray, now: float, body: np.ndarray, in_view: np.ndarray, ox: float,
         oz: float, angle: float, start: float, max_range: float, x0: float, z0: float,
         res: float) -> tuple[float, float, float, float, float]:
    """One beam (odometry angle rad, from (ox, oz) mm) from ``start`` mm (the footprint's edge) out to
    ``max_range``, every half cell: (free_end, first, run, seen, seen_run) mm -- the last sample of the columns
    known free from ``start`` (start: none); the first occupied or hole column outside ``in_view`` (n, n bool: what
    a sensor marks now; one inside ends the free run and the walk goes on, the first of those is ``seen``) (inf:
    none); the start of the run of free columns that ends at ``first`` (``seen_run``: at ``seen``): its own range
    when the column before it is not free, ``start`` when the run reaches back to it. The ``body`` columns (the
    footprint's, free by construction though partly beyond its edge) say nothing: they neither extend nor break a
    free run. A free column whose ``free_until`` (s) is not after ``now`` (a front reached it since the map's last
    tick) counts as unknown."""
    n = state.shape[0]
    step = res * 0.5
    inv = 1.0 / res
    sa, ca = math.sin(angle) * inv, math.cos(angle) * inv  # cells per mm of range
    fx, fz = (ox - x0) * inv, (oz - z0) * inv  # the origin in cells
    r = start
    free_end, first, seen = start, np.inf, np.inf
    run_start, seen_run, run = start, start, start
    contiguous = True
    while r <= max_range:
        ix = int(math.floor(fx + r * sa))
        jz = int(math.floor(fz + r * ca))
        if ix < 0 or ix >= n or jz < 0 or jz >= n:
            break
        s = state[jz, ix]
        if body[jz, ix]:
            pass
        elif (s == 100 or s == 101) and not in_view[jz, ix]:
            first = r
            run_start = run
            break
        elif s == 0 and free_until[jz, ix] > now:
            if contiguous:
                free_end = r
        else:
            if (s == 100 or s == 101) and seen == np.inf:
                seen = r
                seen_run = run
            contiguous = False
            run = r + step  # a free run can start only after this column
        r += step
    return free_end, first, run_start, seen, seen_run


@jit_cached
def merge_beams(state: np.ndarray, free_until: np.ndarray, now: float, body: np.ndarray, in_view: np.ndarray,
                ox: float, oz: float, angles: np.ndarray, edge: np.ndarray, max_range: float, geo: np.ndarray,
                dist: np.ndarray, beam: np.ndarray, near: np.ndarray) -> None:
    """Merge a scan's beams (``combine``'s, in place: dist (N,) float32 mm, beam (N,) uint8 states, near (N,)
    float32 mm; hits seen now, floor seen now) with the map walked along each (``walk``; ``edge`` (N,) the
    footprint's edge mm, ``angles`` the beams' odometry angles rad). With r = 1.5 cells:

    - an obstacle of the map that no sensor marks now, nearer than what the beam sees now (by more than r; or on a
      beam nothing sees), and nearer than any the map sees now on it, is REMEMBERED there (the paper's laser
      memory) -- unless an unknown gap lies between it and a stretch known free from the robot: then that stretch is
      the beam (FREE to its end);
    - an obstacle a sensor marks now met on the beam before any remembered one, nearer than the beam's own hit (by
      more than r), or within its free stretch, or on a beam with nothing of its own (a camera's pixels are coarser
      than the beams), is a HIT there: the map's cells are coarser than a beam near the robot, so this errs on the
      near side;
    - a beam is known free from the robot (near 0) where the map's run from the footprint meets where its own
      known-free stretch begins (within r; the map knowing nothing beyond the footprint, only if that stretch begins
      at the footprint's edge); else its near is the start of the known-free stretch (the floor seen, or the map's
      free run before the obstacle);
    - a free beam known free from the robot is free out to the farther of the two; an unknown beam the map knows
      free from the footprint out is FREE to where that knowledge ends.
    """
    res = geo[2]
    slack = 1.5 * res
    for i in range(angles.shape[0]):
        st, d, nr, e = beam[i], float(dist[i]), float(near[i]), edge[i]
        hit, free = st == HIT, st == FREE
        # a hit's beam needs the map only up to the hit (nothing beyond it changes the beam)
        fe, first, run, seen, seen_run = walk(state, free_until, now, body, in_view, ox, oz, angles[i], e,
                                              min(max_range, d + slack) if hit else max_range, geo[0], geo[1], res)
        seen_at = d if hit else np.inf
        known_beyond = fe > e + res / 2
        remembered = first < seen_at - slack and first < seen
        seen_hit = seen < first and seen < (d - slack if hit else (d if free else np.inf))
        if remembered and first - fe > slack and known_beyond:
            remembered = False  # beyond an unknown gap past a run known free from the robot: the run is the beam
        if remembered:
            beam[i] = REMEMBERED
            dist[i] = first
            if fe >= first - slack and (known_beyond or first <= e + 10.0):
                near[i] = 0.0
            else:
                near[i] = min(run if run < first else first, first)
            continue
        if seen_hit:
            beam[i] = HIT
            dist[i] = seen
            near[i] = 0.0 if fe >= seen - slack and (known_beyond or seen <= e + 10.0) else min(nr, seen_run)
            continue
        reach = min(nr, d)
        from_robot = fe >= reach - slack and (known_beyond or reach <= e + 10.0)
        if hit:
            map_run = seen_run if seen < np.inf and abs(seen - d) <= slack and seen_run < d else np.inf
            near[i] = 0.0 if from_robot else min(nr, map_run)
        elif free:
            if from_robot:
                near[i] = 0.0
                dist[i] = min(max(d, fe), max_range)
        elif known_beyond:
            beam[i] = FREE
            dist[i] = min(fe, max_range)
            near[i] = 0.0
