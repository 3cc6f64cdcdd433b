"""The compiled loops behind ``DepthCaster.cast``: the same geometry as caster.py's numpy path,
one pixel at a time in float64, with no temporaries (``background``, then ``prisms`` and ``cylinders``).

Frames as caster.py: world mm (X right, Y up, Z forward; floor y = 0); pixel (u, v) looks
along R @ (un[u], vn[v], 1), so the ray parameter is the z-depth. Object classes go to ``ids``
where a shape is nearer.
"""

from __future__ import annotations

import math

import numpy as np

from rclaser.components.lib.jit import jit_cached

_INF = math.inf


@jit_cached
def _direction(rot: np.ndarray, un: np.ndarray, vn: np.ndarray, v: int, u: int) -> tuple[float, float, float]:
    a, b = un[u], vn[v]
    return (rot[0, 0] * a + rot[0, 1] * b + rot[0, 2], rot[1, 0] * a + rot[1, 1] * b + rot[1, 2],
            rot[2, 0] * a + rot[2, 1] * b + rot[2, 2])


@jit_cached
def _slab(o: float, d: float, lo: float, hi: float) -> tuple[float, float]:
    """Entry and exit parameters of lo <= o + t d <= hi (parallel: -inf/inf inside, inf/-inf outside)."""
    if d == 0.0:
        return (-_INF, _INF) if lo <= o <= hi else (_INF, -_INF)
    t0, t1 = (lo - o) / d, (hi - o) / d
    return (t0, t1) if t0 < t1 else (t1, t0)


@jit_cached
def background(tbuf: np.ndarray, ids: np.ndarray, rot: np.ndarray, un: np.ndarray, vn: np.ndarray,
               origin: np.ndarray, pits: np.ndarray, room: np.ndarray, wall_height: float, wall_thickness: float,
               use_room: bool, floor_id: int, pit_id: int, wall_id: int) -> None:
    """The floor (with pits) and the room's walls into the (H, W) buffers; inf / 0 where neither. A ray into
    a pit ends on its walls or bottom; the room's walls are cast only from inside a walled arena."""
    ox, oy, oz = origin[0], origin[1], origin[2]
    for v in range(tbuf.shape[0]):
        for u in range(tbuf.shape[1]):
            dx, dy, dz = _direction(rot, un, vn, v, u)
            t, k = _INF, 0
            if oy > 0.0 and dy < 0.0:
                t, k = -oy / dy, floor_id
                hx, hz = ox + t * dx, oz + t * dz
                for p in range(pits.shape[0]):
                    px, pz, uxx, uxz, uzx, uzz, hw, hd, y0, y1 = pits[p, :10]
                    lx, lz = (hx - px) * uxx + (hz - pz) * uxz, (hx - px) * uzx + (hz - pz) * uzz
                    if abs(lx) < hw and abs(lz) < hd:  # into the pit: out by its walls or bottom
                        olx, olz = (ox - px) * uxx + (oz - pz) * uxz, (ox - px) * uzx + (oz - pz) * uzz
                        _, fx = _slab(olx, dx * uxx + dz * uxz, -hw, hw)
                        _, fz = _slab(olz, dx * uzx + dz * uzz, -hd, hd)
                        _, fy = _slab(oy, dy, y0, y1)
                        t, k = min(fx, fz, fy), pit_id
                        break
            if use_room:
                _, fx = _slab(ox, dx, room[0], room[2])
                _, fz = _slab(oz, dz, room[1], room[3])
                tr = min(fx, fz)
                if oy + tr * dy > wall_height:  # over the walls; perhaps down onto a wall's top
                    tr = _INF
                    if dy < 0.0:
                        tt = (wall_height - oy) / dy
                        hx, hz = ox + tt * dx, oz + tt * dz
                        w = wall_thickness
                        if room[0] - w <= hx <= room[2] + w and room[1] - w <= hz <= room[3] + w:
                            tr = tt
                if tr < t:
                    t, k = tr, wall_id
            tbuf[v, u] = t
            ids[v, u] = k


@jit_cached
def prisms(tbuf: np.ndarray, ids: np.ndarray, rot: np.ndarray, un: np.ndarray, vn: np.ndarray,
           origin: np.ndarray, shapes: np.ndarray, windows: np.ndarray) -> None:
    """Each prism over its window: the first hit from outside, where nearer than the buffer.

    A prism row (float64) is ``x, z, uxx, uxz, uzx, uzz, hw, hd, y0, y1, kind`` (centre, unit local X and Z
    axes in the ground plane, half sizes, heights); a window ``v0, v1, u0, u1`` (int64; empty when
    v0 >= v1)."""
    ox, oy, oz = origin[0], origin[1], origin[2]
    for s in range(shapes.shape[0]):
        x, z, uxx, uxz, uzx, uzz, hw, hd, y0, y1, kind = shapes[s]
        olx, olz = (ox - x) * uxx + (oz - z) * uxz, (ox - x) * uzx + (oz - z) * uzz
        for v in range(windows[s, 0], windows[s, 1]):
            for u in range(windows[s, 2], windows[s, 3]):
                dx, dy, dz = _direction(rot, un, vn, v, u)
                nx, fx = _slab(olx, dx * uxx + dz * uxz, -hw, hw)
                nz, fz = _slab(olz, dx * uzx + dz * uzz, -hd, hd)
                ny, fy = _slab(oy, dy, y0, y1)
                near, far = max(nx, nz, ny), min(fx, fz, fy)
                if near <= far and near > 0.0 and near < tbuf[v, u]:
                    tbuf[v, u] = near
                    ids[v, u] = int(kind)


@jit_cached
def cylinders(tbuf: np.ndarray, ids: np.ndarray, rot: np.ndarray, un: np.ndarray, vn: np.ndarray,
              origin: np.ndarray, shapes: np.ndarray, windows: np.ndarray) -> None:
    """Each upright cylinder (side and caps) over its window, where nearer than the buffer. A cylinder row
    (float64) is ``x, z, r, y0, y1, kind``; windows as ``prisms``'."""
    for s in range(shapes.shape[0]):
        cx, cz, r, y0, y1, kind = shapes[s]
        ox, oy, oz = origin[0] - cx, origin[1], origin[2] - cz
        c = ox * ox + oz * oz - r * r
        for v in range(windows[s, 0], windows[s, 1]):
            for u in range(windows[s, 2], windows[s, 3]):
                dx, dy, dz = _direction(rot, un, vn, v, u)
                a = dx * dx + dz * dz
                b = ox * dx + oz * dz
                disc = b * b - a * c
                t = _INF
                if disc >= 0.0 and a > 0.0:
                    ts = (-b - math.sqrt(disc)) / a
                    y = oy + ts * dy
                    if ts > 0.0 and y0 <= y <= y1:
                        t = ts
                if dy != 0.0:
                    for yc in (y0, y1):
                        if yc != oy:
                            tc = (yc - oy) / dy
                            hx, hz = ox + tc * dx, oz + tc * dz
                            if tc > 0.0 and hx * hx + hz * hz <= r * r and tc < t:
                                t = tc
                if t < tbuf[v, u]:
                    tbuf[v, u] = t
                    ids[v, u] = int(kind)
