"""The compiled loops behind ``localmap.LocalMap``: one camera frame, one laser scan or one point set decided into
the voxel grid, the fronts relaxed, the columns summarised. Plain numba loops over cells and pixels; the class
around them (``localmap.py``) owns the state and says what each array holds.

Frames and units: the grid is in the raw odometry frame, cell (jz, ix) covering x in [x0 + ix res, x0 + (ix+1) res)
and z in [z0 + jz res, ...) mm; slice 0 is the floor, slices 1..S obstacle heights between ``bounds`` mm; times in s.
Voxel states: UNKNOWN 0, FREE 1, OCCUPIED 2 (for the floor slice: HOLE 2).
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from rclaser.components.lib.jit import jit_cached

UNKNOWN, FREE, OCCUPIED = 0, 1, 2
#: the bit of a ``decided`` mask that says a point of this frame marked the column (an obstacle seen in it now)
MARKED = 1 << 30


@jit_cached
def camera_frame(vox: np.ndarray, decided: np.ndarray, depth: np.ndarray, factor: float, intr: np.ndarray,
                 cam_from_odom: np.ndarray, colx: np.ndarray, coly: np.ndarray, colz: np.ndarray, rowx: np.ndarray,
                 rowy: np.ndarray, rowz: np.ndarray, bt: np.ndarray, pose_t: np.ndarray, geo: np.ndarray,
                 spans: np.ndarray, samples: np.ndarray, first_sample: np.ndarray, bounds: np.ndarray,
                 slice_lut: np.ndarray, stride: int, top_sample: int) -> int:
    """Decide what one depth frame sees, clear before mark; returns the number of voxels set free (-1: the rays do not
    fit the image, nothing done).

    vox (n, n, S+1) uint8 states; decided (n, n) int32 bit mask of the slices this frame decided, and MARKED where a
    point marked the column (out); depth (H, W)
    uint16 raw, ``factor`` mm per unit; intr (fx, fy, cx, cy, min_depth, max_depth mm); cam_from_odom (3, 4); colx..rowz
    the base-frame ray of sampled pixel (u, v) per raw unit as col[u] + row[v] (float32, every ``stride``-th), bt (3,)
    float32 the camera's origin in the base frame, pose_t (x, z, cos, sin) float32 the robot's pose; geo (x0, z0,
    res, margin, max_range^2, min_height, max_height, min_height_neg, body_hw, body_hd, body_top, cam_y_odom,
    robot_slices K); spans (n, 2) int32 per row the columns [a, b) of the view to test; samples (M,) heights mm of
    the obstacle-slice samples by slice, slice k's from first_sample[k] to first_sample[k + 1] (first_sample
    (S + 2,)); bounds (S + 2,) the slices' boundaries, mm; slice_lut: the slice of a height (mm above min_height)
    // 10; stride: pixels between marks;
    top_sample: the index in ``samples`` of the highest sample of slice K.

    1. Clearing: every column in ``spans`` is projected into the image: its floor sample (y = 0) decides the floor
       slice (the ray toward it ending in the floor band, near it: floor; below min_height_neg: a hole), and each
       obstacle slice is free when every one of its samples' returns lies beyond it by more than ``margin`` (slices
       above the robot's, K, only when they are occupied: the rest never matters), the pixel's own ray (not the
       sample's exact one) crossing the column within the slice (within half a pixel's footprint); with the floor
       reached and both the lowest sample of slice 1 and the top one of slice K seen through, slices 1..K are free
       at once. Pixels with no return decide nothing free; but an occupied slice above the robot's whose samples'
       rays, within the camera's range, each pass beyond it or come back empty (a ray into the sky, where a ceiling
       would have answered) is forgotten: unknown, not occupied.
    2. Marking: every ``stride``-th pixel's point, outside the body (the footprint's box grown by the margin,
       up to its top) and within max range: an obstacle height marks its slice occupied, a hole the floor slice.
    """
    n = vox.shape[0]
    n_slices = vox.shape[2]
    h, w = depth.shape
    if (colx.shape[0] - 1) * stride >= w or (rowx.shape[0] - 1) * stride >= h or vox.shape[1] != n:
        return -1  # rays for another image size: nothing is read out of bounds
    fx, fy, cx, cy, min_depth, max_depth = intr[0], intr[1], intr[2], intr[3], intr[4], intr[5]
    x0, z0, res, margin, max_r2 = geo[0], geo[1], geo[2], geo[3], geo[4]
    min_h, max_h, min_neg = geo[5], geo[6], geo[7]
    bhw, bhd, btop, cam_y = geo[8], geo[9], geo[10], geo[11]
    k_robot = int(geo[12])
    qyx, qyy, qyz = cam_from_odom[0, 1], cam_from_odom[1, 1], cam_from_odom[2, 1]
    freed = 0
    for jz in range(n):
        a, b = spans[jz, 0], spans[jz, 1]
        if a >= b:
            continue
        zc = z0 + (jz + 0.5) * res
        for ix in range(a, b):
            xc = x0 + (ix + 0.5) * res
            q0x = cam_from_odom[0, 0] * xc + cam_from_odom[0, 2] * zc + cam_from_odom[0, 3]
            q0y = cam_from_odom[1, 0] * xc + cam_from_odom[1, 2] * zc + cam_from_odom[1, 3]
            q0z = cam_from_odom[2, 0] * xc + cam_from_odom[2, 2] * zc + cam_from_odom[2, 3]
            bits = 0
            through_floor = False  # the ray toward the floor sample reached it (not a low bump short of it)
            # the floor sample, y = 0: where the ray toward it ended (its height along that ray) says floor (within
            # the floor band, the return no nearer than a pixel row's footprint on the floor short of it), a hole
            # (below min_height_neg, beyond it) or nothing
            if q0z > min_depth:
                u = int(math.floor(fx * q0x / q0z + cx + 0.5))
                ve = cy - fy * q0y / q0z
                v = int(math.floor(ve + 0.5))
                if 0 <= u < w and 0 <= v < h:
                    raw = depth[v, u]
                    if raw != 0:
                        d = raw * factor
                        y_ret = cam_y * (1.0 - d / q0z)
                        short = max(margin, 1.5 * q0z * q0z / (fy * max(cam_y, 1.0)))
                        if y_ret < min_neg:
                            vox[jz, ix, 0] = OCCUPIED
                            bits |= 1
                        elif y_ret < min_h and d >= q0z - short:
                            vox[jz, ix, 0] = FREE
                            bits |= 1
                            # the pixel's own ray crosses the column this high (its row is not the exact one)
                            if d >= q0z - margin and (ve - v) * q0z / fy * qyy <= min_h:
                                through_floor = True
            # the obstacle slices up to the robot's: when the ray toward the floor sample reached it and the ray
            # through the top sample of slice K passes beyond, every ray between them does (an occluder between
            # would be marked in this column by the marking below, clear before mark): all free at once
            # (the floor ray may end at a face just short of the floor sample, within the margin: the lowest
            # obstacle sample must be seen through as well)
            if through_floor:
                seen_through = True
                for s in (first_sample[1], top_sample):
                    y = samples[s]
                    qz = q0z + y * qyz
                    if qz <= min_depth:
                        seen_through = False
                        break
                    u = int(math.floor(fx * (q0x + y * qyx) / qz + cx + 0.5))
                    ve = cy - fy * (q0y + y * qyy) / qz
                    v = int(math.floor(ve + 0.5))
                    if not (0 <= u < w and 0 <= v < h) or (s == top_sample and (ve - v) * qz / fy * qyy < -10.0):
                        seen_through = False
                        break
                    raw = depth[v, u]
                    if raw == 0 or raw * factor <= qz + margin:
                        seen_through = False
                        break
                if seen_through:
                    for k in range(1, k_robot + 1):
                        if vox[jz, ix, k] != FREE:
                            vox[jz, ix, k] = FREE
                            freed += 1
                    bits |= ((1 << (k_robot + 1)) - 1) & ~1
            # else, and above the robot's slice where occupied: each slice free when all its samples are seen through
            for k in range(1, n_slices):
                if (bits >> k) & 1:
                    continue
                state = vox[jz, ix, k]
                if k > k_robot and state != OCCUPIED:
                    continue
                through = True
                # above the robot's slice, an occupied mark that no sample's ray meets (each passes beyond it, or comes
                # back empty: no return within range, a ray into the sky where a ceiling would have answered) is
                # forgotten: unknown, no longer occupied
                unblocked = k > k_robot
                lo, hi = bounds[k], bounds[k + 1]
                for s in range(first_sample[k], first_sample[k + 1]):
                    y = samples[s]
                    qz = q0z + y * qyz
                    if qz > max_depth:
                        through = unblocked = False
                        break
                    if qz <= min_depth:  # too near the camera to be seen: neither seen through nor met
                        through = False
                        continue
                    u = int(math.floor(fx * (q0x + y * qyx) / qz + cx + 0.5))
                    ve = cy - fy * (q0y + y * qyy) / qz
                    v = int(math.floor(ve + 0.5))
                    # where the pixel's own ray crosses the column, within half its footprint (a slice thinner
                    # than a pixel there is crossed by the pixel's cone, not by its centre ray)
                    y_pixel = y + (ve - v) * qz / fy * qyy
                    half_px = 0.5 * qz / fy * abs(qyy)
                    if u < 0 or u >= w or v < 0 or v >= h or y_pixel < lo - half_px or y_pixel > hi + half_px:
                        through = unblocked = False
                        break
                    raw = depth[v, u]
                    if raw == 0:
                        through = False
                    elif raw * factor <= qz + margin:
                        through = unblocked = False
                        break
                if through:
                    if state != FREE:
                        vox[jz, ix, k] = FREE
                        freed += 1
                    bits |= 1 << k
                elif unblocked:
                    vox[jz, ix, k] = UNKNOWN
            decided[jz, ix] |= bits
    # 2. marking: each sampled pixel's point from the base-frame rays (outer sums), tested in the cheapest order
    # (no return, height, body, range), then placed in the odometry frame by the robot's pose
    px0, pz0, pc, ps = pose_t[0], pose_t[1], pose_t[2], pose_t[3]
    btx, bty, btz = bt[0], bt[1], bt[2]
    inv_res = 1.0 / res
    n_lut = slice_lut.shape[0]
    for vi in range(rowx.shape[0]):
        line = depth[vi * stride]
        rx, ry, rz = rowx[vi], rowy[vi], rowz[vi]
        for ui in range(colx.shape[0]):
            raw = line[ui * stride]
            if raw == 0:
                continue
            d = np.float32(raw)
            by = bty + d * (coly[ui] + ry)
            if by >= min_neg and (by < min_h or by > max_h):
                continue  # floor (the clearing decides it) or above the band
            bx = btx + d * (colx[ui] + rx)
            bz = btz + d * (colz[ui] + rz)
            if abs(bx) <= bhw and abs(bz) <= bhd and by <= btop:
                continue  # the robot's own body
            if bx * bx + bz * bz > max_r2:
                continue
            ix = int(math.floor((pc * bx + ps * bz + px0 - x0) * inv_res))
            jz = int(math.floor((-ps * bx + pc * bz + pz0 - z0) * inv_res))
            if ix < 0 or ix >= n or jz < 0 or jz >= n:
                continue
            k = 0 if by < min_neg else slice_lut[min(int((by - min_h) * 0.1), n_lut - 1)]
            vox[jz, ix, k] = OCCUPIED
            decided[jz, ix] |= (1 << k) | MARKED
    return freed


@jit_cached
def frame_views(vox: np.ndarray, decided: np.ndarray, full: int, observed: np.ndarray, seen: np.ndarray,
                seen_now: np.ndarray, moving_mark: np.ndarray, cleared: bool) -> None:
    """After a camera's frame (``decided`` (n, n) int32 its bits): ``observed`` the columns whose floor and slices
    up to the robot's (``full``'s bits) it decided, ``seen`` those whose obstacle it sees now -- it marked them, or
    found their floor a hole (bool (n, n) each, overwritten); ``seen_now`` accumulates the bits; a column observed
    and not marked loses its moving obstacle's mark (``moving_mark`` -inf). A frame that only marked (not
    ``cleared``) adds its marks to ``seen`` and leaves ``observed`` as the last clearing frame left it."""
    n = decided.shape[0]
    if not cleared:
        for jz in range(n):
            for ix in range(n):
                d = decided[jz, ix]
                if d != 0:
                    seen_now[jz, ix] |= d
                    if (d & MARKED) != 0:
                        seen[jz, ix] = True
        return
    for jz in range(n):
        for ix in range(n):
            d = decided[jz, ix]
            obs = (d & full) == full
            marked = (d & MARKED) != 0
            observed[jz, ix] = obs
            seen[jz, ix] = marked or ((d & 1) != 0 and vox[jz, ix, 0] == OCCUPIED)
            seen_now[jz, ix] |= d
            if obs and not marked:
                moving_mark[jz, ix] = -np.inf


@jit_cached
def view_spans(px: np.ndarray, pz: np.ndarray, ox: float, oz: float, max_range: float, slack: float, x0: float,
               z0: float, res: float, out: np.ndarray) -> None:
    """Per row jz of the grid (out (n, 2) int32, rows along Z from z0, cells ``res`` mm from x0), the columns
    [a, b) within ``max_range`` + ``slack`` of the camera's ground point (ox, oz) mm and inside the convex polygon
    (px, pz) (V,) mm, ``slack`` to spare; rows outside either: a = b = 0."""
    n = out.shape[0]
    r = max_range + slack
    nv = px.shape[0]
    for jz in range(n):
        zc = z0 + (jz + 0.5) * res
        dz = zc - oz
        out[jz, 0] = 0
        out[jz, 1] = 0
        if abs(dz) > r:
            continue
        half = math.sqrt(max(r * r - dz * dz, 0.0))
        lo, hi = ox - half, ox + half
        plo, phi = np.inf, -np.inf
        for i in range(nv):  # each edge of the polygon: where it crosses this row's band
            x1, z1 = px[i], pz[i]
            x2, z2 = px[i - 1], pz[i - 1]
            if zc < min(z1, z2) - slack or zc > max(z1, z2) + slack:
                continue
            if abs(z2 - z1) < 1e-9:
                plo = min(plo, min(x1, x2))
                phi = max(phi, max(x1, x2))
            else:
                t = min(max((zc - z1) / (z2 - z1), 0.0), 1.0)
                xs = x1 + t * (x2 - x1)
                plo = min(plo, xs)
                phi = max(phi, xs)
        if plo == np.inf:
            continue
        lo, hi = max(lo, plo - slack), min(hi, phi + slack)
        a = int(min(max(math.floor((lo - x0) / res), 0.0), n))
        b = int(min(max(math.ceil((hi - x0) / res), 0.0), n))
        out[jz, 0] = a
        out[jz, 1] = max(b, a)


@jit_cached
def laser_scan(vox: np.ndarray, decided: np.ndarray, ox: float, oz: float, angles: np.ndarray, near: np.ndarray,
               dist: np.ndarray, hit: np.ndarray, geo: np.ndarray, k_lo: int, k_hi: int, k_mark: int) -> None:
    """A laser's readings decide the slices ``k_lo``..``k_hi``: along each ray (odometry frame, angle rad from +Z
    towards +X, from (ox, oz) mm) the cells from its near limit to its end are free there, the end cell's slice
    ``k_mark`` occupied where ``hit`` (a 2D laser: one slice, its own; another laserrgbd's scan: the floor and
    every slice up to the robot's, a hit in the lowest). geo as camera_frame's (x0, z0, res)."""
    n = vox.shape[0]
    x0, z0, res = geo[0], geo[1], geo[2]
    step = res * 0.5
    bits = 0
    for k in range(k_lo, k_hi + 1):
        bits |= 1 << k
    for i in range(angles.shape[0]):
        sa, ca = math.sin(angles[i]), math.cos(angles[i])
        r = near[i]
        end = dist[i]
        while r < end - step:
            ix = int(math.floor((ox + r * sa - x0) / res))
            jz = int(math.floor((oz + r * ca - z0) / res))
            if 0 <= ix < n and 0 <= jz < n:
                for k in range(k_lo, k_hi + 1):
                    vox[jz, ix, k] = FREE
                decided[jz, ix] |= bits
            r += step
        if hit[i]:
            ix = int(math.floor((ox + end * sa - x0) / res))
            jz = int(math.floor((oz + end * ca - z0) / res))
            if 0 <= ix < n and 0 <= jz < n:
                vox[jz, ix, k_mark] = OCCUPIED
                decided[jz, ix] |= (1 << k_mark) | MARKED


@jit_cached
def mark_points(vox: np.ndarray, decided: np.ndarray, px: np.ndarray, py: np.ndarray, pz: np.ndarray,
                geo: np.ndarray, slice_lut: np.ndarray) -> None:
    """Points (odometry frame, mm) mark their voxels: obstacle heights their slice, holes the floor slice."""
    n = vox.shape[0]
    x0, z0, res, min_h, max_h, min_neg = geo[0], geo[1], geo[2], geo[5], geo[6], geo[7]
    for i in range(px.shape[0]):
        y = py[i]
        if y < min_neg:
            k = 0
        elif min_h <= y <= max_h:
            k = slice_lut[min(int((y - min_h) * 0.1), slice_lut.shape[0] - 1)]
        else:
            continue
        ix = int(math.floor((px[i] - x0) / res))
        jz = int(math.floor((pz[i] - z0) / res))
        if 0 <= ix < n and 0 <= jz < n:
            vox[jz, ix, k] = OCCUPIED
            decided[jz, ix] |= (1 << k) | MARKED


@jit_cached
def columns(vox: np.ndarray, k_robot: int, tops: np.ndarray, state: np.ndarray, top: np.ndarray,
            low_free: np.ndarray, mask: np.ndarray) -> None:
    """Each column's (those of ``mask`` (n, n) bool) state (0 free, 100 occupied, 101 hole, 255 unknown), the top
    (mm) of its highest occupied slice, and whether its floor and slices up to ``k_robot`` are free (``low_free``,
    whatever lies above): occupied if any obstacle slice is; a hole if its floor is; free if low_free; unknown
    otherwise. tops (S+1,) the upper bound of each slice, mm."""
    n, _, n_slices = vox.shape
    for jz in range(n):
        for ix in range(n):
            if not mask[jz, ix]:
                continue
            low = vox[jz, ix, 0] == FREE
            k = 1
            while low and k <= k_robot:
                low = vox[jz, ix, k] == FREE
                k += 1
            low_free[jz, ix] = low
            hi = 0
            for k in range(n_slices - 1, 0, -1):
                if vox[jz, ix, k] == OCCUPIED:
                    hi = k
                    break
            if hi:
                state[jz, ix] = 100
                top[jz, ix] = int(tops[hi])
                continue
            top[jz, ix] = 0
            if vox[jz, ix, 0] == OCCUPIED:
                state[jz, ix] = 101
                continue
            state[jz, ix] = 0 if low else 255


@jit_cached
def front_times(arrival: np.ndarray, passable: np.ndarray, source: np.ndarray, t_obs: np.ndarray, res: float,
                speed: float) -> None:
    """The earliest time (s) a front moving at ``speed`` mm/s out of the ``source`` cells (and from beyond the map's
    edge) reaches each ``passable`` cell, 8-connected (``speed`` already raised to cover the octile metric's
    detour); +inf where it cannot. A passable cell c cannot be entered while it was observed, so its time is
    max(time(n), t_obs(c)) + d(n, c) / speed over its neighbours n, a source neighbour's front starting at the
    boundary between them (half a cell nearer). Exact (Dijkstra over the cells: the relation is monotone), and
    recomputed from the current cells every time: a front's progress persists as the cells it reached (the caller
    makes them unknown), its predictions do not."""
    n = arrival.shape[0]
    straight, diagonal = res / speed, res * math.sqrt(2.0) / speed
    half = 0.5 * res / speed
    arrival[:] = np.inf
    heap = [(np.inf, np.int64(0))]
    heap.pop()
    for jz in range(n):
        for ix in range(n):
            if not passable[jz, ix]:
                continue
            best = np.inf
            t0 = t_obs[jz, ix]
            for dz in range(-1, 2):
                for dx in range(-1, 2):
                    if dx == 0 and dz == 0:
                        continue
                    a, b = jz + dz, ix + dx
                    if a < 0 or a >= n or b < 0 or b >= n or source[a, b]:
                        step = diagonal if dx != 0 and dz != 0 else straight
                        cand = t0 + step - half
                        if cand < best:
                            best = cand
            if best < np.inf:
                arrival[jz, ix] = best
                heapq.heappush(heap, (best, np.int64(jz * n + ix)))
    while len(heap):
        t, idx = heapq.heappop(heap)
        jz, ix = idx // n, idx % n
        if t > arrival[jz, ix]:
            continue
        for dz in range(-1, 2):
            for dx in range(-1, 2):
                if dx == 0 and dz == 0:
                    continue
                a, b = jz + dz, ix + dx
                if a < 0 or a >= n or b < 0 or b >= n or not passable[a, b]:
                    continue
                step = diagonal if dx != 0 and dz != 0 else straight
                cand = max(t, t_obs[a, b]) + step
                if cand < arrival[a, b]:
                    arrival[a, b] = cand
                    heapq.heappush(heap, (cand, np.int64(a * n + b)))


@jit_cached
def rasterise_box(mask: np.ndarray, base_to_odom: np.ndarray, hw: float, hd: float, geo: np.ndarray) -> None:
    """Set the cells whose centre lies in the rectangle |x| <= hw, |z| <= hd of a base frame (base_to_odom (3, 4)),
    plus those its corners and edges cross (sampled every quarter cell): the footprint's columns."""
    n = mask.shape[0]
    x0, z0, res = geo[0], geo[1], geo[2]
    step = res * 0.25
    nx = int(math.ceil(2 * hw / step)) + 1
    nz = int(math.ceil(2 * hd / step)) + 1
    ex, ez = hw - 1e-3, hd - 1e-3  # the edges themselves excluded: a cell the footprint only touches is not under it
    for i in range(nx):
        bx = -ex + min(i * step, 2 * ex)
        for j in range(nz):
            bz = -ez + min(j * step, 2 * ez)
            px = base_to_odom[0, 0] * bx + base_to_odom[0, 2] * bz + base_to_odom[0, 3]
            pz = base_to_odom[2, 0] * bx + base_to_odom[2, 2] * bz + base_to_odom[2, 3]
            ix = int(math.floor((px - x0) / res))
            jz = int(math.floor((pz - z0) / res))
            if 0 <= ix < n and 0 <= jz < n:
                mask[jz, ix] = True
