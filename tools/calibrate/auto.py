"""The automatic steps over several cameras: level each from the floor, then align overlapping ones.

Each step proposes, per camera, a new pose of the node its pose is edited on (``mounts``) with the
residuals before and after (mm); nothing is applied until the caller applies the proposal (the panel
after the user accepts it; ``rc-calibrate --auto`` at once, step after step). Frames and units as in
``mounts``: the laser base frame (floor y = 0), mm and rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from innermodel import InnerModel

from . import floor, icp
from .frames import CameraFrame, organised_points
from .mounts import Mount, NodePose, node_pose, pose_for, set_node_pose, yaw_pitch_roll

#: pixels used: every n-th row and column of a 640-wide image (scaled to the width)
STEP_AT_640 = 2
#: structure used to align: base-frame heights (mm) above the floor band and below a ceiling
STRUCTURE_MIN_Y, STRUCTURE_MAX_Y = 150.0, 2500.0
#: structure this far at most (mm, z-depth), and this many source points at most
STRUCTURE_MAX_DEPTH, SOURCE_POINTS = 5000.0, 20000
#: structure is averaged over cubes this size (mm) before its local planes are fitted
VOXEL_MM = 25.0
#: a camera is aligned only when at least this fraction of its structure finds a counterpart within 50 mm
MIN_OVERLAP = 0.05


@dataclass
class Proposal:
    """One camera's outcome of a step: the mount node's pose ``before`` and proposed ``after`` (None: not
    estimated, ``note`` says why), the residual before and after (mm) and what it measures."""

    camera: str
    node: str
    step: str
    before: NodePose
    after: NodePose | None
    residual_before: float = math.nan
    residual_after: float = math.nan
    residual: str = ""
    note: str = ""
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready: poses as {tx, ty, tz mm, rx, ry, rz rad}."""
        def num(v: float) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v), 3)
        return {"camera": self.camera, "node": self.node, "step": self.step, "before": self.before.as_dict(),
                "after": None if self.after is None else self.after.as_dict(),
                "residual_mm": {"what": self.residual, "before": num(self.residual_before),
                                "after": num(self.residual_after)},
                "note": self.note, **self.extra}


def step_for(frame: CameraFrame) -> int:
    """Pixel step for a frame (every 2nd at 640 px wide, every pixel at 320)."""
    return max(1, round(STEP_AT_640 * frame.camera.width / 640))


def apply(im: InnerModel, proposals: list[Proposal]) -> int:
    """Set every estimated proposal's pose on its node; how many were applied."""
    n = 0
    for p in proposals:
        if p.after is not None:
            set_node_pose(im, p.node, p.after)
            n += 1
    return n


def level(im: InnerModel, mounts: dict[str, Mount], frames: dict[str, CameraFrame], *, base_id: str,
          seed: int = 0) -> list[Proposal]:
    """Per camera: fit the floor (RANSAC) and propose the height, pitch and roll it gives (yaw and the
    horizontal position kept). Residual: RMS height (base frame y, mm) of the floor's points."""
    out = []
    for cam, frame in frames.items():
        mount = mounts[cam]
        before = node_pose(im, mount.node)
        b_from_c = im.transformation_matrix(base_id, cam)
        pts = organised_points(frame, step=step_for(frame)).reshape(-1, 3)
        fit = floor.fit_floor(pts, up=b_from_c[1, :3], height=float(b_from_c[1, 3]), seed=seed)
        prop = Proposal(cam, mount.node, "level", before, None, residual="floor height RMS")
        if fit is None:
            prop.note = "no floor found (too few points on a plane near the expected floor): pose kept"
            out.append(prop)
            continue
        new = floor.level(b_from_c, fit)
        prop.after = pose_for(im, mount, new, base_id=base_id)
        prop.residual_before = _rms(floor.floor_heights(fit.inliers, b_from_c))
        prop.residual_after = _rms(floor.floor_heights(fit.inliers, new))
        _, pitch, roll = yaw_pitch_roll(new[:3, :3])
        prop.extra = {"floor_points": len(fit.inliers), "height_mm": round(fit.height, 1),
                      "pitch_deg": round(math.degrees(pitch), 3), "roll_deg": round(math.degrees(roll), 3)}
        out.append(prop)
    return out


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v)))) if len(v) else math.nan


