"""The calibration being edited: the robot's InnerModel with each camera's mount, laserrgbd's scan
parameters, the latest frame of each camera, and what Save and Revert do. No viser, no Zenoh: the panel
and the headless command drive it, tests call it directly.

Frames and units as in ``mounts``: the laser base frame (LaserBaseID; floor y = 0), mm and rad.
"""

from __future__ import annotations

import math
import re
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from innermodel import InnerModel
from rclaser.components.laserrgbd import LaserRGBDSettings, ScanSpec
from rclaser.components.runtime.conf import Config

from . import auto
from .frames import CameraFrame
from .mounts import Mount, NodePose, node_pose, pose_for, prepare_mounts, set_node_pose

#: laserrgbd's keys the panel edits, and the ScanSpec field of each
SPEC_KEYS = {"LaserSize": "laser_size", "FOV": "fov", "MinRange": "min_range", "MaxRange": "max_range",
             "MinHeight": "min_height", "MaxHeight": "max_height", "MinHeightNeg": "min_height_neg"}


def backup(path: Path) -> Path:
    """Copy ``path`` to ``path.YYYYmmdd-HHMMSS.bak`` (a new name each time); the copy's path."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = path.with_name(f"{path.name}.{stamp}.bak")
    k = 2
    while out.exists():
        out, k = path.with_name(f"{path.name}.{stamp}-{k}.bak"), k + 1
    shutil.copy2(path, out)
    return out


def set_conf_keys(path: Path, values: dict[str, str]) -> None:
    """Rewrite ``Key = value`` lines of a ``.conf`` for ``values`` (text), keeping every other line, its
    comments and its spacing; a key not in the file is appended."""
    lines = path.read_bytes().decode("utf-8").splitlines(keepends=True)  # line ends kept as they are
    left = dict(values)
    for i, raw in enumerate(lines):
        body = raw.rstrip("\r\n")
        end = raw[len(body):]
        hash_at = re.search(r"\s#", body)  # a '#' after white space starts a comment (as conf.py reads it)
        text, comment = (body[:hash_at.start()], body[hash_at.start():]) if hash_at else (body, "")
        m = re.match(r"^(\s*)([^#=\s][^=]*?)(\s*=\s*)(\S.*?|)(\s*)$", text)
        if m and m.group(2) in left:
            lines[i] = f"{m.group(1)}{m.group(2)}{m.group(3)}{left.pop(m.group(2))}{m.group(5)}{comment}{end}"
    if left:
        if lines and not lines[-1].endswith("\n"):
            lines[-1] += "\n"
        lines += [f"{k} = {v}\n" for k, v in left.items()]
    path.write_bytes("".join(lines).encode("utf-8"))


def conf_text(value: float) -> str:
    """A number as a .conf value (integers without a decimal point)."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


