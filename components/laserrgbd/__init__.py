"""laserrgbd: the fused virtual laser from RGBD cameras (the paper's core).

This package is the component's public face for tools (calibration, the benches, coverage, the offline fuser) and
for the tests of other parts: they import these names from ``rclaser.components.laserrgbd``, never its modules
(``tests/packaging/test_component_faces.py``). Each is imported on first use (``components/lib/face.py``), so
importing the package costs nothing and cannot close a cycle with the worker. What each is: the manual's "Its
public face".
"""

from rclaser.components.lib.face import lazy_face

#: each exported name and the module of this package that defines it
_FACE = {
    # the fusion core (Eq. 1-2), exactly as the worker runs it: rc-calibrate's preview and laserrgbd-fuse reproduce it
    "ScanSpec": "fusion",  # the scan's geometry (Table I): beams, heights, ranges; mm, rad
    "CameraProjector": "fusion",  # one camera's depth image, in the base frame, into one BeamPartial
    "BeamPartial": "fusion",  # one source's nearest hit and floor per beam, mm
    "combine": "fusion",  # every fresh source's partials into the scan (distances mm, BeamState, near mm)
    "PIXEL_CLASSES": "fusion",  # the names of CameraProjector's per-pixel classes, by code
    # its configuration
    "LaserRGBD": "worker",  # the worker class: its .conf keys (load_config, config_of) and lockstep runs
    "LaserRGBDSettings": "params",  # a .conf's checked settings: ScanSpec, the InnerModel, the robot's body
    "load_settings": "params",  # a Config into LaserRGBDSettings (ConfigError naming the key)
    # the local map
    "MapSpec": "localmap",  # the local map's geometry and rules (LocalMap* keys)
    "LocalMap": "localmap",  # the voxel map: frames decided into it, scans merged with it
    "TICK_EVERY_S": "policy",  # how often the worker ticks its local map, s
}
__all__ = sorted(_FACE)
__getattr__, __dir__ = lazy_face(__name__, _FACE)