def structure(frame: CameraFrame, base_from_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A camera's structure in the base frame: local plane centroids (K, 3) mm above the floor band and
    their unit normals (K, 3) (``icp.local_planes``)."""
    p = organised_points(frame, step=step_for(frame)).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1) & (p[:, 2] <= STRUCTURE_MAX_DEPTH)]
    rot, t = base_from_camera[:3, :3], base_from_camera[:3, 3]
    pb = p @ rot.T + t
    pb = pb[(pb[:, 1] >= STRUCTURE_MIN_Y) & (pb[:, 1] <= STRUCTURE_MAX_Y)]
    return icp.local_planes(icp.voxel_means(pb, voxel=VOXEL_MM), origin=t)


def align(im: InnerModel, mounts: dict[str, Mount], frames: dict[str, CameraFrame], *, base_id: str,
          reference: str | None = None) -> list[Proposal]:
    """Yaw and horizontal offset of each camera from the structure it shares with cameras already placed,
    starting from ``reference`` (default: the first camera), which keeps its pose. A camera with no
    overlap, or whose overlap leaves a direction unconstrained, keeps its pose and says so. Residual:
    point-to-plane RMS of the correspondences within 100 mm, mm."""
    cams = list(frames)
    if not cams:
        return []
    ref = reference if reference is not None else cams[0]
    if ref not in frames:
        raise ValueError(f"reference camera {ref!r} has no frame (cameras: {', '.join(cams)})")
    poses = {c: im.transformation_matrix(base_id, c) for c in cams}
    clouds = {c: structure(frames[c], poses[c]) for c in cams}
    rng = np.random.default_rng(0)
    placed = [ref]
    out = {ref: Proposal(ref, mounts[ref].node, "align", node_pose(im, mounts[ref].node), None,
                         residual="point-to-plane RMS", note="the reference: pose kept")}
    results: dict[str, tuple[icp.Alignment | None, str]] = {}
    progress = True
    while progress:
        progress = False
        target = icp.Target(np.concatenate([clouds[c][0] for c in placed]),
                            np.concatenate([clouds[c][1] for c in placed]))
        for cam in cams:
            if cam in placed:
                continue
            src, nrm = clouds[cam]
            if len(src) > SOURCE_POINTS:
                pick = rng.choice(len(src), SOURCE_POINTS, replace=False)
                src, nrm = src[pick], nrm[pick]
            res = icp.align(src, target, normals=nrm) if len(src) >= icp.MIN_PAIRS else None
            if res is None or res.overlap < MIN_OVERLAP:
                results[cam] = (res, "no overlap with " + ", ".join(placed))
                continue
            if not res.constrained:
                results[cam] = (res, f"overlap with {', '.join(placed)} leaves {res.weak} unconstrained "
                                     "(one flat surface?)")
                continue
            poses[cam] = res.correction @ poses[cam]
            rot, t = res.correction[:3, :3], res.correction[:3, 3]
            clouds[cam] = (clouds[cam][0] @ rot.T + t, clouds[cam][1] @ rot.T)
            results[cam] = (res, f"aligned to {', '.join(placed)}")
            placed.append(cam)
            progress = True
            break  # the target grew: rebuild it
    for cam in cams:
        if cam == ref:
            continue
        mount = mounts[cam]
        res, note = results.get(cam, (None, "no overlap"))
        prop = Proposal(cam, mount.node, "align", node_pose(im, mount.node), None, residual="point-to-plane RMS",
                        note=note if cam in placed else note + ": pose kept")
        if res is not None:
            prop.residual_before, prop.extra = res.rms_before, {"overlap": round(res.overlap, 3), "pairs": res.pairs,
                                                           "sigma_mm": round(res.sigma, 2)}
            if cam in placed:
                prop.after = pose_for(im, mount, poses[cam], base_id=base_id)
                prop.residual_after = res.rms_after
                prop.extra.update(yaw_deg=round(math.degrees(res.yaw), 3), dx_mm=round(res.dx, 1),
                                  dz_mm=round(res.dz, 1))
        out[cam] = prop
    return [out[c] for c in cams]
