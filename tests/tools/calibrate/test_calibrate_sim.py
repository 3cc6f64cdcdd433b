"""Calibration practice in lockstep (deploy/calibrate.yaml): the simulator and its cameras render the true
robot while laserrgbd reads a mis-calibrated copy (mounts off by 25-40 mm in height and 2-4 degrees in
tilt and roll); a second laserrgbd on the true InnerModel fuses the same frames, as the reference. The
calibration session levels every camera from the frames on the bus, Save rewrites the copy, laserrgbd's
reloadConfig picks it up, and its hits come back to within 20 mm of the reference's.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from helpers import REPO
from rclaser.components.laserrgbd import LaserRGBD, load_settings
from rclaser.components.lib.frame_checks import plausible_camera
from rclaser.components.runtime.component_conf import load_config
from rclaser.components.runtime.conf import Entry, load_conf
from rclaser.components.runtime.lockstep import Lockstep
from rclaser.components.runtime.proxies import CommonBehaviorPrx
from rclaser.interfaces import keys
from rclaser.interfaces import messages as m
from rclaser.tools.calibrate.frames import CameraFrame
from rclaser.tools.calibrate.session import CalibrationSession

DEPLOY = REPO / "deploy"


def hit_errors(scan: m.TLaserData, reference: m.TLaserData) -> tuple[np.ndarray, float]:
    """|dist - reference dist| (mm) of the beams both hit, and the fraction of beams whose state differs."""
    a, b = np.asarray(scan.state), np.asarray(reference.state)
    both = (a == m.BeamState.HIT) & (b == m.BeamState.HIT)
    return np.abs(np.asarray(scan.dist)[both] - np.asarray(reference.dist)[both]), float(np.mean(a != b))


@pytest.mark.slow
def test_perturb_calibrate_save_reload_and_the_scan_snaps_back(tmp_path):
    perturbed = tmp_path / "sim_robot_perturbed.xml"
    shutil.copy(DEPLOY / "innermodel" / "sim_robot_perturbed.xml", perturbed)
    conf = tmp_path / "calibrate-laserrgbd.conf"
    text = (DEPLOY / "conf" / "calibrate-laserrgbd.conf").read_text()
    conf.write_text(text.replace("../innermodel/sim_robot_perturbed.xml", str(perturbed)))
    ls = Lockstep.from_deployment(DEPLOY / "calibrate.yaml", folder=tmp_path, exclude=["laserrgbd"])
    ls.add_conf(LaserRGBD, load_conf(conf))
    reference = load_conf(conf).merged([Entry("Name", "laserrgbd-true", None, origin="test"),
                                        Entry("InnerModelPath", str(DEPLOY / "innermodel" / "sim_robot.xml"), None,
                                              origin="test")], override=True)
    ls.add_conf(LaserRGBD, reference)
    scans: dict[str, m.TLaserData] = {}
    depth: dict[str, m.TDepth] = {}
    for name in ("laserrgbd", "laserrgbd-true"):
        ls.bus.subscribe(keys.member_key(name, "Laser", "pushLaserData"),
                         lambda msg, _k, name=name: scans.__setitem__(name, msg))
    ls.bus.subscribe(keys.member_key("*", "CameraRGBDSimple", "pushDepth"),
                     lambda msg, k: depth.__setitem__(keys.component_of(k), msg))
    ls.start()
    try:
        ls.run(1.5)
        before, disagree_before = hit_errors(scans["laserrgbd"], scans["laserrgbd-true"])
        assert np.percentile(before, 95) > 50 or disagree_before > 0.05, "the perturbation shows in the scan"

        cfg = load_config(LaserRGBD, str(conf))
        session = CalibrationSession(cfg, load_settings(cfg))
        for msg in depth.values():
            node_id = msg.header.nodeId  # the camera's InnerModel node
            camera = plausible_camera(msg, session.im.node(node_id))
            session.frames[node_id] = CameraFrame(node_id, msg.array(), float(msg.depthFactor), camera)
        assert set(session.frames) == {"rgbd_front", "rgbd_right", "rgbd_left"}
        proposals = session.auto_level()
        assert all(p.after is not None and p.residual_after < 10 < p.residual_before for p in proposals), \
            [(p.camera, p.note, p.residual_before, p.residual_after) for p in proposals]
        session.accept(proposals)
        session.save()
        assert list(tmp_path.glob("sim_robot_perturbed.xml.*.bak"))  # the mis-calibrated original kept
        ls.bus.proxy(CommonBehaviorPrx, "laserrgbd").reloadConfig()
        scans.clear()
        ls.run(1.0)
        after, disagree_after = hit_errors(scans["laserrgbd"], scans["laserrgbd-true"])
    finally:
        ls.close()
    print("hit error mm before p50/p95", np.percentile(before, [50, 95]), "states differ", disagree_before,
          "after p50/p95/max", np.percentile(after, [50, 95, 100]), "states differ", disagree_after)
    assert len(after) > 100 and np.percentile(after, 95) <= 20.0 and disagree_after < 0.03, \
        (np.percentile(after, [50, 95, 100]), disagree_after, np.percentile(before, [50, 95]), disagree_before)