class CalibrationSession:
    """One robot's calibration: ``settings`` from its laserrgbd ``.conf`` (``cfg``), its InnerModel with a
    mount per camera (``mounts``; transforms inserted where a camera had none) and the latest frame of
    each camera (``frames``)."""

    def __init__(self, cfg: Config, settings: LaserRGBDSettings) -> None:
        self.cfg = cfg
        self.conf_path = Path(cfg.conf.path)
        self.im_path = Path(cfg["InnerModelPath"])
        self.base_id = settings.base_id
        self.spec: ScanSpec = settings.spec
        self.file_spec: ScanSpec = settings.spec
        self.decimation = max(1, settings.decimation)
        self.frames: dict[str, CameraFrame] = {}
        self.saved: list[str] = []  # what the last save wrote (paths)
        self._load(settings.innermodel)

    def _load(self, im: InnerModel) -> None:
        self.im = im
        self.cameras = [n.id for n in im.nodes_of_type("rgbd")]
        self.mounts: dict[str, Mount] = prepare_mounts(im, base_id=self.base_id, cameras=self.cameras)
        self.file_poses = {c: node_pose(im, m.node) for c, m in self.mounts.items()}
        self.version = 0  # bumped by every change of a pose or a parameter

    # ----------------------------------------------------------------- poses
    def pose(self, camera: str) -> NodePose:
        """The pose of ``camera``'s mount node, as edited."""
        return node_pose(self.im, self.mounts[camera].node)

    def set_pose(self, camera: str, pose: NodePose) -> None:
        """Give ``camera``'s mount node ``pose`` (tx, ty, tz mm; rx, ry, rz rad)."""
        set_node_pose(self.im, self.mounts[camera].node, pose)
        self.version += 1

    def base_from_camera(self, camera: str) -> np.ndarray:
        """4x4 laser-base-from-camera matrix with the edited poses."""
        return self.im.transformation_matrix(self.base_id, camera)

    def set_base_from_camera(self, camera: str, matrix: np.ndarray) -> NodePose:
        """Put ``camera`` at the 4x4 base pose ``matrix`` (the gizmo): solved for its mount node."""
        pose = pose_for(self.im, self.mounts[camera], matrix, base_id=self.base_id)
        self.set_pose(camera, pose)
        return pose

    def changed(self) -> dict[str, NodePose]:
        """Cameras whose pose differs from the file's, with the new pose."""
        out = {}
        for cam in self.cameras:
            a, b = self.pose(cam).as_dict(), self.file_poses[cam].as_dict()
            if any(abs(a[k] - b[k]) > 1e-9 for k in a):
                out[cam] = self.pose(cam)
        return out

    # ------------------------------------------------------------ parameters
    def set_params(self, **values: float) -> ScanSpec:
        """Change scan parameters by their .conf names (LaserSize, FOV rad, MinRange ... mm); ValueError
        for an impossible combination (nothing changes then)."""
        unknown = set(values) - set(SPEC_KEYS)
        if unknown:
            raise ValueError(f"not a scan parameter: {', '.join(sorted(unknown))}")
        fields = {SPEC_KEYS[k]: (int(v) if k == "LaserSize" else float(v)) for k, v in values.items()}
        self.spec = replace(self.spec, **fields)  # ScanSpec checks itself
        self.version += 1
        return self.spec

    def param_values(self) -> dict[str, float]:
        """The scan parameters by .conf name."""
        return {k: getattr(self.spec, f) for k, f in SPEC_KEYS.items()}

    # ------------------------------------------------------------ automatic
    def auto_level(self, *, seed: int = 0) -> list[auto.Proposal]:
        """Floor levelling proposals for every camera with a frame (nothing applied)."""
        return auto.level(self.im, self.mounts, self.frames, base_id=self.base_id, seed=seed)

    def auto_align(self, *, reference: str | None = None) -> list[auto.Proposal]:
        """ICP alignment proposals for the cameras with a frame (nothing applied)."""
        return auto.align(self.im, self.mounts, self.frames, base_id=self.base_id, reference=reference)

    def accept(self, proposals: list[auto.Proposal]) -> int:
        """Apply the estimated proposals; how many."""
        n = auto.apply(self.im, proposals)
        self.version += 1
        return n

    # ------------------------------------------------------------ save, revert
    def save(self, *, innermodel_out: Path | None = None, conf_out: Path | None = None) -> list[str]:
        """Write the InnerModel with the edited poses (to ``innermodel_out``, default its own file, which is
        first copied to a timestamped ``.bak``) and the changed scan parameters into the ``.conf`` (likewise).
        Returns what was written."""
        written = []
        target = Path(innermodel_out) if innermodel_out else self.im_path
        if target.exists() and target.resolve() == self.im_path.resolve():
            written.append(f"backup {backup(self.im_path)}")
        self.im.save(target)
        written.append(str(target))
        params = {k: conf_text(v) for k, v in self.param_values().items()
                  if not math.isclose(v, getattr(self.file_spec, SPEC_KEYS[k]), rel_tol=0, abs_tol=1e-12)}
        if params:
            conf = Path(conf_out) if conf_out else self.conf_path
            if conf.resolve() == self.conf_path.resolve():
                written.append(f"backup {backup(self.conf_path)}")
            else:
                shutil.copy2(self.conf_path, conf)
            set_conf_keys(conf, params)
            written.append(f"{conf} ({', '.join(f'{k} = {v}' for k, v in params.items())})")
        if target.resolve() == self.im_path.resolve():
            self.file_poses = {c: self.pose(c) for c in self.cameras}
        self.file_spec = self.spec
        self.saved = written
        return written

    def revert(self) -> None:
        """Back to the poses and parameters in the files (as last read or saved)."""
        for cam, pose in self.file_poses.items():
            set_node_pose(self.im, self.mounts[cam].node, pose)
        self.spec = self.file_spec
        self.version += 1
